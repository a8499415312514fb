// The stage sections of a session config (pipeline/run_config.h): the defaults are the Options
// structs' own, every key maps onto a field, and bad input (an unknown key, a wrong type, a value
// out of range, a failing Check()) is refused naming the file, the line and the key; the resolved
// config keeps the session's own blocks byte for byte and reads back to the same options.
#include "pipeline/run_config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "core/error.h"

namespace facecap {
namespace {

// The session blocks `facecap synth` writes (abridged), then stage sections.
const char* kSession =
    "# a capture session\n"
    "session:\n"
    "  name: take\n"
    "cameras:\n"
    "  - {name: cam00, video: videos/cam00.avi}\n"
    "  - {name: cam01, video: videos/cam01.avi}\n"
    "calibration:\n"
    "  rig: rig.yaml\n";

std::string ErrorOf(const std::string& text) {
  try {
    ParseRunConfig("/s/session.yaml", text);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(RunConfig, DefaultsAreTheOptionsStructsDefaults) {
  const RunConfig c = ParseRunConfig("/s/session.yaml", kSession);
  EXPECT_EQ(c.reconstruct.cleanup.target_vertices, ReconstructOptions{}.cleanup.target_vertices);
  EXPECT_EQ(c.reconstruct.fusion.min_num_pixels,
            ReconstructOptions::DefaultFusion().min_num_pixels);
  EXPECT_EQ(c.landmarks.frames, LandmarksStageOptions{}.frames);
  EXPECT_EQ(c.select.selection.num_points, 500);
  EXPECT_EQ(c.capture.calibration.max_rms_px, CalibrationOptions{}.max_rms_px);
}

TEST(RunConfig, ReadsNestedKeysOntoTheirFields) {
  const RunConfig c =
      ParseRunConfig("/s/session.yaml", std::string(kSession) +
                                            "reconstruct:\n"
                                            "  check_rig: false\n"
                                            "  stereo: {min_depth_mm: 300, block_size: 7}\n"
                                            "  tracking:\n"
                                            "    flow_preset: medium\n"
                                            "    triangulation: {min_views: 3}\n"
                                            "select:\n"
                                            "  selection: {num_points: 123, strategy: fps}\n"
                                            "landmarks:\n"
                                            "  frames: 3\n");
  EXPECT_FALSE(c.reconstruct.check_rig);
  EXPECT_EQ(c.reconstruct.stereo.min_depth_mm, 300);
  EXPECT_EQ(c.reconstruct.stereo.block_size, 7);
  EXPECT_EQ(c.reconstruct.tracking.flow_preset, FlowPreset::kMedium);
  EXPECT_EQ(c.reconstruct.tracking.triangulation.min_views, 3);
  EXPECT_EQ(c.select.selection.num_points, 123);
  EXPECT_EQ(c.select.selection.strategy, SelectionStrategy::kFarthest);
  EXPECT_EQ(c.landmarks.frames, 3);
}

TEST(RunConfig, UnknownKeyIsRefusedWithItsLine) {
  // Line 11: the misspelt key under reconstruct.stereo.
  const std::string e = ErrorOf(std::string(kSession) +
                                "reconstruct:\n"
                                "  stereo:\n"
                                "    min_depth: 300\n");
  EXPECT_NE(e.find("/s/session.yaml:11:"), std::string::npos) << e;
  EXPECT_NE(e.find("reconstruct.stereo.min_depth: unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("min_depth_mm"), std::string::npos) << e;  // the known keys are listed
  // A key at the top of a section.
  const std::string e2 = ErrorOf(std::string(kSession) + "select:\n  points: 5\n");
  EXPECT_NE(e2.find("/s/session.yaml:10: select.points: unknown key"), std::string::npos) << e2;
}

TEST(RunConfig, WrongTypeIsRefusedWithItsLine) {
  const std::string e = ErrorOf(std::string(kSession) + "landmarks:\n  frames: many\n");
  EXPECT_NE(e.find("/s/session.yaml:10: landmarks.frames: expected a whole number"),
            std::string::npos)
      << e;
  const std::string e2 = ErrorOf(std::string(kSession) + "reconstruct:\n  check_rig: 3\n");
  EXPECT_NE(e2.find(":10: reconstruct.check_rig: expected true or false"), std::string::npos) << e2;
  const std::string e3 = ErrorOf(std::string(kSession) + "reconstruct:\n  stereo: 5\n");
  EXPECT_NE(e3.find(":10: reconstruct.stereo: expected a map"), std::string::npos) << e3;
  const std::string e4 =
      ErrorOf(std::string(kSession) + "reconstruct:\n  tracking: {flow_preset: coarse}\n");
  EXPECT_NE(e4.find("reconstruct.tracking.flow_preset: must be fine | medium, got coarse"),
            std::string::npos)
      << e4;
}

TEST(RunConfig, OutOfRangeIsRefusedWithItsLine) {
  const std::string e =
      ErrorOf(std::string(kSession) + "reconstruct:\n  poisson:\n    depth: 40\n");
  EXPECT_NE(e.find("/s/session.yaml:11: reconstruct.poisson.depth: must be 1 .. 16, got 40"),
            std::string::npos)
      << e;
  const std::string e2 = ErrorOf(std::string(kSession) + "select:\n  selection: {num_points: 0}\n");
  EXPECT_NE(e2.find(":10: select.selection.num_points: must be 1 .. "), std::string::npos) << e2;
  // What only the Options' Check() knows (SGBM's block must be odd) names the section's line.
  const std::string e3 =
      ErrorOf(std::string(kSession) + "reconstruct:\n  stereo: {block_size: 4}\n");
  EXPECT_NE(e3.find("/s/session.yaml:9: reconstruct:"), std::string::npos) << e3;
  EXPECT_NE(e3.find("block_size"), std::string::npos) << e3;
}

TEST(RunConfig, AnimateEvaluateAnimateAndExportSections) {
  const RunConfig d = ParseRunConfig("/s/session.yaml", kSession);
  EXPECT_EQ(d.animate.k, AnimateOptions{}.k);
  EXPECT_EQ(d.evaluate_animate.percents, AnimateEvaluationOptions{}.percents);  // the full table
  EXPECT_EQ(d.evaluate_animate.strategies, AnimateEvaluationOptions{}.strategies);
  EXPECT_EQ(d.export_.formats, "c3d,pc2,glb");
  const RunConfig c = ParseRunConfig(
      "/s/session.yaml", std::string(kSession) +
                             "animate: {k: 6, holdout_every: 0}\n"
                             "evaluate_animate:\n"
                             "  percents: [0.5, 1, 2, 5]\n"
                             "  strategies:\n"
                             "    - fps\n"
                             "    - deim\n"
                             "  rbf: {support: 3}\n"
                             "export: {formats: \"pc2,obj\", sequence: animate, glb: {up: -y}}\n");
  EXPECT_EQ(c.animate.k, 6);
  EXPECT_EQ(c.animate.holdout_every, 0);
  EXPECT_EQ(c.evaluate_animate.percents, (std::vector<double>{0.5, 1, 2, 5}));
  EXPECT_EQ(c.evaluate_animate.strategies, (std::vector<std::string>{"fps", "deim"}));
  EXPECT_EQ(c.evaluate_animate.rbf.support, 3.0);
  EXPECT_EQ(c.export_.formats, "pc2,obj");
  EXPECT_EQ(c.export_.sequence, "animate");
  EXPECT_EQ(c.export_.glb.up, "-y");
  const std::string e = ErrorOf(std::string(kSession) + "animate:\n  kk: 3\n");
  EXPECT_NE(e.find("/s/session.yaml:10: animate.kk: unknown key"), std::string::npos) << e;
  const std::string e2 =
      ErrorOf(std::string(kSession) + "evaluate_animate:\n  percents: [2, 500]\n");
  EXPECT_NE(e2.find(":10: evaluate_animate.percents[1]: must be > 0 and <= 100, got 500"),
            std::string::npos)
      << e2;
  const std::string e3 = ErrorOf(std::string(kSession) + "evaluate_animate:\n  percents: 2\n");
  EXPECT_NE(e3.find("evaluate_animate.percents: expected a list"), std::string::npos) << e3;
  // What only Check() knows: a strategy name, an export format, holdout_every = 1.
  const std::string e4 =
      ErrorOf(std::string(kSession) + "evaluate_animate:\n  strategies: [magic]\n");
  EXPECT_NE(e4.find(":9: evaluate_animate:"), std::string::npos) << e4;
  EXPECT_NE(e4.find("unknown strategy 'magic'"), std::string::npos) << e4;
  const std::string e5 = ErrorOf(std::string(kSession) + "export:\n  formats: c3d,fbx\n");
  EXPECT_NE(e5.find("unknown export format 'fbx'"), std::string::npos) << e5;
  const std::string e6 = ErrorOf(std::string(kSession) + "animate:\n  holdout_every: 1\n");
  EXPECT_NE(e6.find("holdout_every must be 0"), std::string::npos) << e6;
}

TEST(RunConfig, EveryKeyIsPrintedWithItsCommentAndReadsBack) {
  const std::string yaml = RunConfigYaml(RunConfig{}, true);
  std::set<std::string> names;
  for (const RunConfigKey& k : RunConfigKeys()) {
    EXPECT_FALSE(k.comment.empty()) << k.section << "." << k.key;
    EXPECT_TRUE(names.insert(k.section + "." + k.key).second) << "twice: " << k.key;
    EXPECT_NE(yaml.find("# " + k.comment), std::string::npos) << k.key;
  }
  EXPECT_GT(names.size(), 100u);
  // The printed defaults are a valid config giving the defaults again.
  const RunConfig back = ParseRunConfig("defaults.yaml", std::string(kSession) + yaml);
  EXPECT_EQ(RunConfigYaml(back, false), RunConfigYaml(RunConfig{}, false));
}

// One description per option: the range the reader enforces is the one the stage's own Check()
// enforces (they once disagreed: the config accepted 0 for select.range_of_motion.
// min_edge_frequency, which RangeOfMotionOptions::Check() refuses). For every number key with a
// bound, a value just outside it is refused by both, naming the key.
TEST(RunConfig, EveryRangeIsTheOneTheStageChecks) {
  int probed = 0;
  for (const OptionField& f : RunConfigTable().fields()) {
    if (f.type != OptionType::kInt && f.type != OptionType::kUInt32 &&
        f.type != OptionType::kDouble) {
      continue;
    }
    const std::string section = f.key.substr(0, f.key.find('.'));
    for (const bool low : {true, false}) {
      const double bound = low ? f.range.lo : f.range.hi;
      if (!std::isfinite(bound)) continue;
      const bool integer = f.type != OptionType::kDouble;
      const bool open = low ? f.range.lo_open : f.range.hi_open;
      const double step = integer ? 1.0 : std::max(1e-6, std::abs(bound) * 1e-6);
      const double outside = open ? bound : (low ? bound - step : bound + step);
      if (f.type == OptionType::kUInt32 && outside < 0) continue;  // not representable
      if (f.type == OptionType::kUInt32 && outside > 4294967295.0) continue;
      SCOPED_TRACE(f.key + " = " + FormatNumber(outside));
      RunConfig c;
      void* p = f.address(&c);
      if (f.type == OptionType::kInt) *static_cast<int*>(p) = static_cast<int>(outside);
      if (f.type == OptionType::kUInt32) *static_cast<uint32_t*>(p) = static_cast<uint32_t>(outside);
      if (f.type == OptionType::kDouble) *static_cast<double*>(p) = outside;
      EXPECT_THROW(CheckRunConfigSection(c, section), InvalidInput);
      // The same value in session.yaml, as nested maps.
      std::string yaml = std::string(kSession), indent;
      std::string rest = f.key;
      for (size_t dot; (dot = rest.find('.')) != std::string::npos; rest.erase(0, dot + 1)) {
        yaml += indent + rest.substr(0, dot) + ":\n";
        indent += "  ";
      }
      yaml += indent + rest + ": " + OptionValueText(f, &c) + "\n";
      const std::string e = ErrorOf(yaml);
      EXPECT_NE(e.find(f.key), std::string::npos) << e;
      ++probed;
    }
  }
  EXPECT_GT(probed, 200);
}

TEST(RunConfig, ResolvedSessionKeepsTheSessionBlocksAndReadsBack) {
  const std::string text = std::string(kSession) +
                           "select:\n  selection: {num_points: 77}\n"
                           "ground_truth: gt\n";
  const RunConfig c = ParseRunConfig("/s/session.yaml", text);
  const std::string resolved = ResolvedSessionYaml(text, c);
  EXPECT_EQ(resolved.rfind(kSession, 0), 0u) << resolved;  // byte for byte, at the top
  EXPECT_NE(resolved.find("ground_truth: gt\n"), std::string::npos);
  EXPECT_NE(resolved.find("    num_points: 77"), std::string::npos) << resolved;
  const RunConfig back = ParseRunConfig("/s/session.yaml", resolved);
  EXPECT_EQ(RunConfigYaml(back, false), RunConfigYaml(c, false));
  // Resolving again changes nothing (so session.yaml is not rewritten on every run).
  EXPECT_EQ(ResolvedSessionYaml(resolved, back), resolved);
  // The session blocks' canonical form ignores the stage sections.
  EXPECT_EQ(SessionBlocksCanonical("a", text), SessionBlocksCanonical("a", resolved));
}

}  // namespace
}  // namespace facecap
