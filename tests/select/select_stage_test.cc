// `facecap select` as a stage: the three input forms, the outputs, and bad input refused with
// nothing written.
#include "select/select_stage.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

// One call of the stage: what it reads and how it selects.
struct SelectCall {
  SelectInputs inputs;
  SelectOptions options;
};

namespace fs = std::filesystem;

class SelectStage : public ::testing::Test {
 protected:
  void SetUp() override {
    face_ = MakeFaceLikeSequence(6000, 8);
    topology_ = dir_.File("seq.ply");
    WriteMesh(topology_, face_.sequence.FrameMesh(0));
    WriteSequencePc2(dir_.File("seq.pc2"), face_.sequence);
    fs::create_directories(dir_.File("frames"));
    for (int f = 0; f < face_.sequence.num_frames(); ++f) {
      WriteMesh(dir_.File("frames/f" + std::to_string(100 + f) + ".ply"),
                face_.sequence.FrameMesh(f));
    }
    LandmarkSet set;
    for (const auto& [name, v] :
         {std::pair<std::string, int>("endocanthion_left", face_.endocanthion_left),
          {"endocanthion_right", face_.endocanthion_right},
          {"pronasale", face_.pronasale}}) {
      Landmark l;
      l.name = name;
      l.vertex = v;
      set.landmarks.push_back(l);
    }
    WriteLandmarks(dir_.File("landmarks.json"), set);
  }

  SelectCall Job(const std::string& out) const {
    SelectCall job;
    job.inputs.sequence = topology_;
    job.inputs.cache = dir_.File("seq.pc2");
    job.inputs.landmarks = dir_.File("landmarks.json");
    job.options.selection.num_points = 80;
    job.inputs.out_dir = dir_.File(out);
    job.options.write_picture = false;
    return job;
  }

  testing::TempDir dir_;
  FaceLikeSequence face_;
  std::string topology_;
};

std::vector<int> Vertices(const SelectResult& r) {
  std::vector<int> v;
  for (const auto& p : r.selection.points) v.push_back(p.vertex);
  return v;
}

TEST_F(SelectStage, WritesOutputsForTopologyPlusCache) {
  SelectCall job = Job("out");
  job.options.write_picture = true;
  const SelectResult r = RunSelect(job.inputs, job.options);
  EXPECT_EQ(r.num_frames, 8);
  for (const char* f : {"feature_points.json", "segments.ply", "curvature.ply", "report.json",
                        "selection.png"}) {
    EXPECT_TRUE(fs::is_regular_file(dir_.File(std::string("out/") + f))) << f;
  }
  std::ifstream in(dir_.File("out/feature_points.json"));
  const auto doc = nlohmann::json::parse(in);
  EXPECT_EQ(doc["requested"], 80);
  EXPECT_EQ(doc["points"].size(), 80u);
  EXPECT_EQ(doc["points"][0]["role"], "landmark");
  EXPECT_EQ(doc["points"][0]["name"], "endocanthion_left");
  EXPECT_EQ(doc["points"][0]["vertex"], face_.endocanthion_left);
  VertexProperties props;
  ReadMesh(dir_.File("out/segments.ply"), {}, nullptr, &props);
  ASSERT_NE(props.Int("segment"), nullptr);
  EXPECT_EQ(std::set<int>(props.Int("segment")->begin(), props.Int("segment")->end()).size(),
            static_cast<size_t>(r.segments.num_segments()));
  EXPECT_EQ(props.colors.size(), static_cast<size_t>(r.num_vertices));
  ReadMesh(dir_.File("out/curvature.ply"), {}, nullptr, &props);
  for (const char* name : {"H", "K", "k1", "k2"}) EXPECT_NE(props.Float(name), nullptr) << name;
  ASSERT_NE(props.Uchar("hk_class"), nullptr);
  for (const uint8_t c : *props.Uchar("hk_class")) ASSERT_TRUE(c >= 1 && c <= 8);
}

TEST_F(SelectStage, FolderGlobAndCacheGiveTheSameSelection) {
  const SelectResult a = ComputeSelection(Job("a").inputs, Job("a").options);
  SelectCall folder = Job("b");
  folder.inputs.sequence = dir_.File("frames");
  folder.inputs.cache.clear();
  SelectCall glob = Job("c");
  glob.inputs.sequence = dir_.File("frames/f1*.ply");
  glob.inputs.cache.clear();
  // PLY stores float positions like PC2, so the frames are identical.
  EXPECT_EQ(Vertices(ComputeSelection(folder.inputs, folder.options)), Vertices(a));
  EXPECT_EQ(Vertices(ComputeSelection(glob.inputs, glob.options)), Vertices(a));
}

TEST_F(SelectStage, SingleMeshWorksWithoutRangeOfMotion) {
  SelectCall job = Job("single");
  job.inputs.cache.clear();
  const SelectResult r = ComputeSelection(job.inputs, job.options);
  EXPECT_EQ(r.num_frames, 1);
  EXPECT_FALSE(r.refined);
  EXPECT_EQ(r.selection.points.size(), 80u);
}

TEST_F(SelectStage, FrameRangeAndStrategies) {
  SelectCall job = Job("range");
  job.inputs.frames = FrameRange::Parse("2:6");
  EXPECT_EQ(ComputeSelection(job.inputs, job.options).num_frames, 4);
  for (const auto strategy : {SelectionStrategy::kFarthest, SelectionStrategy::kRandom}) {
    SelectCall j = Job("s");
    j.options.selection.strategy = strategy;
    EXPECT_EQ(ComputeSelection(j.inputs, j.options).selection.points.size(), 80u);
  }
  SelectCall motion = Job("m");
  motion.options.selection.quota = QuotaMode::kMotion;
  const SelectResult m = ComputeSelection(motion.inputs, motion.options);
  EXPECT_EQ(m.selection.points.size(), 80u);
}

TEST_F(SelectStage, BadInputIsRefusedAndNothingIsWritten) {
  auto expect_refused = [&](SelectCall job, const char* what) {
    EXPECT_THROW(RunSelect(job.inputs, job.options), Error) << what;
    EXPECT_FALSE(fs::exists(job.inputs.out_dir)) << what;
  };
  SelectCall job = Job("bad1");
  job.options.selection.num_points = 2;  // below the three landmarks
  expect_refused(job, "N below the landmarks");
  job = Job("bad2");
  job.options.selection.num_points = 1000000;
  expect_refused(job, "N above the vertices");
  job = Job("bad3");
  job.inputs.landmarks.clear();
  expect_refused(job, "no scale");
  job = Job("bad4");
  job.inputs.cache.clear();
  job.options.selection.quota = QuotaMode::kMotion;  // one frame cannot give motion
  expect_refused(job, "motion on one frame");
  job = Job("bad5");
  job.inputs.cache.clear();
  job.options.range_of_motion_mode = RangeOfMotionMode::kOn;
  expect_refused(job, "range of motion on one frame");
  // A landmark outside the mesh.
  {
    std::ofstream out(dir_.File("far.json"));
    out << R"({"landmarks": [{"name": "endocanthion_left", "vertex": 99999999}]})";
  }
  job = Job("bad6");
  job.inputs.landmarks = dir_.File("far.json");
  expect_refused(job, "landmark outside");
  // A frame with other connectivity.
  Mesh other = face_.sequence.FrameMesh(1);
  Triangles t = MeshTriangles(other);
  t.row(3).swap(t.row(40));  // the same triangles in another order: face 3 differs
  WriteMesh(dir_.File("frames/f101.ply"), MakeMesh(MeshPositions(other), t));
  job = Job("bad7");
  job.inputs.sequence = dir_.File("frames");
  job.inputs.cache.clear();
  try {
    RunSelect(job.inputs, job.options);
    ADD_FAILURE() << "a frame with other connectivity was accepted";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("f101.ply"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("face 3"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(job.inputs.out_dir));
}

}  // namespace
}  // namespace facecap
