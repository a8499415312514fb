// Training-free dense reconstruction: interpolation of the feature points' displacements over the
// neutral mesh. What a face without training frames gets (retargeting); beside the trained
// weights it shows what the range of motion buys.
//
// Per frame: the head pose is removed (a robust weighted Kabsch of the feature points onto the
// neutral: uniform weights, then w = 1 / (1 + (r / median r)^2)), the displacements d_j of the
// feature points are interpolated, and the pose is restored. Three interpolants (RbfKernel):
//
//   biharmonic (the default)  an affine part beta^T [1, x] fitted to the d_j by least squares,
//       then the residuals interpolated by the field y of least discrete bending energy
//       y^T L^T M^-1 L y (L the cotangent Laplacian of the neutral on the edges of `graph`, M the
//       barycentric vertex areas) with y = the residual at every feature point. This is kernel
//       interpolation with the bilaplacian's Green's function, a positive definite kernel: the
//       free block of L^T M^-1 L is positive definite for any set of distinct points, however
//       clustered, and it has no support radius to leave holes. Natural boundary conditions at the
//       face outline; vertices of a component without feature points get the affine part.
//   wendland-euclidean  d(v) = sum_j alpha_j phi(|x_v - x_j| / h) + beta^T [1, x_v] with the side
//       conditions sum_j alpha_j [1, x_j] = 0: the Wendland C2 function phi(r) = (1 - r)^4 (4 r +
//       1) is positive definite on R^3, so the system is nonsingular for any distinct points; but
//       Euclidean distance ignores the mouth cut (interpolate/geodesic_cut.h).
//   wendland-geodesic  the same on edge-graph geodesic distance (the first version): not positive
//       definite on a surface, ill-conditioned on clustered layouts (22 mm RMS for random points at
//       2 % on the 60-frame default, docs/animate.md). Kept for the comparison.
//
// For the Wendland kernels h = support * sqrt(area / N), a multiple of the mean point spacing.
// Every interpolant is exact for affine motion (its affine part) under any rigid head motion, and
// interpolates the feature points. Positions are in mesh units (mm for the sessions).
#pragma once

#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "core/rigid.h"
#include "interpolate/influence.h"

namespace facecap {

enum class RbfKernel { kBiharmonic, kWendlandEuclidean, kWendlandGeodesic };
// "biharmonic", "wendland-euclidean", "wendland-geodesic".
std::string RbfKernelName(RbfKernel kernel);
RbfKernel ParseRbfKernel(const std::string& name);  // throws InvalidInput naming the choices

struct RbfOptions {
  // Measured on the default session's left-out range-of-motion frames at 2 % (docs/animate.md,
  // "The training-free kernel").
  RbfKernel kernel = RbfKernel::kBiharmonic;
  // Wendland kernels: support radius in units of the mean point spacing sqrt(area / N). Measured
  // on the 60-frame default's left-out range-of-motion frames, fps at 2 %, geodesic kernel:
  // 1.5 / 2 / 2.5 / 3 / 4 gave 0.43 / 0.19 / 0.13 / 0.14 / 2.7 mm RMS.
  double support = 2.5;
  // Wendland kernels: added to the diagonal of the kernel matrix (phi(0) = 1).
  double regularization = 1e-6;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<RbfOptions>& Describe();
};

class RbfInterpolator {
 public:
  // `neutral` holds the neutral positions of `topology`'s vertices (#V by 3). Geodesics and the
  // Laplacian use `topology`'s edges. Throws InvalidInput for feature points outside the topology,
  // repeated, or fewer than 4; TopologyError when the interpolation system is singular (coplanar
  // feature points, degenerate triangles).
  RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                  const std::vector<int>& feature_vertices, const RbfOptions& options);
  // The same on the edges of `graph` (#V vertices; a subgraph of `topology`'s edges, e.g. the
  // CutAdjacency of interpolate/geodesic_cut.h): geodesic distance and the Laplacian follow only
  // its edges. Throws InvalidInput when `graph` has another vertex count.
  RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                  const std::vector<int>& feature_vertices, const RbfOptions& options,
                  const VertexAdjacency& graph);
  ~RbfInterpolator();
  RbfInterpolator(const RbfInterpolator&) = delete;
  RbfInterpolator& operator=(const RbfInterpolator&) = delete;

  // One frame: `features` #points by 3 -> every vertex #V by 3. Throws InvalidInput. Thread-safe
  // (frames can be reconstructed in parallel).
  PositionsD ReconstructFrame(const PositionsD& features) const;
  // Several frames at once (#frames of #points by 3), in parallel; for the biharmonic interpolant
  // blocks of 8 frames share one pass over the factor, much faster than one frame at a time.
  std::vector<PositionsD> ReconstructFrames(const std::vector<PositionsD>& features) const;
  // Every frame of `trajectories` (its vertices must be the interpolator's feature points).
  MeshSequence Reconstruct(const FeatureTrajectories& trajectories) const;

  // Wendland kernels: the support radius h in mesh units; 0 for the biharmonic interpolant.
  double support_radius() const { return support_radius_; }

 private:
  void Build(const Mesh& topology, const PositionsD& neutral,
             const std::vector<int>& feature_vertices, const RbfOptions& options,
             const VertexAdjacency& graph);
  struct Impl;
  Impl* impl_;
  double support_radius_ = 0;
};

// The interpolant's inputs: the rows `vertices` of every frame (#frames of #vertices by 3).
std::vector<PositionsD> FeatureRows(const std::vector<PositionsD>& frames,
                                    const std::vector<int>& vertices);

}  // namespace facecap
