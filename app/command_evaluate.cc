// `facecap evaluate STAGE SESSION`: measure a stage's output against a synthetic session's ground
// truth. Subcommands, one per evaluated stage: `reconstruct` (reconstruct/evaluate_reconstruct.h);
// `animate` (animate/evaluate_animate.h).
#include <cstdio>
#include <string>

#include "animate/evaluate_animate.h"
#include "app/cli_common.h"
#include "app/commands.h"
#include "core/session_layout.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/stage_options.h"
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
      "SESSION/evaluation/reconstruct/ (evaluation.json, geometry_error.png, "
      "vertex_errors.json). " +
          StageOptionsHelp("evaluate"));
  reconstruct->fallthrough();  // --quiet / --verbose after the subcommand too
  using O = ReconstructEvaluationOptions;
  std::string session, out_dir;
  StageFlags<O> flags;
  reconstruct->add_option("SESSION", session, "Session folder (with ground_truth/)")->required();
  reconstruct->add_option("--out", out_dir,
                          "Output folder (default SESSION/evaluation/reconstruct)");
  bool force = false, animate_force = false;
  AddForceFlag(*reconstruct, &force);
  flags.Add(*reconstruct, "--coverage-mm", "coverage_distance_mm");
  flags.Add(*reconstruct, "--colour-limit-mm", "colour_limit_mm");

  CLI::App* animate = app.add_subcommand(
      "animate",
      "Dense motion from feature points, per selection strategy and N: trained influence "
      "weights and training-free RBF, on the held-out speech-like take; writes "
      "SESSION/evaluation/animate/ (evaluation.json, error_vs_n.png)");
  animate->fallthrough();
  std::string animate_session, animate_out;
  AnimateEvaluationOptions animate_options;
  animate->add_option("SESSION", animate_session, "Session folder (with ground_truth/heldout/)")
      ->required();
  animate->add_option("--out", animate_out, "Output folder (default SESSION/evaluation/animate)");
  AddForceFlag(*animate, &animate_force);
  animate->add_option("--percents", animate_options.percents, "N as % of the vertices")
      ->capture_default_str();
  animate->add_option("--strategies", animate_options.strategies,
                      "paper-area, paper-motion, rom-greedy, fps, random, deim")
      ->capture_default_str();
  animate->add_option("--greedy-base", animate_options.greedy.base_fraction,
                      "rom-greedy: share of N placed as farthest points first")
      ->capture_default_str();
  animate->add_option("--greedy-growth", animate_options.greedy.growth,
                      "rom-greedy: each round grows the layout by at most this factor")
      ->capture_default_str();
  animate->add_option("--greedy-spacing", animate_options.greedy.spacing,
                      "rom-greedy: points of one round at least this many mean spacings apart")
      ->capture_default_str();
  animate->add_option("--greedy-frames", animate_options.greedy.max_frames,
                      "rom-greedy: training frames its residual is measured on, at most")
      ->capture_default_str();
  animate->add_option("--noise-mm", animate_options.noise_mm,
                      "Gaussian noise on the training positions (sigma per axis)")
      ->capture_default_str();
  animate->add_option("--seed", animate_options.seed, "Seed of the noise and random strategy")
      ->capture_default_str();
  animate->add_option("--rom-test-every", animate_options.rom_test_every,
                      "Hold out every r-th range-of-motion frame (0 = none)")
      ->capture_default_str();
  animate->add_option("--k", animate_options.animate.k, "Feature points per vertex")
      ->capture_default_str();
  animate->add_option("--regularization", animate_options.animate.regularization,
                      "Relative ridge term of the weights")
      ->capture_default_str();
  animate->add_option("--rbf-support", animate_options.rbf.support,
                      "RBF support radius, in mean point spacings")
      ->capture_default_str();
  std::string rbf_kernel = RbfKernelName(animate_options.rbf.kernel);
  animate->add_option("--rbf-kernel", rbf_kernel,
                      "Training-free interpolant: biharmonic, wendland-euclidean, "
                      "wendland-geodesic")
      ->capture_default_str();
  bool cut = false;
  animate->add_flag("--cut", cut,
                    "Geodesics do not cross the closed mouth and eyes (cut along the lip and lid "
                    "lines; default: not cut)");
  animate->add_option("--mouth-radius-mm", animate_options.mouth_radius_mm,
                      "Mouth region: within this of a mouth corner")
      ->capture_default_str();
  animate->add_option("--eye-radius-mm", animate_options.eye_radius_mm,
                      "Eye region: within this of an eye corner")
      ->capture_default_str();
  bool clean_selection = false;
  animate->add_flag("--clean-selection", clean_selection,
                    "Select on the noise-free training frames (default: the noisy ones)");

  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  if (reconstruct->parsed()) {
    // session.yaml's evaluate: section (checked as facecap run checks it), then the flags.
    const SessionLock lock(SessionFolderArg(session),
                           out_dir.empty() ? SessionAccess::kWrite : SessionAccess::kRead,
                           "evaluate");
    O options = OpenRunSession(session).config.evaluate;
    flags.Apply(&options);
    const ReconstructEvaluation result = RunReconstructEvaluation(session, options, out_dir, force);
    std::printf("%s", result.ToText().c_str());
    std::string written = out_dir.empty()
                              ? SessionPath(result.session, SessionFolder::kEvaluateReconstruct)
                              : out_dir;
    while (written.size() > 1 && written.back() == '/') written.pop_back();
    std::printf("wrote %s/ (evaluation.json, geometry_error.png, vertex_errors.json)\n",
                written.c_str());
  }
  if (animate->parsed()) {
    animate_options.noisy_selection = !clean_selection;
    animate_options.rbf.kernel = ParseRbfKernel(rbf_kernel);
    if (cut) animate_options.cut.mouth = animate_options.cut.eyes = true;
    const SessionLock lock(animate_session,
                           animate_out.empty() ? SessionAccess::kWrite : SessionAccess::kRead,
                           "evaluate");
    const AnimateEvaluation result =
        RunAnimateEvaluation(animate_session, animate_options, animate_out, animate_force);
    std::printf("%s", result.ToText().c_str());
    std::printf("wrote %s/ (evaluation.json, error_vs_n.png)\n",
                animate_out.empty()
                    ? (SessionPath(result.session, SessionFolder::kEvaluateAnimate)).c_str()
                    : animate_out.c_str());
  }
  return 0;
}

}  // namespace facecap
