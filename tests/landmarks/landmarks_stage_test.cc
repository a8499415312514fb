// `facecap landmarks SESSION` on a small synthetic session (3 cameras at 640x480, 20 k vertices,
// a jaw drop over 6 frames) against its ground truth (the goal: endocanthion 3D error
// <= 1.0 mm). The capture and reconstruct stages' outputs are faked from the ground truth:
// capture/rig.yaml is the true rig, capture/sync.json holds the true zero frames, and
// reconstruct/ is the true mesh sequence (so the figures measure this stage alone). Also the
// errors: no face in the videos (one error naming the cameras and frames, nothing written) and
// missing inputs.
//
// ctest runs every TEST in its own process (gtest_discover_tests), so the session (about 6 s to
// synthesize and run) is built once, in the one TEST below, and the checks that share it are
// functions run by Check (SCOPED_TRACE with the check's name): an ASSERT, FAIL or exception
// ends only that check.
#include "landmarks/landmarks_stage.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "capture/camera_rig.h"
#include "capture/sync.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/image.h"
#include "core/landmarks_file.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

SynthOptions SmallSession() {
  SynthOptions o;
  o.vertices = 20000;
  o.texture_size = 1024;
  o.rig.camera_count = 3;
  o.supersample = 1;
  o.frames = 6;
  o.timeline_yaml =
      "keyframes:\n  - {frame: 0, field: jaw_drop, weight: 0}\n"
      "  - {frame: 5, field: jaw_drop, weight: 1}\n";
  o.heldout_frames = 0;
  o.calibration_frames = 0;
  o.lead_in_frames = 5;
  o.flash_frame = 3;
  o.max_offset_frames = 2;
  o.seed = 4;
  return o;
}

// capture/ and reconstruct/ as the earlier stages would write them, from the ground truth.
void FakeEarlierStages(const std::string& s, const SynthOptions& o) {
  fs::create_directories(s + "/capture");
  fs::create_directories(s + "/reconstruct");
  WriteRigYaml(s + "/capture/rig.yaml", ReadRigYaml(s + "/ground_truth/rig.yaml"));
  std::ifstream in(s + "/ground_truth/sync.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  SessionSync sync;
  sync.face.method = SyncMethod::kFlash;
  const int video_frames = truth["face"]["video_frames"].get<int>();
  sync.face.first = -1000000;
  sync.face.last = 1000000;
  for (const auto& camera : truth["face"]["cameras"]) {
    CameraSync c;
    c.name = camera["name"].get<std::string>();
    c.zero_frame = camera["flash_video_frame"].get<int>();
    c.frames = video_frames;
    c.score = 2.0;
    sync.face.first = std::max(sync.face.first, -c.zero_frame);
    sync.face.last = std::min(sync.face.last, video_frames - 1 - c.zero_frame);
    sync.face.cameras.push_back(c);
  }
  WriteSyncJson(s + "/capture/sync.json", sync);
  fs::copy_file(s + "/ground_truth/sequence.ply", s + "/reconstruct/sequence.ply");
  fs::copy_file(s + "/ground_truth/sequence.pc2", s + "/reconstruct/sequence.pc2");
  // Sequence frame 0 is the first performance frame: synchronized frame lead_in - flash_frame.
  std::ofstream(s + "/reconstruct/reconstruct.json")
      << nlohmann::json{{"first_frame", o.lead_in_frames - o.flash_frame}}.dump() << "\n";
}

void InnerEyeCornersWithinAMillimetreOfTheTruth(const std::string& s,
                                                const LandmarksStageResult& result) {
  const LandmarkSet truth = ReadLandmarks(s + "/ground_truth/landmarks.json");
  const LandmarkSet found = ReadLandmarks(s + "/landmarks/landmarks.json");
  ASSERT_TRUE(found.mm_per_unit.has_value());
  EXPECT_DOUBLE_EQ(*found.mm_per_unit, 1.0);
  for (const LandmarkEstimate& l : result.landmarks) {
    const Landmark* t = truth.Find(l.name);
    ASSERT_NE(t, nullptr) << l.name;
    const double surface_mm = (l.surface_point - *t->position).norm();
    const double vertex_mm = (l.vertex_position - *t->position).norm();
    std::printf("%-20s surface point %.2f mm, vertex %.2f mm from the truth\n", l.name.c_str(),
                surface_mm, vertex_mm);
    const Landmark* written = found.Find(l.name);
    ASSERT_NE(written, nullptr) << l.name;
    EXPECT_EQ(written->vertex, l.vertex);
    if (l.name.rfind("endocanthion", 0) == 0) {
      // The goal.
      EXPECT_LT(surface_mm, 1.0) << l.name;
      EXPECT_LT(vertex_mm, 1.0) << l.name;
      EXPECT_GE(l.frames_used, 4) << l.name;
    } else {
      // The other points are softer (the nose tip and mouth corners are less well defined, and
      // the lips move): within 5 mm.
      EXPECT_LT(surface_mm, 5.0) << l.name;
    }
  }
  ASSERT_NE(found.Find("endocanthion_left"), nullptr);
  ASSERT_NE(found.Find("endocanthion_right"), nullptr);
  const double true_width =
      (*truth.Find("endocanthion_left")->position - *truth.Find("endocanthion_right")->position)
          .norm();
  std::printf("intercanthal width %.2f mm, truth %.2f mm\n", result.intercanthal_mm, true_width);
  // Each corner within 1 mm makes the width good to 2 mm (measured: 1.2 mm wider, both corners
  // 0.5-0.8 mm off, mostly outwards).
  EXPECT_NEAR(result.intercanthal_mm, true_width, 2.0);
}

void WritesThePictureAndTheReport(const std::string& s, const LandmarksStageResult& result) {
  const Image picture = ReadPng(s + "/landmarks/landmarks.png");
  EXPECT_EQ(picture.width, 640);
  EXPECT_EQ(picture.height, 480);
  std::ifstream in(s + "/landmarks/report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  EXPECT_NEAR(report["intercanthal_width_mm"].get<double>(), result.intercanthal_mm, 1e-9);
  EXPECT_EQ(report["landmarks"].size(), result.landmarks.size());
  // The mesh-only corners agree with the image-based ones (each about 1 mm from the truth).
  EXPECT_GE(result.mesh_only_left_mm, 0.0);
  EXPECT_LT(result.mesh_only_left_mm, 3.0);
  EXPECT_LT(result.mesh_only_right_mm, 3.0);
  EXPECT_NEAR(report["mesh_only_endocanthion_left_mm"].get<double>(), result.mesh_only_left_mm,
              1e-9);
  // Every camera found the face in every frame of the synthetic session.
  for (int n : result.faces_per_camera) EXPECT_EQ(n, result.frames);
  // No temporary folder is left beside the output.
  for (const auto& entry : fs::directory_iterator(s)) {
    EXPECT_EQ(entry.path().filename().string().find("facecap-tmp"), std::string::npos)
        << entry.path();
  }
}

void NoFaceIsOneErrorNamingTheCamerasAndFrames(const testing::TempDir& dir) {
  // A copy of the session whose face videos show a grey wall.
  const std::string s = dir.File("blank");
  fs::create_directories(s);
  for (const char* item : {"session.yaml", "capture", "reconstruct", "ground_truth"}) {
    fs::copy(dir.File("s") + "/" + item, s + "/" + item, fs::copy_options::recursive);
  }
  fs::create_directories(s + "/videos");
  for (const auto& entry : fs::directory_iterator(dir.File("s") + "/videos")) {
    if (!entry.is_regular_file()) continue;
    const VideoInfo info = ProbeVideo(entry.path().string());
    VideoWriter writer(s + "/videos/" + entry.path().filename().string(), info.width, info.height,
                       info.frames_per_second);
    const Image grey(info.width, info.height, {120, 120, 120});
    for (int k = 0; k < info.frame_count; ++k) writer.Write(grey);
    writer.Close();
  }
  try {
    RunLandmarksStage(s);
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    std::printf("error: %s\n", message.c_str());
    EXPECT_NE(message.find("no face found in cam00 frame"), std::string::npos) << message;
    EXPECT_NE(message.find("video frame"), std::string::npos) << message;
  }
  EXPECT_FALSE(fs::exists(s + "/landmarks"));
}

void MissingReconstructionNamesTheStage(const testing::TempDir& dir) {
  const std::string s = dir.File("norecon");
  fs::create_directories(s);
  for (const char* item : {"session.yaml", "capture"}) {
    fs::copy(dir.File("s") + "/" + item, s + "/" + item, fs::copy_options::recursive);
  }
  try {
    RunLandmarksStage(s);
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("facecap reconstruct"), std::string::npos) << e.what();
  }
}

// One check on the shared session, as its own TEST would run: its failures carry its name, and
// an exception fails it without skipping the checks after it.
template <typename F>
void Check(const char* name, F check) {
  SCOPED_TRACE(name);
  try {
    check();
  } catch (const std::exception& e) {
    ADD_FAILURE() << name << " threw: " << e.what();
  }
}

TEST(LandmarksStageTest, SmallSyntheticSession) {
  const testing::TempDir dir;
  const std::string s = dir.File("s");
  RunSynthSession(SmallSession(), s);
  FakeEarlierStages(s, SmallSession());
  const LandmarksStageResult result = RunLandmarksStage(s);
  std::printf("%s", result.ToText().c_str());
  Check("InnerEyeCornersWithinAMillimetreOfTheTruth",
        [&] { InnerEyeCornersWithinAMillimetreOfTheTruth(s, result); });
  Check("WritesThePictureAndTheReport", [&] { WritesThePictureAndTheReport(s, result); });
  Check("NoFaceIsOneErrorNamingTheCamerasAndFrames",
        [&] { NoFaceIsOneErrorNamingTheCamerasAndFrames(dir); });
  Check("MissingReconstructionNamesTheStage", [&] { MissingReconstructionNamesTheStage(dir); });
}

}  // namespace
}  // namespace facecap
