// Geometry kernels against exact answers: adjacency of a small fan, ring sizes and hop distances
// on a regular triangulated grid, areas against the analytic sphere, outward normals, and edge
// geodesics against closed-form edge-path lengths and a straightforward reference Dijkstra.
#include "core/geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "core/error.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A regular n x n grid with spacing h in the plane z = 0, every quad split along the same
// diagonal (i, j)-(i+1, j+1): interior vertices have valence 6 (a hexagonal lattice).
struct RegularGrid {
  int n;
  double h;
  Mesh mesh;
  int Index(int i, int j) const { return j * n + i; }
};

RegularGrid MakeRegularGrid(int n, double h) {
  PositionsD p(n * n, 3);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) p.row(j * n + i) << h * i, h * j, 0.0;
  }
  Triangles t(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      t.row(f++) << a, b, c;
      t.row(f++) << a, c, d;
    }
  }
  return {n, h, MakeMesh(p, t)};
}

// Edge hops between grid offsets (di, dj) on that lattice: a diagonal step covers (1, 1).
int LatticeHops(int di, int dj) {
  if ((di >= 0) == (dj >= 0)) return std::max(std::abs(di), std::abs(dj));
  return std::abs(di) + std::abs(dj);
}

// Shortest edge path on the lattice with spacing h: diagonals where both offsets agree in sign.
double LatticeEdgePath(int di, int dj, double h) {
  const int a = std::abs(di), b = std::abs(dj);
  if ((di >= 0) == (dj >= 0)) return h * (std::sqrt(2.0) * std::min(a, b) + std::abs(a - b));
  return h * (a + b);
}

// O(V^2) Dijkstra without a heap: slow and obviously right, the reference for the fast one.
std::vector<double> ReferenceDijkstra(const Mesh& mesh, const std::vector<int>& sources) {
  const int n = static_cast<int>(mesh.n_vertices());
  std::vector<double> d(n, kInf);
  std::vector<bool> done(n, false);
  for (const int s : sources) d[s] = 0;
  for (int step = 0; step < n; ++step) {
    int v = -1;
    for (int u = 0; u < n; ++u) {
      if (!done[u] && d[u] < kInf && (v < 0 || d[u] < d[v])) v = u;
    }
    if (v < 0) break;
    done[v] = true;
    for (const auto w : mesh.vv_range(Mesh::VertexHandle(v))) {
      const double candidate = d[v] + (mesh.point(w) - mesh.point(Mesh::VertexHandle(v))).norm();
      d[w.idx()] = std::min(d[w.idx()], candidate);
    }
  }
  return d;
}

std::set<int> Neighbors(const VertexAdjacency& adjacency, int v) {
  return std::set<int>(adjacency.begin(v), adjacency.end(v));
}

TEST(Adjacency, SmallFan) {
  // A square around vertex 0: four triangles, vertices 1..4 on the boundary.
  PositionsD p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  Triangles t(4, 3);
  t << 0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1;
  const VertexAdjacency adjacency = BuildAdjacency(MakeMesh(p, t));
  ASSERT_EQ(adjacency.num_vertices(), 5);
  EXPECT_EQ(adjacency.Degree(0), 4);
  EXPECT_EQ(Neighbors(adjacency, 0), (std::set<int>{1, 2, 3, 4}));
  EXPECT_EQ(Neighbors(adjacency, 1), (std::set<int>{0, 2, 4}));
  EXPECT_EQ(Neighbors(adjacency, 3), (std::set<int>{0, 2, 4}));
  EXPECT_EQ(adjacency.is_boundary, (std::vector<uint8_t>{0, 1, 1, 1, 1}));
  EXPECT_EQ(adjacency.neighbors.size(), 2u * 8);  // 8 edges, each seen from both ends
}

TEST(Adjacency, IsSymmetricWithoutRepeats) {
  const Mesh mesh = MakeTorus(3.0, 1.0, 12, 20).mesh;
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  EXPECT_EQ(adjacency.neighbors.size(), 2 * mesh.n_edges());
  for (int v = 0; v < adjacency.num_vertices(); ++v) {
    const std::set<int> n = Neighbors(adjacency, v);
    ASSERT_EQ(static_cast<int>(n.size()), adjacency.Degree(v)) << "repeated neighbour of " << v;
    ASSERT_EQ(n.count(v), 0u);
    for (const int w : n) ASSERT_EQ(Neighbors(adjacency, w).count(v), 1u) << v << "-" << w;
    ASSERT_EQ(adjacency.is_boundary[v], 0);  // a torus is closed
  }
}

TEST(RingCollector, RingSizesOnARegularGrid) {
  const RegularGrid grid = MakeRegularGrid(15, 1.0);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  RingCollector collector(adjacency);
  std::vector<int> vertices, starts;
  const int center = grid.Index(7, 7);
  collector.Collect(center, 4, &vertices, &starts);
  ASSERT_EQ(starts.size(), 6u);  // rings 0..4 and the end
  EXPECT_EQ(vertices[0], center);
  for (int k = 1; k <= 4; ++k) EXPECT_EQ(starts[k + 1] - starts[k], 6 * k) << "ring " << k;
  // Each vertex sits in the ring of its hop distance, and appears once.
  std::set<int> seen(vertices.begin(), vertices.end());
  EXPECT_EQ(seen.size(), vertices.size());
  for (int k = 0; k <= 4; ++k) {
    for (int i = starts[k]; i < starts[k + 1]; ++i) {
      const int v = vertices[i];
      EXPECT_EQ(LatticeHops(v % grid.n - 7, v / grid.n - 7), k) << "vertex " << v;
    }
  }
}

TEST(RingCollector, StopsWhenTheComponentIsExhaustedAndIsReusable) {
  const RegularGrid grid = MakeRegularGrid(4, 1.0);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  RingCollector collector(adjacency);
  std::vector<int> vertices, starts;
  // From a corner on the short diagonal's end, the farthest vertex is 6 hops away.
  collector.Collect(grid.Index(3, 0), 20, &vertices, &starts);
  EXPECT_EQ(vertices.size(), 16u);
  EXPECT_EQ(starts.size(), 8u);  // rings 0..6 and the end: no empty rings
  EXPECT_EQ(starts.back(), 16);
  // A second collection (other centre, fewer rings) is not disturbed by the first.
  collector.Collect(grid.Index(1, 1), 1, &vertices, &starts);
  EXPECT_EQ(vertices.size(), 7u);
  EXPECT_EQ((std::vector<int>(starts.begin(), starts.end())), (std::vector<int>{0, 1, 7}));
  collector.Collect(grid.Index(0, 0), 0, &vertices, &starts);
  EXPECT_EQ(vertices, std::vector<int>{0});
}

TEST(Areas, VertexAreasSumToTheTriangleAreas) {
  const SyntheticSurface saddle = MakeSaddle(2.0, 1.0, 13, {0.5, 0.0, 4});
  const Triangles t = MeshTriangles(saddle.mesh);
  const PositionsD p = MeshPositions(saddle.mesh);
  double triangles = 0;
  for (const auto fh : saddle.mesh.faces()) triangles += saddle.mesh.calc_face_area(fh);
  const Eigen::VectorXd areas = VertexAreas(t, p);
  EXPECT_NEAR(areas.sum(), triangles, 1e-12 * triangles);
  EXPECT_NEAR(SurfaceArea(t, p), triangles, 1e-12 * triangles);
  EXPECT_GT(areas.minCoeff(), 0.0);
}

TEST(Areas, FlatGridAndItsCorners) {
  const RegularGrid grid = MakeRegularGrid(11, 0.5);  // 5 x 5 square
  const Triangles t = MeshTriangles(grid.mesh);
  const PositionsD p = MeshPositions(grid.mesh);
  EXPECT_NEAR(SurfaceArea(t, p), 25.0, 1e-12);
  const Eigen::VectorXd areas = VertexAreas(t, p);
  const double cell = 0.25;                                // one quad
  EXPECT_NEAR(areas[grid.Index(5, 5)], cell, 1e-12);       // six triangles of cell / 2
  EXPECT_NEAR(areas[grid.Index(0, 0)], cell / 3, 1e-12);   // two triangles
  EXPECT_NEAR(areas[grid.Index(10, 0)], cell / 6, 1e-12);  // one triangle
}

TEST(Areas, IcosphereApproachesTheSphere) {
  const double radius = 2.5;
  const double sphere = 4 * kPi * radius * radius;
  double previous_error = kInf;
  for (int s = 2; s <= 5; ++s) {
    const Mesh mesh = MakeIcosphere(radius, s).mesh;
    const double area = SurfaceArea(MeshTriangles(mesh), MeshPositions(mesh));
    const double error = (sphere - area) / sphere;
    EXPECT_GT(error, 0.0) << "an inscribed polyhedron has less area, s = " << s;
    EXPECT_LT(error, previous_error) << "refining must approach the sphere, s = " << s;
    previous_error = error;
  }
  EXPECT_LT(previous_error, 1e-3);  // s = 5: 10242 vertices
}

TEST(Normals, IcospherePointsOutward) {
  const Mesh mesh = MakeIcosphere(3.0, 3).mesh;
  const PositionsD p = MeshPositions(mesh);
  const PositionsD normals = VertexNormals(MeshTriangles(mesh), p);
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    ASSERT_NEAR(normals.row(v).norm(), 1.0, 1e-12) << "vertex " << v;
    ASSERT_GT(normals.row(v).dot(p.row(v).normalized()), 0.99) << "vertex " << v;
  }
}

TEST(Normals, FlatGridFollowsTheWinding) {
  const RegularGrid grid = MakeRegularGrid(5, 1.0);  // counter-clockwise seen from +z
  PositionsD normals = VertexNormals(MeshTriangles(grid.mesh), MeshPositions(grid.mesh));
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    EXPECT_NEAR((normals.row(v) - Eigen::RowVector3d(0, 0, 1)).norm(), 0.0, 1e-12);
  }
  // Reversed winding, reversed normals.
  Triangles flipped = MeshTriangles(grid.mesh);
  flipped.col(1).swap(flipped.col(2));
  normals = VertexNormals(flipped, MeshPositions(grid.mesh));
  EXPECT_NEAR(normals(0, 2), -1.0, 1e-12);
}

TEST(Normals, ZeroAreaVertexHasZeroNormal) {
  PositionsD p(4, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 9, 9, 9;  // vertex 3 in no triangle
  Triangles t(1, 3);
  t << 0, 1, 2;
  const PositionsD normals = VertexNormals(t, p);
  EXPECT_EQ(normals.row(3).norm(), 0.0);
  EXPECT_TRUE(normals.allFinite());
}

TEST(Geodesic, FlatGridMatchesTheExactEdgePath) {
  const RegularGrid grid = MakeRegularGrid(21, 0.3);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  const PositionsD p = MeshPositions(grid.mesh);
  const int source = grid.Index(8, 11);
  const std::vector<double> d = GeodesicDistances(adjacency, p, {source});
  for (int j = 0; j < grid.n; ++j) {
    for (int i = 0; i < grid.n; ++i) {
      const int v = grid.Index(i, j);
      ASSERT_NEAR(d[v], LatticeEdgePath(i - 8, j - 11, grid.h), 1e-12) << i << ", " << j;
      ASSERT_GE(d[v], (p.row(v) - p.row(source)).norm() - 1e-12);  // never below straight line
    }
  }
}

TEST(Geodesic, IrregularMeshMatchesAReferenceDijkstra) {
  const SyntheticSurface face = MakeFaceLikeSurface(1500, {0.6, 0.0, 9}).surface;
  const VertexAdjacency adjacency = BuildAdjacency(face.mesh);
  const PositionsD p = MeshPositions(face.mesh);
  const std::vector<int> sources = {17, 700};
  const std::vector<double> expected = ReferenceDijkstra(face.mesh, sources);
  std::vector<int> nearest;
  const std::vector<double> d = GeodesicDistances(adjacency, p, sources, {}, &nearest);
  for (size_t v = 0; v < d.size(); ++v) {
    ASSERT_NEAR(d[v], expected[v], 1e-9 * std::max(1.0, expected[v])) << "vertex " << v;
    const double euclidean =
        std::min((p.row(v) - p.row(17)).norm(), (p.row(v) - p.row(700)).norm());
    ASSERT_GE(d[v], euclidean - 1e-9);
  }
}

TEST(Geodesic, MultiSourceIsTheMinimumAndNamesTheNearestSource) {
  const RegularGrid grid = MakeRegularGrid(17, 1.0);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  const PositionsD p = MeshPositions(grid.mesh);
  const std::vector<int> sources = {grid.Index(2, 3), grid.Index(12, 14), grid.Index(15, 1)};
  std::vector<std::vector<double>> single;
  for (const int s : sources) single.push_back(GeodesicDistances(adjacency, p, {s}));
  std::vector<int> nearest;
  const std::vector<double> d = GeodesicDistances(adjacency, p, sources, {}, &nearest);
  for (size_t v = 0; v < d.size(); ++v) {
    const double best = std::min({single[0][v], single[1][v], single[2][v]});
    ASSERT_NEAR(d[v], best, 1e-12) << "vertex " << v;
    const auto it = std::find(sources.begin(), sources.end(), nearest[v]);
    ASSERT_NE(it, sources.end()) << "vertex " << v << " has nearest source " << nearest[v];
    ASSERT_NEAR(single[it - sources.begin()][v], best, 1e-12) << "vertex " << v;
  }
  for (const int s : sources) EXPECT_EQ(nearest[s], s);
}

TEST(Geodesic, EarlyExitSettlesTheTargetsAndLeavesTheRestInfinite) {
  const RegularGrid grid = MakeRegularGrid(31, 1.0);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  const PositionsD p = MeshPositions(grid.mesh);
  const int source = grid.Index(15, 15);
  const std::vector<double> full = GeodesicDistances(adjacency, p, {source});
  const std::vector<int> targets = {grid.Index(17, 15), grid.Index(15, 12), grid.Index(13, 14)};
  GeodesicOptions options;
  options.targets = &targets;
  std::vector<int> nearest;
  const std::vector<double> d = GeodesicDistances(adjacency, p, {source}, options, &nearest);
  double farthest_target = 0;
  for (const int t : targets) {
    EXPECT_NEAR(d[t], full[t], 1e-12) << "target " << t;
    EXPECT_EQ(nearest[t], source);
    farthest_target = std::max(farthest_target, full[t]);
  }
  int settled = 0;
  for (size_t v = 0; v < d.size(); ++v) {
    if (std::isinf(d[v])) {
      EXPECT_EQ(nearest[v], -1) << "vertex " << v;
      // Dijkstra settles in order of distance: everything closer than the last target is final.
      EXPECT_GE(full[v], farthest_target - 1e-12) << "vertex " << v << " was left unsettled";
    } else {
      ++settled;
      EXPECT_NEAR(d[v], full[v], 1e-12) << "a settled distance must be final, vertex " << v;
    }
  }
  EXPECT_LT(settled, static_cast<int>(d.size()) / 10) << "the search did not stop early";
}

TEST(Geodesic, MaxDistanceCutsOff) {
  const RegularGrid grid = MakeRegularGrid(25, 1.0);
  const VertexAdjacency adjacency = BuildAdjacency(grid.mesh);
  const PositionsD p = MeshPositions(grid.mesh);
  const int source = grid.Index(12, 12);
  const std::vector<double> full = GeodesicDistances(adjacency, p, {source});
  GeodesicOptions options;
  options.max_distance = 4.5;
  const std::vector<double> d = GeodesicDistances(adjacency, p, {source}, options);
  int inside = 0;
  for (size_t v = 0; v < d.size(); ++v) {
    if (full[v] <= 4.5) {
      ++inside;
      EXPECT_NEAR(d[v], full[v], 1e-12) << "vertex " << v;
    } else {
      EXPECT_TRUE(std::isinf(d[v])) << "vertex " << v << " at " << full[v];
    }
  }
  EXPECT_GT(inside, 30);
  EXPECT_LT(inside, static_cast<int>(d.size()) / 4);
}

TEST(Geodesic, UnreachableComponentIsInfiniteAndBadSourceIsAnError) {
  // Two separate triangles.
  PositionsD p(6, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 5, 1, 0;
  Triangles t(2, 3);
  t << 0, 1, 2, 3, 4, 5;
  const Mesh mesh = MakeMesh(p, t);
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  const std::vector<double> d = GeodesicDistances(adjacency, p, {0});
  EXPECT_NEAR(d[1], 1.0, 1e-12);
  EXPECT_TRUE(std::isinf(d[3]) && std::isinf(d[4]) && std::isinf(d[5]));
  EXPECT_THROW(GeodesicDistances(adjacency, p, {6}), InvalidInput);
  EXPECT_THROW(GeodesicDistances(adjacency, p, {-1}), InvalidInput);
}

TEST(EdgeLengths, MatchTheGridSpacing) {
  const RegularGrid grid = MakeRegularGrid(6, 0.2);
  const PositionsD p = MeshPositions(grid.mesh);
  const Eigen::VectorXd lengths = EdgeLengths(grid.mesh, p);
  int axis = 0, diagonal = 0;
  for (Eigen::Index e = 0; e < lengths.size(); ++e) {
    if (std::abs(lengths[e] - 0.2) < 1e-12) {
      ++axis;
    } else if (std::abs(lengths[e] - 0.2 * std::sqrt(2.0)) < 1e-12) {
      ++diagonal;
    }
  }
  EXPECT_EQ(axis, 2 * 6 * 5);
  EXPECT_EQ(diagonal, 5 * 5);
  EXPECT_EQ(axis + diagonal, lengths.size());
  EXPECT_NEAR(MeanEdgeLength(grid.mesh, p), lengths.mean(), 1e-15);
}

}  // namespace
}  // namespace facecap
