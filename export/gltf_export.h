// glTF 2.0 binary (.glb) of a mesh sequence, through tinygltf: the topology (positions and
// triangle indices only: no normals or texture coordinates, so that importers such as Blender's
// keep one vertex per mesh vertex, in facecap's order) and its motion as morph targets, one per
// exported frame, driven by a "weights" animation whose key i is the one-hot weight vector of
// frame i (frame 0 is the base mesh: all weights zero). With LINEAR interpolation the playback
// between two keys is exactly the linear blend of the two frames.
//
// Units: glTF is in metres; positions are multiplied by `metres_per_unit` (0.001 for facecap's
// millimetres). The orientation is put on the node (a rotation), the vertex data stay in the
// sequence's world frame: glTF's +y is up and +z the front of the asset.
//
// Size: a dense target holds 12 bytes per vertex, so 20 k vertices x 60 frames are 14 MB. Two
// options reduce it: `frame_stride` (every k-th frame becomes a target, the in-between frames are
// played as linear blends) and `sparse_epsilon_mm` (displacements shorter than this are dropped;
// a target that keeps fewer than 3/4 of its vertices is written as a sparse accessor, 16 bytes
// per kept vertex; 0 keeps everything that moves at all, which is lossless).
#pragma once

#include <cstddef>
#include <string>

#include "core/option_table.h"
#include "core/sequence.h"

namespace facecap {

struct GlbOptions {
  // Every frame_stride-th frame (and the last) becomes a morph target and a key.
  int frame_stride = 1;
  // Displacements from frame 0 shorter than this (in the sequence's units times mm_per_unit,
  // i.e. mm) are stored as zero; 0 is lossless.
  double sparse_epsilon_mm = 0.0;
  // The world axis that points up: "+y" (the synthetic rig's face frame: +y up, +z out of the
  // face, as glTF), "-y" (a camera frame of OpenCV: y down, z into the scene; the node is turned
  // 180 degrees about x) or "+z" (z up, -y front, as Blender).
  std::string up = "+y";
  // "linear" (smooth blends between keys) or "step" (each frame held until the next key).
  std::string interpolation = "linear";
  void Check() const;  // throws InvalidInput naming the field
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<GlbOptions>& Describe();
};

struct GlbStats {
  int num_vertices = 0;
  int num_triangles = 0;
  int num_keys = 0;        // exported frames, frame 0 included
  int num_targets = 0;     // num_keys - 1
  int sparse_targets = 0;  // targets written as sparse accessors
  double duration_s = 0;   // time of the last key
  size_t file_bytes = 0;
};

// Writes the sequence as a .glb atomically. `mm_per_unit` converts the sequence's units to mm
// (1 for facecap's sequences); `frames_per_second` times the keys (frame i at i / fps).
// Throws InvalidInput (options, an empty sequence, a rate that is not positive) or IoError.
GlbStats WriteGlb(const std::string& path, const MeshSequence& sequence, double mm_per_unit,
                  double frames_per_second, const GlbOptions& options = {});

}  // namespace facecap
