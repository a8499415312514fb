#include "landmarks/multiview_landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/log.h"
#include "reconstruct/register.h"

namespace facecap {

void MultiViewLandmarkOptions::Check() const {
  triangulation.Check();
  if (!(max_surface_distance_mm > 0) || !std::isfinite(max_surface_distance_mm)) {
    throw InvalidInput("multi-view landmarks: max_surface_distance_mm must be positive, got " +
                       FormatNumber(max_surface_distance_mm));
  }
  if (!(max_frame_deviation_mm > 0) || !std::isfinite(max_frame_deviation_mm)) {
    throw InvalidInput("multi-view landmarks: max_frame_deviation_mm must be positive, got " +
                       FormatNumber(max_frame_deviation_mm));
  }
}

namespace {

double Median(std::vector<double> values) {
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + mid));
  }
  return m;
}

struct FrameEstimate {
  Eigen::Vector3d point_in_frame0;
  int views = 0;
  double residual_px = 0;
};

struct SurfaceFit {
  bool valid = false;
  SurfaceLocator::Hit hit;
  int views = 0;
  double rms_px = 0;
};

// The surface point whose projections best match the observations (least squares over the
// pixels): Gauss-Newton in the tangent plane, each step re-snapped onto the surface. While the
// largest residual exceeds max_residual_px (and more than min_views remain), the view whose
// removal leaves the smallest largest residual is dropped (leave-one-out: with 3 views and one
// 25 px outlier, least squares spreads the error so that the worst residual can be a good view's).
SurfaceFit FitOnSurface(const CameraRig& rig, const std::vector<PointObservation>& observations,
                        const SurfaceLocator& locator, const Eigen::Vector3d& start,
                        double max_residual_px, int min_views) {
  auto residual = [&](size_t i, const Eigen::Vector3d& x) {
    return Eigen::Vector2d(rig.cameras[observations[i].camera].Project(x) - observations[i].pixel);
  };
  // Gauss-Newton from `hit` with the views in `used`; false when a projection is undefined.
  auto solve = [&](const std::vector<bool>& used, SurfaceLocator::Hit* hit) {
    for (int iteration = 0; iteration < 30; ++iteration) {
      const Eigen::Vector3d x = hit->point;
      const Eigen::Vector3d t1 = hit->normal.unitOrthogonal();
      const Eigen::Vector3d t2 = hit->normal.cross(t1);
      Eigen::Matrix2d normal_matrix = Eigen::Matrix2d::Zero();
      Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
      const double h = 0.01;  // mm
      for (size_t i = 0; i < observations.size(); ++i) {
        if (!used[i]) continue;
        const Eigen::Vector2d r = residual(i, x);
        Eigen::Matrix2d J;
        J.col(0) = (residual(i, x + h * t1) - r) / h;
        J.col(1) = (residual(i, x + h * t2) - r) / h;
        if (!r.allFinite() || !J.allFinite()) return false;
        normal_matrix += J.transpose() * J;
        gradient += J.transpose() * r;
      }
      Eigen::Vector2d step = -normal_matrix.ldlt().solve(gradient);
      if (!step.allFinite()) return false;
      if (step.norm() > 2.0) step *= 2.0 / step.norm();  // mm: stay on the local surface
      *hit = locator.Closest(x + step.x() * t1 + step.y() * t2);
      if (step.norm() < 1e-4) break;
    }
    return true;
  };
  // Largest residual of the used views (and its index), RMS in *rms.
  auto evaluate = [&](const std::vector<bool>& used, const Eigen::Vector3d& x, size_t* worst_index,
                      double* rms) {
    double worst = -1, sum = 0;
    int count = 0;
    for (size_t i = 0; i < observations.size(); ++i) {
      if (!used[i]) continue;
      const double e = residual(i, x).norm();
      sum += e * e;
      ++count;
      if (e > worst) {
        worst = e;
        if (worst_index) *worst_index = i;
      }
    }
    if (rms) *rms = std::sqrt(sum / std::max(1, count));
    return worst;
  };
  std::vector<bool> used(observations.size(), true);
  int count = static_cast<int>(observations.size());
  SurfaceFit fit;
  fit.hit = locator.Closest(start);
  if (!solve(used, &fit.hit)) return {};
  for (;;) {
    const double worst = evaluate(used, fit.hit.point, nullptr, &fit.rms_px);
    fit.views = count;
    if (worst <= max_residual_px) {
      fit.valid = true;
      return fit;
    }
    if (count <= min_views) return fit;  // invalid
    double best = std::numeric_limits<double>::infinity();
    size_t drop = 0;
    SurfaceLocator::Hit best_hit = fit.hit;
    for (size_t i = 0; i < observations.size(); ++i) {
      if (!used[i]) continue;
      std::vector<bool> without = used;
      without[i] = false;
      SurfaceLocator::Hit hit = fit.hit;
      if (!solve(without, &hit)) continue;
      const double w = evaluate(without, hit.point, nullptr, nullptr);
      if (w < best) {
        best = w;
        drop = i;
        best_hit = hit;
      }
    }
    if (!std::isfinite(best)) return fit;  // invalid
    used[drop] = false;
    --count;
    fit.hit = best_hit;
  }
}

}  // namespace

std::vector<LandmarkEstimate> TriangulateLandmarks(const CameraRig& rig,
                                                   const MeshSequence& sequence,
                                                   const std::vector<FrameDetections>& detections,
                                                   const std::vector<std::string>& names,
                                                   const MultiViewLandmarkOptions& options,
                                                   std::vector<std::string>* failures) {
  options.Check();
  std::vector<int> indices;
  for (const std::string& name : names) {
    const int index = Ibug68Index(name);
    if (index < 0) throw InvalidInput("multi-view landmarks: unknown landmark '" + name + "'");
    indices.push_back(index);
  }
  for (const FrameDetections& f : detections) {
    if (f.views.size() != rig.cameras.size()) {
      throw InvalidInput("multi-view landmarks: frame " + std::to_string(f.sequence_frame) +
                         " has detections for " + std::to_string(f.views.size()) +
                         " views, the rig has " + std::to_string(rig.cameras.size()) + " cameras");
    }
    if (f.sequence_frame < 0 || f.sequence_frame >= sequence.num_frames()) {
      throw InvalidInput("multi-view landmarks: frame " + std::to_string(f.sequence_frame) +
                         " is outside the sequence (" + std::to_string(sequence.num_frames()) +
                         " frames)");
    }
  }
  const Triangles triangles = MeshTriangles(sequence.topology());
  const PositionsD frame0 = sequence.Frame(0).cast<double>();

  // Per landmark, per frame: the estimate carried to frame 0.
  std::vector<std::vector<FrameEstimate>> estimates(names.size());
  std::vector<int> failed(names.size(), 0);
  for (const FrameDetections& f : detections) {
    const PositionsD positions = sequence.Frame(f.sequence_frame).cast<double>();
    const SurfaceLocator locator(triangles, positions);
    for (size_t l = 0; l < names.size(); ++l) {
      std::vector<PointObservation> observations;
      for (size_t c = 0; c < f.views.size(); ++c) {
        if (f.views[c]) observations.push_back({int(c), f.views[c]->points[indices[l]]});
      }
      if (static_cast<int>(observations.size()) < options.triangulation.min_views) {
        ++failed[l];
        continue;
      }
      const std::string where =
          "landmarks: frame " + std::to_string(f.sequence_frame) + " " + names[l];
      TriangulatedPoint t = TriangulatePoint(rig, observations, options.triangulation);
      if (!t.valid && options.fit_on_surface) {
        // A start for the surface fit: every view, none dropped.
        TriangulationOptions lenient = options.triangulation;
        lenient.max_residual_px = 1e9;
        t = TriangulatePoint(rig, observations, lenient);
      }
      if (!t.valid) {
        LogVerbose(where + ": no triangulation within " +
                   FormatNumber(options.triangulation.max_residual_px) + " px in " +
                   std::to_string(options.triangulation.min_views) + " of " +
                   std::to_string(observations.size()) + " views");
        ++failed[l];
        continue;
      }
      SurfaceLocator::Hit hit = locator.Closest(t.point_in_world);
      if (hit.distance > options.max_surface_distance_mm) {
        LogVerbose(where + ": triangulated " + FormatNumber(hit.distance) + " mm off the mesh");
        ++failed[l];
        continue;
      }
      int views = t.views_used;
      double residual_px = t.rms_residual_px;
      if (options.fit_on_surface) {
        const SurfaceFit fit =
            FitOnSurface(rig, observations, locator, hit.point,
                         options.triangulation.max_residual_px, options.triangulation.min_views);
        if (!fit.valid) {
          LogVerbose(where + ": no surface point within " +
                     FormatNumber(options.triangulation.max_residual_px) + " px in " +
                     std::to_string(options.triangulation.min_views) + " views");
          ++failed[l];
          continue;
        }
        if (GetLogLevel() == LogLevel::kVerbose) {
          std::string line = where + ": on the surface, residuals";
          for (const PointObservation& o : observations) {
            line += " " + rig.cameras[o.camera].name + " " +
                    FormatNumber(
                        std::round(
                            10 * (rig.cameras[o.camera].Project(fit.hit.point) - o.pixel).norm()) /
                        10);
          }
          LogVerbose(line + " px, " + std::to_string(fit.views) + " used");
        }
        hit = fit.hit;
        views = fit.views;
        residual_px = fit.rms_px;
      }
      Eigen::Vector3d in_frame0 = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        in_frame0 += hit.barycentric[k] * frame0.row(triangles(hit.triangle, k)).transpose();
      }
      estimates[l].push_back({in_frame0, views, residual_px});
    }
  }

  const SurfaceLocator locator0(triangles, frame0);
  std::vector<LandmarkEstimate> out;
  for (size_t l = 0; l < names.size(); ++l) {
    const std::vector<FrameEstimate>& e = estimates[l];
    if (e.empty()) {
      if (failures) {
        failures->push_back(names[l] + ": no frame gave a triangulation (" +
                            std::to_string(failed[l]) +
                            " frames with too few views or off the "
                            "mesh)");
      }
      continue;
    }
    Eigen::Vector3d median;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> values;
      for (const FrameEstimate& x : e) values.push_back(x.point_in_frame0[k]);
      median[k] = Median(values);
    }
    LandmarkEstimate r;
    r.name = names[l];
    r.frames_failed = failed[l];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const FrameEstimate& x : e) {
      if ((x.point_in_frame0 - median).norm() > options.max_frame_deviation_mm) {
        ++r.frames_rejected;
        continue;
      }
      sum += x.point_in_frame0;
      r.mean_views += x.views;
      r.mean_residual_px += x.residual_px;
      ++r.frames_used;
    }
    if (r.frames_used == 0) {
      if (failures) {
        failures->push_back(names[l] + ": the " + std::to_string(e.size()) +
                            " frames' estimates disagree by more than " +
                            FormatNumber(options.max_frame_deviation_mm) + " mm");
      }
      continue;
    }
    const Eigen::Vector3d mean = sum / r.frames_used;
    r.mean_views /= r.frames_used;
    r.mean_residual_px /= r.frames_used;
    double spread = 0;
    for (const FrameEstimate& x : e) {
      if ((x.point_in_frame0 - median).norm() <= options.max_frame_deviation_mm) {
        spread += (x.point_in_frame0 - mean).squaredNorm();
      }
    }
    r.spread_mm = std::sqrt(spread / r.frames_used);
    const SurfaceLocator::Hit hit = locator0.Closest(mean);
    r.surface_point = hit.point;
    // The nearest vertex of the surface point's triangle is its nearest vertex of the mesh in all
    // but degenerate cases; check the triangle's corners.
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const int v = triangles(hit.triangle, k);
      const double d = (frame0.row(v).transpose() - hit.point).norm();
      if (d < best) {
        best = d;
        r.vertex = v;
      }
    }
    r.vertex_position = frame0.row(r.vertex).transpose();
    out.push_back(r);
  }
  return out;
}

}  // namespace facecap
