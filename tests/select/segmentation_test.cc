#include "select/segmentation.h"

#include <gtest/gtest.h>

#include <set>

#include "core/geometry.h"
#include "core/synthetic_surfaces.h"

namespace facecap {
namespace {

struct Grid {
  Mesh mesh;
  VertexAdjacency adjacency;
  PositionsD positions;
  Eigen::VectorXd areas;
  int n = 0;  // n x n vertices, spacing 1
};

Grid MakeGrid(int n) {
  Grid g;
  g.n = n;
  g.mesh = MakeParaboloid(1e9, 0.5 * (n - 1), n).mesh;
  g.adjacency = BuildAdjacency(g.mesh);
  g.positions = MeshPositions(g.mesh);
  g.areas = VertexAreas(MeshTriangles(g.mesh), g.positions);
  return g;
}

TEST(Segmentation, TwoHalvesAreTwoSegmentsWithEdges) {
  const Grid g = MakeGrid(20);
  std::vector<uint8_t> labels(g.n * g.n);
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.n; ++i) labels[j * g.n + i] = i < 10 ? 1 : 2;
  }
  const Segmentation s = SegmentByLabels(g.adjacency, g.positions, labels, g.areas, 0.0);
  ASSERT_EQ(s.num_segments(), 2);
  EXPECT_EQ(s.segment_class[s.segment_of[0]], 1);
  EXPECT_NEAR(s.area[0] + s.area[1], 19.0 * 19.0, 1e-6);
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.n; ++i) {
      const bool should_be_edge = i == 9 || i == 10;
      EXPECT_EQ(s.is_edge[j * g.n + i], should_be_edge ? 1 : 0) << i << "," << j;
    }
  }
}

TEST(Segmentation, SmallRegionsMergeIntoLongestBorderNeighbour) {
  const Grid g = MakeGrid(30);
  std::vector<uint8_t> labels(g.n * g.n);
  for (int j = 0; j < g.n; ++j) {
    for (int i = 0; i < g.n; ++i) labels[j * g.n + i] = i < 15 ? 1 : 2;
  }
  // A 2x2 speck of class 3 inside the left half, and one straddling the border mostly on the
  // right (3 of 4 cells right of the border share its longest border with class 2).
  for (const int v : {5 * 30 + 5, 5 * 30 + 6, 6 * 30 + 5, 6 * 30 + 6}) labels[v] = 3;
  for (const int v : {20 * 30 + 14, 20 * 30 + 15, 20 * 30 + 16, 21 * 30 + 15, 21 * 30 + 16,
                      21 * 30 + 17}) {
    labels[v] = 4;
  }
  const Segmentation raw = SegmentByLabels(g.adjacency, g.positions, labels, g.areas, 0.0);
  EXPECT_EQ(raw.num_segments(), 4);
  const Segmentation merged = SegmentByLabels(g.adjacency, g.positions, labels, g.areas, 20.0);
  ASSERT_EQ(merged.num_segments(), 2);
  EXPECT_EQ(merged.raw_regions, 4);
  EXPECT_EQ(merged.segment_class[merged.segment_of[5 * 30 + 5]], 1);
  EXPECT_EQ(merged.segment_class[merged.segment_of[21 * 30 + 16]], 2);
}

TEST(Segmentation, DeterministicNumberingBySmallestVertex) {
  const Grid g = MakeGrid(12);
  std::vector<uint8_t> labels(g.n * g.n, 1);
  for (int v = 0; v < g.n * g.n; ++v) labels[v] = (v / g.n) < 6 ? 7 : 5;
  const Segmentation a = SegmentByLabels(g.adjacency, g.positions, labels, g.areas, 0.0);
  const Segmentation b = SegmentByLabels(g.adjacency, g.positions, labels, g.areas, 0.0);
  EXPECT_EQ(a.segment_of, b.segment_of);
  EXPECT_EQ(a.segment_of[0], 0);
  EXPECT_EQ(a.segment_class[0], 7);
}

TEST(Segmentation, FromIdsSplitsDisconnectedIds) {
  const Grid g = MakeGrid(10);
  std::vector<int> ids(100, 0);
  for (int j = 0; j < 10; ++j) ids[j * 10 + 5] = 1;  // a column of id 1 splits id 0 in two
  const Segmentation s = SegmentationFromIds(g.adjacency, ids, {4, 9}, g.areas);
  EXPECT_EQ(s.num_segments(), 3);
  std::set<int> left, right;
  for (int j = 0; j < 10; ++j) {
    left.insert(s.segment_of[j * 10 + 0]);
    right.insert(s.segment_of[j * 10 + 9]);
  }
  EXPECT_EQ(left.size(), 1u);
  EXPECT_EQ(right.size(), 1u);
  EXPECT_NE(*left.begin(), *right.begin());
  EXPECT_EQ(s.segment_class[s.segment_of[5]], 9);
}

}  // namespace
}  // namespace facecap
