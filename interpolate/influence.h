// Marker-influence weights (the paper's purpose "store only a small subset of vertices per frame
// and compute the others from it"; after its reference [10], influence learnt from performance
// capture) and the dense reconstruction of every vertex from feature-point trajectories.
//
// Model. Rigid head motion is removed first: each frame's pose onto the neutral (training frame
// 0) is a weighted Kabsch fit of the feature points, with weight 1 on the stable ones (the
// `stable_fraction` of feature points that move least over the training frames) and 0 on the
// rest; it is restored afterwards, so a rigidly moved input gives the rigidly moved output exactly.
// In the head frame, vertex v's displacement from the neutral is a linear map of the
// displacements of its k geodesically nearest feature points:
//   y_v(f) = rest_v + A_v^T (q_{n(v)}(f) - q_{n(v)}(0)),  A_v: 3k by 3,
// fitted over the training frames by ridge-regularised least squares with an intercept (so rest_v
// is the fitted neutral: noise in the neutral frame averages out over the training frames).
// Positions are millimetres (or any unit, consistently), world frame unless noted.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "core/rigid.h"
#include "core/sequence.h"

namespace facecap {

struct AnimateOptions {
  // Feature points each vertex depends on (its k geodesically nearest). Measured on the default
  // session's left-out range-of-motion frames, fps at 2 %, 0.1 mm training noise
  // (docs/animate.md): k = 4 / 6 / 10 gave 0.072 / 0.077 / 0.096 mm RMS.
  int k = 4;
  // Ridge term, relative: lambda = regularization * (mean squared centred input coordinate) *
  // (training frames). 0 = plain least squares (minimum-norm when rank deficient). Measured as
  // k: 1e-4 / 1e-3 / 1e-2 gave 0.082 / 0.077 / 0.079 mm (k = 6).
  double regularization = 1e-3;
  // Share of the feature points (those that move least over the training frames) that carry the
  // head pose; at least 3 of them are used.
  double stable_fraction = 0.25;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<AnimateOptions>& Describe();
};

// Feature-point trajectories: frames[f] is #points by 3 (row i = feature point i), world frame.
struct FeatureTrajectories {
  std::vector<int> vertices;       // the topology vertex of each feature point
  std::vector<PositionsD> frames;  // #frames of #points by 3
  float sample_rate = 30.0f;
  int num_points() const { return static_cast<int>(vertices.size()); }
  int num_frames() const { return static_cast<int>(frames.size()); }
};

// The positions of `vertices` in every frame of `sequence`. Throws InvalidInput for a vertex
// outside the topology.
FeatureTrajectories SampleTrajectories(const MeshSequence& sequence,
                                       const std::vector<int>& vertices);

// For every vertex, up to `k` sources (indices into `sources`) nearest along edges within
// `max_distance` (mesh units), nearest first: neighbours[v] holds (source index, distance).
// Exact for edge-graph geodesics (multi-source Dijkstra where each vertex is settled once per
// source, by at most k sources).
struct NearbySources {
  std::vector<std::vector<std::pair<int, double>>> of_vertex;
};
NearbySources FindNearbySources(const VertexAdjacency& adjacency, const PositionsD& positions,
                                const std::vector<int>& sources, int k,
                                double max_distance = std::numeric_limits<double>::infinity());

struct InfluenceWeights {
  int num_vertices = 0;
  int k = 0;
  std::vector<int> feature_vertices;  // N topology vertices
  std::vector<float> stable_weight;   // N Kabsch weights of the head pose (0 or 1)
  PositionsD rest_features;           // N by 3: q(0), head frame = world frame of frame 0
  PositionsD rest_vertices;           // V by 3: the fitted neutral
  std::vector<int32_t> neighbours;    // V * k feature indices, nearest first
  std::vector<double> maps;           // V * 3k * 3: A_v row-major (3k rows, 3 columns)
  int num_points() const { return static_cast<int>(feature_vertices.size()); }
  // Bytes of the stored file (WriteInfluenceWeights).
  int64_t StoredBytes() const;
};

// Fits the weights on `training` (its topology and every frame). Throws InvalidInput for feature
// points outside the topology or repeated, fewer training frames than the 3k + 1 unknowns per
// coordinate, or fewer than 3 stable points; TopologyError when a vertex reaches no feature point.
InfluenceWeights TrainInfluenceWeights(const MeshSequence& training,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options);
// The same on double-precision frames (#frames of #V by 3) of `topology`'s connectivity.
InfluenceWeights TrainInfluenceWeights(const Mesh& topology, const std::vector<PositionsD>& frames,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options);
// The same with the k nearest feature points found along the edges of `graph` (a subgraph of
// `topology`'s edges with #V vertices, e.g. without the edges across the closed mouth and eyes:
// interpolate/geodesic_cut.h). Throws InvalidInput when `graph` has another vertex count.
InfluenceWeights TrainInfluenceWeights(const Mesh& topology, const std::vector<PositionsD>& frames,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options, const VertexAdjacency& graph);

// Head pose of one frame of feature positions (#points by 3): the rigid transform that maps them
// onto `rest` (weighted Kabsch with `weights`). Throws InvalidInput on a size mismatch.
RigidTransform FeaturePose(const PositionsD& points, const PositionsD& rest,
                           const Eigen::VectorXd& weights);

// Every vertex in every frame of `trajectories` (whose vertices must be the weights' feature
// vertices, in order): the topology `topology` (its positions are replaced) with one frame per
// trajectory frame. Throws InvalidInput for other feature points or a topology of another size.
MeshSequence ReconstructFromFeatures(const InfluenceWeights& weights, const Mesh& topology,
                                     const FeatureTrajectories& trajectories);
// One frame in double precision: `features` is #points by 3 (the weights' feature points in
// order), the result #V by 3. Frames are independent (a frame range can run anywhere).
// Throws InvalidInput for a wrong row count or non-finite values.
PositionsD ReconstructFrame(const InfluenceWeights& weights, const PositionsD& features);

// animate/weights.bin (float32 on disk: reading back rounds to single precision): "FCAPWTS1", int32
// V, k, N, then N int32 feature vertices, N float32 stable weights, N*3 float32 rest features, V*3
// float32 rest vertices, V*k int32 neighbours, V*3k*3 float32 maps (little-endian). Written
// atomically; throws IoError. The reader throws IoError (missing, truncated) or InvalidInput (bad
// magic, sizes, indices, non-finite values).
void WriteInfluenceWeights(const std::string& path, const InfluenceWeights& weights);
InfluenceWeights ReadInfluenceWeights(const std::string& path);

}  // namespace facecap
