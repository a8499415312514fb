// `facecap reconstruct SESSION`: the reference frame's mesh from dense stereo (COLMAP fusion and
// Poisson), tracked through the session into one topology (reconstruct/reconstruct_stage.h).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "reconstruct/reconstruct_stage.h"

namespace facecap {

int RunReconstructCommand(int argc, char** argv) {
  CLI::App app("From a captured session (SESSION/capture/ from `facecap capture`) to one tracked "
               "mesh sequence: COLMAP rig check, dense stereo of the reference frame, COLMAP "
               "fusion and Poisson meshing, cleanup, tracking through every frame. Writes "
               "SESSION/reconstruct/ (reference.ply, sequence.ply + .pc2, reconstruct.json, "
               "overlay.png, colmap/).",
               "reconstruct");
  std::string session;
  ReconstructOptions options;
  bool no_rig_check = false, quiet = false, verbose = false;
  std::string flow = "fine";
  app.add_option("SESSION", session, "Session folder or its session.yaml")->required();
  app.add_option("--first", options.first_frame,
                 "First synchronized frame (the reference); -1 = session.yaml's frames.first")
      ->capture_default_str();
  app.add_option("--frames", options.frame_count,
                 "Frames to reconstruct; -1 = session.yaml's frames.count")
      ->capture_default_str();
  app.add_option("--vertices", options.cleanup.target_vertices,
                 "Vertex count of the reference mesh (0 = as Poisson and the trimming leave it)")
      ->capture_default_str();
  app.add_flag("--no-rig-check", no_rig_check,
               "Skip COLMAP's check of the rig against the footage (the depth range then comes "
               "from --min-depth/--max-depth)");
  app.add_option("--min-depth", options.stereo.min_depth_mm,
                 "Nearest depth of the face, mm (without the rig check)")
      ->capture_default_str();
  app.add_option("--max-depth", options.stereo.max_depth_mm,
                 "Farthest depth of the face, mm (without the rig check)")
      ->capture_default_str();
  app.add_option("--flow", flow, "Optical flow: fine (full resolution) or medium (faster)")
      ->capture_default_str()
      ->check(CLI::IsMember({"fine", "medium"}));
  app.add_option("--poisson-depth", options.poisson.depth, "Octree depth of Poisson meshing")
      ->capture_default_str();
  app.add_option("--colmap", options.rig_check.run.executable, "The COLMAP program")
      ->capture_default_str();
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  options.check_rig = !no_rig_check;
  options.fusion.run = options.rig_check.run;
  options.poisson.run = options.rig_check.run;
  options.tracking.flow_preset = flow == "medium" ? FlowPreset::kMedium : FlowPreset::kFine;
  const ReconstructResult result = RunReconstructStage(session, options);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/ (reference.ply, sequence.ply, sequence.pc2, reconstruct.json, "
              "overlay.png)\n",
              result.output_folder.c_str());
  return 0;
}

}  // namespace facecap
