// The canonical face of the synthetic capture rig: MediaPipe's canonical face mesh (468
// vertices, real facial proportions, Apache-2.0), read with facecap's own code from the npm
// package @mediapipe/face_mesh@0.4.1657299874, and a refinement of it to a dense, scan-like
// mesh with skin-scale relief.
//
// Frame of every mesh here ("face frame"), millimetres: origin at the midpoint of the inner eye
// corners (endocanthia, canonical vertices 133 and 362), +x to the face's left (viewer's right
// when the face looks at the viewer), +y up, +z out of the face towards the viewer (the nose tip
// has the largest z). Triangles are counter-clockwise seen from the front, so normals point out
// of the face, towards the cameras.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace facecap {

// Canonical vertex ids of landmarks (MediaPipe's numbering; "left" is the face's own left).
inline constexpr int kCanonicalVertexCount = 468;
inline constexpr int kCanonicalEndocanthionLeft = 362;   // at +x
inline constexpr int kCanonicalEndocanthionRight = 133;  // at -x
inline constexpr int kCanonicalPronasale = 4;            // nose tip, largest z
inline constexpr int kCanonicalUpperLipInner = 13;       // upper inner lip, on the mid-line
inline constexpr int kCanonicalLowerLipInner = 14;       // lower inner lip, on the mid-line

struct CanonicalFace {
  // 468 vertices and 898 triangles in the face frame, millimetres. One boundary (the outline
  // of the face); mouth (18 triangles) and eyes (14 triangles each) are spanned by the surface.
  Mesh mesh;
  // #V by 2 texture coordinates of MediaPipe's face texture, in [0, 1]: u grows with x
  // (towards the face's left), v grows downwards (image convention, origin at the top left, as
  // in glTF).
  Eigen::Matrix<float, Eigen::Dynamic, 2> uv;
};

// The folder of the npm package @mediapipe/face_mesh: $FACECAP_NPM_DIR/@mediapipe/face_mesh
// when FACECAP_NPM_DIR is set (and nothing else then), else <source dir>/node_modules/...,
// else <executable>/../node_modules/.... Throws IoError naming scripts/setup.sh when absent.
std::string FindFaceMeshPackage();

// Reads the canonical face mesh out of the package's emscripten file pack
// (face_mesh_solution_packed_assets.data, offsets from face_mesh_solution_packed_assets_loader.js;
// the mesh is the protobuf geometry_pipeline_metadata_landmarks.binarypb) and converts it from
// centimetres into the face frame in millimetres. Throws IoError when the package is missing
// (naming scripts/setup.sh) or a file cannot be read, InvalidInput when its content is not the
// expected pack, protobuf or mesh (wrong vertex layout, index out of range, ...).
CanonicalFace LoadCanonicalFace();

// How RefineFace reaches its vertex count: sqrt(3) steps (Kobbelt 2000), then 1:4 Loop steps;
// vertices multiply by about 4 and 3 per step. Both schemes approximate (smooth, no ripples
// where the canonical triangles are long and thin): vertices move onto the smooth surface.
struct RefinementSteps {
  int loop = 0;
  int sqrt3 = 0;
  int64_t vertices = 0;  // the vertex count these steps give
};

// The vertex count `loop` 1:4 steps and `sqrt3` sqrt(3) steps give from `base` (exact, from
// Euler's formula: subdivision keeps V - E + F, and E = (3F + boundary edges) / 2).
int64_t RefinedVertexCount(const Mesh& base, int loop, int sqrt3);
// The steps whose vertex count is nearest to `target_vertices` in ratio (fewer steps on a tie).
RefinementSteps ChooseRefinementSteps(const Mesh& base, int target_vertices);

// The canonical face subdivided to about `target_vertices` vertices, with relief.
struct RefinedFace {
  // The refined mesh in the face frame, millimetres, relief included; one boundary.
  Mesh mesh;
  // 468 entries: the refined vertex id of every canonical vertex (the subdividers keep vertex
  // ids: entry i is i). Smoothing moves canonical vertices, relief not included: the inner eye
  // corners by 0.33 mm (intercanthal width 37.13 -> 37.33 mm), vertices by 0.96 mm on average,
  // at most 3.4 mm (vertex 213, low on the side of the face).
  std::vector<int> canonical_to_refined;
  // #V by 2 texture coordinates (the canonical ones, subdivided with the same stencils).
  Eigen::Matrix<float, Eigen::Dynamic, 2> uv;
  // #V signed relief in millimetres along the smooth surface's unit normal (positive = out of
  // the face): mesh positions = smooth positions + relief_mm * normal.
  Eigen::VectorXd relief_mm;
  RefinementSteps steps;
};

// Subdivides `canonical` with the steps ChooseRefinementSteps picks (the reachable counts are
// 468 * about 4^a * 3^b, so the result is within about 15 % of the target: 50 000 gives 48 601,
// 1 500 000 gives 1 379 905), then adds skin-scale relief along the smooth surface's normal:
// relief = a(p) * n(p), where n is a band-limited noise (a sum of 64 plane waves) scaled to a peak
// |n| of 1 over the face (its RMS is then about 0.2) and the amplitude a varies smoothly over the
// face (wavelengths 40 to 120 mm) between relief_mm_min and relief_mm_max. So |relief| <=
// relief_mm_max everywhere and its peak is at least relief_mm_min; 0, 0 gives no relief. The
// waves are 1 to 4 mm long, but never shorter than four mean edge lengths, so that the mesh
// resolves them (at 48 601 vertices: 3.3 to 13 mm). Deterministic: the same inputs and seed give
// the identical mesh. Takes 0.3 s for 50 000 vertices, 7 s and 0.7 GB for 1.5 M. Throws
// InvalidInput when target_vertices is outside [468, 5 000 000], the relief bounds are negative,
// not finite or min > max, or `canonical` is not the canonical face.
RefinedFace RefineFace(const CanonicalFace& canonical, int target_vertices = 50000,
                       uint32_t seed = 1, double relief_mm_min = 0.05, double relief_mm_max = 0.2);

}  // namespace facecap
