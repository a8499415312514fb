// Mesh sequences: one topology and float positions per frame (what tracking produces and what
// selection and animation consume), and PC2 point caches (Blender's Mesh Cache, 3ds Max).
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"

namespace facecap {

// A half-open frame range [begin, end); end < 0 means "to the last frame".
struct FrameRange {
  int begin = 0;
  int end = -1;
  // Parses "a:b", "a:" or ":b"; throws InvalidInput naming the text.
  static FrameRange Parse(const std::string& text);
};

class MeshSequence {
 public:
  MeshSequence() = default;
  // Frame 0 is taken from the topology's positions.
  explicit MeshSequence(Mesh topology);

  const Mesh& topology() const { return topology_; }
  int num_vertices() const { return static_cast<int>(topology_.n_vertices()); }
  int num_frames() const { return num_frames_; }
  float sample_rate() const { return sample_rate_; }
  void set_sample_rate(float rate) { sample_rate_ = rate; }

  // Positions of frame f, #V by 3 (a view into the sequence's storage).
  Eigen::Map<const PositionsF> Frame(int f) const;
  Eigen::Map<PositionsF> MutableFrame(int f);
  // Appends a frame; throws InvalidInput when the row count differs from the vertex count or a
  // coordinate is not finite.
  void AddFrame(const PositionsF& positions);
  void Clear();  // keeps the topology, removes every frame
  // The topology with the positions of frame f.
  Mesh FrameMesh(int f) const;
  // Keeps only the frames of `range`; throws InvalidInput when it lies outside the sequence.
  void Restrict(const FrameRange& range);

 private:
  Mesh topology_;
  int num_frames_ = 0;
  float sample_rate_ = 30.0f;
  std::vector<float> positions_;  // frame-major: frame, vertex, xyz
};

// PC2 point cache: "POINTCACHE2\0", int32 version 1, int32 point count, float32 start frame,
// float32 sample rate, int32 sample count, then float32 xyz per point per sample.
struct PointCache {
  int num_points = 0;
  float start_frame = 0.0f;
  float sample_rate = 30.0f;
  int num_samples = 0;
  std::vector<float> xyz;  // num_samples * num_points * 3
};

// Throws IoError (missing, truncated) or InvalidInput (bad header, non-finite values).
PointCache ReadPc2(const std::string& path);
// The header's start frame alone (0 when the file cannot be read or holds a non-finite one).
float ReadPc2StartFrame(const std::string& path);
// Writes atomically; throws IoError.
void WritePc2(const std::string& path, const PointCache& cache);
// start_frame: the PC2 header's start frame (e.g. the first synchronized frame of a take).
void WriteSequencePc2(const std::string& path, const MeshSequence& sequence,
                      float start_frame = 0.0f);

// Loads a sequence from:
//  - a single mesh file (one frame; with `cache_path`, a topology whose frames come from a PC2);
//  - a folder (every .ply / .obj in it, sorted by name) or a glob pattern ("frames/f_*.ply").
// Every frame must have the connectivity of the first: a mismatch throws TopologyError naming
// the file and the first differing face. Throws IoError / InvalidInput for unreadable input.
MeshSequence LoadSequence(const std::string& spec, const std::string& cache_path = "",
                          const FrameRange& range = {});

// The files a folder or glob names, sorted; a plain file gives itself. Throws IoError when
// nothing matches.
std::vector<std::string> ExpandMeshFiles(const std::string& spec);

}  // namespace facecap
