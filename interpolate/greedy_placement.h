// facecap's layout for the training-free interpolant (interpolate/rbf.h): greedy residual selection
// on the range of motion, the paper's range-of-motion refinement carried to its end. Where the
// paper refines its segmentation with the training performance and then places points by quotas,
// this places the points themselves where the interpolant that will carry the motion fails on it.
//
// Algorithm (SelectGreedyPoints), N the point count:
//   base    the fixed points (the characteristic points), then geodesic farthest points (along
//           `graph` on the neutral) up to base_fraction * N: coverage, so that no region is left
//           without points because it happens to be still in the training frames;
//   rounds  while fewer than N: the training-free interpolant of the current layout (the caller's
//           RbfOptions and graph: the ones the evaluation uses) reconstructs the selection frames
//           from their own feature points; each vertex's residual energy is the sum over those
//           frames of its squared distance to the frame; the vertices are taken in decreasing
//           energy, skipping any within `spacing` * sqrt(area / target) (Euclidean, neutral) of a
//           point taken in the same round, until the round's target, min(N, growth * current).
//           One interpolator set-up (one sparse LDLT) and one pass over the frames per round.
//   The criterion is the sum of squares because the evaluation's figure is the RMS over vertices
//   and frames: a point added where that energy is largest removes the most of it locally.
//
// Selection frames (PrepareGreedyFrames, once for every N): the training frames rigidly aligned
// onto the neutral (uniform weights, every vertex), denoised by their own PCA, subsampled evenly
// to at most max_frames. Denoising matters: with 0.1 mm of noise per coordinate every vertex's
// noise energy (3 sigma^2 per frame) dwarfs the interpolant's residual away from the mouth, so on
// raw frames the later rounds pick noise maxima, a random layout. The modes kept are those whose
// eigenvalue (of the centred frames' Gram matrix) exceeds twice the noise level, estimated as the
// lower quartile of the nonzero eigenvalues: noise spreads evenly over the modes (sigma^2 * 3V
// each when the frames are far fewer than 3V), the face's motion over a few.
//
// Positions in mesh units (mm for the sessions). Only the training frames are used, never held-out
// ones; the neutral is the interpolant's own (the training-free protocol's neutral scan).
#pragma once

#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "interpolate/rbf.h"

namespace facecap {

// Defaults measured on the default session's left-out range-of-motion frames at N = 2 %,
// training-free RMS (docs/animate.md, "rom-greedy"): 0.040 mm at these defaults.
struct GreedyPlacementOptions {
  // Share of N placed as farthest points before the residual rounds (the fixed points count).
  // 0.1 / 0.25 / 0.5: 0.042 / 0.040 / 0.045 mm.
  double base_fraction = 0.25;
  // Each round grows the layout by at most this factor (> 1). 1.25 / 1.5 / 2: 0.035 / 0.040 /
  // 0.052 mm, 25 / 12 / 7 s for the 2 % layout alone (each round one interpolator set-up).
  double growth = 1.5;
  // Points added in one round are at least this many mean spacings sqrt(area / target) apart.
  // 0.25 / 0.5 / 1: 0.064 / 0.040 / 0.069 mm (clusters on one peak; kept from the mouth).
  double spacing = 0.5;
  // Selection frames at most (evenly subsampled from the training frames after denoising).
  // 16 / 32 / 64: 0.040 / 0.040 / 0.039 mm.
  int max_frames = 32;
  // PCA denoising of the training frames (false: the raw aligned frames).
  bool denoise = true;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<GreedyPlacementOptions>& Describe();
};

// The N-independent part: the selection frames.
struct GreedyFrames {
  PositionsD neutral;              // #V by 3
  std::vector<PositionsD> frames;  // aligned onto the neutral, denoised, subsampled
  int modes_kept = 0;              // PCA modes kept (0 without denoising)
  int modes_total = 0;             // nonzero modes of the centred training frames
  double noise_sigma = 0;          // estimated noise per coordinate, mesh units (denoising only)
};
// `frames`: the training frames (#frames of #V by 3, the noisy ones as every strategy sees them).
// Throws InvalidInput for fewer than 2 frames or frames of another vertex count.
GreedyFrames PrepareGreedyFrames(const PositionsD& neutral, const std::vector<PositionsD>& frames,
                                 const GreedyPlacementOptions& options);

struct GreedyPlacement {
  std::vector<int> vertices;  // the fixed points first, then the base, then round by round
  int base_points = 0;        // the fixed points and the farthest points
  // Per round: the points at its start and the residual RMS (mesh units, per vertex and frame)
  // of that layout on the selection frames.
  std::vector<int> round_points;
  std::vector<double> round_rms;
  double seconds = 0;  // wall time of this layout's rounds (from the previous layout's, if any)
};

// The layout of `num_points` vertices (the fixed ones included, a repeated one once) for the
// interpolant of `rbf` on `topology` and `graph` (#V vertices; e.g. the evaluation's cut graph).
// Throws InvalidInput for num_points below the fixed points, below 4 (the interpolant's minimum)
// or above #V, a fixed vertex outside the topology, a graph or frames of another vertex count;
// the interpolator's errors as RbfInterpolator.
GreedyPlacement SelectGreedyPoints(const Mesh& topology, const VertexAdjacency& graph,
                                   const GreedyFrames& frames, const std::vector<int>& fixed,
                                   int num_points, const RbfOptions& rbf,
                                   const GreedyPlacementOptions& options);
// Nested layouts for increasing `counts`, cheaper than one call per count: the base is laid for
// the first count, and each layout continues the rounds of the previous one (its points are the
// previous layout's plus those added after it). So a layout equals SelectGreedyPoints' for the
// first count only; later ones depend on the earlier counts through the rounds' boundaries.
// Throws as SelectGreedyPoints, and InvalidInput for counts that do not increase.
std::vector<GreedyPlacement> SelectGreedyLayouts(const Mesh& topology, const VertexAdjacency& graph,
                                                 const GreedyFrames& frames,
                                                 const std::vector<int>& fixed,
                                                 const std::vector<int>& counts,
                                                 const RbfOptions& rbf,
                                                 const GreedyPlacementOptions& options);

}  // namespace facecap
