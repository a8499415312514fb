// `facecap export` as a stage (tests/app/export_cli_test.cc runs the command): every format from a
// tiny session, the frame rate's source, labels, the PC2 start frame, and bad input (one error
// line, non-zero exit, nothing written).
#include "export/export_stage.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "core/sequence.h"
#include "export/c3d.h"
#include "tests/export/export_fixture.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// One call of the stage: what it reads and how it exports.
struct ExportCall {
  ExportInputs inputs;
  ExportOptions options;
};

ExportCall Job(const TempDir& dir, const std::string& formats) {
  ExportCall job;
  job.inputs.session = dir.File("s");
  job.options.formats = formats;
  return job;
}

TEST(ExportStage, WritesEveryFormat) {
  TempDir dir;
  const MeshSequence s = testing::WriteTinySession(dir.File("s"));
  const ExportResult r = RunExport(Job(dir, "c3d,pc2,glb,obj").inputs, Job(dir, "c3d,pc2,glb,obj").options);
  EXPECT_EQ(r.rate_source, "session.yaml");
  EXPECT_EQ(r.frames_per_second, 25.0);
  EXPECT_EQ(r.start_frame, 4.0f);
  for (const char* f : {"feature_points.c3d", "sequence.ply", "sequence.pc2", "sequence.glb",
                        "obj/frame_0000.obj", "obj/frame_0004.obj"}) {
    EXPECT_TRUE(fs::exists(dir.File("s/export/") + f)) << f;
  }
  const C3dFile c = ReadC3d(dir.File("s/export/feature_points.c3d"));
  EXPECT_EQ(c.points.labels, (std::vector<std::string>{"pronasale", "FP0002", "FP0003"}));
  EXPECT_EQ(c.points.units, "mm");
  EXPECT_EQ(c.frame_rate, 25.0f);
  EXPECT_EQ(c.first_frame, 5);  // synchronized frame 4, C3D counts from 1
  EXPECT_EQ(c.points.num_frames, 5);
  for (int f = 0; f < 5; ++f) {
    for (int c3 = 0; c3 < 3; ++c3) {
      EXPECT_EQ(c.points.xyz[size_t((f * 3 + 2) * 3 + c3)], s.Frame(f)(27, c3));
    }
  }
  const PointCache pc2 = ReadPc2(dir.File("s/export/sequence.pc2"));
  EXPECT_EQ(pc2.start_frame, 4.0f);
  EXPECT_EQ(pc2.sample_rate, 25.0f);
  EXPECT_EQ(pc2.num_samples, 5);
  const MeshSequence back =
      LoadSequence(dir.File("s/export/sequence.ply"), dir.File("s/export/sequence.pc2"));
  EXPECT_EQ(back.Frame(3), s.Frame(3));
}

TEST(ExportStage, RateFromThePc2WithoutSessionYamlOrFromTheOption) {
  TempDir dir;
  testing::WriteTinySession(dir.File("s"));
  fs::remove(dir.File("s/session.yaml"));
  ExportCall job = Job(dir, "pc2");
  EXPECT_EQ(RunExport(job.inputs, job.options).frames_per_second, 30.0);
  job.inputs.frames_per_second = 50.0;
  const ExportResult r = RunExport(job.inputs, job.options);
  EXPECT_EQ(r.rate_source, "--fps");
  EXPECT_EQ(ReadPc2(dir.File("s/export/sequence.pc2")).sample_rate, 50.0f);
  // The export folder holds exactly the last export.
  EXPECT_FALSE(fs::exists(dir.File("s/export/sequence.glb")));
}

TEST(ExportStage, AnotherSequenceByOption) {
  TempDir dir;
  const MeshSequence s = testing::WriteTinySession(dir.File("s"));
  MeshSequence other = s;
  other.Restrict({1, 3});
  WriteMesh(dir.File("o.ply"), other.FrameMesh(0));
  WriteSequencePc2(dir.File("o.pc2"), other);
  ExportCall job = Job(dir, "c3d");
  job.inputs.sequence = dir.File("o.ply");
  job.inputs.cache = dir.File("o.pc2");
  job.options.max_point_offset_mm = 100.0;
  job.inputs.out_dir = dir.File("out");
  EXPECT_EQ(RunExport(job.inputs, job.options).num_frames, 2);
  EXPECT_EQ(ReadC3d(dir.File("out/feature_points.c3d")).points.num_frames, 2);
}

TEST(ExportStage, ErrorsWriteNothing) {
  TempDir dir;
  testing::WriteTinySession(dir.File("s"));
  EXPECT_THROW(ParseExportFormats("c3d,fbx"), InvalidInput);
  EXPECT_THROW(ParseExportFormats("glb,glb"), InvalidInput);
  EXPECT_THROW(ParseExportFormats(""), InvalidInput);

  // Feature points of a bigger mesh.
  std::ofstream(dir.File("big.json")) << R"({"mm_per_unit": 1, "points": [{"vertex": 30}]})";
  ExportCall job = Job(dir, "c3d,glb");
  job.inputs.feature_points = dir.File("big.json");
  EXPECT_THROW(RunExport(job.inputs, job.options), TopologyError);
  // Feature points whose recorded positions are elsewhere (another mesh of the same size).
  std::ofstream(dir.File("moved.json")) << R"({"points": [{"vertex": 3, "position": [0, 0, 0]}]})";
  job.inputs.feature_points = dir.File("moved.json");
  EXPECT_THROW(RunExport(job.inputs, job.options), TopologyError);
  // No feature points at all, for c3d.
  job.inputs.feature_points = dir.File("none.json");
  EXPECT_THROW(RunExport(job.inputs, job.options), IoError);
  // No sequence.
  job = Job(dir, "glb");
  fs::rename(dir.File("s/reconstruct"), dir.File("s/r"));
  EXPECT_THROW(RunExport(job.inputs, job.options), IoError);
  EXPECT_FALSE(fs::exists(dir.File("s/export")));
  // Nothing half-written beside it either.
  for (const auto& e : fs::directory_iterator(dir.File("s"))) {
    EXPECT_EQ(e.path().filename().string().find("facecap-tmp"), std::string::npos);
  }
}

}  // namespace
}  // namespace facecap
