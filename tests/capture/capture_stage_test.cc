// The capture stage on a synthetic session: the flash gives the true zero frames, the calibrated
// rig matches the true one (in camera 0's frame) and reprojects sub-pixel; a given rig is used as
// is; bad sessions are refused naming the camera, and nothing is written then.
#include "capture/capture_stage.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/rigid.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

SynthOptions Session() {
  SynthOptions o;
  o.vertices = 2000;
  o.texture_size = 512;
  o.rig.camera_count = 3;
  o.rig.width = 640;  // the default resolution: the goals are stated for it
  o.rig.height = 480;
  o.supersample = 1;
  o.frames = 4;
  o.timeline_yaml = "builtin: none\n";
  o.heldout_frames = 0;
  o.calibration_frames = 36;
  o.lead_in_frames = 5;
  o.flash_frame = 3;
  o.max_offset_frames = 2;
  o.seed = 3;
  return o;
}

class CaptureStageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    RunSynthSession(Session(), dir_->File("s"));
    result_ = new CaptureResult(RunCaptureStage(dir_->File("s")));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static CaptureResult* result_;
};
testing::TempDir* CaptureStageTest::dir_ = nullptr;
CaptureResult* CaptureStageTest::result_ = nullptr;

TEST_F(CaptureStageTest, FindsTheTrueSyncAndCalibratesTheRig) {
  const std::string s = dir_->File("s");
  for (const char* f : {"rig.yaml", "sync.json", "calibration.json", "calibration.png"}) {
    EXPECT_TRUE(fs::is_regular_file(s + "/capture/" + f)) << f;
  }
  std::ifstream in(s + "/ground_truth/sync.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  const SessionSync sync = ReadSyncJson(s + "/capture/sync.json");
  ASSERT_TRUE(sync.calibration.has_value());
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(sync.face.cameras[c].zero_frame,
              truth["face"]["cameras"][c]["flash_video_frame"].get<int>());
    EXPECT_EQ(sync.calibration->cameras[c].zero_frame,
              truth["calibration"]["cameras"][c]["flash_video_frame"].get<int>());
  }
  const CameraRig rig = ReadRigYaml(s + "/capture/rig.yaml");
  const CameraRig true_rig = ReadRigYaml(s + "/ground_truth/rig.yaml");
  ASSERT_EQ(rig.cameras.size(), 3u);
  // The calibrated world is camera 0's frame, whose own pose error moves every other camera: align
  // the calibrated centres to the true ones rigidly (the gauge), then compare.
  PositionsD calibrated(3, 3), true_centres(3, 3);
  for (int c = 0; c < 3; ++c) {
    calibrated.row(c) = rig.cameras[c].Center().transpose();
    true_centres.row(c) = true_rig.cameras[c].Center().transpose();
  }
  const RigidTransform truth_from_calibrated = FitRigid(calibrated, true_centres);
  for (int c = 0; c < 3; ++c) {
    const Camera& cam = rig.cameras[c];
    const Camera& truth_cam = true_rig.cameras[c];
    EXPECT_GE(cam.reprojection_rms_px, 0.0);
    EXPECT_LT(cam.reprojection_rms_px, 0.3) << cam.name;
    EXPECT_NEAR(cam.K(0, 0) / truth_cam.K(0, 0), 1.0, 0.005) << cam.name;
    const double centre_mm =
        (truth_from_calibrated.Apply(cam.Center()) - truth_cam.Center()).norm();
    // 36 board poses at 640x480: measured 0.04-0.08 mm (at 320x240: 0.55-1.14 mm); the goal
    // is 0.5 mm.
    EXPECT_LT(centre_mm, 0.3) << cam.name;
    // World-from-camera rotations, the calibrated one carried into the true world.
    const Eigen::Matrix3d relative = (truth_from_calibrated.rotation * cam.R.transpose()) *
                                     truth_cam.R;
    const double degrees =
        std::acos(std::clamp((relative.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
    EXPECT_LT(degrees, 0.2) << cam.name;  // measured 0.01-0.05 degrees
    RecordProperty(cam.name + "_centre_error_mm", std::to_string(centre_mm));
    RecordProperty(cam.name + "_rotation_error_deg", std::to_string(degrees));
  }
  ASSERT_TRUE(result_->calibration.has_value());
  EXPECT_LT(result_->calibration->rms_px, 0.3);
}

TEST_F(CaptureStageTest, AGivenRigIsUsedAsIsAndBadSessionsAreRefused) {
  const std::string s = dir_->File("s");
  // A session that gives the true rig instead of a board.
  std::ifstream in(s + "/session.yaml");
  std::stringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const auto at = yaml.find("  board:");
  ASSERT_NE(at, std::string::npos);
  yaml = yaml.substr(0, at) + "  rig: ground_truth/rig.yaml\n" +
         yaml.substr(yaml.find('\n', at) + 1);
  std::ofstream(s + "/given.yaml") << yaml;
  const CaptureResult given = RunCaptureStage(s + "/given.yaml");
  EXPECT_TRUE(given.rig_given);
  const CameraRig truth = ReadRigYaml(s + "/ground_truth/rig.yaml");
  EXPECT_TRUE(given.rig.cameras[1].R.isApprox(truth.cameras[1].R, 1e-12));

  // A shorter video for one camera: refused naming it; the earlier capture/ is untouched.
  const auto before = fs::last_write_time(s + "/capture/rig.yaml");
  fs::copy_file(s + "/videos/cam01.avi", s + "/cam01_backup.avi");
  fs::copy_file(s + "/videos/calibration/cam01.avi", s + "/videos/cam01.avi",
                fs::copy_options::overwrite_existing);
  try {
    RunCaptureStage(s);
    FAIL() << "mismatched frame counts were accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("camera cam01"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frames"), std::string::npos) << e.what();
  }
  fs::remove(s + "/videos/cam01.avi");
  try {
    RunCaptureStage(s);
    FAIL() << "a missing video was accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("camera cam01"), std::string::npos) << e.what();
  }
  EXPECT_EQ(fs::last_write_time(s + "/capture/rig.yaml"), before);
  for (const auto& e : fs::directory_iterator(s)) {
    EXPECT_EQ(e.path().filename().string().find(".capture"), std::string::npos)
        << "left behind: " << e.path();
  }
  fs::rename(s + "/cam01_backup.avi", s + "/videos/cam01.avi");
}

}  // namespace
}  // namespace facecap
