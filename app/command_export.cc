#include <cstdio>

#include "app/cli_common.h"
#include "app/commands.h"
#include "export/export_stage.h"
#include "pipeline/stage_options.h"

namespace facecap {

int RunExportCommand(int argc, char** argv) {
  CLI::App app(
      "Export a session's tracked mesh sequence and feature points: C3D (feature-point "
      "trajectories, mm), PC2 (+ topology PLY), glTF binary (mesh + morph-target "
      "animation, metres), OBJ/PLY per frame. See docs/export.md.",
      "export");
  ExportInputs inputs;
  StageFlags<ExportOptions> flags;
  double fps = 0, mm_per_unit = 0;
  bool quiet = false, verbose = false;
  app.add_option("session", inputs.session, "The session folder")->required();
  flags.Add(app, "--format", "formats")->required();
  app.add_option("--out", inputs.out_dir, "Output folder (default: SESSION/export)");
  app.add_option("--sequence", inputs.sequence,
                 "Another sequence: a mesh (.ply/.obj), a folder or glob of per-frame meshes "
                 "(default: SESSION/reconstruct/sequence.ply)");
  app.add_option("--pc2", inputs.cache,
                 "PC2 with the frames of --sequence "
                 "(default: SESSION/reconstruct/sequence.pc2 with the default sequence)");
  app.add_option("--feature-points", inputs.feature_points,
                 "feature_points.json (default: SESSION/select/feature_points.json)");
  auto* fps_option =
      app.add_option("--fps", fps, "Frame rate (default: session.yaml, else the PC2's rate)");
  auto* scale = app.add_option("--mm-per-unit", mm_per_unit,
                               "Millimetres per sequence unit (default: feature_points.json's, "
                               "else 1)");
  flags.Add(app, "--glb-frame-stride", "glb.frame_stride");
  flags.Add(app, "--glb-sparse-epsilon-mm", "glb.sparse_epsilon_mm");
  flags.Add(app, "--glb-up", "glb.up");
  flags.Add(app, "--glb-interpolation", "glb.interpolation");
  flags.Add(app, "--max-point-offset-mm", "max_point_offset_mm");
  AddForceFlag(app, &inputs.force);
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  // Writing SESSION/export is a write to the session; --out elsewhere only reads it.
  const SessionLock lock(
      inputs.session, inputs.out_dir.empty() ? SessionAccess::kWrite : SessionAccess::kRead, "export");

  if (fps_option->count() > 0) inputs.frames_per_second = fps;
  if (scale->count() > 0) inputs.mm_per_unit = mm_per_unit;
  const ExportResult result = RunExport(inputs, flags.Defaults());
  std::printf("%s", result.ToText().c_str());
  return 0;
}

}  // namespace facecap
