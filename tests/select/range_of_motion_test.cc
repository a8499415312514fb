// Range-of-motion refinement (the paper's section "Significance of range of motion") on a
// constructed moving crease (tests/support/moving_crease.h): a valley 1 mm deep, 3 mm wide,
// bowed by 3 mm over a 30 mm sheet, sliding 6 mm sideways over 20 frames, 0.01 mm noise.
// Per frame the HK segmentation has a valley strip between two flat regions; over the frames
// its edges sweep an 8 mm band and the modal class loses the crease altogether. The refinement
// must recover one boundary along the crease's mean centre line from the band.
//
// Bounds: the sheet's grid spacing is 0.5 mm, so a vertex path along a curve deviates from it by
// up to ~0.35 mm (half a diagonal) from staircasing alone; path vertices are required within
// 1 mm of the mean centre line (a third of the 3 mm bow, so the straight chord between the
// ends, 3 mm off in the middle, fails it) and within 0.3 mm RMS.
#include "select/range_of_motion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "core/error.h"
#include "core/geometry.h"
#include "select/sequence_analysis.h"
#include "tests/support/moving_crease.h"

namespace facecap {
namespace {

using testing::MakeMovingCrease;
using testing::MovingCrease;
using testing::MovingCreaseOptions;

// The crease's peak |H| as estimated over the 3 mm patches is ~0.088 /mm, its convex shoulders
// reach ~0.041 /mm. A zero band of 0.075 /mm puts the shoulders into "flat", so each frame has
// exactly one moving feature, the valley strip, with an edge on either side. (With the default
// band the shoulders become ridges too; docs/method.md shows that case.)
constexpr double kEpsH = 0.075;

MovingCreaseOptions CreaseOptions() {
  MovingCreaseOptions o;
  o.noise_mm = 0.01;
  return o;
}

struct Scene {
  MovingCrease crease;
  VertexAdjacency adjacency;
  SequenceAnalysis analysis;
  PositionsD frame0;
  std::vector<CharacteristicPoint> ends;
};

Scene MakeScene() {
  Scene s;
  s.crease = MakeMovingCrease(CreaseOptions());
  s.adjacency = BuildAdjacency(s.crease.sequence.topology());
  SequenceAnalysisOptions options;
  options.hk.eps_h_per_mm = kEpsH;
  s.analysis = AnalyzeSequence(s.crease.sequence, s.adjacency, 1.0, options);
  s.frame0 = s.crease.sequence.Frame(0).cast<double>();
  s.ends = {{s.crease.end_bottom, "crease_bottom"}, {s.crease.end_top, "crease_top"}};
  return s;
}

const Scene& SharedScene() {
  static const Scene scene = MakeScene();
  return scene;
}

RangeOfMotionResult Refine(const Scene& s, const std::vector<CharacteristicPoint>& points,
                           const RangeOfMotionOptions& options = {}) {
  return RefineWithRangeOfMotion(s.adjacency, s.frame0, s.analysis.vertex_areas, s.analysis.base,
                                 s.analysis.edge_frequency, points, 1.0, options);
}

// Signed sideways distance (mm) of vertex v from the crease's mean centre line.
double Offset(const Scene& s, int v) {
  return s.frame0(v, 0) - s.crease.MeanCentreX(s.frame0(v, 1));
}

bool Adjacent(const VertexAdjacency& adjacency, int a, int b) {
  return std::find(adjacency.begin(a), adjacency.end(a), b) != adjacency.end(a);
}

// ---------------------------------------------------------------------------------------------
// The problem the paper describes: per frame a sharp edge, over the frames a blurred band.

TEST(RangeOfMotionCrease, FrameEdgesBlurIntoABand) {
  const Scene& s = SharedScene();
  // Every frame sees the valley strip and the flat skin on either side of it.
  for (size_t f = 0; f < s.analysis.frame_segments.size(); ++f) {
    EXPECT_EQ(s.analysis.frame_segments[f], 3) << "frame " << f;
  }
  // Across the middle row (y = 0) the vertices that were ever on an edge span the sweep (6 mm)
  // plus the strip (~2 mm); none is on an edge in more than half of the frames (a static edge
  // would be on it in all of them).
  double lo = 1e9, hi = -1e9;
  float highest = 0;
  for (int v = 0; v < s.crease.sequence.num_vertices(); ++v) {
    highest = std::max(highest, s.analysis.edge_frequency[v]);
    if (std::abs(s.frame0(v, 1)) > 1e-6 || s.analysis.edge_frequency[v] <= 0) continue;
    lo = std::min(lo, s.frame0(v, 0));
    hi = std::max(hi, s.frame0(v, 0));
  }
  EXPECT_GE(hi - lo, 7.0) << "band from x = " << lo << " to " << hi;
  EXPECT_LE(highest, 0.5f);
  // The modal class is flat everywhere: the static reading has lost the crease.
  EXPECT_EQ(s.analysis.base.num_segments(), 1);
}

TEST(RangeOfMotionCrease, OneClusterOneCurveBetweenTheCharacteristicPoints) {
  const Scene& s = SharedScene();
  const RangeOfMotionResult r = Refine(s, s.ends);
  EXPECT_EQ(r.num_clusters, 1);
  ASSERT_EQ(r.curves.size(), 1u);
  const RangeOfMotionCurve& c = r.curves[0];
  EXPECT_EQ(c.cluster, 0);
  EXPECT_EQ(std::min(c.from_point, c.to_point), 0);
  EXPECT_EQ(std::max(c.from_point, c.to_point), 1);
  // The fitted curve follows the mean centre line, not the chord (3 mm off in the middle).
  double worst = 0;
  for (const Eigen::Vector3d& p : c.samples) {
    worst = std::max(worst, std::abs(p.x() - s.crease.MeanCentreX(p.y())));
  }
  EXPECT_LE(worst, 0.5);
  // Its RMS fit is the band's spread around the centre line (uniform over +-4 mm: ~2.3 mm,
  // less where the frequency weights concentrate), not zero and not the whole sheet.
  EXPECT_GT(c.rms_fit_mm, 1.0);
  EXPECT_LT(c.rms_fit_mm, 3.0);
}

TEST(RangeOfMotionCrease, SnappedPathIsOneConnectedBoundaryOnTheMeanCentreLine) {
  const Scene& s = SharedScene();
  const RangeOfMotionResult r = Refine(s, s.ends);
  ASSERT_EQ(r.curves.size(), 1u);
  const std::vector<int>& path = r.curves[0].path;
  ASSERT_GE(path.size(), 2u);
  const std::set<int> ends{path.front(), path.back()};
  EXPECT_EQ(ends, (std::set<int>{s.crease.end_bottom, s.crease.end_top}));
  EXPECT_EQ(std::set<int>(path.begin(), path.end()).size(), path.size()) << "path repeats";
  double worst = 0, sum2 = 0;
  for (size_t i = 0; i < path.size(); ++i) {
    if (i > 0) {
      EXPECT_TRUE(Adjacent(s.adjacency, path[i - 1], path[i])) << "gap at " << i;
    }
    const double d = Offset(s, path[i]);
    worst = std::max(worst, std::abs(d));
    sum2 += d * d;
  }
  EXPECT_LE(worst, 1.0);
  EXPECT_LE(std::sqrt(sum2 / path.size()), 0.3);
  // The control: the chord between the ends misses the line by the full bow.
  EXPECT_NEAR(s.crease.MeanCentreX(0.0) - s.crease.MeanCentreX(15.0), 3.0, 1e-9);
  // on_path marks exactly the path.
  int marked = 0;
  for (const uint8_t m : r.on_path) marked += m;
  EXPECT_EQ(marked, static_cast<int>(path.size()));
}

TEST(RangeOfMotionCrease, PathCutsTheSheetIntoTwoSegmentsOnEitherSide) {
  const Scene& s = SharedScene();
  const RangeOfMotionResult r = Refine(s, s.ends);
  ASSERT_EQ(r.segments.num_segments(), 2);
  int left = -1, right = -1;
  for (int v = 0; v < s.crease.sequence.num_vertices(); ++v) {
    const double d = Offset(s, v);
    if (d < -1.0) {
      if (left < 0) left = r.segments.segment_of[v];
      ASSERT_EQ(r.segments.segment_of[v], left) << "vertex " << v << " left of the crease";
    } else if (d > 1.0) {
      if (right < 0) right = r.segments.segment_of[v];
      ASSERT_EQ(r.segments.segment_of[v], right) << "vertex " << v << " right of the crease";
    }
  }
  EXPECT_NE(left, right);
  // Areas: left of x = bow (1 - (y/15)^2) over the 30 x 30 mm sheet is 450 + 2/3 * 3 * 30 =
  // 510 mm^2, right 390 mm^2; the path's own strip (half an edge wide) is the tolerance.
  EXPECT_NEAR(r.segments.area[left], 510.0, 15.0);
  EXPECT_NEAR(r.segments.area[right], 390.0, 15.0);
  // Both keep the base segment's class.
  EXPECT_EQ(r.segments.segment_class[left], s.analysis.base.segment_class[0]);
  EXPECT_EQ(r.segments.segment_class[right], s.analysis.base.segment_class[0]);
}

TEST(RangeOfMotionCrease, DeterministicAndIndependentOfTheOrderOfTheEnds) {
  const Scene& s = SharedScene();
  const RangeOfMotionResult a = Refine(s, s.ends);
  const RangeOfMotionResult b = Refine(s, {s.ends[1], s.ends[0]});
  EXPECT_EQ(a.cluster, b.cluster);
  EXPECT_EQ(a.on_path, b.on_path);
  EXPECT_EQ(a.segments.segment_of, b.segments.segment_of);
}

TEST(RangeOfMotionCrease, ACurveThatEndsInsideASegmentCutsNothing) {
  // Characteristic points 10 mm in from the sheet's edges: the path between them is a slit, not
  // a boundary, and its vertices go back to the segment they were taken from.
  const Scene& s = SharedScene();
  std::vector<CharacteristicPoint> inner;
  for (const double y : {-10.0, 10.0}) {
    int best = -1;
    double best_d = 1e9;
    for (int v = 0; v < s.crease.sequence.num_vertices(); ++v) {
      const double d = std::hypot(s.frame0(v, 0) - s.crease.MeanCentreX(y), s.frame0(v, 1) - y);
      if (d < best_d) best_d = d, best = v;
    }
    inner.push_back({best, ""});
  }
  const RangeOfMotionResult r = Refine(s, inner);
  ASSERT_EQ(r.curves.size(), 1u);
  EXPECT_FALSE(r.curves[0].path.empty());
  EXPECT_EQ(r.segments.num_segments(), 1);
}

TEST(RangeOfMotionCrease, ClustersWithoutCharacteristicPoints) {
  const Scene& s = SharedScene();
  // Strictly between characteristic points (the default): none given, no curve, base kept.
  const RangeOfMotionResult strict = Refine(s, {});
  EXPECT_EQ(strict.num_clusters, 1);  // the cluster is still found
  EXPECT_TRUE(strict.curves.empty());
  EXPECT_EQ(strict.segments.segment_of, s.analysis.base.segment_of);
  // With min_cluster_anchors = 0 the cluster's principal-axis extremes stand in for the ends:
  // they sit somewhere across the band at the sheet's edges, so only the middle half of the path
  // is held to the centre line.
  RangeOfMotionOptions options;
  options.min_cluster_anchors = 0;
  const RangeOfMotionResult free = Refine(s, {}, options);
  ASSERT_EQ(free.curves.size(), 1u);
  EXPECT_EQ(free.curves[0].from_point, -1);
  EXPECT_EQ(free.curves[0].to_point, -1);
  for (const int v : free.curves[0].path) {
    if (std::abs(s.frame0(v, 1)) < 7.5) {
      EXPECT_LE(std::abs(Offset(s, v)), 1.0) << "vertex " << v;
    }
  }
  EXPECT_GE(std::abs(s.frame0(free.curves[0].from_vertex, 1)), 13.0);
  EXPECT_GE(std::abs(s.frame0(free.curves[0].to_vertex, 1)), 13.0);
}

TEST(RangeOfMotionCrease, AFarCharacteristicPointNeitherSeedsNorAnchors) {
  const Scene& s = SharedScene();
  // The sheet's corner is ~11 mm from the band: beyond anchor_distance_mm (3 mm).
  const std::vector<CharacteristicPoint> points{{0, "corner"}, s.ends[0], s.ends[1]};
  const RangeOfMotionResult r = Refine(s, points);
  ASSERT_EQ(r.curves.size(), 1u);
  EXPECT_EQ(std::min(r.curves[0].from_point, r.curves[0].to_point), 1);
  EXPECT_EQ(std::max(r.curves[0].from_point, r.curves[0].to_point), 2);
}

// ---------------------------------------------------------------------------------------------
// DBSCAN.

TEST(Dbscan, TwoClustersAndNoise) {
  std::vector<Eigen::Vector3d> points;
  // A: 5 x 5 grid, spacing 0.5, around the origin (indices 0..24).
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) points.emplace_back(0.5 * i, 0.5 * j, 0.0);
  }
  // B: a line of 15 points, spacing 0.6, at x = 20 (indices 25..39): each has 2-3 neighbours
  // within eps = 1, so it is dense enough only with min_points <= 3.
  for (int k = 0; k < 15; ++k) points.emplace_back(20.0, 0.6 * k, 1.0);
  // Noise: isolated points (indices 40..44), far from each other and from A and B.
  for (int k = 0; k < 5; ++k) points.emplace_back(-10.0 - 5.0 * k, 10.0, 0.0);

  const std::vector<int> c = Dbscan(points, 1.0, 3);
  for (int i = 0; i < 25; ++i) EXPECT_EQ(c[i], c[0]) << i;
  for (int i = 25; i < 40; ++i) EXPECT_EQ(c[i], c[25]) << i;
  EXPECT_NE(c[0], c[25]);
  EXPECT_GE(c[0], 0);
  EXPECT_GE(c[25], 0);
  for (int i = 40; i < 45; ++i) EXPECT_EQ(c[i], -1) << i;
  // Without seeds, clusters are numbered in index order.
  EXPECT_EQ(c[0], 0);
  EXPECT_EQ(c[25], 1);

  // A seed near B grows B first, so B gets id 0; a seed too far away is ignored.
  const std::vector<int> seeded =
      Dbscan(points, 1.0, 3, {Eigen::Vector3d(100, 100, 100), Eigen::Vector3d(20, 9, 1)}, 2.0);
  EXPECT_EQ(seeded[25], 0);
  EXPECT_EQ(seeded[0], 1);

  // With min_points = 4 the line is too sparse: none of its points has 4 within eps.
  std::vector<uint8_t> core;
  const std::vector<int> dense = Dbscan(points, 1.0, 4, {}, 0.0, &core);
  for (int i = 25; i < 40; ++i) {
    EXPECT_EQ(dense[i], -1) << i;
    EXPECT_EQ(core[i], 0) << i;
  }
  EXPECT_EQ(dense[0], 0);
}

TEST(Dbscan, BorderPointsJoinButDoNotExtend) {
  // A dense run of 5 points (0 .. 0.4), a border point 0.95 beyond it and a point 0.9 beyond
  // that: the border point is reachable from a core point, the last one only from the border
  // point, which is not core, so it is noise (Ester et al.'s density-reachability).
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 5; ++i) points.emplace_back(0.1 * i, 0.0, 0.0);
  points.emplace_back(1.35, 0.0, 0.0);  // 5: border (itself, 0.4 and point 6 within eps)
  points.emplace_back(2.25, 0.0, 0.0);  // 6: noise
  std::vector<uint8_t> core;
  const std::vector<int> c = Dbscan(points, 1.0, 4, {}, 0.0, &core);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(core[i], 1) << i;
  EXPECT_EQ(c[5], c[0]);
  EXPECT_EQ(core[5], 0);
  EXPECT_EQ(c[6], -1);
}

// ---------------------------------------------------------------------------------------------
// Curve fit.

double DistanceToCircle(const Eigen::Vector3d& p, double radius) {
  return std::abs(std::hypot(p.x(), p.y()) - radius) + std::abs(p.z());
}

Eigen::Vector3d OnArc(double radius, double degrees) {
  const double a = degrees * M_PI / 180.0;
  return Eigen::Vector3d(radius * std::cos(a), radius * std::sin(a), 0.0);
}

// 120 degrees of a circle of radius 10 mm, 201 points, fitted between its ends.
CurveFit FitArc(double smoothing_length, double* worst_distance) {
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k <= 200; ++k) points.push_back(OnArc(10.0, -60.0 + 120.0 * k / 200.0));
  CurveFitOptions options;
  options.control_points = 8;
  options.smoothing_length = smoothing_length;
  const CurveFit fit = FitCurve(points, {}, OnArc(10.0, -60), OnArc(10.0, 60), options);
  *worst_distance = 0;
  for (const Eigen::Vector3d& p : fit.curve.Sample(400)) {
    *worst_distance = std::max(*worst_distance, DistanceToCircle(p, 10.0));
  }
  return fit;
}

TEST(FitCurve, RecoversACircularArc) {
  double worst = 0;
  const CurveFit fit = FitArc(0.3, &worst);
  EXPECT_TRUE(fit.converged);
  EXPECT_LT(fit.rms, 0.005);
  EXPECT_LT(worst, 0.01);
  EXPECT_TRUE(fit.curve.Evaluate(0.0).isApprox(OnArc(10.0, -60), 1e-12));
  EXPECT_TRUE(fit.curve.Evaluate(1.0).isApprox(OnArc(10.0, 60), 1e-12));
  // Foot points: each point's parameter is where it sits along the arc, so they increase.
  for (size_t i = 1; i < fit.foot_parameters.size(); ++i) {
    EXPECT_GE(fit.foot_parameters[i], fit.foot_parameters[i - 1] - 1e-9) << i;
  }
}

TEST(FitCurve, SmoothingBiasGrowsAsCurvatureTimesLengthSquared) {
  // A smoothing spline straightens a bend near its free-curvature ends over about one smoothing
  // length l: the bias is of the order kappa l^2 (kappa = 0.1 /mm here), whatever l. This is
  // the price of curve_smoothing_mm (docs/method.md).
  for (const double l : {1.0, 2.0, 4.0}) {
    double worst = 0;
    FitArc(l, &worst);
    EXPECT_GT(worst, 0.4 * 0.1 * l * l) << "l = " << l;
    EXPECT_LT(worst, 0.8 * 0.1 * l * l) << "l = " << l;
  }
}

TEST(FitCurve, RecoversANoisySineToTheNoiseLevel) {
  // One period of 2 sin(2 pi x / 20) in 3D (a z-ramp too), 0.05 mm Gaussian noise per axis.
  const auto truth = [](double x) {
    return Eigen::Vector3d(x, 2.0 * std::sin(2 * M_PI * x / 20.0), 0.1 * x);
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k <= 400; ++k) {
    points.push_back(truth(20.0 * k / 400.0) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  CurveFitOptions options;
  options.control_points = 10;
  options.smoothing_length = 1.0;
  const CurveFit fit = FitCurve(points, {}, truth(0), truth(20), options);
  // Orthogonal distances of 3D noise (two of three axes): RMS ~ 0.05 * sqrt(2) = 0.071.
  EXPECT_NEAR(fit.rms, 0.071, 0.012);
  double worst = 0;
  for (const Eigen::Vector3d& p : fit.curve.Sample(400)) {
    worst = std::max(worst, (p - truth(p.x())).norm());
  }
  EXPECT_LT(worst, 0.06);
}

TEST(FitCurve, SmoothingLengthFiltersShortWavelengths) {
  // A 30 mm straight line with a 3 mm-wavelength ripple of amplitude 0.5 mm: with a smoothing
  // length of 3 mm (k l = 6.3) the ripple is rejected and the line recovered.
  std::vector<Eigen::Vector3d> points;
  for (int k = 0; k <= 600; ++k) {
    const double x = 30.0 * k / 600.0;
    points.emplace_back(x, 0.5 * std::sin(2 * M_PI * x / 3.0), 0.0);
  }
  CurveFitOptions options;
  options.control_points = 24;
  options.smoothing_length = 3.0;
  const CurveFit smooth = FitCurve(points, {}, {0, 0, 0}, {30, 0, 0}, options);
  double worst = 0;
  for (const Eigen::Vector3d& p : smooth.curve.Sample(300))
    worst = std::max(worst, std::abs(p.y()));
  EXPECT_LT(worst, 0.1);
  EXPECT_NEAR(smooth.rms, 0.5 / std::sqrt(2.0), 0.05);  // the ripple's own RMS
}

TEST(FitCurve, WeightsPullTheCurve) {
  // Two parallel rows of points, 2 mm apart; the heavier row wins in proportion.
  std::vector<Eigen::Vector3d> points;
  std::vector<double> weights;
  for (int k = 0; k <= 50; ++k) {
    points.emplace_back(k * 0.4, 1.0, 0.0);
    weights.push_back(3.0);
    points.emplace_back(k * 0.4, -1.0, 0.0);
    weights.push_back(1.0);
  }
  CurveFitOptions options;
  options.control_points = 6;
  const CurveFit fit = FitCurve(points, weights, {0, 0.5, 0}, {20, 0.5, 0}, options);
  // Weighted mean of the rows: (3 * 1 - 1) / 4 = 0.5.
  EXPECT_NEAR(fit.curve.Evaluate(0.5).y(), 0.5, 0.02);
}

// ---------------------------------------------------------------------------------------------
// Errors.

TEST(RangeOfMotionErrors, BadOptions) {
  const auto check = [](auto change) {
    RangeOfMotionOptions o;
    change(o);
    EXPECT_THROW(o.Check(), InvalidInput);
  };
  check([](RangeOfMotionOptions& o) { o.min_edge_frequency = 0; });
  check([](RangeOfMotionOptions& o) { o.min_edge_frequency = 1.5; });
  check([](RangeOfMotionOptions& o) { o.dbscan_eps_mm = 0; });
  check([](RangeOfMotionOptions& o) { o.dbscan_eps_mm = NAN; });
  check([](RangeOfMotionOptions& o) { o.dbscan_min_points = 0; });
  check([](RangeOfMotionOptions& o) { o.anchor_distance_mm = -1; });
  check([](RangeOfMotionOptions& o) { o.min_cluster_anchors = 3; });
  check([](RangeOfMotionOptions& o) { o.curve_control_points = 3; });
  check([](RangeOfMotionOptions& o) { o.curve_smoothing_mm = 0; });
  check([](RangeOfMotionOptions& o) { o.path_distance_weight = -1; });
  check([](RangeOfMotionOptions& o) { o.min_area_mm2 = -1; });
  EXPECT_NO_THROW(RangeOfMotionOptions().Check());
  try {
    RangeOfMotionOptions o;
    o.dbscan_eps_mm = -2;
    o.Check();
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("dbscan_eps_mm"), std::string::npos) << e.what();
  }
}

TEST(RangeOfMotionErrors, BadInputs) {
  const Scene& s = SharedScene();
  RangeOfMotionOptions bad;
  bad.curve_control_points = 2;
  EXPECT_THROW(Refine(s, s.ends, bad), InvalidInput);
  EXPECT_THROW(Refine(s, {{-1, "nowhere"}}), InvalidInput);
  EXPECT_THROW(Refine(s, {{s.crease.sequence.num_vertices(), "beyond"}}), InvalidInput);
  std::vector<float> short_frequency(s.analysis.edge_frequency.begin(),
                                     s.analysis.edge_frequency.end() - 1);
  EXPECT_THROW(RefineWithRangeOfMotion(s.adjacency, s.frame0, s.analysis.vertex_areas,
                                       s.analysis.base, short_frequency, s.ends, 1.0, {}),
               InvalidInput);
  EXPECT_THROW(RefineWithRangeOfMotion(s.adjacency, s.frame0, s.analysis.vertex_areas,
                                       s.analysis.base, s.analysis.edge_frequency, s.ends, 0.0, {}),
               InvalidInput);
}

TEST(RangeOfMotionErrors, BadDbscanAndFitArguments) {
  const std::vector<Eigen::Vector3d> points{{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(Dbscan(points, 0.0, 3), InvalidInput);
  EXPECT_THROW(Dbscan(points, 1.0, 0), InvalidInput);
  CurveFitOptions options;
  EXPECT_THROW(FitCurve({}, {}, {0, 0, 0}, {1, 0, 0}, options), InvalidInput);
  EXPECT_THROW(FitCurve(points, {}, {0, 0, 0}, {0, 0, 0}, options), InvalidInput);
  EXPECT_THROW(FitCurve(points, {1.0}, {0, 0, 0}, {1, 0, 0}, options), InvalidInput);
  EXPECT_THROW(FitCurve(points, {1.0, 0.0}, {0, 0, 0}, {1, 0, 0}, options), InvalidInput);
  options.control_points = 3;
  EXPECT_THROW(FitCurve(points, {}, {0, 0, 0}, {1, 0, 0}, options), InvalidInput);
  options.control_points = 8;
  options.smoothing_length = -1;
  EXPECT_THROW(FitCurve(points, {}, {0, 0, 0}, {1, 0, 0}, options), InvalidInput);
  EXPECT_THROW(CubicBSpline{}.Evaluate(0.5), InvalidInput);
}

}  // namespace
}  // namespace facecap
