// Input checking for meshes. Every check names the offending element; nothing is silently
// dropped. The one repair facecap makes on reading (triangulating polygons) is reported.
#pragma once

#include <string>

#include "core/mesh.h"

namespace facecap {

// Throws when the mesh cannot be used as a face surface:
//  - InvalidInput: no vertices or no faces; a vertex with a NaN or infinite coordinate;
//    an isolated vertex (used by no face); a degenerate face (area below
//    `degenerate_area_ratio` times the squared mean edge length, or repeated vertices);
//  - TopologyError: a non-manifold vertex (faces meeting only at it) or a non-manifold edge
//    (marked by the reader when a face could not be attached).
// `name` (usually the file path) starts every message.
void CheckMesh(const Mesh& mesh, const std::string& name, double degenerate_area_ratio = 1e-10);

// Throws InvalidInput when any coordinate of a #V by 3 matrix is not finite, naming the row.
void CheckFinitePositions(const float* xyz, size_t num_points, const std::string& name);
// The same for #V by 3 positions: "NAME: vertex V has a non-finite coordinate".
void CheckFinitePositions(const PositionsD& positions, const std::string& name);

}  // namespace facecap
