// `facecap evaluate reconstruct SESSION` as a user runs it: on a tiny synthetic session (the true
// rig given to capture, the true sequence as the reconstruction) it prints the goal table and
// writes SESSION/evaluation/reconstruct/ (or --out); a missing session or stage is one error line
// and a non-zero exit; a failing goal is not an error.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "capture/capture_stage.h"
#include "core/files.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "synth/synth_session.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::RunFacecap;
using testing::TempDir;

int CountLines(const std::string& text) {
  int n = 0;
  for (const char c : text) n += c == '\n';
  return n;
}

// The tiny session (tests/support/small_session.h), 3 frames of the neutral face.
void MakeSession(const std::string& s) {
  const SynthOptions o = testing::TinySessionOptions(3, "builtin: none\n");
  RunSynthSession(o, s);
  RunCaptureStage(s);
  // The reconstruction: the true sequence (capture's world is the given true rig's).
  const MeshSequence truth =
      LoadSequence(s + "/ground_truth/sequence.ply", s + "/ground_truth/sequence.pc2");
  fs::create_directories(s + "/reconstruct");
  WriteMesh(s + "/reconstruct/reference.ply", truth.FrameMesh(0));
  WriteMesh(s + "/reconstruct/sequence.ply", truth.FrameMesh(0));
  PointCache cache;
  cache.num_points = truth.num_vertices();
  cache.start_frame = static_cast<float>(o.lead_in_frames - o.flash_frame);
  cache.num_samples = truth.num_frames();
  for (int f = 0; f < truth.num_frames(); ++f) {
    cache.xyz.insert(cache.xyz.end(), truth.Frame(f).data(),
                     truth.Frame(f).data() + truth.Frame(f).size());
  }
  WritePc2(s + "/reconstruct/sequence.pc2", cache);
  WriteTextAtomically(s + "/reconstruct/reconstruct.json",
                      nlohmann::json({{"first_frame", o.lead_in_frames - o.flash_frame},
                                      {"frame_count", truth.num_frames()},
                                      {"seconds", {{"per_frame", 2.5}}}})
                          .dump());
}

TEST(EvaluateCliTest, PrintsTheGoalTableAndWritesTheFolder) {
  TempDir dir;
  const std::string s = dir.File("s");
  MakeSession(s);
  std::string out;
  ASSERT_EQ(RunFacecap("evaluate reconstruct " + s, &out), 0) << out;
  EXPECT_NE(out.find("geometry RMS, reference frame"), std::string::npos) << out;
  EXPECT_NE(out.find("pass"), std::string::npos) << out;
  // 2.5 s per frame misses the 1 s goal: reported, and still exit 0.
  EXPECT_NE(out.find("FAIL"), std::string::npos) << out;
  EXPECT_TRUE(fs::is_regular_file(s + "/evaluation/reconstruct/evaluation.json"));
  EXPECT_TRUE(fs::is_regular_file(s + "/evaluation/reconstruct/geometry_error.png"));

  ASSERT_EQ(
      RunFacecap("evaluate reconstruct " + s + " --out " + dir.File("elsewhere") + " -q", &out), 0)
      << out;
  std::ifstream in(dir.File("elsewhere") + "/evaluation.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_LT(j["reference"]["geometry"]["max_mm"].get<double>(), 1e-3);
  EXPECT_EQ(j["cameras"][0]["sync_error_frames"].get<int>(), 0);
}

TEST(EvaluateCliTest, BadInputIsOneLineAndANonZeroExit) {
  TempDir dir;
  std::string out;
  EXPECT_EQ(RunFacecap("evaluate reconstruct " + dir.File("missing"), &out), 1) << out;
  EXPECT_EQ(CountLines(out), 1) << out;
  EXPECT_NE(out.find("facecap evaluate: error:"), std::string::npos) << out;
  EXPECT_EQ(RunFacecap("evaluate", &out), 2) << out;            // a subcommand is required
  EXPECT_EQ(RunFacecap("evaluate animate x", &out), 1) << out;  // no such session
  EXPECT_EQ(RunFacecap("evaluate --help", &out), 0) << out;
  EXPECT_NE(out.find("reconstruct"), std::string::npos) << out;
}

}  // namespace
}  // namespace facecap
