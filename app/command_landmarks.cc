// `facecap landmarks SESSION` and `facecap landmarks --mesh M.ply --out L.json`: the inner eye
// corners (and other anthropometric landmarks) and the scale (landmarks/landmarks_stage.h).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "landmarks/landmarks_stage.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/stage_options.h"

namespace facecap {

int RunLandmarksCommand(int argc, char** argv) {
  CLI::App app(
      "Find the inner eye corners (endocanthion left/right), outer eye corners, nose tip, mouth "
      "corners, lips' and lids' middles and the scale. With SESSION: dlib's 68-point model in every camera on a few frames, "
      "triangulated and snapped onto SESSION/reconstruct/sequence.ply/.pc2; writes "
      "SESSION/landmarks/ (landmarks.json, landmarks.png, report.json). With --mesh: from the "
      "mesh's shape alone (any pose and scale); writes --out. With SESSION: " +
          StageOptionsHelp("landmarks"),
      "landmarks");
  using O = LandmarksStageOptions;
  std::string session, mesh, out, units;
  StageFlags<O> flags;
  double mm_per_unit = 0;
  bool quiet = false, verbose = false;
  app.add_option("SESSION", session, "Session folder (or its session.yaml)");
  app.add_option("--mesh", mesh, "A face mesh (PLY or OBJ): the mesh-only path");
  app.add_option("--out", out, "landmarks.json to write (with --mesh)");
  app.add_option("--units", units,
                 "Unit of the --mesh coordinates when known: mm, cm, m (the width is then "
                 "measured); default: unknown, mm_per_unit from the width");
  app.add_option("--mm-per-unit", mm_per_unit, "Millimetres per mesh unit when known (--mesh)");
  flags.Add(app, "--population", "population");
  flags.Add(app, "--anthropometry", "anthropometry_path");
  flags.Add(app, "--frames", "frames");
  flags.Add(app, "--upsample", "detector.upsample");
  flags.Add(app, "--max-residual-px", "multiview.triangulation.max_residual_px");
  flags.Add(app, "--max-deviation-mm", "multiview.max_frame_deviation_mm");
  flags.Add(app, "--max-view-bias-px", "multiview.max_view_bias_px");
  flags.Add(app, "--surface-fit", "multiview.fit_on_surface");
  flags.Add(app, "--max-surface-distance-mm", "multiview.max_surface_distance_mm");
  flags.Add(app, "--max-rig-distance-mm", "multiview.max_rig_distance_mm");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  if (session.empty() == mesh.empty()) {
    std::fprintf(stderr,
                 "facecap landmarks: error: give either SESSION or --mesh M.ply --out "
                 "L.json (see --help)\n");
    return 2;
  }
  if (!mesh.empty()) {
    if (out.empty()) {
      std::fprintf(stderr, "facecap landmarks: error: --mesh needs --out L.json\n");
      return 2;
    }
    MeshLandmarksJob job;
    job.mesh_path = mesh;
    job.out_path = out;
    const O given = flags.Defaults();
    job.population = given.population;
    job.anthropometry_path = given.anthropometry_path;
    if (!units.empty()) {
      if (units == "mm")
        job.mm_per_unit = 1.0;
      else if (units == "cm")
        job.mm_per_unit = 10.0;
      else if (units == "m")
        job.mm_per_unit = 1000.0;
      else
        throw InvalidInput("--units '" + units + "': give mm, cm or m");
    }
    if (mm_per_unit != 0) {
      if (job.mm_per_unit) throw InvalidInput("give --units or --mm-per-unit, not both");
      if (!(mm_per_unit > 0)) throw InvalidInput("--mm-per-unit must be positive");
      job.mm_per_unit = mm_per_unit;
    }
    const MeshLandmarksSummary summary = RunMeshLandmarksJob(job);
    if (!quiet) std::printf("%s", summary.ToText().c_str());
    std::printf("wrote %s\n", out.c_str());
    return 0;
  }
  if (!out.empty() || !units.empty() || mm_per_unit != 0) {
    std::fprintf(stderr,
                 "facecap landmarks: error: --out, --units and --mm-per-unit go with "
                 "--mesh (a session writes SESSION/landmarks/, in the rig's mm)\n");
    return 2;
  }
  const SessionLock lock(SessionFolderArg(session), SessionAccess::kWrite, "landmarks");
  // session.yaml's landmarks: section (checked as facecap run checks it), then the flags.
  O options = OpenRunSession(session).config.landmarks;
  flags.Apply(&options);
  const LandmarksStageResult result = RunLandmarksStage(session, options);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/ (landmarks.json, landmarks.png, report.json)\n", result.out_dir.c_str());
  return 0;
}

}  // namespace facecap
