// The training-free reconstruction: every kernel exact for affine motion (its affine part) under
// any rigid head motion and interpolating at the feature points; the biharmonic interpolant
// reproducing a smooth bump on a clustered layout (pairs of points one edge apart) where the
// geodesic Wendland kernel, not positive definite, breaks down; bad input refused.
#include "interpolate/rbf.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

const RbfKernel kKernels[] = {RbfKernel::kBiharmonic, RbfKernel::kWendlandEuclidean,
                              RbfKernel::kWendlandGeodesic};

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

RbfOptions WithKernel(RbfKernel kernel) {
  RbfOptions o;
  o.kernel = kernel;
  return o;
}

double Rms(const PositionsD& a, const PositionsD& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean());
}

// A smooth bump of 0.5 mm along z (wavelengths 19 and 25 mm on the 40 mm paraboloid).
PositionsD Bump(const PositionsD& rest) {
  PositionsD moved = rest;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    moved(v, 2) += 0.5 * std::sin(rest(v, 0) / 3.0) * std::cos(rest(v, 1) / 4.0);
  }
  return moved;
}

TEST(RbfTest, AffineMotionUnderRigidMotionIsExact) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 25);
  const PositionsD rest = MeshPositions(s.mesh);
  const std::vector<int> features = EveryNth(rest.rows(), 7);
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
  for (const RbfKernel kernel : kKernels) {
    SCOPED_TRACE(RbfKernelName(kernel));
    const RbfInterpolator rbf(s.mesh, rest, features, WithKernel(kernel));
    const PositionsD x = rbf.ReconstructFrame(Rows(truth, features));
    EXPECT_LT((x - truth).rowwise().norm().maxCoeff(), 1e-8);
  }
}

TEST(RbfTest, InterpolatesTheFeaturePoints) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 25);
  const PositionsD rest = MeshPositions(s.mesh);
  const std::vector<int> features = EveryNth(rest.rows(), 11);
  const PositionsD moved = Bump(rest);
  for (const RbfKernel kernel : kKernels) {
    SCOPED_TRACE(RbfKernelName(kernel));
    RbfOptions options = WithKernel(kernel);
    options.regularization = 0;
    const RbfInterpolator rbf(s.mesh, rest, features, options);
    const PositionsD x = rbf.ReconstructFrame(Rows(moved, features));
    EXPECT_LT((Rows(x, features) - Rows(moved, features)).rowwise().norm().maxCoeff(), 1e-8);
    // Between the points the smooth bump (0.5 mm amplitude) is followed closely.
    EXPECT_LT(Rms(x, moved), 0.05);
  }
}

// Every 11th vertex plus, beside each, a neighbour one edge away: the close pairs of a random
// selection, everywhere. The biharmonic interpolant does better than on the even half alone; the
// geodesic Wendland one (not positive definite) does worse.
TEST(RbfTest, ClusteredLayoutStaysAccurate) {
  const SyntheticSurface s = MakeParaboloid(20.0, 10.0, 25);
  const PositionsD rest = MeshPositions(s.mesh);
  const VertexAdjacency adjacency = BuildAdjacency(s.mesh);
  std::vector<int> features;
  std::vector<uint8_t> taken(rest.rows(), 0);
  for (const int v : EveryNth(rest.rows(), 11)) {
    if (taken[v]) continue;
    taken[v] = 1;
    features.push_back(v);
    for (const int* u = adjacency.begin(v); u != adjacency.end(v); ++u) {
      if (!taken[*u]) {
        taken[*u] = 1;
        features.push_back(*u);
        break;
      }
    }
  }
  const PositionsD moved = Bump(rest);
  auto error_of = [&](const std::vector<int>& points, RbfKernel kernel) {
    const RbfInterpolator rbf(s.mesh, rest, points, WithKernel(kernel));
    return Rms(rbf.ReconstructFrame(Rows(moved, points)), moved);
  };
  const double even = error_of(EveryNth(rest.rows(), 11), RbfKernel::kBiharmonic);
  const double clustered = error_of(features, RbfKernel::kBiharmonic);
  const double geodesic_even = error_of(EveryNth(rest.rows(), 11), RbfKernel::kWendlandGeodesic);
  const double geodesic = error_of(features, RbfKernel::kWendlandGeodesic);
  std::printf(
      "bump RMS, mm: biharmonic even %.4f clustered %.4f; wendland-geodesic even %.4f "
      "clustered %.4f\n",
      even, clustered, geodesic_even, geodesic);
  // Measured: biharmonic 0.029 even, 0.024 clustered; geodesic Wendland 0.038 and 0.050.
  EXPECT_LT(even, 0.035);
  // The close pairs do not hurt: twice the points, no worse than the even half alone. The
  // geodesic Wendland interpolant gets worse with the added points (the control: this layout is
  // the hard case for a kernel that is not positive definite).
  EXPECT_LE(clustered, even);
  EXPECT_GT(geodesic, geodesic_even);
  EXPECT_LT(clustered, 0.6 * geodesic);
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
  EXPECT_THROW(ParseRbfKernel("gaussian"), InvalidInput);
  EXPECT_EQ(ParseRbfKernel("wendland-euclidean"), RbfKernel::kWendlandEuclidean);
  // A graph of another mesh.
  const SyntheticSurface other = MakeParaboloid(20.0, 10.0, 5);
  EXPECT_THROW(
      RbfInterpolator(s.mesh, rest, {0, 10, 40, 80}, RbfOptions(), BuildAdjacency(other.mesh)),
      InvalidInput);
  const RbfInterpolator rbf(s.mesh, rest, {0, 10, 40, 80}, RbfOptions());
  EXPECT_THROW(rbf.ReconstructFrame(PositionsD::Zero(3, 3)), InvalidInput);
}

}  // namespace
}  // namespace facecap
