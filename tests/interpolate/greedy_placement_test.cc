// rom-greedy (interpolate/greedy_placement.h) on the synthetic face refined for 3 000 vertices
// (4 096) with the compact range of motion (80 frames): trained on the frames but every fifth, with
// 0.05 mm of noise, its layout carries the left-out frames training-free better than farthest
// points at the same N (the characteristic points kept by both); the denoising finds the noise
// level; nested layouts continue one another; bad input is one InvalidInput.
#include "interpolate/greedy_placement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "core/error.h"
#include "interpolate/sensor_placement.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/synth_session.h"

namespace facecap {
namespace {

// RMS over vertices and frames of the training-free reconstruction of `test` from `points`.
double TrainingFreeRms(const Mesh& mesh, const PositionsD& rest, const std::vector<int>& points,
                       const std::vector<PositionsD>& test) {
  const RbfInterpolator rbf(mesh, rest, points, RbfOptions());
  const std::vector<PositionsD> out = rbf.ReconstructFrames(FeatureRows(test, points));
  double sum = 0;
  for (size_t f = 0; f < test.size(); ++f) sum += (out[f] - test[f]).rowwise().squaredNorm().sum();
  return std::sqrt(sum / (double(test.size()) * rest.rows()));
}

template <typename F>
void ExpectInvalid(const F& f, const std::string& words) {
  try {
    f();
    ADD_FAILURE() << "no error (expected '" << words << "')";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(GreedyPlacementTest, RangeOfMotionOnTheSyntheticFace) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 3000, 1, 0.0, 0.0);
  const ExpressionModel model(face);
  const MeshSequence rom = Perform(model, RangeOfMotionTimeline(80, CompactRangeOfMotionPoses()));
  const PositionsD rest = model.rest_positions_mm();
  const VertexAdjacency graph = BuildAdjacency(face.mesh);
  const double sigma = 0.05;
  std::vector<PositionsD> training, test;
  std::mt19937 random(3);
  std::normal_distribution<double> noise(0.0, sigma);
  for (int f = 0; f < rom.num_frames(); ++f) {
    PositionsD x = rom.Frame(f).cast<double>();
    if (f % 5 == 4) {
      test.push_back(x);
      continue;
    }
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(random);
    training.push_back(x);
  }
  std::vector<int> fixed;
  for (const auto& [name, id] : SynthCanonicalLandmarks())
    fixed.push_back(model.CanonicalVertex(id));
  const int n = static_cast<int>(0.05 * rest.rows());
  const GreedyPlacementOptions options;
  const GreedyFrames frames = PrepareGreedyFrames(rest, training, options);
  {
    SCOPED_TRACE("the denoising keeps the motion's modes and finds the noise level");
    EXPECT_EQ(static_cast<int>(frames.frames.size()), options.max_frames);
    EXPECT_EQ(frames.modes_total, static_cast<int>(training.size()) - 1);
    EXPECT_GT(frames.modes_kept, 5);
    EXPECT_LT(frames.modes_kept, frames.modes_total / 2);
    EXPECT_NEAR(frames.noise_sigma, sigma, 0.2 * sigma);
  }
  const GreedyPlacement greedy =
      SelectGreedyPoints(face.mesh, graph, frames, fixed, n, RbfOptions(), options);
  {
    SCOPED_TRACE("the layout: N distinct vertices, the fixed ones first, residual falling");
    ASSERT_EQ(static_cast<int>(greedy.vertices.size()), n);
    EXPECT_EQ(std::set<int>(greedy.vertices.begin(), greedy.vertices.end()).size(), size_t(n));
    for (size_t i = 0; i < fixed.size(); ++i) EXPECT_EQ(greedy.vertices[i], fixed[i]);
    EXPECT_EQ(greedy.base_points, static_cast<int>(std::lround(options.base_fraction * n)));
    ASSERT_GE(greedy.round_rms.size(), 2u);
    for (size_t r = 1; r < greedy.round_rms.size(); ++r) {
      EXPECT_LT(greedy.round_rms[r], greedy.round_rms[r - 1]) << "round " << r;
    }
  }
  {
    SCOPED_TRACE("left-out frames, training-free: better than farthest points at the same N");
    std::vector<int> fps = fixed;
    PadWithFarthestPoints(graph, rest, n, &fps);
    const double greedy_rms = TrainingFreeRms(face.mesh, rest, greedy.vertices, test);
    const double fps_rms = TrainingFreeRms(face.mesh, rest, fps, test);
    std::printf(
        "%d points of %d vertices, %d rounds: left-out frames RMS rom-greedy %.4f mm, "
        "fps %.4f mm\n",
        n, static_cast<int>(rest.rows()), static_cast<int>(greedy.round_rms.size()), greedy_rms,
        fps_rms);
    // Measured 0.158 against 0.458 mm.
    EXPECT_LT(greedy_rms, 0.6 * fps_rms);
  }
  {
    SCOPED_TRACE("nested layouts: the first is the single layout, the second continues it");
    const std::vector<GreedyPlacement> nested =
        SelectGreedyLayouts(face.mesh, graph, frames, fixed, {n / 2, n}, RbfOptions(), options);
    ASSERT_EQ(nested.size(), 2u);
    EXPECT_EQ(
        nested[0].vertices,
        SelectGreedyPoints(face.mesh, graph, frames, fixed, n / 2, RbfOptions(), options).vertices);
    ASSERT_EQ(static_cast<int>(nested[1].vertices.size()), n);
    EXPECT_TRUE(std::equal(nested[0].vertices.begin(), nested[0].vertices.end(),
                           nested[1].vertices.begin()));
  }
  {
    SCOPED_TRACE("bad input: one InvalidInput");
    const RbfOptions rbf;
    const int few = static_cast<int>(fixed.size()) - 1;
    ExpectInvalid([&] { SelectGreedyPoints(face.mesh, graph, frames, fixed, few, rbf, options); },
                  "points requested");
    ExpectInvalid(
        [&] {
          SelectGreedyPoints(face.mesh, graph, frames, {1, 2}, 3, rbf, options);
        },
        "at least 4");
    ExpectInvalid(
        [&] { SelectGreedyPoints(face.mesh, graph, frames, fixed, rest.rows() + 1, rbf, options); },
        "points requested");
    // A repeated fixed vertex is kept once.
    const GreedyPlacement repeated =
        SelectGreedyPoints(face.mesh, graph, frames, {1, 1, 2, 3}, 10, rbf, options);
    ASSERT_EQ(repeated.vertices.size(), 10u);
    EXPECT_EQ(std::set<int>(repeated.vertices.begin(), repeated.vertices.end()).size(), 10u);
    ExpectInvalid(
        [&] {
          SelectGreedyLayouts(face.mesh, graph, frames, fixed, {n, n}, rbf, options);
        },
        "must increase");
    ExpectInvalid(
        [&] {
          SelectGreedyPoints(face.mesh, graph, frames, {1, 2, 3, int(rest.rows())}, 10, rbf,
                             options);
        },
        "outside the topology");
    ExpectInvalid([&] { PrepareGreedyFrames(rest, {training[0]}, options); }, "at least 2");
    ExpectInvalid(
        [&] {
          PrepareGreedyFrames(rest, {training[0], rest.topRows(10)}, options);
        },
        "vertices");
    GreedyPlacementOptions bad;
    bad.growth = 1.0;
    ExpectInvalid([&] { bad.Check(); }, "growth");
    bad = GreedyPlacementOptions();
    bad.base_fraction = 1.5;
    ExpectInvalid([&] { bad.Check(); }, "base_fraction");
    bad = GreedyPlacementOptions();
    bad.max_frames = 0;
    ExpectInvalid([&] { bad.Check(); }, "max_frames");
  }
}

}  // namespace
}  // namespace facecap
