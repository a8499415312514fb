// `facecap animate SESSION`: influence weights trained on the session's tracked take and the
// dense sequence from feature-point trajectories (animate/animate_stage.h).
#include <cstdio>
#include <filesystem>

#include "animate/animate_stage.h"
#include "app/cli_common.h"
#include "app/commands.h"
#include "core/session_layout.h"
#include "pipeline/run_config.h"
#include "pipeline/stage_options.h"

namespace facecap {

int RunAnimateCommand(int argc, char** argv) {
  CLI::App app(
      "Train influence weights on the session's tracked take (reconstruct/sequence.ply + .pc2) "
      "with its feature points (select/feature_points.json) and reconstruct every vertex of every "
      "frame from feature-point trajectories: the session's own (default), a C3D file's, or "
      "another capture's of the same topology. Writes SESSION/animate/ (weights.bin, "
      "animate.json, sequence.ply + .pc2). See docs/animate.md. " +
          StageOptionsHelp("animate"),
      "animate");
  AnimateJob job;
  StageFlags<AnimateStageOptions> flags;
  bool quiet = false, verbose = false;
  app.add_option("SESSION", job.session, "The session folder")->required();
  auto* c3d = app.add_option("--trajectories", job.trajectories,
                             "A C3D file whose markers are the feature points (as facecap export "
                             "names them), mm / cm / m");
  auto* sequence = app.add_option("--sequence", job.sequence,
                                  "Another capture of the same face in the tracked topology (a "
                                  "mesh, folder or glob of meshes)");
  app.add_option("--pc2", job.cache, "PC2 with the frames of --sequence")->needs(sequence);
  c3d->excludes(sequence);
  flags.Add(app, "--k", "k");
  flags.Add(app, "--regularization", "regularization");
  flags.Add(app, "--stable-fraction", "stable_fraction");
  flags.Add(app, "--holdout-every", "holdout_every");
  flags.Add(app, "--max-point-offset-mm", "max_point_offset_mm");
  app.add_option("--out", job.out_dir, "Output folder (default SESSION/animate)");
  AddForceFlag(app, &job.force);
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  // Writing SESSION/animate is a write to the session; --out elsewhere only reads it.
  const SessionLock lock(
      job.session, job.out_dir.empty() ? SessionAccess::kWrite : SessionAccess::kRead, "animate");
  // session.yaml's animate: section when the session has a config (its stage sections checked
  // as facecap run checks them; animate needs none of the capture blocks), then the flags.
  if (std::filesystem::is_regular_file(SessionPath(job.session, SessionFile::kSessionYaml))) {
    job.options = LoadRunConfig(SessionPath(job.session, SessionFile::kSessionYaml)).animate;
  }
  flags.Apply(&job.options);
  const AnimateResult result = RunAnimate(job);
  std::printf("%s", result.ToText().c_str());
  return 0;
}

}  // namespace facecap
