// `facecap synth` as a user runs it: a small session from a config with command-line overrides,
// and bad input (an existing folder, a bad size, an unknown config key), which must end in one
// error line naming the problem, a non-zero exit and no session folder.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "capture/video.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::RunFacecap;
using testing::TempDir;

// The error line of a failed run (progress lines aside).
std::string ErrorLine(const std::string& output) {
  const auto at = output.find("facecap synth: error:");
  if (at == std::string::npos) return "(no error line in: " + output + ")";
  return output.substr(at, output.find('\n', at) - at);
}

class SynthCli : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = dir_.File("small.yaml");
    std::ofstream(config_) << "face:\n  vertices: 2000\nperformance:\n  frames: 4\n"
                              "  builtin: none\n  heldout_frames: 0\n"
                              "rig:\n  cameras: 3\n  width: 320\n  height: 240\n"
                              "appearance:\n  texture_size: 512\nrender:\n  supersample: 1\n"
                              "calibration:\n  frames: 3\n"
                              "sync:\n  lead_in_frames: 4\n  flash_frame: 2\n"
                              "  max_offset_frames: 1\n";
  }
  TempDir dir_;
  std::string config_;
};

TEST_F(SynthCli, WritesASessionWithOverridesFromTheCommandLine) {
  const std::string out = dir_.File("session");
  std::string output;
  ASSERT_EQ(RunFacecap("synth --out " + out + " --config " + config_ +
                           " --cameras 2 --size 160x120 --frames 5 --seed 3",
                       &output),
            0)
      << output;
  EXPECT_NE(output.find("wrote " + out), std::string::npos) << output;
  EXPECT_NE(output.find("2 x 160x120"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(out + "/videos/cam02.avi")) << "--cameras 2 overrides the config's 3";
  const VideoInfo info = ProbeVideo(out + "/videos/cam01.avi");
  EXPECT_EQ(info.width, 160);
  EXPECT_EQ(info.height, 120);
  EXPECT_EQ(info.frame_count, 4 + 5);  // lead-in + --frames
  EXPECT_FALSE(fs::exists(out + "/ground_truth/heldout"));
  ASSERT_TRUE(fs::exists(out + "/ground_truth/sequence.pc2"));

  // The same folder again: refused, untouched; --overwrite replaces it.
  const auto written = fs::last_write_time(out + "/ground_truth/sequence.pc2");
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + config_, &output), 1);
  EXPECT_NE(ErrorLine(output).find("already exists"), std::string::npos) << output;
  EXPECT_EQ(fs::last_write_time(out + "/ground_truth/sequence.pc2"), written);
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + config_ + " --overwrite -q", &output),
            0)
      << output;
  EXPECT_TRUE(fs::exists(out + "/videos/cam02.avi"));
}

TEST_F(SynthCli, BadInputGivesOneErrorLineAndNoSession) {
  const std::string out = dir_.File("bad");
  std::string output;
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + config_ + " --size 640", &output), 1);
  EXPECT_NE(ErrorLine(output).find("--size must be WIDTHxHEIGHT"), std::string::npos) << output;
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + config_ + " --cameras 17", &output),
            1);
  EXPECT_NE(ErrorLine(output).find("camera_count"), std::string::npos) << output;

  const std::string typo = dir_.File("typo.yaml");
  std::ofstream(typo) << "rig:\n  cameras: 2\nsnyc:\n  flash: true\n";
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + typo, &output), 1);
  EXPECT_NE(ErrorLine(output).find("typo.yaml:3: snyc: unknown key"), std::string::npos)
      << output;
  EXPECT_EQ(RunFacecap("synth --out " + out + " --config " + dir_.File("none.yaml"), &output), 1);
  EXPECT_NE(ErrorLine(output).find("none.yaml"), std::string::npos) << output;
  EXPECT_EQ(RunFacecap("synth --config " + config_, &output), 2);  // --out is required
  EXPECT_FALSE(fs::exists(out));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir_.path())) entries += (void(e), 1);
  EXPECT_EQ(entries, 2);  // the two configs, no half-written session
}

}  // namespace
}  // namespace facecap
