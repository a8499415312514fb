// Training-free dense reconstruction: radial basis function interpolation of the feature points'
// displacements on geodesic distance (along edges of the neutral mesh). What a face without
// training frames gets (retargeting); beside the trained weights it shows what the range of
// motion buys.
//
// Per frame: the head pose is removed (a robust weighted Kabsch of the feature points onto the
// neutral: uniform weights, then w = 1 / (1 + (r / median r)^2)), the displacements d_j of the
// feature points are interpolated by
//   d(v) = sum_j alpha_j phi(g(v, j) / h) + beta^T [1, x_v],
// phi the compactly supported Wendland C2 function (1 - r)^4 (4 r + 1), g the geodesic distance,
// h = support * sqrt(area / N) (a multiple of the mean point spacing), with the affine part beta
// (exact for affine motion) and the side conditions sum alpha_j [1, x_j] = 0; the pose is restored.
#pragma once

#include <vector>

#include "animate/influence.h"
#include "core/mesh.h"
#include "core/rigid.h"

namespace facecap {

struct RbfOptions {
  // Support radius in units of the mean point spacing sqrt(area / N). Measured on the default
  // session's left-out range-of-motion frames, fps at 2 % (docs/animate.md): 1.5 / 2 / 2.5 / 3 / 4
  // gave 0.43 / 0.19 / 0.13 / 0.14 / 2.7 mm RMS; wide supports make the geodesic kernel matrix
  // (not positive definite, unlike Euclidean Wendland) ill-conditioned.
  double support = 2.5;
  // Added to the diagonal of the kernel matrix (phi(0) = 1), for geodesic kernels that are not
  // strictly positive definite.
  double regularization = 1e-6;
  void Check() const;  // throws InvalidInput
};

class RbfInterpolator {
 public:
  // `neutral` holds the neutral positions of `topology`'s vertices (#V by 3). Throws InvalidInput
  // for feature points outside the topology, repeated, or fewer than 4; TopologyError when the
  // interpolation system is singular.
  RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                  const std::vector<int>& feature_vertices, const RbfOptions& options);
  ~RbfInterpolator();
  RbfInterpolator(const RbfInterpolator&) = delete;
  RbfInterpolator& operator=(const RbfInterpolator&) = delete;

  // One frame: `features` #points by 3 -> every vertex #V by 3. Throws InvalidInput.
  PositionsD ReconstructFrame(const PositionsD& features) const;
  // Every frame of `trajectories` (its vertices must be the interpolator's feature points).
  MeshSequence Reconstruct(const FeatureTrajectories& trajectories) const;

  double support_radius() const { return support_radius_; }

 private:
  struct Impl;
  Impl* impl_;
  double support_radius_ = 0;
};

}  // namespace facecap
