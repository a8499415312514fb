// The `facecap export SESSION` stage: the tracked (or animated) mesh sequence and its feature
// points in the formats animation tools read.
//
// Inputs (defaults inside SESSION):
//   sequence         reconstruct/sequence.ply + reconstruct/sequence.pc2 (the tracked mesh, mm)
//   feature points   select/feature_points.json (needed for c3d)
//   frame rate       --fps, else session.yaml's session.frames_per_second, else the PC2's
//                    sample rate (the reconstruction writes the session's rate there)
// Output, SESSION/export/ (or --out), written as a whole (StagingFolder: a failed export leaves
// the folder as it was; a successful one replaces it):
//   feature_points.c3d   c3d: the feature points' trajectories, mm (export/c3d.h)
//   sequence.ply + .pc2  pc2: the topology and every frame (Blender's Mesh Cache, 3ds Max)
//   sequence.glb         glb: mesh + morph-target animation, metres (export/gltf_export.h)
//   obj/frame_NNNN.obj   obj: one mesh per frame (ply: ply/frame_NNNN.ply)
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/option_table.h"
#include "export/gltf_export.h"

namespace facecap {

// "c3d,pc2,glb" -> {"c3d", "pc2", "glb"}; throws InvalidInput for an unknown or repeated format
// (known: c3d, pc2, glb, obj, ply) or an empty list.
std::vector<std::string> ParseExportFormats(const std::string& text);

// What the stage reads and where it writes (`facecap export`'s arguments; facecap run: the
// session's defaults).
struct ExportInputs {
  std::string session;         // the session folder
  std::string out_dir;         // empty: SESSION/export
  bool force = false;          // write into an out_dir with other files, beside them
  std::string sequence;        // empty: the session's (ExportOptions::sequence)
  std::string cache;           // empty: the session sequence's PC2 with the default sequence,
                               // none with a given one
  std::string feature_points;  // empty: SESSION/select/feature_points.json
  std::optional<double> frames_per_second;
  // Millimetres per sequence unit; default: feature_points.json's mm_per_unit (with c3d), else 1.
  std::optional<double> mm_per_unit;
  void Check() const;  // throws InvalidInput
};

// How the stage exports: session.yaml's export: section and `facecap export`'s flags.
struct ExportOptions {
  // Comma-separated: c3d, pc2, glb, obj, ply (ParseExportFormats).
  std::string formats = "c3d,pc2,glb";
  // The session's sequence when the inputs name none: "reconstruct" (reconstruct/, the tracked
  // one) or "animate" (animate/'s reconstruction from the feature points).
  std::string sequence = "reconstruct";
  // A feature point whose recorded position is farther than this from its vertex in every frame
  // means the points belong to another mesh (mm).
  double max_point_offset_mm = 1.0;
  GlbOptions glb;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<ExportOptions>& Describe();
};

struct ExportResult {
  std::string out_dir;
  std::vector<std::pair<std::string, size_t>> files;  // name inside out_dir, bytes
  int num_frames = 0;
  int num_vertices = 0;
  int num_points = 0;  // feature points (c3d)
  double frames_per_second = 0;
  std::string rate_source;  // "--fps", "session.yaml", "sequence.pc2"
  float start_frame = 0;    // the PC2 header's start frame, kept in the exported PC2
  GlbStats glb;
  std::string ToText() const;
};

// Reads the inputs, checks them, writes every requested format into out_dir. Nothing is written
// unless everything succeeded. Throws IoError (missing inputs), InvalidInput (formats, options,
// bad files) or TopologyError (feature points of another mesh, frames of other connectivity).
ExportResult RunExport(const ExportInputs& inputs, const ExportOptions& options);

}  // namespace facecap
