#include <cstdio>

#include "app/cli_common.h"
#include "app/commands.h"
#include "export/export_stage.h"

namespace facecap {

int RunExportCommand(int argc, char** argv) {
  CLI::App app(
      "Export a session's tracked mesh sequence and feature points: C3D (feature-point "
      "trajectories, mm), PC2 (+ topology PLY), glTF binary (mesh + morph-target "
      "animation, metres), OBJ/PLY per frame. See docs/export.md.",
      "export");
  ExportInputs inputs;
  ExportOptions options;
  double fps = 0, mm_per_unit = 0;
  bool quiet = false, verbose = false;
  app.add_option("session", inputs.session, "The session folder")->required();
  app.add_option("--format", options.formats, "Comma-separated: c3d, pc2, glb, obj, ply")->required();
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
  app.add_option("--glb-frame-stride", options.glb.frame_stride,
                 "Every k-th frame (and the last) becomes a glTF morph target")
      ->capture_default_str();
  app.add_option("--glb-sparse-epsilon-mm", options.glb.sparse_epsilon_mm,
                 "Displacements shorter than this are dropped (sparse accessors); 0 is lossless")
      ->capture_default_str();
  app.add_option("--glb-up", options.glb.up,
                 "World axis that is up: +y (face frame), -y (OpenCV camera frame) or +z")
      ->capture_default_str();
  app.add_option("--glb-interpolation", options.glb.interpolation, "linear or step")
      ->capture_default_str();
  app.add_option("--max-point-offset-mm", options.max_point_offset_mm,
                 "Largest distance of a feature point's recorded position from its vertex")
      ->capture_default_str();
  AddForceFlag(app, &inputs.force);
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);
  // Writing SESSION/export is a write to the session; --out elsewhere only reads it.
  const SessionLock lock(
      inputs.session, inputs.out_dir.empty() ? SessionAccess::kWrite : SessionAccess::kRead, "export");

  if (fps_option->count() > 0) inputs.frames_per_second = fps;
  if (scale->count() > 0) inputs.mm_per_unit = mm_per_unit;
  const ExportResult result = RunExport(inputs, options);
  std::printf("%s", result.ToText().c_str());
  return 0;
}

}  // namespace facecap
