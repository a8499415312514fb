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
  std::string flow = "fine";
  app.add_option("SESSION", session, "Session folder or its session.yaml")->required();
  flags.Add(app, "--first", [](O& o) -> auto& { return o.first_frame; },
            "First synchronized frame (the reference); -1 = session.yaml's frames.first");
  flags.Add(app, "--frames", [](O& o) -> auto& { return o.frame_count; },
            "Frames to reconstruct; -1 = session.yaml's frames.count");
  flags.Add(app, "--vertices", [](O& o) -> auto& { return o.cleanup.target_vertices; },
            "Vertex count of the reference mesh (0 = as Poisson and the trimming leave it)");
  flags.OnGiven(app.add_flag("--no-rig-check", no_rig_check,
                             "Skip COLMAP's check of the rig against the footage (the depth "
                             "range then comes from --min-depth/--max-depth)"),
                [](O& o) { o.check_rig = false; });
  flags.Add(app, "--min-depth", [](O& o) -> auto& { return o.stereo.min_depth_mm; },
            "Nearest depth of the face, mm (without the rig check)");
  flags.Add(app, "--max-depth", [](O& o) -> auto& { return o.stereo.max_depth_mm; },
            "Farthest depth of the face, mm (without the rig check)");
  CLI::Option* flow_option =
      app.add_option("--flow", flow, "Optical flow: fine (full resolution) or medium (faster)")
          ->capture_default_str()
          ->check(CLI::IsMember({"fine", "medium"}));
  flags.OnGiven(flow_option, [&flow](O& o) {
    o.tracking.flow_preset = flow == "medium" ? FlowPreset::kMedium : FlowPreset::kFine;
  });
  flags.Add(app, "--poisson-depth", [](O& o) -> auto& { return o.poisson.depth; },
            "Octree depth of Poisson meshing");
  flags.Add(app, "--colmap", [](O& o) -> auto& { return o.rig_check.run.executable; },
            "The COLMAP program");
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
