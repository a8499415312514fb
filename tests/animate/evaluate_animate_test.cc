// `facecap evaluate animate SESSION` end to end on a small synthetic session (one TEST: the
// session is the expensive part): the table and the goals are printed, evaluation.json and
// error_vs_n.png are written, every strategy and N is there with sane figures, and bad input is
// one error line, a non-zero exit and nothing written.
#include "animate/evaluate_animate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/image.h"
#include "synth/synth_session.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

int CountLines(const std::string& text) {
  int n = 0;
  for (const char c : text) n += c == '\n';
  return n;
}

// The tiny session (tests/support/small_session.h) with a 30-frame speech-like training take and
// a 10-frame held-out one.
void MakeSession(const std::string& s) {
  RunSynthSession(testing::TinySessionOptions(30, "frames: 30\nbuiltin: speech\nseed: 5\n", 10), s);
}

TEST(EvaluateAnimateTest, SmallSessionEndToEnd) {
  testing::TempDir dir;
  const std::string s = dir.File("s");
  MakeSession(s);
  std::string out;
  {
    SCOPED_TRACE("the command prints the table and writes the folder");
    ASSERT_EQ(testing::RunFacecap("evaluate animate " + s + " --percents 2 5 -q", &out), 0) << out;
    EXPECT_NE(out.find("paper-area"), std::string::npos) << out;
    EXPECT_NE(out.find("\ngoals\n"), std::string::npos) << out;
    EXPECT_TRUE(fs::is_regular_file(s + "/evaluation/animate/evaluation.json"));
    const Image plot = ReadPng(s + "/evaluation/animate/error_vs_n.png");
    EXPECT_GT(plot.width, 500);
  }
  {
    SCOPED_TRACE("evaluation.json holds every strategy and N with sane figures");
    std::ifstream in(s + "/evaluation/animate/evaluation.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["frames"]["training"].get<int>(), 24);
    EXPECT_EQ(j["frames"]["rom_test"].get<int>(), 6);
    EXPECT_EQ(j["frames"]["heldout"].get<int>(), 10);
    EXPECT_GT(j["regions"]["mouth_vertices"].get<int>(), 0);
    EXPECT_GT(j["regions"]["eye_vertices"].get<int>(), 0);
    ASSERT_EQ(j["rows"].size(), 12u);
    for (const auto& r : j["rows"]) {
      for (const char* kind : {"trained", "training_free"}) {
        const double rms = r[kind]["face"]["rms_mm"].get<double>();
        EXPECT_TRUE(std::isfinite(rms) && rms > 0) << r["strategy"] << " " << kind;
        // Both stay sane for every layout (the biharmonic interpolant is well posed on random
        // layouts too; the first, geodesic Wendland kernel was not: docs/animate.md).
        EXPECT_LT(rms, 1.0) << r["strategy"] << " " << kind;
        EXPECT_LE(rms, r[kind]["face"]["max_mm"].get<double>());
        EXPECT_GT(r[kind]["face"]["kg"].get<double>(), 0);
      }
      EXPECT_GT(r["compression_trained"].get<double>(), 0);
    }
    EXPECT_EQ(j["goals"].size(), 4u);
  }
  {
    SCOPED_TRACE("the library call measures the same without writing");
    AnimateEvaluationOptions o;
    o.percents = {8};
    o.strategies = {"fps"};
    o.noise_mm = 0;
    const AnimateEvaluation e = EvaluateAnimate(s, o);
    ASSERT_EQ(e.rows.size(), 1u);
    // Noise-free training, frames of the same take: the weights do better than the RBF.
    EXPECT_LT(e.rows[0].trained_rom.face.rms_mm, e.rows[0].rbf_rom.face.rms_mm);
    EXPECT_EQ(e.cut_mouth_edges + e.cut_eye_edges, 0);
    // With the geodesics cut along the lip and lid lines: edges removed, figures still sane.
    o.cut.mouth = o.cut.eyes = true;
    const AnimateEvaluation cut = EvaluateAnimate(s, o);
    EXPECT_GT(cut.cut_mouth_edges, 0);
    EXPECT_GT(cut.cut_eye_edges, 0);
    ASSERT_EQ(cut.rows.size(), 1u);
    EXPECT_LT(cut.rows[0].rbf.face.rms_mm, 1.0);
    EXPECT_LT(cut.rows[0].trained.face.rms_mm, 1.0);
  }
  {
    SCOPED_TRACE("bad input: one line, exit 1, nothing written");
    EXPECT_EQ(testing::RunFacecap("evaluate animate " + dir.File("missing"), &out), 1) << out;
    EXPECT_EQ(CountLines(out), 1) << out;
    // k = 8 needs 25 training frames; the session has 24.
    const std::string k8 = "evaluate animate " + s + " --k 8 -q --out " + dir.File("o");
    EXPECT_EQ(testing::RunFacecap(k8, &out), 1) << out;
    EXPECT_EQ(CountLines(out), 1) << out;
    EXPECT_NE(out.find("training frames"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir.File("o")));
    EXPECT_EQ(testing::RunFacecap("evaluate animate " + s + " --strategies magic", &out), 1)
        << out;
  }
}

}  // namespace
}  // namespace facecap
