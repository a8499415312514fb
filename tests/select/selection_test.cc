#include "select/selection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <set>

#include "core/error.h"
#include "core/geometry.h"
#include "core/synthetic_surfaces.h"
#include "select/hk_classification.h"
#include "select/segmentation.h"
#include "tests/support/metrics.h"

namespace facecap {
namespace {

// The face-like surface (mm) with HK segments of its curvature, as `facecap select` makes them.
struct SegmentedFace {
  FaceLikeSurface face;
  VertexAdjacency adjacency;
  PositionsD positions;
  Eigen::VectorXd areas;
  Segmentation segments;
  std::vector<CharacteristicPoint> landmarks;
};

const SegmentedFace& Face() {
  static const SegmentedFace* face = [] {
    auto* f = new SegmentedFace;
    f->face = MakeFaceLikeSurface(12000);
    const Mesh& mesh = f->face.surface.mesh;
    f->adjacency = BuildAdjacency(mesh);
    f->positions = MeshPositions(mesh);
    f->areas = VertexAreas(MeshTriangles(mesh), f->positions);
    const VertexCurvatures c = EstimateCurvature(mesh, 1.0, CurvatureOptions());
    const auto classes = ClassifyHk(c, 1.0, HkOptions());
    f->segments = SegmentByLabels(f->adjacency, f->positions, classes, f->areas, 7.07);
    f->landmarks = {{f->face.endocanthion_left, "endocanthion_left"},
                    {f->face.endocanthion_right, "endocanthion_right"},
                    {f->face.pronasale, "pronasale"}};
    return f;
  }();
  return *face;
}

Selection Select(int n, SelectionStrategy strategy, QuotaMode quota = QuotaMode::kArea,
                 const std::vector<double>& weights = {}) {
  const SegmentedFace& f = Face();
  SelectionOptions options;
  options.num_points = n;
  options.strategy = strategy;
  options.quota = quota;
  return SelectFeaturePoints(f.adjacency, f.positions, f.areas, f.segments, f.landmarks, weights,
                             options);
}

std::vector<int> Vertices(const Selection& s) {
  std::vector<int> v;
  for (const auto& p : s.points) v.push_back(p.vertex);
  return v;
}

TEST(LargestRemainder, ApportionsAndCaps) {
  EXPECT_EQ(LargestRemainderQuotas({1, 1, 1}, {10, 10, 10}, 7), (std::vector<int>{3, 2, 2}));
  EXPECT_EQ(LargestRemainderQuotas({0.5, 0.3, 0.2}, {10, 10, 10}, 10),
            (std::vector<int>{5, 3, 2}));
  // The first segment can hold only 2: its excess goes to the others by weight.
  EXPECT_EQ(LargestRemainderQuotas({8, 1, 1}, {2, 10, 10}, 10), (std::vector<int>{2, 4, 4}));
  EXPECT_THROW(LargestRemainderQuotas({1, 1}, {1, 1}, 3), InvalidInput);
}

TEST(Selection, PaperGivesExactlyNDistinctPointsWithLandmarksAndQuotas) {
  const SegmentedFace& f = Face();
  for (const int n : {10, 60, 240}) {
    const Selection s = Select(n, SelectionStrategy::kPaper);
    ASSERT_EQ(static_cast<int>(s.points.size()), n);
    const std::vector<int> v = Vertices(s);
    EXPECT_EQ(std::set<int>(v.begin(), v.end()).size(), v.size());
    for (size_t k = 0; k < f.landmarks.size(); ++k) {
      EXPECT_EQ(s.points[k].vertex, f.landmarks[k].vertex);
      EXPECT_EQ(s.points[k].role, PointRole::kLandmark);
    }
    // Every segment holds exactly its quota besides its landmarks; quotas sum to N - C.
    std::vector<int> count(f.segments.num_segments(), 0);
    for (const auto& p : s.points) {
      if (p.role != PointRole::kLandmark) {
        ASSERT_EQ(f.segments.segment_of[p.vertex], p.segment);
        ++count[p.segment];
      }
    }
    int total = 0;
    for (const auto& q : s.quotas) {
      EXPECT_EQ(count[q.segment], q.quota) << "segment " << q.segment;
      EXPECT_LE(q.quota + q.landmarks, q.vertices);
      total += q.quota;
    }
    EXPECT_EQ(total, n - 3);
  }
}

TEST(Selection, QuotasFollowArea) {
  const Selection s = Select(500, SelectionStrategy::kPaper);
  double area = 0;
  for (const auto& q : s.quotas) area += q.area;
  for (const auto& q : s.quotas) {
    // Largest remainder: within one point of the exact share (no segment is capped here).
    EXPECT_NEAR(q.quota, 497.0 * q.area / area, 1.0 + 1e-9) << "segment " << q.segment;
  }
}

TEST(Selection, PaperRolesInEachSegment) {
  const Selection s = Select(120, SelectionStrategy::kPaper);
  const SegmentedFace& f = Face();
  std::vector<int> first_role(f.segments.num_segments(), -1);
  for (const auto& p : s.points) {
    if (p.role == PointRole::kLandmark) continue;
    if (first_role[p.segment] < 0) first_role[p.segment] = static_cast<int>(p.role);
  }
  for (const auto& q : s.quotas) {
    if (q.quota > 0) {
      EXPECT_EQ(first_role[q.segment], static_cast<int>(PointRole::kDeepest));
    }
  }
  for (const auto& p : s.points) {
    if (p.role == PointRole::kEdge) {
      const bool on_edge = f.segments.is_edge[p.vertex] || f.adjacency.is_boundary[p.vertex];
      EXPECT_TRUE(on_edge) << "vertex " << p.vertex;
    }
  }
}

TEST(Selection, Deterministic) {
  for (const auto strategy :
       {SelectionStrategy::kPaper, SelectionStrategy::kFarthest, SelectionStrategy::kRandom}) {
    EXPECT_EQ(Vertices(Select(150, strategy)), Vertices(Select(150, strategy)));
  }
}

TEST(Selection, CoverageWithinTwiceTheUniformSpacing) {
  const SegmentedFace& f = Face();
  const double area = f.areas.sum();
  for (const int n : {50, 200, 800}) {
    for (const auto strategy : {SelectionStrategy::kPaper, SelectionStrategy::kFarthest}) {
      const Selection s = Select(n, strategy);
      const double radius = CoverageRadius(f.adjacency, f.positions, Vertices(s));
      EXPECT_LE(radius, 2.0 * std::sqrt(area / n))
          << ToString(strategy) << " N=" << n << " radius " << radius;
    }
  }
}

TEST(Selection, MotionQuotasFollowWeights) {
  const SegmentedFace& f = Face();
  std::vector<double> weights(f.segments.num_segments(), 1.0);
  weights[0] = 1000.0;  // segment 0 moves a lot
  const Selection s = Select(100, SelectionStrategy::kPaper, QuotaMode::kMotion, weights);
  const Selection a = Select(100, SelectionStrategy::kPaper, QuotaMode::kArea);
  EXPECT_GT(s.quotas[0].quota, a.quotas[0].quota);
  EXPECT_EQ(s.points.size(), 100u);
}

TEST(Selection, RandomAndFarthestBaselines) {
  const Selection r = Select(300, SelectionStrategy::kRandom);
  const Selection p = Select(300, SelectionStrategy::kFarthest);
  for (const auto* s : {&r, &p}) {
    ASSERT_EQ(s->points.size(), 300u);
    const std::vector<int> v = Vertices(*s);
    EXPECT_EQ(std::set<int>(v.begin(), v.end()).size(), 300u);
    EXPECT_EQ(s->points[0].role, PointRole::kLandmark);
  }
  // Farthest-point sampling covers the surface better than random sampling.
  const SegmentedFace& f = Face();
  EXPECT_LT(CoverageRadius(f.adjacency, f.positions, Vertices(p)),
            CoverageRadius(f.adjacency, f.positions, Vertices(r)));
}

TEST(Selection, Errors) {
  EXPECT_THROW(Select(2, SelectionStrategy::kPaper), InvalidInput);  // below the 3 landmarks
  EXPECT_THROW(Select(1000000, SelectionStrategy::kPaper), InvalidInput);
  const SegmentedFace& f = Face();
  SelectionOptions options;
  options.num_points = 10;
  EXPECT_THROW(SelectFeaturePoints(f.adjacency, f.positions, f.areas, f.segments,
                                   {{-1, "nowhere"}}, {}, options),
               InvalidInput);
  EXPECT_THROW(ParseSelectionStrategy("best"), InvalidInput);
  EXPECT_THROW(ParseQuotaMode("volume"), InvalidInput);
}

}  // namespace
}  // namespace facecap
