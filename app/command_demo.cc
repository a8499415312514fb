// The built-in demo: the default synthetic capture session (configs/synth/default.yaml: the
// canonical face through the range of motion, four cameras, a calibration take, ground truth),
// then the paper's feature-point selection on the session's ground-truth sequence. Once the
// reconstruction stages land, the demo runs them on the session's videos instead.
#include <cstdio>
#include <filesystem>

#include "app/cli_common.h"
#include "app/commands.h"
#include "capture/synth_session.h"
#include "core/error.h"
#include "select/select_stage.h"

namespace facecap {

int RunDemoCommand(int argc, char** argv) {
  CLI::App app("The built-in demo: render the default synthetic capture session (the canonical "
               "face through a range of motion, filmed by four calibrated cameras, with a "
               "calibration take and exact ground truth) into OUT/session, then select feature "
               "points on its ground-truth mesh sequence into OUT/select.",
               "demo");
  std::string out_dir = "demo";
  std::string config = std::string(FACECAP_SOURCE_DIR) + "/configs/synth/default.yaml";
  int points = 500;
  bool quiet = false, verbose = false;
  app.add_option("--out", out_dir, "Output folder (replaced if it holds an earlier demo)")
      ->capture_default_str();
  app.add_option("--config", config, "Synth config of the session")->capture_default_str();
  app.add_option("--points", points, "Feature points to select")->capture_default_str();
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  if (points < 1) throw InvalidInput("--points must be positive, got " + std::to_string(points));

  // The shipped default config holds the defaults of SynthOptions: a binary moved away from the
  // source tree runs the same session without it.
  const bool shipped = !app.get_option("--config")->count();
  const SynthOptions options = shipped && !std::filesystem::exists(config)
                                   ? SynthOptions()
                                   : LoadSynthConfig(config);
  std::filesystem::create_directories(out_dir);
  const std::string session = out_dir + "/session";
  const SynthSummary synth = RunSynthSession(options, session, /*overwrite=*/true);
  if (!quiet) std::printf("synthetic session:\n%s\n", synth.ToText().c_str());

  SelectJob select;
  select.sequence = session + "/ground_truth/sequence.ply";
  select.cache = session + "/ground_truth/sequence.pc2";
  select.landmarks = session + "/ground_truth/landmarks.json";
  select.selection.num_points = points;
  select.out_dir = out_dir + "/select";
  const SelectResult result = RunSelectJob(select);
  if (!quiet) {
    std::printf("selection on the %d-frame ground-truth sequence:\n%s", result.num_frames,
                result.ToText().c_str());
  }
  std::printf("wrote %s/ (session.yaml, videos/, ground_truth/) and %s/ (feature_points.json, "
              "segments.ply, curvature.ply, report.json, selection.png)\n",
              session.c_str(), select.out_dir.c_str());
  return 0;
}

}  // namespace facecap
