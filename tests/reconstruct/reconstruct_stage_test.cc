// The reconstruction stage end to end on a small synthetic session: synth (4 cameras at
// 640x480, the goal's resolution; a 6-frame take with the jaw opening and a smile), capture
// with the true rig given (so that the reconstruction and the truth share one world frame and
// the figures here measure reconstruction alone; calibration has its own tests), reconstruct;
// then the reference mesh against the true surface, the tracked vertices against where their
// true surface points moved, the outputs, and the errors.
#include "reconstruct/reconstruct_stage.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/capture_stage.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/image.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "reconstruct/register.h"
#include "synth/synth_session.h"
#include "tests/support/session_text.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

// The small session of facecap run's tests (tests/support/small_session.h) with a calibration
// take, which the stage does not use: the true rig is given.
SynthOptions Session() {
  SynthOptions o = testing::SmallSessionOptions();
  o.calibration_frames = 4;
  return o;
}

double Rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}


void CheckOutputs(const std::string& session, const ReconstructResult* result) {
  const std::string out = session + "/reconstruct";
  for (const char* f : {"reference.ply", "sequence.ply", "sequence.pc2", "reconstruct.json",
                        "overlay.png", "colmap/dense/fused.ply"}) {
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  }
  // Nothing is left beside the output.
  for (const auto& entry : fs::directory_iterator(session)) {
    EXPECT_EQ(entry.path().filename().string().find("facecap-tmp"), std::string::npos)
        << entry.path();
  }
  EXPECT_EQ(result->first_frame, 2);  // lead_in 5 - flash 3
  EXPECT_EQ(result->frame_count, 6);
  const MeshSequence sequence = LoadSequence(out + "/sequence.ply", out + "/sequence.pc2");
  EXPECT_EQ(sequence.num_frames(), 6);
  EXPECT_EQ(sequence.num_vertices(), result->vertices);
  EXPECT_NEAR(result->vertices, 8000, 10);
  const PointCache cache = ReadPc2(out + "/sequence.pc2");
  EXPECT_EQ(cache.start_frame, 2.0f);
  EXPECT_EQ(cache.sample_rate, 30.0f);

  std::ifstream in(out + "/reconstruct.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["first_frame"], 2);
  EXPECT_EQ(j["frame_count"], 6);
  EXPECT_EQ(j["frames"].size(), 5u);
  // Timings are kept apart (core/json_file.h), so that the figures compare byte for byte.
  EXPECT_FALSE(j.contains("seconds"));
  std::ifstream timings_in(out + "/reconstruct.timings.json");
  const nlohmann::json timings = nlohmann::json::parse(timings_in);
  EXPECT_GT(timings["seconds"]["per_frame"].get<double>(), 0.0);
  EXPECT_GT(j["rig_check"]["points3d"].get<int>(), 300);
  EXPECT_LT(j["rig_check"]["median_reprojection_error_px"].get<double>(), 0.3);

  const Image overlay = ReadPng(out + "/overlay.png");
  EXPECT_EQ(overlay.width, 2 * 640);
  EXPECT_GT(overlay.height, 2 * 480);
}

// The reference mesh lies on the true surface of the first frame, and covers the face.
void CheckReferenceMesh(const std::string& session) {
  const MeshSequence truth = LoadSequence(session + "/ground_truth/sequence.ply",
                                          session + "/ground_truth/sequence.pc2");
  const Mesh reference = ReadMesh(session + "/reconstruct/reference.ply");
  const SurfaceLocator true_surface(MeshTriangles(truth.topology()),
                                    truth.Frame(0).cast<double>());
  std::vector<double> distances;
  const PositionsD positions = MeshPositions(reference);
  for (int v = 0; v < positions.rows(); ++v) {
    distances.push_back(true_surface.Closest(positions.row(v).transpose()).distance);
  }
  const double rms = Rms(distances), p95 = Percentile(distances, 0.95);
  ::testing::Test::RecordProperty("reference_rms_mm", std::to_string(rms));
  ::testing::Test::RecordProperty("reference_p95_mm", std::to_string(p95));
  // Stereo alone measured 0.055 mm median depth error; Poisson and decimation smooth it.
  EXPECT_LT(rms, 0.3);
  EXPECT_LT(p95, 0.5);

  // Coverage: the true vertices facing the middle cameras that the reconstruction reaches.
  const SurfaceLocator reconstructed(MeshTriangles(reference), positions);
  int near = 0, frontal = 0;
  const PositionsD true_positions = truth.Frame(0).cast<double>();
  const PositionsD normals = VertexNormals(MeshTriangles(truth.topology()), true_positions);
  for (int v = 0; v < true_positions.rows(); ++v) {
    if (normals(v, 2) < 0.8) continue;  // the synthetic world: +z out of the face, at the cameras
    ++frontal;
    if (reconstructed.Closest(true_positions.row(v).transpose()).distance < 0.5) ++near;
  }
  const double coverage = static_cast<double>(near) / frontal;
  ::testing::Test::RecordProperty("frontal_coverage", std::to_string(coverage));
  EXPECT_GT(coverage, 0.9);
}

// Each tracked vertex follows its true surface point: the point of the true surface it lies on
// in the first frame, carried with the true mesh (same triangle, same barycentric coordinates).
void CheckTracking(const std::string& session) {
  const MeshSequence truth = LoadSequence(session + "/ground_truth/sequence.ply",
                                          session + "/ground_truth/sequence.pc2");
  const MeshSequence tracked = LoadSequence(session + "/reconstruct/sequence.ply",
                                            session + "/reconstruct/sequence.pc2");
  const Triangles true_triangles = MeshTriangles(truth.topology());
  const SurfaceLocator first(true_triangles, truth.Frame(0).cast<double>());
  std::vector<SurfaceLocator::Hit> anchors;
  for (int v = 0; v < tracked.num_vertices(); ++v) {
    anchors.push_back(first.Closest(tracked.Frame(0).row(v).cast<double>().transpose()));
  }
  double largest_motion = 0.0;
  for (int f = 1; f < tracked.num_frames(); ++f) {
    const PositionsD moved = truth.Frame(f).cast<double>();
    std::vector<double> drift;
    for (int v = 0; v < tracked.num_vertices(); ++v) {
      const SurfaceLocator::Hit& a = anchors[v];
      if (a.distance > 1.0) continue;  // not on the true surface to begin with
      Eigen::Vector3d target = Eigen::Vector3d::Zero(), start = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        target += a.barycentric[k] * moved.row(true_triangles(a.triangle, k)).transpose();
        start += a.barycentric[k] *
                 truth.Frame(0).row(true_triangles(a.triangle, k)).cast<double>().transpose();
      }
      largest_motion = std::max(largest_motion, (target - start).norm());
      drift.push_back((tracked.Frame(f).row(v).cast<double>().transpose() - target).norm());
    }
    const double rms = Rms(drift), p95 = Percentile(drift, 0.95);
    ::testing::Test::RecordProperty("drift_rms_mm_frame" + std::to_string(f), std::to_string(rms));
    EXPECT_LT(rms, 0.4) << "frame " << f;
    EXPECT_LT(p95, 0.8) << "frame " << f;
  }
  // The take moves the chin by millimetres: following it is not standing still.
  EXPECT_GT(largest_motion, 3.0);
}

void CheckErrors(const std::string& session, const testing::TempDir* dir) {
  const auto before = fs::last_write_time(session + "/reconstruct/sequence.pc2");
  ReconstructOptions options;
  options.frame_count = 100;  // beyond the videos
  EXPECT_THROW(RunReconstructStage(session, options), InvalidInput);
  ReconstructOptions missing;
  missing.rig_check.run.executable = dir->File("no-such-colmap");
  missing.frame_count = 2;
  try {
    RunReconstructStage(session, missing);
    ADD_FAILURE() << "no error without COLMAP";
  } catch (const ExternalToolError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-colmap"), std::string::npos) << e.what();
  }
  // COLMAP failed, and the "full log" its message named lay in the staging
  // folder that the failure had just removed. The log is kept in SESSION/logs/.
  const std::string fake = dir->File("failing-colmap");
  std::ofstream(fake) << "#!/bin/sh\necho \"the fake COLMAP fails: $1\"\nexit 3\n";
  fs::permissions(fake, fs::perms::owner_all);
  ReconstructOptions failing;
  failing.rig_check.run.executable = fake;
  failing.frame_count = 2;
  try {
    RunReconstructStage(session, failing);
    ADD_FAILURE() << "no error from a failing COLMAP";
  } catch (const ExternalToolError& e) {
    const std::string message = e.what();
    const size_t at = message.find("full log: ");
    ASSERT_NE(at, std::string::npos) << message;
    const std::string log = message.substr(at + 10);
    EXPECT_EQ(log.rfind(session + "/logs/", 0), 0u) << message;
    EXPECT_NE(testing::ReadText(log).find("the fake COLMAP fails: feature_extractor"),
              std::string::npos)
        << log;
  }
  EXPECT_EQ(fs::last_write_time(session + "/reconstruct/sequence.pc2"), before);
  for (const auto& entry : fs::directory_iterator(session)) {
    EXPECT_EQ(entry.path().filename().string().find("facecap-tmp"), std::string::npos)
        << entry.path();
  }
}

// One test case: ctest runs every case in its own process, and the session (synth, capture,
// reconstruct: about 30 s) is what takes the time.
TEST(ReconstructStage, EndToEndOnASyntheticSession) {
  testing::TempDir dir;
  const std::string session = dir.File("s");
  RunSynthSession(Session(), session);
  testing::UseTrueRig(session);
  RunCaptureStage(session);
  ReconstructOptions options;
  options.cleanup.target_vertices = 8000;
  const ReconstructResult result = RunReconstructStage(session, options);
  {
    SCOPED_TRACE("outputs");
    CheckOutputs(session, &result);
  }
  {
    SCOPED_TRACE("reference mesh against the true surface");
    CheckReferenceMesh(session);
  }
  {
    SCOPED_TRACE("tracked vertices against their true surface points");
    CheckTracking(session);
  }
  {
    SCOPED_TRACE("bad input");
    CheckErrors(session, &dir);
  }
}

TEST(ReconstructStageErrors, NeedsTheCaptureOutput) {
  testing::TempDir dir;
  SynthOptions o = Session();
  o.vertices = 2000;
  o.frames = 2;
  o.timeline_yaml = "frames: 2\n";
  o.rig.width = 320;
  o.rig.height = 240;
  RunSynthSession(o, dir.File("s"));
  try {
    RunReconstructStage(dir.File("s"));
    ADD_FAILURE() << "no error without capture/";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("facecap capture"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.File("s/reconstruct")));
}

}  // namespace
}  // namespace facecap
