// Accuracy metrics and helpers shared by the tests.
#pragma once

#include <string>

#include "core/curvature.h"
#include "core/synthetic_surfaces.h"

namespace facecap::testing {

// sqrt(mean((estimate - truth)^2)) / sqrt(mean(truth^2)).
double RelativeRms(const Eigen::VectorXf& estimate, const Eigen::VectorXd& truth);
// Share of vertices where sign(estimate) == sign(truth).
double SignAgreement(const Eigen::VectorXf& estimate, const Eigen::VectorXd& truth);

// Curvature of a synthetic surface with a patch of `patch_units` mesh units (scale 1 mm/unit).
VertexCurvatures CurvatureOf(const SyntheticSurface& surface, double patch_units,
                             const CurvatureOptions& base = {},
                             CurvatureNeighbourhoods* neighbourhoods = nullptr);

}  // namespace facecap::testing
