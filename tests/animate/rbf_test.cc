// The training-free RBF reconstruction: exact for affine motion (its polynomial part) under any
// rigid head motion, interpolating at the feature points, and refusing bad input.
#include "animate/rbf.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

std::vector<int> EveryNth(int count, int step) {
  std::vector<int> v;
  for (int i = 0; i < count; i += step) v.push_back(i);
  return v;
}

PositionsD Rows(const PositionsD& p, const std::vector<int>& rows) {
  PositionsD out(rows.size(), 3);
  for (size_t i = 0; i < rows.size(); ++i) out.row(i) = p.row(rows[i]);
  return out;
}

TEST(RbfTest, AffineMotionUnderRigidMotionIsExact) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 25);
  const PositionsD rest = MeshPositions(s.mesh);
  const std::vector<int> features = EveryNth(rest.rows(), 7);
  const RbfInterpolator rbf(s.mesh, rest, features, RbfOptions());
  Eigen::Matrix3d B;
  B << 0.02, 0.01, 0.0, -0.01, 0.03, 0.02, 0.0, 0.01, -0.02;
  const Eigen::RowVector3d c(0.5, -0.3, 0.2);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(5, -7, 12);
  PositionsD truth(rest.rows(), 3);
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    const Eigen::Vector3d deformed = (rest.row(v) + rest.row(v) * B.transpose() + c).transpose();
    truth.row(v) = (R * deformed + t).transpose();
  }
  const PositionsD x = rbf.ReconstructFrame(Rows(truth, features));
  EXPECT_LT((x - truth).rowwise().norm().maxCoeff(), 1e-9);
}

TEST(RbfTest, InterpolatesTheFeaturePoints) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 25);
  const PositionsD rest = MeshPositions(s.mesh);
  const std::vector<int> features = EveryNth(rest.rows(), 11);
  RbfOptions options;
  options.regularization = 0;
  const RbfInterpolator rbf(s.mesh, rest, features, options);
  PositionsD moved = rest;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    moved(v, 2) += 0.5 * std::sin(rest(v, 0) / 3.0) * std::cos(rest(v, 1) / 4.0);
  }
  const PositionsD x = rbf.ReconstructFrame(Rows(moved, features));
  EXPECT_LT((Rows(x, features) - Rows(moved, features)).rowwise().norm().maxCoeff(), 1e-8);
  // Between the points the smooth bump (0.5 mm amplitude) is followed closely.
  const double rms = std::sqrt((x - moved).rowwise().squaredNorm().mean());
  EXPECT_LT(rms, 0.05);
}

TEST(RbfTest, BadInput) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 9);
  const PositionsD rest = MeshPositions(s.mesh);
  EXPECT_THROW(RbfInterpolator(s.mesh, rest, {0, 1, 2, 1000}, RbfOptions()), InvalidInput);
  EXPECT_THROW(RbfInterpolator(s.mesh, rest, {0, 1, 2}, RbfOptions()), InvalidInput);
  EXPECT_THROW(RbfInterpolator(s.mesh, rest, {0, 1, 2, 2}, RbfOptions()), InvalidInput);
  RbfOptions bad;
  bad.support = 0;
  EXPECT_THROW(bad.Check(), InvalidInput);
  const RbfInterpolator rbf(s.mesh, rest, {0, 10, 40, 80}, RbfOptions());
  EXPECT_THROW(rbf.ReconstructFrame(PositionsD::Zero(3, 3)), InvalidInput);
}

}  // namespace
}  // namespace facecap
