// Geodesics that do not cross the closed mouth or the closed eyes.
//
// A face mesh in its neutral spans the mouth and the eyes: the synthetic face closes the mouth with
// 18 triangles on the inner lip contour and each eye with 14 on the lid contour (a sheet that
// stretches when the lips part, synth/expressions.h), and a reconstructed real face has its lips
// and lids touching, joined by the surface. Along edges, a lower-lip vertex is then ~5 mm from the
// upper lip (the sheet's height), as near as its own lip: the k nearest feature points of
// interpolate/influence.h and the geodesic kernels of interpolate/rbf.h couple the lips, and every
// jaw opening pays for it.
//
// The cut is made from the anthropometric landmarks only (so it applies to any face that has them,
// real or synthetic, whatever spans its mouth): the edges that cross
//   mouth  the plane through both cheilions (the mouth corners) and the midpoint of labiale
//          superius and inferius (the upper and lower vermilion borders on the mid-line, an
//          estimate of stomion, the lip line), between the corners;
//   eyes   per eye, the plane through its endocanthion and exocanthion that holds the face's
//          forward direction (x: right to left endocanthion, up: from the mouth corners' midpoint
//          to the endocanthia's, forward = x cross up), between the two corners.
// "Between the corners": both ends of the edge project onto the corner-to-corner segment (0 <= t
// <= 1) and lie within `reach` times the corner distance of it. The graph stays connected around
// the corners. A neutral with the mouth open has no edge across the lip line there, and nothing
// is cut. A lip line that curves away from the plane (a smiling neutral) would need a curve
// through more lip landmarks; on the synthetic face the plane runs inside the mouth sheet
// (tests/interpolate/geodesic_cut_test.cc).
//
// Measured (docs/animate.md): on the synthetic face the cut helps the skin around the mouth
// (a jaw drop, training-free: 1.56 -> 1.00 mm RMS) but the truth stretches the sheet across the
// mouth as a membrane, so vertices in it get worse, and over the default session's left-out
// frames the cut loses; animate's evaluation leaves it off by default.
#pragma once

#include <utility>
#include <vector>

#include "core/geometry.h"
#include "core/landmarks_file.h"
#include "core/mesh.h"
#include "core/option_table.h"

namespace facecap {

struct GeodesicCutOptions {
  bool mouth = true;  // cut along the lip line
  bool eyes = true;   // cut along each lid line
  // How far from the corner-to-corner segment an edge may lie and still be cut, in units of the
  // corner distance (it keeps the cut to the lips and lids: nothing else lies on the planes
  // between the corners).
  double reach = 0.5;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<GeodesicCutOptions>& Describe();
};

struct GeodesicCut {
  std::vector<std::pair<int, int>> edges;  // (a, b) with a < b: removed from the graph
  int mouth_edges = 0, eye_edges = 0;
};

// The edges of `topology` (positions `neutral`, #V by 3, mesh units) across the lip and lid lines.
// `landmarks` must be resolved (core/landmarks_file.h ResolveLandmarks). Throws InvalidInput
// naming a missing landmark (cheilion_left/right, labiale_superius/inferius for the mouth;
// endocanthion_left/right, exocanthion_left/right for the eyes) or coinciding corners.
GeodesicCut FindMouthAndEyeCut(const Mesh& topology, const PositionsD& neutral,
                               const LandmarkSet& landmarks, const GeodesicCutOptions& options);

// `adjacency` without the cut's edges (both directions). is_boundary is kept as it was.
VertexAdjacency CutAdjacency(const VertexAdjacency& adjacency, const GeodesicCut& cut);

}  // namespace facecap
