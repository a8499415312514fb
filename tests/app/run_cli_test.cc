// `facecap run` end to end on a small synthetic session (4 cameras at 640x480, 8 k vertices, a
// 6-frame jaw drop and smile; the true rig given, so capture only synchronizes): every stage runs
// and writes its outputs and fingerprint (evaluate-animate is not applicable: no held-out take),
// the resolved config lands in session.yaml (still what `facecap capture` reads), a second run
// skips everything, a changed select option reruns select and what reads it (animate, export,
// the report), a changed animate option reruns animate and the report only, a run killed inside landmarks resumes there, a bad config is refused with
// its line before any work, and the report renders in headless Chromium with no missing image.
//
// ctest runs every TEST in its own process and the session (synth and the chain, about 40 s) is
// what takes the time, so it is built once, in the one TEST below; each check is a SCOPED_TRACE
// section.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "capture/session.h"
#include "synth/synth_session.h"
#include "tests/support/session_text.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

int Facecap(const std::string& args, std::string* out) {
  const int code = testing::RunFacecap(args, out);
  return code;
}

TEST(RunCommand, ChainResumeConfigAndReport) {
  testing::TempDir dir;
  const std::string s = dir.File("s");
  RunSynthSession(testing::SmallSessionOptions(), s);
  testing::AppendSmallStageOptions(s, /*check_rig=*/false);
  std::string out;

  {
    SCOPED_TRACE("a bad config is refused with its line, before any work");
    const std::string good = testing::ReadText(s + "/session.yaml");
    std::ofstream(s + "/session.yaml") << good << "  selction: {num_points: 5}\n";
    EXPECT_EQ(Facecap("run " + s, &out), 1) << out;
    EXPECT_NE(out.find("session.yaml:"), std::string::npos) << out;
    EXPECT_NE(out.find("select.selction: unknown key"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(s + "/capture"));
    EXPECT_FALSE(fs::exists(s + "/run.log"));
    std::ofstream(s + "/session.yaml") << good;
  }
  {
    SCOPED_TRACE("the first run runs every stage");
    ASSERT_EQ(Facecap("run " + s, &out), 0) << out;
    for (const char* stage : {"capture", "reconstruct", "landmarks", "select", "animate",
                              "evaluate", "export", "report"}) {
      EXPECT_EQ(testing::StageStatus(out, stage), "ran") << stage << "\n" << out;
    }
    EXPECT_EQ(testing::StageStatus(out, "evaluate-animate"), "not applicable") << out;
    for (const char* f :
         {"capture/rig.yaml", "capture/sync.json", "capture/.fingerprint",
          "reconstruct/sequence.pc2", "reconstruct/.fingerprint", "landmarks/landmarks.json",
          "select/feature_points.json", "select/.fingerprint",
          "evaluation/reconstruct/evaluation.json", "evaluation/reconstruct/.fingerprint",
          "animate/weights.bin", "animate/animate.json", "animate/sequence.pc2",
          "animate/.fingerprint", "export/feature_points.c3d", "export/sequence.pc2",
          "export/sequence.glb", "export/.fingerprint",
          "report/index.html", "report/rig.png", "report/cameras.png", "report/drift.png",
          "run.log"}) {
      EXPECT_TRUE(fs::exists(s + "/" + f)) << f;
    }
    EXPECT_NE(out.find("report: " + fs::absolute(s).string() + "/report/index.html"),
              std::string::npos)
        << out;
    // The resolved config: every key, and still a session `facecap capture` reads.
    const std::string yaml = testing::ReadText(s + "/session.yaml");
    EXPECT_NE(yaml.find("    num_points: 60"), std::string::npos);
    EXPECT_NE(yaml.find("min_depth_mm: 350"), std::string::npos);
    EXPECT_NO_THROW(LoadSessionConfig(s));
    const std::string log = testing::ReadText(s + "/run.log");
    EXPECT_NE(log.find("==== facecap run"), std::string::npos);
    EXPECT_NE(log.find("reconstruct: done in"), std::string::npos) << log;
  }
  {
    SCOPED_TRACE("a second run skips every stage");
    ASSERT_EQ(Facecap("run " + s, &out), 0) << out;
    for (const char* stage : {"capture", "reconstruct", "landmarks", "select", "animate",
                              "evaluate", "export", "report"}) {
      EXPECT_EQ(testing::StageStatus(out, stage), "up to date") << stage << "\n" << out;
    }
    EXPECT_NE(out.find("reconstruct: up to date, skipped"), std::string::npos) << out;
  }
  {
    SCOPED_TRACE("a changed select option reruns select and the report");
    std::string yaml = testing::ReadText(s + "/session.yaml");
    const size_t at = yaml.find("    num_points: 60");
    ASSERT_NE(at, std::string::npos);
    yaml.replace(at, 18, "    num_points: 70");
    std::ofstream(s + "/session.yaml") << yaml;
    ASSERT_EQ(Facecap("run " + s, &out), 0) << out;
    EXPECT_EQ(testing::StageStatus(out, "reconstruct"), "up to date") << out;
    EXPECT_EQ(testing::StageStatus(out, "landmarks"), "up to date") << out;
    EXPECT_EQ(testing::StageStatus(out, "select"), "ran") << out;
    EXPECT_EQ(testing::StageStatus(out, "animate"), "ran") << out;
    EXPECT_EQ(testing::StageStatus(out, "export"), "ran") << out;
    EXPECT_EQ(testing::StageStatus(out, "report"), "ran") << out;
    EXPECT_NE(out.find("select: running (options changed)"), std::string::npos) << out;
  }
  {
    SCOPED_TRACE("a changed animate option reruns animate and the report");
    std::string yaml = testing::ReadText(s + "/session.yaml");
    const std::string from = "\n  regularization: 0.001";
    const size_t at = yaml.find(from);
    ASSERT_NE(at, std::string::npos) << yaml;
    yaml.replace(at, from.size(), "\n  regularization: 0.01 ");
    std::ofstream(s + "/session.yaml") << yaml;
    ASSERT_EQ(Facecap("run " + s, &out), 0) << out;
    EXPECT_EQ(testing::StageStatus(out, "select"), "up to date") << out;
    EXPECT_EQ(testing::StageStatus(out, "animate"), "ran") << out;
    EXPECT_EQ(testing::StageStatus(out, "export"), "up to date") << out;  // it exports the tracked sequence
    EXPECT_EQ(testing::StageStatus(out, "report"), "ran") << out;
    EXPECT_NE(out.find("animate: running (options changed)"), std::string::npos) << out;
    EXPECT_NE(testing::ReadText(s + "/animate/animate.json").find("\"regularization\": 0.01"),
              std::string::npos);
  }
  {
    SCOPED_TRACE("a run killed inside landmarks resumes there");
    // What `kill -9` inside landmarks leaves: its staging folder, no new fingerprint.
    fs::create_directories(s + "/.landmarks.facecap-tmp-999999999/partial");
    fs::remove(s + "/landmarks/.fingerprint");
    ASSERT_EQ(Facecap("run " + s, &out), 0) << out;
    EXPECT_NE(out.find("removed .landmarks.facecap-tmp-999999999"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(s + "/.landmarks.facecap-tmp-999999999"));
    EXPECT_EQ(testing::StageStatus(out, "capture"), "up to date") << out;
    EXPECT_EQ(testing::StageStatus(out, "reconstruct"), "up to date") << out;
    EXPECT_EQ(testing::StageStatus(out, "landmarks"), "ran") << out;
  }
  {
    SCOPED_TRACE("--only forces one stage");
    ASSERT_EQ(Facecap("run " + s + " --only report", &out), 0) << out;
    EXPECT_EQ(testing::StageStatus(out, "report"), "ran") << out;
    EXPECT_EQ(testing::StageStatus(out, "select"), "not requested") << out;
  }
  {
    SCOPED_TRACE("facecap config --print-defaults");
    ASSERT_EQ(Facecap("config --print-defaults", &out), 0) << out;
    EXPECT_NE(out.find("reconstruct:\n"), std::string::npos);
    EXPECT_NE(out.find("  # Poisson octree depth [1 .. 16]"), std::string::npos) << out;
    EXPECT_NE(out.find("\nanimate:\n  k: 4 "), std::string::npos) << out;
    EXPECT_NE(out.find("\nevaluate_animate:\n  percents: [0.5, 1, 2, 5] "), std::string::npos) << out;
    EXPECT_NE(out.find("\nexport:\n  formats: \"c3d,pc2,glb\""), std::string::npos) << out;
  }
  {
    SCOPED_TRACE("the report renders in headless Chromium with no missing image");
    const std::string html = testing::ReadText(s + "/report/index.html");
    EXPECT_NE(html.find("<img src=\"geometry_error.png\""), std::string::npos);
    EXPECT_NE(html.find("Animation from the feature points"), std::string::npos);
    EXPECT_NE(html.find("<td>sequence.glb</td>"), std::string::npos);
    EXPECT_EQ(html.find("http://"), std::string::npos);  // offline: nothing from elsewhere
    EXPECT_EQ(html.find("https://"), std::string::npos);
    if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
      GTEST_SKIP() << "chromium is not installed (Debian package chromium, scripts/setup.sh): "
                      "the headless rendering check of the report did not run";
    }
    const std::string profile = dir.File("chromium-profile");
    const std::string dom = dir.File("dom.html");
    const std::string command =
        "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic "
        "--no-first-run --disable-background-networking --disable-component-update "
        "--disable-sync --user-data-dir=" + profile + " --dump-dom file://" +
        fs::absolute(s).string() + "/report/index.html > " + dom + " 2>/dev/null";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    const std::string rendered = testing::ReadText(dom);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(rendered, m,
                                  std::regex("data-images=\"([0-9]+)\" data-broken-images=\"([0-9]+)\"")))
        << rendered.substr(0, 2000);
    EXPECT_GE(std::stoi(m[1].str()), 8) << "images on the page";
    EXPECT_EQ(m[2].str(), "0") << "images that did not load";
  }
}

}  // namespace
}  // namespace facecap
