// Synchronization: on a synthetic session the flash gives back each camera's true start offset
// (ground_truth/sync.json), brightness correlation gives the same relative offsets, known lags
// of synthetic brightness series are recovered, and takes without a flash or that cannot be
// aligned are refused naming the camera. session.yaml is read strictly.
#include "capture/sync.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "capture/session.h"
#include "core/error.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

SynthOptions SmallSession() {
  SynthOptions o;
  o.vertices = 2000;
  o.texture_size = 512;
  o.rig.camera_count = 3;
  o.rig.width = 160;
  o.rig.height = 120;
  o.supersample = 1;
  o.frames = 12;
  o.timeline_yaml =
      "keyframes:\n  - {frame: 0, field: jaw_drop, weight: 0}\n"
      "  - {frame: 11, field: jaw_drop, weight: 1}\n";
  o.heldout_frames = 0;
  o.calibration_frames = 10;
  o.lead_in_frames = 6;
  o.flash_frame = 4;
  o.max_offset_frames = 3;
  o.seed = 5;
  return o;
}

class SyncSessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    RunSynthSession(SmallSession(), dir_->File("s"));
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Session() { return dir_->File("s"); }
  static nlohmann::json Truth() {
    std::ifstream in(Session() + "/ground_truth/sync.json");
    return nlohmann::json::parse(in);
  }
  static testing::TempDir* dir_;
};
testing::TempDir* SyncSessionTest::dir_ = nullptr;

TEST_F(SyncSessionTest, FlashGivesTheTrueOffsetsOfBothTakes) {
  const SessionConfig session = LoadSessionConfig(Session());
  ASSERT_EQ(session.camera_count(), 3);
  EXPECT_EQ(session.sync, SyncMethod::kFlash);
  const SessionVideos videos = ValidateSessionVideos(session);
  EXPECT_EQ(videos.face_frames, 6 + 12);
  const nlohmann::json truth = Truth();
  for (const char* take : {"face", "calibration"}) {
    std::vector<std::string> names;
    std::vector<BrightnessProfile> profiles;
    for (const SessionCamera& c : session.cameras) {
      names.push_back(c.name);
      profiles.push_back(ReadBrightnessProfile(std::string(take) == "face" ? c.video
                                                                       : c.calibration_video));
    }
    const SyncResult sync = Synchronize(SyncMethod::kFlash, names, profiles);
    std::vector<int> offsets;
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(sync.cameras[c].zero_frame,
                truth[take]["cameras"][c]["flash_video_frame"].get<int>())
          << take << " " << names[c];
      EXPECT_GT(sync.cameras[c].score, 1.3);
      offsets.push_back(truth[take]["cameras"][c]["start_offset"].get<int>());
    }
    // The offsets differ between cameras (the test is not trivially satisfied).
    EXPECT_NE(*std::min_element(offsets.begin(), offsets.end()),
              *std::max_element(offsets.begin(), offsets.end()))
        << take;
    // Brightness correlation (no flash knowledge) agrees on the relative offsets of the face
    // take. Not on this 16-frame calibration take: each camera sees the white board turn to
    // the light differently (measured: cam02 at lag 7 instead of -2), see capture/sync.h.
    if (std::string(take) != "face") continue;
    const SyncResult correlated = Synchronize(SyncMethod::kBrightness, names, profiles);
    for (int c = 1; c < 3; ++c) {
      EXPECT_EQ(correlated.cameras[c].zero_frame,
                sync.cameras[c].zero_frame - sync.cameras[0].zero_frame)
          << take << " " << names[c];
    }
    if (std::string(take) == "face") {
      // session.yaml's frames lie in the common range; the performance starts at
      // synchronized frame lead_in - flash = 2.
      EXPECT_EQ(session.first_frame, 2);
      ASSERT_TRUE(session.frame_count.has_value());
      EXPECT_NO_THROW(sync.CheckRange(session.first_frame, *session.frame_count));
      EXPECT_THROW(sync.CheckRange(session.first_frame, *session.frame_count + 4), InvalidInput);
    }
  }
}

TEST_F(SyncSessionTest, SyncJsonRoundTrips) {
  const SessionConfig session = LoadSessionConfig(Session());
  std::vector<std::string> names;
  std::vector<BrightnessProfile> profiles;
  for (const SessionCamera& c : session.cameras) {
    names.push_back(c.name);
    profiles.push_back(ReadBrightnessProfile(c.video));
  }
  SessionSync s;
  s.face = Synchronize(SyncMethod::kFlash, names, profiles);
  testing::TempDir dir;
  WriteSyncJson(dir.File("sync.json"), s);
  const SessionSync back = ReadSyncJson(dir.File("sync.json"));
  EXPECT_FALSE(back.calibration.has_value());
  EXPECT_EQ(back.face.first, s.face.first);
  EXPECT_EQ(back.face.last, s.face.last);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(back.face.cameras[c].zero_frame, s.face.cameras[c].zero_frame);
    EXPECT_EQ(back.face.VideoFrame(c, 5), 5 + s.face.cameras[c].zero_frame);
  }
}

// A smooth random brightness signal; camera c sees it from frame lag_c on.
BrightnessProfile Signal(int length, int lag, uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> step(0.0, 1.0);
  std::vector<double> base(length + 100);
  double v = 100;
  for (double& b : base) b = (v += step(random));
  std::vector<double> out;
  for (int k = 0; k < length; ++k) out.push_back(base[50 + k - lag]);
  return {out, out};
}

TEST(SyncTest, BrightnessCorrelationRecoversKnownLags) {
  const std::vector<int> lags = {0, 3, -5, 11};
  std::vector<BrightnessProfile> profiles;
  for (int lag : lags) profiles.push_back(Signal(120, lag, 9));
  const SyncResult r =
      Synchronize(SyncMethod::kBrightness, {"a", "b", "c", "d"}, profiles, SyncOptions{});
  for (int c = 0; c < 4; ++c) {
    // Camera c's frame k + lag shows what camera 0 shows at frame k.
    EXPECT_EQ(r.cameras[c].zero_frame, lags[c]) << c;
  }
  EXPECT_EQ(r.first, 5);          // camera c (lag -5) holds synchronized frames from 5 on
  EXPECT_EQ(r.last, 120 - 1 - 11);
}

TEST(SyncTest, RefusesTakesThatCannotBeSynchronized) {
  std::vector<double> grey(30, 80.0);
  for (size_t i = 0; i < grey.size(); ++i) grey[i] += 0.5 * std::sin(i * 0.7);
  const BrightnessProfile flat{grey, grey};
  BrightnessProfile flashed = flat;
  flashed.median[7] = flashed.mean[7] = 130;
  try {
    Synchronize(SyncMethod::kFlash, {"cam00", "cam01"}, {flashed, flat});
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("camera cam01: no flash found"), std::string::npos)
        << e.what();
  }
  BrightnessProfile twice = flashed;
  twice.median[20] = 128;
  EXPECT_THROW(Synchronize(SyncMethod::kFlash, {"cam00", "cam01"}, {flashed, twice}),
               InvalidInput);
  BrightnessProfile first = flat;
  first.median[0] = 140;
  EXPECT_THROW(Synchronize(SyncMethod::kFlash, {"cam00", "cam01"}, {flashed, first}),
               InvalidInput);
  // Unrelated signals do not correlate.
  EXPECT_THROW(Synchronize(SyncMethod::kBrightness, {"a", "b"},
                           {Signal(100, 0, 1), Signal(100, 0, 2)}),
               InvalidInput);
  const SyncResult none = Synchronize(SyncMethod::kNone, {"a", "b"}, {flat, flashed});
  EXPECT_EQ(none.cameras[1].zero_frame, 0);
}

TEST(SessionConfigTest, ErrorsNameTheKeyAndLine) {
  testing::TempDir dir;
  auto error = [&](const std::string& text) -> std::string {
    std::ofstream(dir.File("session.yaml")) << text;
    try {
      LoadSessionConfig(dir.path());
    } catch (const Error& e) {
      return e.what();
    }
    return "(accepted)";
  };
  const std::string board =
      "calibration:\n  board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 30, "
      "marker_mm: 22, dictionary: DICT_5X5_100}\n";
  const std::string two = "cameras:\n  - {name: a, video: a.avi, calibration_video: ca.avi}\n"
                          "  - {name: b, video: b.avi, calibration_video: cb.avi}\n";
  EXPECT_EQ(error(board + two), "(accepted)");
  const std::string typo = error(board + two + "sync:\n  methd: flash\n");
  EXPECT_NE(typo.find("session.yaml:7: sync.methd: unknown key"), std::string::npos) << typo;
  EXPECT_NE(error(board + two + "sync:\n  method: clap\n").find("sync.method"),
            std::string::npos);
  EXPECT_NE(error(board + "cameras:\n  - {name: a, video: a.avi, calibration_video: c.avi}\n"
                          "  - {name: a, video: b.avi, calibration_video: d.avi}\n")
                .find("listed twice"),
            std::string::npos);
  EXPECT_NE(error(board + "cameras:\n  - {name: a, video: a.avi}\n  - {name: b, video: b.avi}\n")
                .find("calibration_video"),
            std::string::npos);
  EXPECT_NE(error(two).find("calibration"), std::string::npos);
  EXPECT_NE(error(board + "cameras:\n  - {name: a, video: a.avi, calibration_video: c.avi}\n")
                .find("at least two"),
            std::string::npos);
  EXPECT_NE(error(board + two + "frames:\n  first: one\n").find("whole number"),
            std::string::npos);
  EXPECT_NE(error(board + two + "session:\n  length_unit: cm\n").find("must be mm"),
            std::string::npos);
  // 99999999999 passed and wrapped to 1215752194; a key given twice kept the
  // last; 40 000 levels of nesting crashed yaml-cpp.
  const std::string huge = error(board + two + "frames:\n  count: 99999999999\n");
  EXPECT_NE(huge.find("frames.count: expected a whole number from -2147483648 to 2147483647"),
            std::string::npos)
      << huge;
  const std::string twice = error(board + two + "frames:\n  count: 10\n  count: 20\n");
  EXPECT_NE(twice.find("session.yaml:8: count: the key appears twice in one map"),
            std::string::npos)
      << twice;
  const std::string deep =
      error(board + two + "frames: " + std::string(40000, '{') + std::string(40000, '}') + "\n");
  EXPECT_NE(deep.find("nested deeper than 32 levels"), std::string::npos) << deep;
  // A given rig needs no calibration videos; paths resolve against the session folder.
  std::ofstream(dir.File("session.yaml"))
      << "calibration:\n  rig: rig.yaml\ncameras:\n  - {name: a, video: v/a.avi}\n"
         "  - {name: b, video: /abs/b.avi}\nframes: {first: 3, count: 10}\n";
  const SessionConfig s = LoadSessionConfig(dir.File("session.yaml"));
  EXPECT_EQ(s.rig_path, dir.File("rig.yaml"));
  EXPECT_EQ(s.cameras[0].video, dir.File("v/a.avi"));
  EXPECT_EQ(s.cameras[1].video, "/abs/b.avi");
  EXPECT_EQ(s.first_frame, 3);
  EXPECT_EQ(*s.frame_count, 10);
  // The videos do not exist: validation names the camera and the file.
  try {
    ValidateSessionVideos(s);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("camera a:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("v/a.avi does not exist"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(LoadSessionConfig(dir.File("nothing")), IoError);
}

}  // namespace
}  // namespace facecap
