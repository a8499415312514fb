// Curvature against analytic ground truth (the paper's section "Curvature-based segmentation").
// Thresholds are anchored on CGAL's degree-2 jet fitting of the same noisy surfaces (at 6 rings
// 0.049 / 0.118 relative RMS error of H on sphere / torus and the sign of K right on 99.8 % of the
// torus, benchmarks/curvature_benchmark.cc): relative RMS error of H <= 0.06 on the noisy sphere
// and <= 0.15 on the noisy torus, sign of K right on >= 99 % of noisy-torus vertices, <= 0.01
// relative error of H on noise-free fine meshes. Noise is Gaussian along the normal with
// sigma = 0.1 x mean edge length.
#include "core/curvature.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/geometry.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/metrics.h"

namespace facecap {
namespace {

using testing::CurvatureOf;
using testing::RelativeRms;
using testing::SignAgreement;

constexpr double kLarge = 1e9;  // a patch limit that never binds: max_rings decides

CurvatureOptions Rings(int max_rings, CurvatureFit fit = CurvatureFit::kQuadric) {
  CurvatureOptions options;
  options.max_rings = max_rings;
  options.fit = fit;
  return options;
}

TEST(Curvature, SphereSignConventionIsConvexPositive) {
  const auto sphere = MakeIcosphere(2.0, 4);
  const auto c = CurvatureOf(sphere, kLarge, Rings(2));
  for (Eigen::Index v = 0; v < c.H.size(); ++v) {
    ASSERT_GT(c.H[v], 0) << "vertex " << v;
    ASSERT_GT(c.K[v], 0) << "vertex " << v;
    ASSERT_GE(c.k1[v], c.k2[v]);
    // Fitted normal points outward.
    const Eigen::Vector3d n = c.normal.row(v).cast<double>();
    const Eigen::Vector3d p = sphere.mesh.point(Mesh::VertexHandle(v)).normalized();
    ASSERT_GT(n.dot(p), 0.99);
  }
}

TEST(Curvature, NoiseFreeFineSphereWithinOnePercent) {
  const auto sphere = MakeIcosphere(10.0, 6);  // 40962 vertices
  const auto c = CurvatureOf(sphere, kLarge, Rings(2));
  EXPECT_LE(RelativeRms(c.H, sphere.truth.H), 0.01);
  EXPECT_LE(RelativeRms(c.K, sphere.truth.K), 0.02);
}

TEST(Curvature, NoiseFreeFineTorusWithinOnePercent) {
  const auto torus = MakeTorus(2.0, 1.0, 150, 300);
  const auto c = CurvatureOf(torus, kLarge, Rings(2));
  EXPECT_LE(RelativeRms(c.H, torus.truth.H), 0.01);
}

TEST(Curvature, NoiseFreeJitteredCylinderAndSaddle) {
  SurfaceOptions jitter;
  jitter.jitter = 0.4;
  const auto cylinder = MakeCylinder(1.0, 4.0, 120, 120, jitter);
  const auto c = CurvatureOf(cylinder, kLarge, Rings(2));
  EXPECT_LE(RelativeRms(c.H, cylinder.truth.H), 0.01);
  EXPECT_LE(RelativeRms(c.k1, cylinder.truth.k1), 0.01);
  // K = 0 on a cylinder: compare with the scale of k1^2.
  EXPECT_LE(std::sqrt(c.K.cast<double>().squaredNorm() / c.K.size()), 0.01);

  const auto saddle = MakeSaddle(2.0, 1.0, 101, jitter);
  const auto s = CurvatureOf(saddle, kLarge, Rings(2));
  // H crosses zero on a saddle: judge its error against the size of the principal curvatures.
  const double h_error = std::sqrt((s.H.cast<double>() - saddle.truth.H).squaredNorm());
  EXPECT_LE(h_error / saddle.truth.k1.norm(), 0.01);
  EXPECT_LE(RelativeRms(s.K, saddle.truth.K), 0.01);
  EXPECT_GE(SignAgreement(s.K, saddle.truth.K), 0.999);
}

TEST(Curvature, ParaboloidWithBoundaryIsValidEverywhere) {
  const auto cap = MakeParaboloid(1.5, 1.0, 61);
  CurvatureNeighbourhoods neighbourhoods;
  const auto c = CurvatureOf(cap, kLarge, Rings(3), &neighbourhoods);
  const VertexAdjacency adjacency = BuildAdjacency(cap.mesh);
  double boundary_err2 = 0, boundary_ref2 = 0;
  for (Eigen::Index v = 0; v < c.H.size(); ++v) {
    ASSERT_TRUE(std::isfinite(c.H[v]) && std::isfinite(c.K[v])) << "vertex " << v;
    if (adjacency.is_boundary[v]) {
      boundary_err2 += std::pow(c.H[v] - cap.truth.H[v], 2);
      boundary_ref2 += std::pow(cap.truth.H[v], 2);
    }
  }
  EXPECT_EQ(c.num_undetermined, 0);
  // One-sided patches at the boundary still give the curvature, a little less accurately.
  EXPECT_LE(std::sqrt(boundary_err2 / boundary_ref2), 0.03);
  EXPECT_LE(RelativeRms(c.H, cap.truth.H), 0.01);
}

TEST(Curvature, NoisySphereMatchesCgalAnchor) {
  SurfaceOptions noisy;
  noisy.normal_noise = 0.1;
  const auto sphere = MakeIcosphere(1.0, 4, noisy);  // 2562 vertices
  const auto c = CurvatureOf(sphere, kLarge, Rings(5));
  EXPECT_LE(RelativeRms(c.H, sphere.truth.H), 0.06);
  EXPECT_GE(SignAgreement(c.K, sphere.truth.K), 0.999);
}

TEST(Curvature, NoisyTorusMatchesCgalAnchor) {
  SurfaceOptions noisy;
  noisy.normal_noise = 0.1;
  // 50 vertices around the tube: no vertex lies exactly on the parabolic circles (K = 0).
  const auto torus = MakeTorus(2.0, 1.0, 50, 100, noisy);
  const auto c = CurvatureOf(torus, kLarge, Rings(5, CurvatureFit::kCubic));
  EXPECT_LE(RelativeRms(c.H, torus.truth.H), 0.15);
  EXPECT_GE(SignAgreement(c.K, torus.truth.K), 0.99);
}

TEST(Curvature, NoisyJitteredTorus) {
  SurfaceOptions noisy;
  noisy.normal_noise = 0.1;
  noisy.jitter = 0.3;
  const auto torus = MakeTorus(2.0, 1.0, 50, 100, noisy);
  const auto c = CurvatureOf(torus, kLarge, Rings(5, CurvatureFit::kCubic));
  EXPECT_LE(RelativeRms(c.H, torus.truth.H), 0.15);
  EXPECT_GE(SignAgreement(c.K, torus.truth.K), 0.98);
}

TEST(Curvature, IntrinsicParameterizationAgreesOnNoiseFreeSphere) {
  const auto sphere = MakeIcosphere(10.0, 5);
  CurvatureOptions options = Rings(3);
  options.param = Parameterization::kIntrinsic;
  const auto c = CurvatureOf(sphere, kLarge, options);
  EXPECT_LE(RelativeRms(c.H, sphere.truth.H), 0.01);
  EXPECT_LE(RelativeRms(c.K, sphere.truth.K), 0.02);
}

TEST(Curvature, IntrinsicParameterizationOnNoisyTorus) {
  SurfaceOptions noisy;
  noisy.normal_noise = 0.1;
  const auto torus = MakeTorus(2.0, 1.0, 50, 100, noisy);
  CurvatureOptions options = Rings(5, CurvatureFit::kCubic);
  options.param = Parameterization::kIntrinsic;
  const auto c = CurvatureOf(torus, kLarge, options);
  EXPECT_LE(RelativeRms(c.H, torus.truth.H), 0.2);
  EXPECT_GE(SignAgreement(c.K, torus.truth.K), 0.98);
}

TEST(Curvature, PrincipalDirectionsOnCylinder) {
  const auto cylinder = MakeCylinder(1.0, 4.0, 100, 100);
  const auto c = CurvatureOf(cylinder, kLarge, Rings(2));
  int checked = 0;
  for (Eigen::Index v = 0; v < c.H.size(); ++v) {
    const Eigen::Vector3d p = cylinder.mesh.point(Mesh::VertexHandle(v));
    if (std::abs(p.z()) > 1.5) continue;  // away from the boundary circles
    // k1 = 1/r around the axis, k2 = 0 along it.
    const Eigen::Vector3d dir2 = c.dir2.row(v).cast<double>();
    EXPECT_GT(std::abs(dir2.z()), 0.99) << "vertex " << v;
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(CurvatureNeighbourhoods, RingRuleFollowsPatchDistance) {
  // Grid with unit spacing and alternating diagonals; the centre has valence 8, so ring r
  // reaches the corner (r, r) along r diagonals: ring r is within r * sqrt(2) along edges.
  const auto plane = MakeParaboloid(1e6, 10.0, 21);  // ~flat, spacing 1
  const Mesh& mesh = plane.mesh;
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  const PositionsD positions = MeshPositions(mesh);
  const int center = 10 * 21 + 10;
  for (const auto& [limit, expected] :
       {std::pair<double, int>(1.5, 1), {2.9, 2}, {4.3, 3}, {5.6, 3}, {5.7, 4}, {100.0, 5}}) {
    CurvatureOptions options;
    options.patch_mm = limit;
    const auto n = BuildCurvatureNeighbourhoods(mesh, adjacency, positions, 1.0, options);
    EXPECT_EQ(n.rings[center], expected) << "limit " << limit;
    EXPECT_EQ(n.forced[center], 0);
  }
  // Scale: 2.5 mm at 0.5 mm per unit is 5 units: 3 rings (4.24 <= 5 < 5.66).
  CurvatureOptions options;
  options.patch_mm = 2.5;
  const auto n = BuildCurvatureNeighbourhoods(mesh, adjacency, positions, 0.5, options);
  EXPECT_EQ(n.rings[center], 3);
}

TEST(CurvatureNeighbourhoods, BoundaryCornerIsGrownUntilDetermined) {
  const auto plane = MakeParaboloid(1e6, 10.0, 21);
  const VertexAdjacency adjacency = BuildAdjacency(plane.mesh);
  CurvatureOptions options;
  options.patch_mm = 0.1;  // smaller than any edge: only the 1-ring by the rule
  const auto n = BuildCurvatureNeighbourhoods(plane.mesh, adjacency, MeshPositions(plane.mesh),
                                              1.0, options);
  EXPECT_GE(n.rings[0], 2);  // a corner's 1-ring has 3 or 4 vertices: too few for 6 unknowns
  EXPECT_EQ(n.forced[0], 1);
  EXPECT_GE(n.offsets[1] - n.offsets[0], 7);
}

TEST(CurvatureNeighbourhoods, SequenceReusesNeighbourhoods) {
  // Same topology, a moved frame: curvature from the first frame's neighbourhoods on the
  // second frame's positions equals curvature computed from scratch when the rule is met.
  const auto sphere = MakeIcosphere(1.0, 4);
  const VertexAdjacency adjacency = BuildAdjacency(sphere.mesh);
  PositionsD frame0 = MeshPositions(sphere.mesh);
  const CurvatureOptions options = Rings(3);
  const auto n = BuildCurvatureNeighbourhoods(sphere.mesh, adjacency, frame0, 1.0, options);
  const PositionsD frame1 = 2.0 * frame0;  // a sphere of radius 2
  const auto c = EstimateCurvature(MeshTriangles(sphere.mesh), n, frame1, options);
  for (Eigen::Index v = 0; v < c.H.size(); ++v) ASSERT_NEAR(c.H[v], 0.5, 0.05);
}

TEST(CurvatureOptions, RejectsBadValues) {
  CurvatureOptions options;
  options.max_rings = 0;
  EXPECT_THROW(options.Check(), InvalidInput);
  options = CurvatureOptions();
  options.patch_mm = -1;
  EXPECT_THROW(options.Check(), InvalidInput);
  options = CurvatureOptions();
  options.patch_mm = std::nan("");
  EXPECT_THROW(options.Check(), InvalidInput);
  EXPECT_THROW(ParseCurvatureFit("quartic"), InvalidInput);
  EXPECT_THROW(ParseParameterization("conformal"), InvalidInput);
  const auto sphere = MakeIcosphere(1.0, 1);
  EXPECT_THROW(EstimateCurvature(sphere.mesh, 0.0, CurvatureOptions()), InvalidInput);
}

}  // namespace
}  // namespace facecap
