// Target faces for retargeting: the canonical face (synth/canonical_face.h)
// with other anthropometry, at another mesh resolution, optionally moved rigidly, with its own
// true landmarks, and the same expressions (synth/expressions.h) placed on its own geometry so
// that what the target "should" do is known.
//
// The warp (face frame, mm; applied to the refined face's rest positions, relief included):
//   1. regional stretches, summed: each region r moves a point p by
//        w_r(p) * (k_r - 1) * (p_a - fixed_r) along its axis a (x or y),
//      with a smooth bump w_r (1 within half of an ellipsoid of radii R_r, a smoothstep to 0 at
//      its surface; w_r is evaluated at the rest position, so the map is one closed-form smooth
//      function):
//        eyes   a = x about x = 0, bump at (0, 0, -5), R = (70, 22, 40): intercanthal width
//        mouth  a = x about x = 0, bump at the mouth centre, R = (50, 22, 40): mouth width
//        nose   a = x about x = 0, bump at the nose centre (mean of the alar curvature points
//               and the pronasale), R = (28, 24, 30): nose width (alar curvature points)
//        nose   a = y about the sellion's y, the same bump: nose length (sellion to pronasale)
//      The regions overlap a little (the nose bump reaches the inner eye corners), so k_r is
//      solved by a fixed-point iteration until every named ratio holds to 1e-6;
//   2. then the whole face is scaled by face_width along x and face_height along y about the
//      origin (the midpoint of the inner eye corners stays at the origin: every stretch is
//      mirror symmetric), so the named regional ratios are the final ones (they include the
//      global scale); face_height is then the ratio of the sellion-gnathion height, face_width of
//      the x extent.
// Every Jacobian stays close to the identity for ratios within [0.7, 1.4] (what Check allows):
// the warp folds nothing.
//
// Frames and units: the target is built in the face frame (millimetres) and then moved by
// world_from_face (rotation_deg, translation_mm); `mesh` and `landmarks` are in that world frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/landmarks_file.h"
#include "core/mesh.h"
#include "core/rigid.h"
#include "core/sequence.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"

namespace facecap {

struct TargetFaceOptions {
  // Vertex count of the refinement (RefineFace: the result is within about 15 %; 20 000 gives
  // 21 625, 6 000 gives 5 425), seed and peak relief amplitudes (mm) as in RefineFace.
  int vertices = 20000;
  uint32_t seed = 2;
  double relief_mm_min = 0.05;
  double relief_mm_max = 0.2;
  // Ratios of the target's proportions to the canonical face's (1 = the canonical face). Each
  // in [0.7, 1.4].
  double intercanthal_width = 1.0;  // en-en
  double mouth_width = 1.0;         // ch-ch
  double nose_width = 1.0;          // between the alar curvature points (canonical 129, 358)
  double nose_length = 1.0;         // sellion to pronasale, vertically
  double face_width = 1.0;          // the whole face along x
  double face_height = 1.0;         // the whole face along y (sellion to gnathion)
  // The rigid move after the warp: a rotation vector in degrees (axis times angle) and a
  // translation in mm (world = R face + t).
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Zero();
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// The proportions measured on a face's landmarks (mm).
struct FaceProportions {
  double intercanthal_mm = 0;  // en-en
  double mouth_width_mm = 0;   // ch-ch
  double nose_width_mm = 0;    // alar curvature points
  double nose_length_mm = 0;   // sellion to pronasale, along y of the face frame
  double face_height_mm = 0;   // sellion to gnathion, along y of the face frame
};

// The landmarks a target face knows: SynthCanonicalLandmarks() (endocanthion, exocanthion,
// pronasale, subnasale, sellion, cheilion, labiale superius / inferius, gnathion, palpebrale
// superius / inferius) plus alar curvature points (the nose wing's junction with
// the cheek, 358 / 129) as "alar_curvature_left/right". Name and canonical vertex id.
const std::vector<std::pair<std::string, int>>& TargetFaceLandmarks();

// The parameters of one warp (what MakeTargetFace solved), to apply it to other points.
struct TargetFaceWarp {
  struct Region {
    Eigen::Vector3d center = Eigen::Vector3d::Zero();  // of the bump (mm, face frame)
    Eigen::Vector3d radii = Eigen::Vector3d::Ones();   // of the bump's ellipsoid (mm)
    int axis = 0;                                      // 0 = x, 1 = y
    double fixed = 0.0;  // the coordinate along the axis that the stretch keeps (mm)
    double k = 1.0;      // stretch along the axis in the region's plateau
  };
  std::vector<Region> regions;
  double face_width = 1.0;
  double face_height = 1.0;
  // Face frame (mm, canonical proportions) -> face frame of the target (mm).
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const;
};

struct TargetFace {
  // The target in the world frame (mm) and in its face frame (before world_from_face).
  Mesh mesh;
  Mesh face_frame_mesh;
  RigidTransform world_from_face;
  TargetFaceWarp warp;
  // The target vertex of every canonical vertex (468 entries), the relief (#V, mm along the
  // smooth normal, as RefinedFace::relief_mm), the refinement steps used.
  std::vector<int> canonical_to_vertex;
  Eigen::VectorXd relief_mm;
  RefinementSteps steps;
  // TargetFaceLandmarks() with vertices and world positions; mm_per_unit 1.
  LandmarkSet landmarks;
  // The proportions of the target and of the unwarped refinement (same resolution).
  FaceProportions proportions;
  FaceProportions canonical_proportions;
};

// Refines `canonical` (RefineFace), warps it as described above and moves it. Deterministic.
// Throws InvalidInput for bad options (and what RefineFace throws).
TargetFace MakeTargetFace(const CanonicalFace& canonical, const TargetFaceOptions& options);

// The proportions of a face given its canonical vertex map and rest positions (face frame, mm).
FaceProportions MeasureFaceProportions(const PositionsD& positions_mm,
                                       const std::vector<int>& canonical_to_vertex);

// The expressions of synth/expressions.h placed on the target's own geometry (face frame)
// and a timeline performed by it, moved into the world frame: what the target does when it
// makes the same expressions itself (the reference a retargeted performance is compared with).
// Throws what ExpressionModel and Perform throw.
MeshSequence PerformTargetFace(const TargetFace& target, const Timeline& timeline,
                               const ExpressionOptions& options = {});

// The target face `facecap synth` writes into a session (targets/face.ply, targets/landmarks.json):
// intercanthal width x 1.10, mouth width x 1.15, nose width x 1.08, nose length x 0.95, face
// width x 1.04, face height x 1.08, at 20 000 vertices (21 625 reached: the source has 48 601),
// seed 2, in the face frame (not moved).
TargetFaceOptions SessionTargetFaceOptions();

// Writes the target as a mesh (.ply) and its landmarks (landmarks.json) atomically. Throws IoError.
void WriteTargetFace(const TargetFace& target, const std::string& mesh_path,
                     const std::string& landmarks_path);

}  // namespace facecap
