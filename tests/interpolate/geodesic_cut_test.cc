// The cut along the lip and lid lines (interpolate/geodesic_cut.h) on the synthetic face refined to
// ~3 000 vertices, whose mouth and eyes are spanned by a sheet: geodesics between the lips and the
// lids go around the corners afterwards, distances on one lip do not change, the graph stays
// connected; a lower-lip vertex's nearest feature points are on the lower lip; the training-free
// reconstruction of a jaw drop improves on the skin around the mouth and gets worse in the band of
// the lip line (the sheet). Bad input is one InvalidInput.
#include "interpolate/geodesic_cut.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "interpolate/influence.h"
#include "interpolate/rbf.h"
#include "interpolate/sensor_placement.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/synth_session.h"

namespace facecap {
namespace {

// Canonical ids (refinement keeps them): inner lip contour and lid contour mid-points.
constexpr int kUpperLipInner = 13, kLowerLipInner = 14, kUpperLipTop = 0;
constexpr int kUpperLidLeft = 386, kLowerLidLeft = 374;

LandmarkSet FaceLandmarks(const Mesh& mesh) {
  LandmarkSet set;
  set.mm_per_unit = 1.0;
  for (const auto& [name, id] : SynthCanonicalLandmarks()) set.landmarks.push_back({name, id, {}});
  ResolveLandmarks(&set, mesh, "canonical landmarks");
  return set;
}

double Distance(const VertexAdjacency& graph, const PositionsD& p, int a, int b) {
  return GeodesicDistances(graph, p, {a})[b];
}

TEST(GeodesicCutTest, SyntheticFace) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 3000, 1, 0.0, 0.0);
  const PositionsD rest = MeshPositions(face.mesh);
  const LandmarkSet landmarks = FaceLandmarks(face.mesh);
  const GeodesicCut cut = FindMouthAndEyeCut(face.mesh, rest, landmarks, GeodesicCutOptions());
  const VertexAdjacency full = BuildAdjacency(face.mesh);
  const VertexAdjacency graph = CutAdjacency(full, cut);
  {
    SCOPED_TRACE("the lips and lids are apart, one lip is not, the graph is connected");
    EXPECT_GT(cut.mouth_edges, 0);
    EXPECT_GT(cut.eye_edges, 0);
    EXPECT_LT(cut.edges.size(), full.neighbors.size() / 2 / 50);  // a few lines, < 2 % of edges
    const double lips_before = Distance(full, rest, kUpperLipInner, kLowerLipInner);
    const double lips_after = Distance(graph, rest, kUpperLipInner, kLowerLipInner);
    EXPECT_LT(lips_before, 8.0);  // across the sheet: the inner contours are 5.7 mm apart
    EXPECT_GT(lips_after, 30.0);  // around a mouth corner (~21 mm from the mid-line)
    const double lids_before = Distance(full, rest, kUpperLidLeft, kLowerLidLeft);
    const double lids_after = Distance(graph, rest, kUpperLidLeft, kLowerLidLeft);
    EXPECT_LT(lids_before, 8.0);
    EXPECT_GT(lids_after, 20.0);
    EXPECT_NEAR(Distance(graph, rest, kUpperLipInner, kUpperLipTop),
                Distance(full, rest, kUpperLipInner, kUpperLipTop), 1e-9);
    for (const double d : GeodesicDistances(graph, rest, {0})) EXPECT_TRUE(std::isfinite(d));
  }
  // Feature points: the landmarks and farthest points, 3 % of the vertices.
  std::vector<int> points;
  for (const auto& l : landmarks.landmarks) points.push_back(l.vertex);
  PadWithFarthestPoints(full, rest, static_cast<int>(0.03 * rest.rows()), &points);
  {
    SCOPED_TRACE("a lower-lip vertex takes its nearest points from below the lip line");
    const int below = kLowerLipInner;
    const double side_y = rest(kLowerLipInner, 1);
    const double lip_line = 0.5 * (rest(kUpperLipInner, 1) + rest(kLowerLipInner, 1));
    ASSERT_LT(side_y, lip_line);
    const NearbySources nearby = FindNearbySources(graph, rest, points, 4);
    for (const auto& [j, d] : nearby.of_vertex[below]) {
      EXPECT_LT(rest(points[j], 1), lip_line) << "point " << points[j] << " at " << d << " mm";
    }
  }
  {
    SCOPED_TRACE("jaw drop: the cut helps the lips' skin and costs in the sheet across the mouth");
    const ExpressionModel model(face);
    ASSERT_LT((model.rest_positions_mm() - rest).cwiseAbs().maxCoeff(), 1e-4);
    const PositionsD posed = model.PoseField("jaw_drop", 0.6).cast<double>();
    PositionsD input(points.size(), 3);
    for (size_t i = 0; i < points.size(); ++i) input.row(i) = posed.row(points[i]);
    const RbfInterpolator uncut(face.mesh, rest, points, RbfOptions(), full);
    const RbfInterpolator with_cut(face.mesh, rest, points, RbfOptions(), graph);
    const PositionsD a = uncut.ReconstructFrame(input), b = with_cut.ReconstructFrame(input);
    // Within 25 mm of a mouth corner: the lip line band (within 3 mm of the lip line between the
    // corners: the sheet across the mouth and the lips' inner edges) and the rest (skin).
    const double lip_line = 0.5 * (rest(kUpperLipInner, 1) + rest(kLowerLipInner, 1));
    const double corner_x = std::abs(rest(landmarks.Find("cheilion_left")->vertex, 0));
    double sum[2][2] = {{0, 0}, {0, 0}};
    int count[2] = {0, 0};
    for (Eigen::Index v = 0; v < rest.rows(); ++v) {
      const double to_corner =
          std::min((rest.row(v) - rest.row(landmarks.Find("cheilion_left")->vertex)).norm(),
                   (rest.row(v) - rest.row(landmarks.Find("cheilion_right")->vertex)).norm());
      if (to_corner > 25.0) continue;
      const int band = std::abs(rest(v, 1) - lip_line) < 3.0 && std::abs(rest(v, 0)) < corner_x;
      sum[band][0] += (a.row(v) - posed.row(v)).squaredNorm();
      sum[band][1] += (b.row(v) - posed.row(v)).squaredNorm();
      ++count[band];
    }
    auto rms = [&](int band, int which) { return std::sqrt(sum[band][which] / count[band]); };
    std::printf(
        "jaw drop 0.6, %zu points, RMS mm: skin %d vertices %.3f uncut, %.3f cut; lip "
        "line band %d vertices %.3f uncut, %.3f cut\n",
        points.size(), count[0], rms(0, 0), rms(0, 1), count[1], rms(1, 0), rms(1, 1));
    // Measured: skin 1.56 -> 1.00 mm; band 2.37 -> 2.66 mm (the truth stretches the sheet as a
    // membrane between the lips; the cut runs through its middle).
    EXPECT_LT(rms(0, 1), 0.8 * rms(0, 0));
    EXPECT_GT(rms(1, 1), rms(1, 0));
  }
  {
    SCOPED_TRACE("bad input: one InvalidInput naming the landmark");
    LandmarkSet missing = landmarks;
    missing.landmarks.erase(missing.landmarks.begin() + 9);  // labiale_superius
    try {
      FindMouthAndEyeCut(face.mesh, rest, missing, GeodesicCutOptions());
      ADD_FAILURE() << "no error";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("labiale_superius"), std::string::npos) << e.what();
    }
    GeodesicCutOptions only_eyes;
    only_eyes.mouth = false;
    EXPECT_EQ(FindMouthAndEyeCut(face.mesh, rest, missing, only_eyes).mouth_edges, 0);
    GeodesicCutOptions bad;
    bad.reach = 0;
    EXPECT_THROW(bad.Check(), InvalidInput);
    EXPECT_THROW(FindMouthAndEyeCut(face.mesh, rest.topRows(10), landmarks, GeodesicCutOptions()),
                 InvalidInput);
  }
}

}  // namespace
}  // namespace facecap
