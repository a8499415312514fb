// `facecap reconstruct SESSION`: the reference frame's mesh from dense stereo (COLMAP fusion and
// Poisson), tracked through the session into one topology (reconstruct/reconstruct_stage.h).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/stage_options.h"
#include "reconstruct/reconstruct_stage.h"

namespace facecap {

int RunReconstructCommand(int argc, char** argv) {
  CLI::App app("From a captured session (SESSION/capture/ from `facecap capture`) to one tracked "
               "mesh sequence: COLMAP rig check, dense stereo of the reference frame, COLMAP "
               "fusion and Poisson meshing, cleanup, tracking through every frame. Writes "
               "SESSION/reconstruct/ (reference.ply, sequence.ply + .pc2, reconstruct.json, "
               "overlay.png, colmap/). " +
                   StageOptionsHelp("reconstruct"),
               "reconstruct");
  using O = ReconstructOptions;
  std::string session;
  StageFlags<O> flags;
  bool no_rig_check = false, quiet = false, verbose = false;
  app.add_option("SESSION", session, "Session folder or its session.yaml")->required();
  flags.Add(app, "--first", "first_frame");
  flags.Add(app, "--frames", "frame_count");
  flags.Add(app, "--vertices", "cleanup.target_vertices");
  flags.OnGiven(app.add_flag("--no-rig-check", no_rig_check,
                             "Skip COLMAP's check of the rig against the footage (the depth "
                             "range then comes from --min-depth/--max-depth)"),
                [](O& o) { o.check_rig = false; });
  flags.Add(app, "--min-depth", "stereo.min_depth_mm");
  flags.Add(app, "--max-depth", "stereo.max_depth_mm");
  flags.Add(app, "--flow", "tracking.flow_preset");
  flags.Add(app, "--poisson-depth", "poisson.depth");
  flags.Add(app, "--colmap", "rig_check.run.executable");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  const SessionLock lock(SessionFolderArg(session), SessionAccess::kWrite, "reconstruct");
  ApplyLogFlags(quiet, verbose);
  // session.yaml's reconstruct: section (checked as facecap run checks it), then the flags.
  ReconstructOptions options = OpenRunSession(session).config.reconstruct;
  flags.Apply(&options);
  // One COLMAP program for every step (as facecap run).
  options.fusion.run.executable = options.rig_check.run.executable;
  options.poisson.run.executable = options.rig_check.run.executable;
  const ReconstructResult result = RunReconstructStage(session, options);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/ (reference.ply, sequence.ply, sequence.pc2, reconstruct.json, "
              "overlay.png)\n",
              result.output_folder.c_str());
  return 0;
}

}  // namespace facecap
