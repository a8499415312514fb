// The strong data-driven baseline of the evaluation: sensor placement on a PCA basis of the
// training performance (Q-DEIM: QR with column pivoting of the basis, Drmac & Gugercin 2016),
// padded with geodesic farthest points, and the farthest-point padding itself.
#pragma once

#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"

namespace facecap {

struct DeimOptions {
  // PCA modes kept: the fewest whose energy (sum of squared singular values of the centred,
  // rigidly aligned training frames) reaches this share; at most the free point count.
  double energy = 0.999;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<DeimOptions>& Describe();
};

struct DeimSelection {
  std::vector<int> vertices;  // `fixed` first, then the QR pivots, then farthest points
  int modes = 0;              // PCA modes used
  int pivots = 0;             // vertices the QR pivots gave
};

// `frames`: the training frames (#frames of #V by 3). `fixed` (e.g. the landmarks) are kept
// first. Throws InvalidInput for num_points below fixed.size() or above #V, fewer than 2 frames,
// or a fixed vertex outside the topology.
DeimSelection SelectDeimPoints(const Mesh& topology, const std::vector<PositionsD>& frames,
                               const std::vector<int>& fixed, int num_points,
                               const DeimOptions& options);

// The N-independent part of SelectDeimPoints, for reuse over several N: the PCA basis of the
// training frames and its QR pivots. Throws InvalidInput for fewer than 2 frames.
struct DeimPivots {
  int modes = 0;                // modes reaching the energy share
  Eigen::MatrixXd basis_t;      // modes by 3V: U_r^T
  std::vector<int> pivot_rows;  // the first `modes` column pivots of U_r^T (rows 3v + axis)
  int num_vertices = 0;
};
DeimPivots ComputeDeimPivots(const std::vector<PositionsD>& frames, const DeimOptions& options);
// The frames rigidly aligned onto `reference` (a fit over every vertex, uniform weights), one
// column per frame: vertex v's x, y, z in rows 3v .. 3v + 2. The PCA of DEIM and of rom-greedy's
// denoising work on these.
Eigen::MatrixXd AlignedFrameColumns(const std::vector<PositionsD>& frames,
                                    const PositionsD& reference);
// SelectDeimPoints from precomputed pivots (the same result): padding along `adjacency` on
// `positions` (training frame 0). Throws InvalidInput as SelectDeimPoints.
DeimSelection SelectDeimPoints(const DeimPivots& pivots, const VertexAdjacency& adjacency,
                               const PositionsD& positions, const std::vector<int>& fixed,
                               int num_points);

// Adds geodesic farthest points (along edges, on `positions`) to `points` until it holds
// `num_points`: each new point is the vertex farthest from all points so far.
void PadWithFarthestPoints(const VertexAdjacency& adjacency, const PositionsD& positions,
                           int num_points, std::vector<int>* points);

}  // namespace facecap
