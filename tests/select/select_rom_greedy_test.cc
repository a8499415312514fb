// `facecap select --strategy rom-greedy` (select/select_stage.h) on the synthetic face refined for
// 3 000 vertices (4 096) with the compact range of motion in 80 frames, every fifth left out and
// 0.05 mm of noise on the others (the "tracked" sequence the stage reads): N points with the
// landmarks first, the same layout twice, the left-out frames carried training-free better than
// by the stage's farthest points at the same N, the rounds in report.json, and a one-frame
// sequence refused with nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "core/error.h"
#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "interpolate/rbf.h"
#include "select/select_stage.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

// One call of the stage: what it reads and how it selects.
struct SelectCall {
  SelectInputs inputs;
  SelectOptions options;
};

// RMS over vertices and frames of the training-free reconstruction of `test` from `points`.
double TrainingFreeRms(const Mesh& mesh, const PositionsD& rest, const std::vector<int>& points,
                       const std::vector<PositionsD>& test) {
  const RbfInterpolator rbf(mesh, rest, points, RbfOptions());
  const std::vector<PositionsD> out = rbf.ReconstructFrames(FeatureRows(test, points));
  double sum = 0;
  for (size_t f = 0; f < test.size(); ++f) sum += (out[f] - test[f]).rowwise().squaredNorm().sum();
  return std::sqrt(sum / (double(test.size()) * rest.rows()));
}

std::vector<int> Vertices(const Selection& s) {
  std::vector<int> v;
  for (const auto& p : s.points) v.push_back(p.vertex);
  return v;
}

TEST(SelectRomGreedyTest, RangeOfMotionOnTheSyntheticFace) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 3000, 1, 0.0, 0.0);
  const ExpressionModel model(face);
  const MeshSequence rom = Perform(model, RangeOfMotionTimeline(80, CompactRangeOfMotionPoses()));
  const PositionsD rest = rom.Frame(0).cast<double>();
  MeshSequence tracked(rom.FrameMesh(0));
  tracked.Clear();
  std::vector<PositionsD> test;
  std::mt19937 random(3);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (int f = 0; f < rom.num_frames(); ++f) {
    if (f % 5 == 4) {
      test.push_back(rom.Frame(f).cast<double>());
      continue;
    }
    PositionsF x = rom.Frame(f);
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] += noise(random);
    tracked.AddFrame(x);
  }
  testing::TempDir dir;
  WriteMesh(dir.File("seq.ply"), tracked.FrameMesh(0));
  WriteSequencePc2(dir.File("seq.pc2"), tracked);
  WriteMesh(dir.File("neutral.ply"), tracked.FrameMesh(0));
  LandmarkSet landmarks;
  std::vector<int> landmark_vertices;
  for (const auto& [name, id] : SynthCanonicalLandmarks()) {
    Landmark l;
    l.name = name;
    l.vertex = model.CanonicalVertex(id);
    landmarks.landmarks.push_back(l);
    landmark_vertices.push_back(l.vertex);
  }
  WriteLandmarks(dir.File("landmarks.json"), landmarks);

  const int n = static_cast<int>(0.05 * rest.rows());
  SelectCall job;
  job.inputs.sequence = dir.File("seq.ply");
  job.inputs.cache = dir.File("seq.pc2");
  job.inputs.landmarks = dir.File("landmarks.json");
  job.inputs.mm_per_unit = 1.0;
  job.options.selection.num_points = n;
  job.options.selection.strategy = SelectionStrategy::kRomGreedy;
  job.inputs.out_dir = dir.File("greedy");
  job.options.write_picture = false;
  const SelectResult greedy = RunSelect(job.inputs, job.options);
  {
    SCOPED_TRACE("N distinct points, the landmarks first, then the base and the rounds");
    ASSERT_EQ(static_cast<int>(greedy.selection.points.size()), n);
    const std::vector<int> vertices = Vertices(greedy.selection);
    EXPECT_EQ(std::set<int>(vertices.begin(), vertices.end()).size(), size_t(n));
    int roles[6] = {0, 0, 0, 0, 0, 0};
    for (size_t i = 0; i < vertices.size(); ++i) {
      const FeaturePoint& p = greedy.selection.points[i];
      ++roles[static_cast<int>(p.role)];
      if (i < landmark_vertices.size()) {
        EXPECT_EQ(p.vertex, landmark_vertices[i]);
        EXPECT_EQ(p.role, PointRole::kLandmark);
        EXPECT_EQ(p.name, landmarks.landmarks[i].name);
      } else {
        EXPECT_NE(p.role, PointRole::kLandmark);
      }
    }
    EXPECT_EQ(roles[static_cast<int>(PointRole::kLandmark)], int(landmark_vertices.size()));
    EXPECT_EQ(roles[static_cast<int>(PointRole::kLandmark)] +
                  roles[static_cast<int>(PointRole::kFarthest)],
              greedy.rom_greedy.base_points);
    EXPECT_EQ(roles[static_cast<int>(PointRole::kGreedy)], n - greedy.rom_greedy.base_points);
    EXPECT_GT(roles[static_cast<int>(PointRole::kGreedy)], n / 2);
  }
  {
    SCOPED_TRACE("the rounds: residual falling, in report.json and feature_points.json");
    const RomGreedySummary& g = greedy.rom_greedy;
    EXPECT_EQ(g.selection_frames, job.options.greedy.max_frames);
    EXPECT_EQ(g.modes_total, tracked.num_frames() - 1);
    EXPECT_NEAR(g.noise_sigma_mm, 0.05, 0.01);
    ASSERT_GE(g.round_rms_mm.size(), 2u);
    for (size_t r = 1; r < g.round_rms_mm.size(); ++r) {
      EXPECT_LT(g.round_rms_mm[r], g.round_rms_mm[r - 1]) << "round " << r;
    }
    EXPECT_LT(g.final_rms_mm, g.round_rms_mm.back());
    std::ifstream report_in(job.inputs.out_dir + "/report.json");
    const nlohmann::json report = nlohmann::json::parse(report_in);
    EXPECT_EQ(report["parameters"]["strategy"], "rom-greedy");
    EXPECT_EQ(report["rom_greedy"]["rounds"].size(), g.round_rms_mm.size());
    EXPECT_NEAR(report["rom_greedy"]["final_residual_rms_mm"].get<double>(), g.final_rms_mm, 1e-12);
    std::ifstream points_in(job.inputs.out_dir + "/feature_points.json");
    const nlohmann::json points = nlohmann::json::parse(points_in);
    EXPECT_EQ(points["strategy"], "rom-greedy");
    ASSERT_EQ(static_cast<int>(points["points"].size()), n);
    EXPECT_EQ(points["points"][0]["role"], "landmark");
    EXPECT_EQ(points["points"][n - 1]["role"], "greedy");
  }
  {
    SCOPED_TRACE("deterministic: the same layout again");
    SelectCall again = job;
    again.inputs.out_dir = dir.File("again");
    EXPECT_EQ(Vertices(ComputeSelection(again.inputs, again.options).selection),
              Vertices(greedy.selection));
  }
  {
    SCOPED_TRACE("left-out frames, training-free: better than the stage's farthest points");
    SelectCall fps = job;
    fps.options.selection.strategy = SelectionStrategy::kFarthest;
    fps.options.range_of_motion_mode = RangeOfMotionMode::kOff;
    const SelectResult farthest = ComputeSelection(fps.inputs, fps.options);
    ASSERT_EQ(static_cast<int>(farthest.selection.points.size()), n);
    const double greedy_rms = TrainingFreeRms(face.mesh, rest, Vertices(greedy.selection), test);
    const double fps_rms = TrainingFreeRms(face.mesh, rest, Vertices(farthest.selection), test);
    std::printf("%d points of %d vertices: left-out frames RMS rom-greedy %.4f mm, fps %.4f mm\n",
                n, static_cast<int>(rest.rows()), greedy_rms, fps_rms);
    EXPECT_LT(greedy_rms, 0.6 * fps_rms);
  }
  {
    SCOPED_TRACE("one frame: one InvalidInput, nothing written");
    SelectCall one = job;
    one.inputs.sequence = dir.File("neutral.ply");
    one.inputs.cache.clear();
    one.inputs.out_dir = dir.File("one");
    try {
      RunSelect(one.inputs, one.options);
      ADD_FAILURE() << "no error";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("rom-greedy needs the frames of a range of motion"),
                std::string::npos)
          << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(one.inputs.out_dir));
    EXPECT_THROW(ParseSelectionStrategy("greedy"), InvalidInput);
    EXPECT_EQ(ParseSelectionStrategy("rom-greedy"), SelectionStrategy::kRomGreedy);
  }
}

}  // namespace
}  // namespace facecap
