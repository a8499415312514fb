#include "capture/triangulation.h"

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"

namespace facecap {
namespace {

// The distorted pixel of a camera-frame point and d pixel / d point_in_camera (2 x 3).
Eigen::Vector2d ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& p_cam,
                                    Eigen::Matrix<double, 2, 3>* jacobian) {
  const double iz = 1.0 / p_cam.z();
  const double x = p_cam.x() * iz, y = p_cam.y() * iz;
  const double k1 = camera.distortion[0], k2 = camera.distortion[1], p1 = camera.distortion[2],
               p2 = camera.distortion[3], k3 = camera.distortion[4];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  const double fx = camera.K(0, 0), fy = camera.K(1, 1);
  if (jacobian != nullptr) {
    const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
    // d(xd, yd) / d(x, y)
    const double dxx = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    const double dxy = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double dyx = 2.0 * x * y * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double dyy = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    Eigen::Matrix<double, 2, 3> dn;  // d(x, y) / d p_cam
    dn << iz, 0.0, -x * iz, 0.0, iz, -y * iz;
    Eigen::Matrix2d dd;
    dd << fx * dxx, fx * dxy, fy * dyx, fy * dyy;
    *jacobian = dd * dn;
  }
  return Eigen::Vector2d(fx * xd + camera.K(0, 2), fy * yd + camera.K(1, 2));
}

}  // namespace

const OptionTable<TriangulationOptions>& TriangulationOptions::Describe() {
  using O = TriangulationOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_views", &O::min_views, Between(2, 64), "views a triangulated point needs")
          .Add("max_residual_px", &O::max_residual_px, Above(0, 1e4),
               "drop the worst view while its reprojection residual exceeds this, px")
          .Add("gauss_newton_iterations", &O::gauss_newton_iterations, Between(0, 100),
               "Gauss-Newton iterations of the triangulation");
  return table;
}

void TriangulationOptions::Check() const { Describe().CheckRanges(*this, "triangulation"); }

TriangulatedPoint TriangulatePoint(const CameraRig& rig,
                                   const std::vector<PointObservation>& observations,
                                   const TriangulationOptions& options) {
  options.Check();
  const int n = static_cast<int>(observations.size());
  TriangulatedPoint result;
  result.used.assign(n, false);
  std::vector<Eigen::Vector2d> normalized(n);
  for (int i = 0; i < n; ++i) {
    const int c = observations[i].camera;
    if (c < 0 || c >= static_cast<int>(rig.cameras.size())) {
      throw InvalidInput("triangulation: camera index " + std::to_string(c) +
                         " is outside the rig of " + std::to_string(rig.cameras.size()) +
                         " cameras");
    }
    if (!observations[i].pixel.allFinite()) continue;
    normalized[i] = rig.cameras[c].PixelToNormalized(observations[i].pixel);
    result.used[i] = normalized[i].allFinite();
  }
  std::vector<double> residuals(n, 0.0);
  while (true) {
    int count = 0;
    for (int i = 0; i < n; ++i) count += result.used[i];
    result.views_used = count;
    if (count < options.min_views) {
      result.valid = false;
      return result;
    }
    // Linear triangulation: for x_n = (X_c / Z_c, Y_c / Z_c) with X_c = R X + t,
    // (x_n R_3 - R_1) X = t_1 - x_n t_3 and likewise for y (inhomogeneous DLT).
    Eigen::Matrix3d normal_matrix = Eigen::Matrix3d::Zero();
    Eigen::Vector3d normal_rhs = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      if (!result.used[i]) continue;
      const Camera& camera = rig.cameras[observations[i].camera];
      for (int k = 0; k < 2; ++k) {
        const Eigen::RowVector3d row = normalized[i][k] * camera.R.row(2) - camera.R.row(k);
        const double rhs = camera.t[k] - normalized[i][k] * camera.t[2];
        normal_matrix += row.transpose() * row;
        normal_rhs += row.transpose() * rhs;
      }
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(normal_matrix);
    if (eigen.eigenvalues()[0] <= 1e-12 * std::max(1e-300, eigen.eigenvalues()[2])) {
      result.valid = false;  // parallel rays
      return result;
    }
    Eigen::Vector3d x = normal_matrix.ldlt().solve(normal_rhs);
    // Gauss-Newton on the distorted pixel residuals.
    bool in_front = true;
    for (int iteration = 0; iteration < options.gauss_newton_iterations; ++iteration) {
      Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
      Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
      for (int i = 0; i < n && in_front; ++i) {
        if (!result.used[i]) continue;
        const Camera& camera = rig.cameras[observations[i].camera];
        const Eigen::Vector3d p_cam = camera.PointInCamera(x);
        if (p_cam.z() <= 0) {
          in_front = false;
          break;
        }
        Eigen::Matrix<double, 2, 3> j_cam;
        const Eigen::Vector2d r =
            ProjectWithJacobian(camera, p_cam, &j_cam) - observations[i].pixel;
        const Eigen::Matrix<double, 2, 3> j = j_cam * camera.R;
        jtj += j.transpose() * j;
        jtr += j.transpose() * r;
      }
      if (!in_front) break;
      const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
      if (!step.allFinite()) break;
      x += step;
      if (step.norm() < 1e-9) break;
    }
    // Residuals of the views used; drop the worst while it is too large.
    int worst = -1;
    double worst_residual = 0.0, sum_sq = 0.0;
    for (int i = 0; i < n; ++i) {
      if (!result.used[i]) continue;
      const Camera& camera = rig.cameras[observations[i].camera];
      const Eigen::Vector3d p_cam = camera.PointInCamera(x);
      if (p_cam.z() <= 0) in_front = false;
      const double residual = (camera.Project(x) - observations[i].pixel).norm();
      residuals[i] = residual;
      sum_sq += residual * residual;
      if (!(residual <= worst_residual)) {
        worst_residual = residual;
        worst = i;
      }
    }
    if (!in_front || !x.allFinite()) {
      result.valid = false;
      return result;
    }
    if (worst >= 0 && !(worst_residual <= options.max_residual_px)) {
      result.used[worst] = false;
      continue;
    }
    result.valid = true;
    result.point_in_world = x;
    result.rms_residual_px = std::sqrt(sum_sq / count);
    return result;
  }
}

}  // namespace facecap
