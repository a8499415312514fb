// Landmarks from the mesh alone (`facecap landmarks --mesh M.ply`, when there are no images):
// pronasale (the nose tip) and endocanthion left and right (the inner eye corners), for a face
// mesh in any pose and at any scale, with plausibility checks.
//
// Method (every length relative to the face's size s = sqrt(surface area), so that the scale
// of the mesh does not matter until the inner eye corners give it):
//   1. The surface must be an open shell: its area-weighted mean normal (facecap's meshes have
//      normals out of the face) must be long (>= min_shell of the area), else it is not a face
//      (a closed surface's normals cancel).
//   2. Pronasale: the vertex of largest prominence, its height above the area-weighted centroid
//      of the surface within prominence_radius * s, along that neighbourhood's mean normal (the
//      nose sticks out of the face in every pose); only vertices at least that far from the
//      outline (the longest boundary loop) are considered: holes inside the face (a stereo
//      mesh's nostrils, 10 mm from the tip, mouth slit, alar creases) do not exclude the nose,
//      they only keep corner candidates corner_boundary_margin away. Then the face's forward
//      direction is the mean normal around it.
//   3. The mid-sagittal plane: the plane through the nose tip that maps the face best onto its
//      mirror image (a search over the angle about the forward direction, then mirror-ICP on
//      plane normal and offset). It gives the lateral axis up to its sign.
//   4. Endocanthia: curvature (core/curvature.h over patches of curvature_patch_mm at the scale
//      the canonical face's proportion en-en = 0.2 s implies; only the patch size depends on it)
//      with H smoothed over corner_smoothing * s. For both senses of "up" in the symmetry plane,
//      the mirror pair (a vertex and the vertex nearest its mirror image) in the window above
//      the nose tip (|x| 0.04-0.22 s, y 0.08-0.4 s, at least 0.03 s behind the tip; the
//      canonical face's corners lie at |x| 0.10, y 0.15, z -0.20) with the lowest sum of
//      smoothed H (most concave). The sense is the one whose mid-line between the pair is convex
//      across: the least smoothed H of the mid-line vertices within 0.025 s of the pair's height
//      is positive (the nasal bridge: +5.6 to +7.3 / s on the refined canonical face; the other
//      sense finds the mouth corners, between which the lips meet in a concave seam, -32 / s);
//      the more concave pair if both are. Each corner is then refined to the lowest H smoothed
//      over half the radius, within the radius.
//   5. Plausibility: the two corners' distances from the symmetry plane agree (asymmetry), the
//      intercanthal width lies within [min_intercanthal_mm, max_intercanthal_mm] when the unit is
//      known; in any case the depth of the nose tip in front of the corners, converted with the
//      scale the mean width implies, must be a plausible nose.
// Measured (tests/landmarks/mesh_landmarks_test.cc; random rotation, translation and scale
// 10^U(-2, 2); the results do not depend on the pose): endocanthion error 2.4 mm on the
// 468-vertex canonical face, 0.7 / 1.0 mm (left / right) on its 20 k-vertex refinement, 1.2 / 0.7
// mm with 0.05 mm of normal noise added; pronasale 0.0 / 0.4 mm; intercanthal width 38.7 mm
// against the true 37.3 mm; on frame 0 of the default synthetic session (50 k vertices,
// `facecap landmarks --mesh ground_truth/sequence.ply --units mm`) 0.87 / 0.68 mm, pronasale
// 0.25 mm; on the holed, decimated stereo mesh of a reconstruction (reconstruct/reference.ply,
// 20 k vertices, default session, `--units mm`) 0.93 / 1.67 mm, pronasale 2.30 mm (seed 1),
// 2.96 / 0.94 mm, pronasale 1.78 mm (seed 2). 0.6-1 s for 20 k vertices, 1.8 s for 50 k.
// A sphere, a paraboloid cap
// and a bump on a plane are refused with the check that failed. Limitation: the corners must be
// concave pits as on the canonical face. On core/'s procedural face-like surface (Gaussian eye
// sockets whose "inner corners" are no curvature feature) the sockets' floors are found, 17-19 mm
// from its corners, 64 mm apart, and accepted (without a known unit no check sees that 64 mm is too
// wide). Every failure throws InvalidInput saying which check failed, with the figures.
//
// Frames and units: the input mesh's own (any rotation, translation, scale); the face frame
// found is reported as unit axes in those coordinates (+x the face's left, +y up, +z out of the
// face, as in synth/canonical_face.h).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "core/landmarks_file.h"
#include "core/mesh.h"

namespace facecap {

struct MeshLandmarkOptions {
  // Smallest |area-weighted mean normal| / area of an open, face-like shell (a hemisphere
  // gives 0.5, the canonical face 0.8, a closed surface 0).
  double min_shell = 0.3;
  // Radius of the neighbourhood over which a vertex's prominence is measured, relative to
  // s = sqrt(surface area).
  double prominence_radius = 0.2;
  // Smallest nose prominence accepted, relative to the prominence radius.
  double min_prominence = 0.15;
  // Diameter of the curvature patch, mm at the provisional scale (the anthropometric mean
  // intercanthal width).
  double curvature_patch_mm = 4.0;
  // The corner search compares mean curvature smoothed over a ball of this radius, relative to
  // s (0.015 s = 2.8 mm on the canonical face): robust to noise, still sharper than the corner.
  double corner_smoothing = 0.015;
  // Corner candidates (and their mirror images) lie at least this far from every boundary,
  // the outline and holes alike, relative to s (0.03 s = 5 mm on a reconstruction): a hole's
  // rim gives one-sided curvature patches that can look like pits.
  double corner_boundary_margin = 0.03;
  // Then refine each corner to the minimum of H smoothed over half that radius, within it.
  bool refine_corners = true;
  // Intercanthal width, mm, giving the provisional scale when the unit is unknown.
  double intercanthal_mean_mm = 33.8;
  // The unit of the mesh when known (1 for millimetres); unset = unknown.
  std::optional<double> mm_per_unit;
  // Plausible intercanthal widths, mm (the populations of configs/anthropometry.yaml, mean
  // +- 3 sd, span 26.7 to 48.1 mm).
  double min_intercanthal_mm = 24.0;
  double max_intercanthal_mm = 50.0;
  // Largest |d_left - d_right| / width, d the corners' distances from the symmetry plane.
  double max_asymmetry = 0.2;
  // Plausible depth of the nose tip in front of the inner eye corners, mm at the scale the
  // mean width implies (the canonical face: about one width, 35 mm).
  double min_nose_depth_mm = 10.0;
  double max_nose_depth_mm = 50.0;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

struct MeshLandmarks {
  int pronasale = -1;
  int endocanthion_left = -1;  // at the face's left (+x of the face frame)
  int endocanthion_right = -1;
  Eigen::Vector3d pronasale_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d endocanthion_left_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d endocanthion_right_position = Eigen::Vector3d::Zero();
  // The face frame found, unit axes in mesh coordinates (right-handed: left = up x forward).
  Eigen::Vector3d left_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d up_axis = Eigen::Vector3d::UnitY();
  Eigen::Vector3d forward_axis = Eigen::Vector3d::UnitZ();
  // Figures of the checks: face size s (mesh units), intercanthal width (mesh units), nose
  // prominence / prominence radius, asymmetry, RMS distance of the mirrored face from itself
  // relative to s, and the nose tip's depth in front of the corners relative to the width.
  double face_size = 0;
  double intercanthal_units = 0;
  double prominence = 0;
  double asymmetry = 0;
  double mirror_rms = 0;
  double nose_depth_ratio = 0;
  // The scale: options.mm_per_unit when given, else intercanthal_mean_mm / width.
  double mm_per_unit = 0;
  bool scale_known = false;

  // pronasale, endocanthion_left, endocanthion_right with vertices and positions, and the scale.
  LandmarkSet ToLandmarkSet() const;
};

// Finds the landmarks as described above. Throws InvalidInput (invalid options, a mesh that is
// not a face: which check failed and its figures) and TopologyError (fewer than 100 vertices or no
// triangles).
MeshLandmarks FindMeshLandmarks(const Mesh& mesh, const MeshLandmarkOptions& options = {});

}  // namespace facecap
