#include <cstdio>

#include "animate/retarget.h"
#include "app/cli_common.h"
#include "app/commands.h"
#include "pipeline/stage_options.h"

namespace facecap {

int RunRetargetCommand(int argc, char** argv) {
  CLI::App app(
      "Carry a session's performance over to another face (other proportions, any topology) "
      "through the anthropometric landmarks: landmark warp and projection, the feature points' "
      "motion in the target's local frames scaled per region, the target's dense motion by RBF. "
      "Writes target.ply, target.pc2, target.glb, retarget.json and feature_points.json. See "
      "docs/retarget.md.",
      "retarget");
  RetargetJob job;
  StageFlags<RetargetOptions> retarget_flags;
  StageFlags<GlbOptions> glb_flags;
  double mm_per_unit = 0, fps = 0;
  bool quiet = false, verbose = false;
  app.add_option("--source", job.source, "The source session folder")->required();
  app.add_option("--target", job.target, "The target face mesh (.ply/.obj), any topology")
      ->required();
  app.add_option("--target-landmarks", job.target_landmarks,
                 "landmarks.json of the target (default: found on the mesh alone: the inner eye "
                 "corners and the nose tip)");
  app.add_option("--out", job.out_dir, "Output folder (written as a whole)")->required();
  app.add_option("--sequence", job.sequence,
                 "Source sequence instead of SESSION/reconstruct/sequence.ply (e.g. "
                 "SESSION/ground_truth/sequence.ply)");
  app.add_option("--pc2", job.cache, "PC2 with the frames of --sequence");
  app.add_option("--source-landmarks", job.source_landmarks,
                 "Source landmarks.json (default: SESSION/landmarks/landmarks.json)");
  app.add_option("--feature-points", job.feature_points,
                 "Source feature_points.json (default: SESSION/select/feature_points.json)");
  auto* units = app.add_option("--target-mm-per-unit", mm_per_unit,
                               "Millimetres per target mesh unit, for the mesh-only landmarks "
                               "(default: from the anthropometric intercanthal width)");
  auto* fps_option =
      app.add_option("--fps", fps, "Frame rate of the .glb (default: the source sequence's)");
  bool no_icp = false, no_cut = false;
  app.add_flag("--no-icp", no_icp,
               "Project the landmark warp onto the target without the non-rigid ICP refinement");
  app.add_flag("--no-cut", no_cut,
               "Interpolate the target's motion across the lips and lids (no geodesic cut)");
  retarget_flags.Add(app, "--rbf-support", "rbf.support");
  glb_flags.Add(app, "--glb-frame-stride", "frame_stride");
  AddForceFlag(app, &job.force);
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  const SessionLock lock(job.source, SessionAccess::kRead, "retarget");

  job.options = retarget_flags.Defaults();
  job.glb = glb_flags.Defaults();
  if (no_icp) job.options.nonrigid_icp = false;
  if (no_cut) job.options.cut = false;
  if (units->count() > 0) job.target_mm_per_unit = mm_per_unit;
  if (fps_option->count() > 0) job.frames_per_second = fps;
  const RetargetResult result = RunRetarget(job);
  std::printf("%s", result.ToText().c_str());
  std::printf("retarget: %s\n", job.out_dir.c_str());
  return 0;
}

}  // namespace facecap
