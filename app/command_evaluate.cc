// `facecap evaluate STAGE SESSION`: measure a stage's output against a synthetic session's ground
// truth. Subcommands, one per evaluated stage: `reconstruct` (reconstruct/evaluate_reconstruct.h);
// `animate` is to come (issue 8).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "reconstruct/evaluate_reconstruct.h"

namespace facecap {

int RunEvaluateCommand(int argc, char** argv) {
  CLI::App app(
      "Measure a stage's output against the ground truth of a synthetic session "
      "(facecap synth) and print the goal table. A goal that fails is reported, not an "
      "error: the exit code is non-zero only for bad input.",
      "evaluate");
  app.require_subcommand(1);
  bool quiet = false, verbose = false;
  AddLogFlags(app, &quiet, &verbose);

  CLI::App* reconstruct = app.add_subcommand(
      "reconstruct",
      "Calibration, sync, reference-frame geometry and coverage, tracked geometry and drift, "
      "timing of SESSION/capture and SESSION/reconstruct; writes "
      "SESSION/evaluation/reconstruct/ (evaluation.json, geometry_error.png)");
  reconstruct->fallthrough();  // --quiet / --verbose after the subcommand too
  std::string session, out_dir;
  ReconstructEvaluationOptions options;
  reconstruct->add_option("SESSION", session, "Session folder (with ground_truth/)")->required();
  reconstruct->add_option("--out", out_dir,
                          "Output folder (default SESSION/evaluation/reconstruct)");
  reconstruct
      ->add_option("--coverage-mm", options.coverage_distance_mm,
                   "A seen true point is covered within this distance of the reference "
                   "mesh")
      ->capture_default_str();
  reconstruct
      ->add_option("--colour-limit-mm", options.colour_limit_mm,
                   "Error at full colour in the picture (0 = the reference's p95)")
      ->capture_default_str();

  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  if (reconstruct->parsed()) {
    const ReconstructEvaluation result = RunReconstructEvaluation(session, options, out_dir);
    std::printf("%s", result.ToText().c_str());
    std::string written = out_dir.empty() ? result.session + "/evaluation/reconstruct" : out_dir;
    while (written.size() > 1 && written.back() == '/') written.pop_back();
    std::printf("wrote %s/ (evaluation.json, geometry_error.png)\n", written.c_str());
  }
  return 0;
}

}  // namespace facecap
