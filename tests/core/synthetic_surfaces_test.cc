// The ground-truth surfaces: sizes, outward orientation, exact curvature in facecap's sign
// convention (convex = positive), jitter that stays on the surface, noise of the requested
// sigma, and reproducibility from the seed. The curvature tests trust all of these.
#include "core/synthetic_surfaces.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "core/error.h"
#include "core/geometry.h"

namespace facecap {
namespace {

// Share of vertices whose area-weighted normal has a positive dot product with `outward(p)`.
double ShareOutward(const SyntheticSurface& s,
                    const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& outward) {
  const PositionsD p = MeshPositions(s.mesh);
  const PositionsD normals = VertexNormals(MeshTriangles(s.mesh), p);
  int good = 0;
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    good += normals.row(v).dot(outward(p.row(v).transpose()).transpose()) > 0;
  }
  return static_cast<double>(good) / p.rows();
}

// Curvature identities every truth must satisfy: H = (k1 + k2) / 2, K = k1 k2, k1 >= k2.
void ExpectConsistentTruth(const SyntheticSurface& s) {
  const auto& t = s.truth;
  ASSERT_EQ(t.H.size(), static_cast<Eigen::Index>(s.mesh.n_vertices())) << s.name;
  for (Eigen::Index v = 0; v < t.H.size(); ++v) {
    ASSERT_TRUE(std::isfinite(t.H[v]) && std::isfinite(t.K[v])) << s.name << " vertex " << v;
    ASSERT_NEAR(t.H[v], 0.5 * (t.k1[v] + t.k2[v]), 1e-9 * (1 + std::abs(t.H[v])))
        << s.name << " vertex " << v;
    ASSERT_NEAR(t.K[v], t.k1[v] * t.k2[v], 1e-9 * (1 + std::abs(t.K[v])))
        << s.name << " vertex " << v;
    ASSERT_GE(t.k1[v], t.k2[v]) << s.name << " vertex " << v;
  }
}

TEST(SyntheticSurfaces, VertexAndFaceCounts) {
  for (int s = 0; s <= 4; ++s) {
    const Mesh mesh = MakeIcosphere(1.0, s).mesh;
    const int four_s = 1 << (2 * s);
    EXPECT_EQ(mesh.n_vertices(), static_cast<size_t>(10 * four_s + 2)) << "s = " << s;
    EXPECT_EQ(mesh.n_faces(), static_cast<size_t>(20 * four_s)) << "s = " << s;
  }
  const Mesh torus = MakeTorus(3.0, 1.0, 16, 24).mesh;
  EXPECT_EQ(torus.n_vertices(), 16u * 24);
  EXPECT_EQ(torus.n_faces(), 2u * 16 * 24);
  const Mesh cylinder = MakeCylinder(1.0, 2.0, 20, 7).mesh;
  EXPECT_EQ(cylinder.n_vertices(), 20u * 7);
  EXPECT_EQ(cylinder.n_faces(), 2u * 20 * 6);
  const Mesh saddle = MakeSaddle(2.0, 1.0, 9).mesh;
  EXPECT_EQ(saddle.n_vertices(), 81u);
  EXPECT_EQ(saddle.n_faces(), 2u * 8 * 8);
  const FaceLikeSurface face = MakeFaceLikeSurface(5000);
  EXPECT_GT(face.surface.mesh.n_vertices(), 4000u);
  EXPECT_LT(face.surface.mesh.n_vertices(), 6000u);
}

TEST(SyntheticSurfaces, ClosedSurfacesAreClosedAndOpenOnesHaveTheirBoundaries) {
  auto boundary = [](const Mesh& mesh) {
    int n = 0;
    for (const auto vh : mesh.vertices()) n += mesh.is_boundary(vh);
    return n;
  };
  EXPECT_EQ(boundary(MakeIcosphere(1.0, 2).mesh), 0);
  EXPECT_EQ(boundary(MakeTorus(3.0, 1.0, 16, 24).mesh), 0);
  EXPECT_EQ(boundary(MakeCylinder(1.0, 2.0, 20, 7).mesh), 2 * 20);  // two rims
  EXPECT_EQ(boundary(MakeParaboloid(2.0, 1.0, 9).mesh), 4 * 8);
}

TEST(SyntheticSurfaces, EveryGeneratorFacesOutward) {
  const double R = 3.0, r = 1.0;
  EXPECT_EQ(ShareOutward(MakeIcosphere(2.0, 3), [](const Eigen::Vector3d& p) { return p; }), 1.0);
  EXPECT_EQ(ShareOutward(MakeTorus(R, r, 24, 48),
                         [&](const Eigen::Vector3d& p) {
                           const Eigen::Vector3d axis_point =
                               R * Eigen::Vector3d(p.x(), p.y(), 0).normalized();
                           return Eigen::Vector3d(p - axis_point);
                         }),
            1.0);
  EXPECT_EQ(ShareOutward(MakeCylinder(1.5, 4.0, 24, 9),
                         [](const Eigen::Vector3d& p) { return Eigen::Vector3d(p.x(), p.y(), 0); }),
            1.0);
  // Height fields face +z (the viewer), like a face.
  const auto up = [](const Eigen::Vector3d&) { return Eigen::Vector3d(0, 0, 1); };
  EXPECT_EQ(ShareOutward(MakeSaddle(2.0, 1.0, 15), up), 1.0);
  EXPECT_EQ(ShareOutward(MakeParaboloid(2.0, 1.0, 15), up), 1.0);
  // The face-like surface is a dome that turns almost vertical at its rim.
  EXPECT_GT(ShareOutward(MakeFaceLikeSurface(3000).surface, up), 0.98);
  // Jitter and noise do not flip triangles.
  EXPECT_EQ(ShareOutward(MakeIcosphere(2.0, 3, {0.5, 0.1, 2}),
                         [](const Eigen::Vector3d& p) { return p; }),
            1.0);
  EXPECT_GT(
      ShareOutward(MakeTorus(R, r, 24, 48, {0.5, 0.1, 2}),
                   [&](const Eigen::Vector3d& p) {
                     return Eigen::Vector3d(p - R * Eigen::Vector3d(p.x(), p.y(), 0).normalized());
                   }),
      0.99);
}

TEST(SyntheticSurfaces, SphereTruth) {
  const double R = 2.5;
  const SyntheticSurface s = MakeIcosphere(R, 2, {0.3, 0.1, 5});
  ExpectConsistentTruth(s);
  for (Eigen::Index v = 0; v < s.truth.H.size(); ++v) {
    ASSERT_DOUBLE_EQ(s.truth.H[v], 1 / R);
    ASSERT_DOUBLE_EQ(s.truth.K[v], 1 / (R * R));
    ASSERT_DOUBLE_EQ(s.truth.k1[v], 1 / R);
    ASSERT_DOUBLE_EQ(s.truth.k2[v], 1 / R);
  }
}

TEST(SyntheticSurfaces, CylinderTruth) {
  const double r = 1.5;
  const SyntheticSurface s = MakeCylinder(r, 4.0, 24, 9, {0.4, 0.0, 1});
  ExpectConsistentTruth(s);
  for (Eigen::Index v = 0; v < s.truth.H.size(); ++v) {
    ASSERT_DOUBLE_EQ(s.truth.K[v], 0.0);
    ASSERT_DOUBLE_EQ(s.truth.H[v], 0.5 / r);
    ASSERT_DOUBLE_EQ(s.truth.k1[v], 1 / r);
    ASSERT_DOUBLE_EQ(s.truth.k2[v], 0.0);
  }
}

TEST(SyntheticSurfaces, TorusTruthAtEachVertex) {
  const double R = 3.0, r = 1.0;
  const SyntheticSurface s = MakeTorus(R, r, 24, 36, {0.5, 0.0, 8});
  ExpectConsistentTruth(s);
  const PositionsD p = s.clean_positions;
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    // cos(theta) from the vertex's own (jittered) position: the truth follows the vertex.
    const double rho = std::hypot(p(v, 0), p(v, 1));
    const double c = (rho - R) / r;
    const double b = c / (R + r * c);
    ASSERT_NEAR(s.truth.K[v], b / r, 1e-9) << "vertex " << v;
    ASSERT_NEAR(s.truth.H[v], 0.5 * (1 / r + b), 1e-9) << "vertex " << v;
    // Outside (rho > R) the torus is convex (K > 0), inside it is saddle-shaped (K < 0).
    if (rho > R + 1e-6) {
      ASSERT_GT(s.truth.K[v], 0) << "vertex " << v;
    }
    if (rho < R - 1e-6) {
      ASSERT_LT(s.truth.K[v], 0) << "vertex " << v;
    }
  }
}

TEST(SyntheticSurfaces, HeightFieldTruthAtTheCentre) {
  const double a = 2.0;
  // Odd n: the centre (0, 0) is a vertex.
  const SyntheticSurface saddle = MakeSaddle(a, 1.0, 11);
  const SyntheticSurface cap = MakeParaboloid(a, 1.0, 11);
  ExpectConsistentTruth(saddle);
  ExpectConsistentTruth(cap);
  const int centre = 5 * 11 + 5;
  ASSERT_NEAR(saddle.clean_positions.row(centre).norm(), 0.0, 1e-12);
  EXPECT_NEAR(saddle.truth.H[centre], 0.0, 1e-12);
  EXPECT_NEAR(saddle.truth.K[centre], -1 / (a * a), 1e-12);
  EXPECT_NEAR(saddle.truth.k1[centre], 1 / a, 1e-12);
  EXPECT_NEAR(saddle.truth.k2[centre], -1 / a, 1e-12);
  // The cap bulges towards +z, its outward side: convex, positive.
  EXPECT_NEAR(cap.truth.H[centre], 1 / a, 1e-12);
  EXPECT_NEAR(cap.truth.K[centre], 1 / (a * a), 1e-12);
  for (Eigen::Index v = 0; v < cap.truth.K.size(); ++v) {
    ASSERT_GT(cap.truth.K[v], 0) << "vertex " << v;
    ASSERT_LT(saddle.truth.K[v], 0) << "vertex " << v;
  }
}

TEST(SyntheticSurfaces, FaceLikeSurfaceHasItsLandmarks) {
  const FaceLikeSurface face = MakeFaceLikeSurface(4000);
  ExpectConsistentTruth(face.surface);
  const Mesh& mesh = face.surface.mesh;
  const Eigen::Vector3d left = mesh.point(Mesh::VertexHandle(face.endocanthion_left));
  const Eigen::Vector3d right = mesh.point(Mesh::VertexHandle(face.endocanthion_right));
  const Eigen::Vector3d nose = mesh.point(Mesh::VertexHandle(face.pronasale));
  // Millimetres, human proportions: inner eye corners about 32 mm apart, the left one at +x.
  EXPECT_GT(left.x(), 0);
  EXPECT_LT(right.x(), 0);
  EXPECT_NEAR((left - right).norm(), 32.0, 4.0);
  // The nose tip is (to a grid vertex) the front-most point of the face.
  Eigen::Vector3d front = nose;
  for (const auto vh : mesh.vertices()) {
    if (mesh.point(vh).z() > front.z()) front = mesh.point(vh);
  }
  EXPECT_LT(front.z() - nose.z(), 0.1);
  EXPECT_LT((front - nose).head<2>().norm(), 5.0);
  EXPECT_GT(nose.z() - left.z(), 10.0);  // and well in front of the eyes
}

TEST(SyntheticSurfaces, JitterKeepsPointsOnTheSurface) {
  const double R = 2.0;
  const SyntheticSurface clean = MakeIcosphere(R, 3);
  const SyntheticSurface jittered = MakeIcosphere(R, 3, {0.5, 0.0, 4});
  const PositionsD p0 = MeshPositions(clean.mesh), p = MeshPositions(jittered.mesh);
  const double edge = MeanEdgeLength(clean.mesh, p0);
  double moved = 0;
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    ASSERT_NEAR(p.row(v).norm(), R, 1e-12) << "vertex " << v;
    moved = std::max(moved, (p.row(v) - p0.row(v)).norm());
  }
  EXPECT_GT(moved, 0.1 * edge);  // the jitter did something
  EXPECT_LT(moved, 0.5 * edge);  // and not more than asked for

  const SyntheticSurface cylinder = MakeCylinder(1.5, 4.0, 24, 9, {0.5, 0.0, 4});
  for (const auto vh : cylinder.mesh.vertices()) {
    const Eigen::Vector3d& q = cylinder.mesh.point(vh);
    ASSERT_NEAR(std::hypot(q.x(), q.y()), 1.5, 1e-12);
    ASSERT_LE(std::abs(q.z()), 2.0 + 1e-12);
  }
  const double a = 2.0;
  const SyntheticSurface saddle = MakeSaddle(a, 1.0, 11, {0.5, 0.0, 4});
  for (const auto vh : saddle.mesh.vertices()) {
    const Eigen::Vector3d& q = saddle.mesh.point(vh);
    ASSERT_NEAR(q.z(), (q.x() * q.x() - q.y() * q.y()) / (2 * a), 1e-12);
  }
  const SyntheticSurface torus = MakeTorus(3.0, 1.0, 24, 36, {0.5, 0.0, 4});
  for (const auto vh : torus.mesh.vertices()) {
    const Eigen::Vector3d& q = torus.mesh.point(vh);
    ASSERT_NEAR(std::hypot(std::hypot(q.x(), q.y()) - 3.0, q.z()), 1.0, 1e-12);
  }
}

TEST(SyntheticSurfaces, NoiseHasTheRequestedSigma) {
  const double R = 1.0;
  const SyntheticSurface s = MakeIcosphere(R, 4, {0.0, 0.1, 6});  // 2562 vertices
  const double sigma = 0.1 * MeanEdgeLength(s.mesh, s.clean_positions);
  double sum = 0, sum2 = 0;
  const PositionsD p = MeshPositions(s.mesh);
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    ASSERT_NEAR(s.clean_positions.row(v).norm(), R, 1e-12);  // the clean copy is clean
    const double radial = p.row(v).norm() - R;
    sum += radial;
    sum2 += radial * radial;
  }
  const double n = static_cast<double>(p.rows());
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(sd, sigma, 0.1 * sigma);
  EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(n));
}

TEST(SyntheticSurfaces, AddNormalNoiseMovesAlongTheNormal) {
  SyntheticSurface plane = MakeParaboloid(1e9, 1.0, 41);  // flat to 1e-9
  const PositionsD before = MeshPositions(plane.mesh);
  AddNormalNoise(plane.mesh, 0.01, 3);
  const PositionsD after = MeshPositions(plane.mesh);
  double sum2 = 0;
  for (Eigen::Index v = 0; v < after.rows(); ++v) {
    ASSERT_NEAR(after(v, 0), before(v, 0), 1e-9);
    ASSERT_NEAR(after(v, 1), before(v, 1), 1e-9);
    sum2 += std::pow(after(v, 2) - before(v, 2), 2);
  }
  EXPECT_NEAR(std::sqrt(sum2 / after.rows()), 0.01, 0.001);
}

TEST(SyntheticSurfaces, SameSeedSameMesh) {
  const SurfaceOptions options{0.5, 0.1, 42};
  SurfaceOptions other = options;
  other.seed = 43;
  auto same = [](const SyntheticSurface& a, const SyntheticSurface& b) {
    return MeshPositions(a.mesh) == MeshPositions(b.mesh) &&
           MeshTriangles(a.mesh) == MeshTriangles(b.mesh);
  };
  EXPECT_TRUE(same(MakeIcosphere(1.0, 3, options), MakeIcosphere(1.0, 3, options)));
  EXPECT_FALSE(same(MakeIcosphere(1.0, 3, options), MakeIcosphere(1.0, 3, other)));
  EXPECT_TRUE(same(MakeTorus(3, 1, 20, 30, options), MakeTorus(3, 1, 20, 30, options)));
  EXPECT_FALSE(same(MakeTorus(3, 1, 20, 30, options), MakeTorus(3, 1, 20, 30, other)));
  EXPECT_TRUE(
      same(MakeFaceLikeSurface(2000, options).surface, MakeFaceLikeSurface(2000, options).surface));
  EXPECT_FALSE(
      same(MakeFaceLikeSurface(2000, options).surface, MakeFaceLikeSurface(2000, other).surface));
}

TEST(SyntheticSurfaces, BadParametersAreInvalidInput) {
  EXPECT_THROW(MakeIcosphere(1.0, -1), InvalidInput);
  EXPECT_THROW(MakeIcosphere(1.0, 10), InvalidInput);
  EXPECT_THROW(MakeTorus(1.0, 2.0, 10, 10), InvalidInput);
  EXPECT_THROW(MakeTorus(3.0, 1.0, 2, 10), InvalidInput);
  EXPECT_THROW(MakeCylinder(0.0, 1.0, 10, 10), InvalidInput);
  EXPECT_THROW(MakeFaceLikeSurface(10), InvalidInput);
}

}  // namespace
}  // namespace facecap
