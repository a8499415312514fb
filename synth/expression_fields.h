// The expression fields' recipes placed on a rest face, for the model's construction
// (ExpressionModel in expressions.cc); the recipes themselves are private to expression_fields.cc.
// Internal to synth/: only synth/*.cc include it, never a public header.
#pragma once

#include <vector>

#include "core/mesh.h"
#include "synth/expression_geometry.h"
#include "synth/expressions.h"

namespace facecap::expressions_internal {

// Every field of the catalogue, in ExpressionNames() order (sided ones left then right), placed
// on the smooth rest surface of `g`: `smooth` and `normals` are its #V by 3 positions (mm) and unit
// normals. Displacements, rotation angles and jaw, lid and lip roll motions are scaled by
// options.motion_scale, wrinkles by options.wrinkle_scale (none at 0). Each field's measured
// region (region_center_mm, region_radius_mm, max_displacement_mm) is left for the model, which
// measures it by posing.
std::vector<ExpressionField> PlaceFields(const FaceGeometry& g, const PositionsD& smooth,
                                         const PositionsD& normals,
                                         const ExpressionOptions& options);

}  // namespace facecap::expressions_internal
