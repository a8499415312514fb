// The reconstruction stage refuses footage it cannot reconstruct, end to end from a synthetic
// session, with one line that names the camera and says what to check, and writes nothing:
// cameras that do not overlap (one turned away from the others), footage without a face (every
// camera filmed a featureless scene), and the capture stage's calibration with a camera that
// never saw the board.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "capture/camera_rig.h"
#include "capture/capture_stage.h"
#include "capture/video.h"
#include "core/error.h"
#include "reconstruct/reconstruct_stage.h"
#include "synth/synth_session.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

SynthOptions Session() {
  SynthOptions o;
  o.vertices = 3000;
  o.texture_size = 512;
  o.supersample = 1;
  o.rig.camera_count = 4;
  o.rig.width = 320;
  o.rig.height = 240;
  o.frames = 2;
  o.timeline_yaml = "frames: 2\n";
  o.heldout_frames = 0;
  o.calibration_frames = 12;
  o.lead_in_frames = 5;
  o.flash_frame = 3;
  o.max_offset_frames = 2;
  o.seed = 7;
  return o;
}

// Rewrites `path` (same size, rate and frame count) as a featureless scene: every frame becomes
// its own mean grey level plus sensor noise, so that brightness over time (the sync flash)
// survives and everything else (the face, the board) is gone.
void FlattenVideo(const std::string& path, uint32_t seed) {
  VideoReader reader(path);
  const VideoInfo info = reader.info();
  VideoWriter writer(path, info.width, info.height, info.frames_per_second);
  std::mt19937 random(seed);
  std::normal_distribution<double> noise(0.0, 1.5);
  Image frame;
  while (reader.Read(&frame)) {
    double mean = 0.0;
    for (uint8_t value : frame.rgb) mean += value;
    mean /= static_cast<double>(frame.rgb.size());
    for (auto& value : frame.rgb) {
      value = static_cast<uint8_t>(std::clamp(mean + noise(random), 0.0, 255.0));
    }
    writer.Write(frame);
  }
  writer.Close();
}

// The message of the InvalidInput `run` throws ("" and a failure when it throws nothing).
template <typename Run>
std::string InvalidInputOf(Run run) {
  try {
    run();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InvalidInput";
  return "";
}

void ExpectNothingWritten(const std::string& session, const std::string& stage) {
  EXPECT_FALSE(fs::exists(session + "/" + stage)) << stage << "/ was written";
  for (const auto& entry : fs::directory_iterator(session)) {
    EXPECT_EQ(entry.path().filename().string().find("facecap-tmp"), std::string::npos)
        << "left behind: " << entry.path();
  }
}

// One test case: ctest runs every case in its own process, and the session is what takes the
// time.
TEST(ReconstructErrors, NoOverlapNoFaceNoBoard) {
  testing::TempDir dir;
  const std::string session = dir.File("s");
  RunSynthSession(Session(), session);
  const std::string with_board = testing::ReadText(session + "/session.yaml");
  std::ofstream(session + "/session.yaml") << testing::WithTrueRig(with_board);
  RunCaptureStage(session);
  const CameraRig rig = ReadRigYaml(session + "/capture/rig.yaml");
  ReconstructOptions options;
  options.frame_count = 1;
  {
    SCOPED_TRACE("a camera turned away from the others");
    CameraRig turned = rig;
    Camera& c = turned.cameras[1];
    // Turned about its own centre by 150 degrees about its vertical axis: it films the room
    // behind it, which no other camera sees.
    const Eigen::Matrix3d q = Eigen::AngleAxisd(150.0 * M_PI / 180.0, Eigen::Vector3d::UnitY())
                                  .toRotationMatrix();
    c.R = q * c.R;
    c.t = q * c.t;
    WriteRigYaml(session + "/capture/rig.yaml", turned);
    const std::string what = InvalidInputOf([&] { RunReconstructStage(session, options); });
    EXPECT_NE(what.find("camera cam01"), std::string::npos) << what;
    EXPECT_NE(what.find("overlap"), std::string::npos) << what;
    ExpectNothingWritten(session, "reconstruct");
    WriteRigYaml(session + "/capture/rig.yaml", rig);
  }
  {
    SCOPED_TRACE("footage without a face");
    for (int c = 0; c < 4; ++c) {
      const std::string video = session + "/videos/cam0" + std::to_string(c) + ".avi";
      fs::copy_file(video, video + ".keep");
      FlattenVideo(video, c);
    }
    const std::string what = InvalidInputOf([&] { RunReconstructStage(session, options); });
    EXPECT_NE(what.find("camera cam00"), std::string::npos) << what;
    EXPECT_NE(what.find("face in view"), std::string::npos) << what;
    ExpectNothingWritten(session, "reconstruct");
    for (int c = 0; c < 4; ++c) {
      const std::string video = session + "/videos/cam0" + std::to_string(c) + ".avi";
      fs::rename(video + ".keep", video);
    }
  }
  {
    SCOPED_TRACE("a camera that never saw the board");
    std::ofstream(session + "/session.yaml") << with_board;
    FlattenVideo(session + "/videos/calibration/cam02.avi", 9);
    const auto before = fs::last_write_time(session + "/capture/rig.yaml");
    const std::string what = InvalidInputOf([&] { RunCaptureStage(session); });
    EXPECT_NE(what.find("cam02"), std::string::npos) << what;
    EXPECT_NE(what.find("board"), std::string::npos) << what;
    EXPECT_EQ(fs::last_write_time(session + "/capture/rig.yaml"), before);
  }
}

}  // namespace
}  // namespace facecap
