#include "tests/support/metrics.h"

#include <cmath>

namespace facecap::testing {

double RelativeRms(const Eigen::VectorXf& estimate, const Eigen::VectorXd& truth) {
  const Eigen::VectorXd difference = estimate.cast<double>() - truth;
  return std::sqrt(difference.squaredNorm() / truth.squaredNorm());
}

double SignAgreement(const Eigen::VectorXf& estimate, const Eigen::VectorXd& truth) {
  int agree = 0;
  for (Eigen::Index i = 0; i < truth.size(); ++i) {
    agree += (estimate[i] > 0) == (truth[i] > 0);
  }
  return static_cast<double>(agree) / truth.size();
}

VertexCurvatures CurvatureOf(const SyntheticSurface& surface, double patch_units,
                             const CurvatureOptions& base,
                             CurvatureNeighbourhoods* neighbourhoods) {
  CurvatureOptions options = base;
  options.patch_mm = patch_units;
  return EstimateCurvature(surface.mesh, 1.0, options, neighbourhoods);
}

}  // namespace facecap::testing
