// Retargeting (the paper's second purpose of the feature points): the recorded
// mimicry of one face carried over to another face with other proportions and another topology,
// through the anthropometric landmarks (`facecap retarget`).
//
// Method (source: a tracked sequence, its landmarks and feature points; target: a mesh and its
// landmarks, given or found by the mesh-only path of landmarks/mesh_landmarks.h):
//   1. Correspondence. The landmarks both faces name (at least endocanthion_left/right and
//      pronasale) give a similarity (Umeyama: rotation, translation, one scale) of the source
//      neutral (frame 0) onto the target; with 5 or more, a thin-plate spline (3D kernel
//      phi(r) = r, with its affine part, exact at the landmarks) takes up the rest. Every
//      source vertex is warped; a feature point lands on the target vertex nearest to the closest
//      point of the target surface (core SurfaceLocator) to its warped position. Optionally the
//      warped source is refined onto the target surface by non-rigid ICP (reconstruct/register.h)
//      before that projection (`nonrigid_icp`; measured in docs/retarget.md: on by default).
//   2. Head motion. Per source frame, the rigid pose of the feature points onto frame 0 (robust
//      weighted Kabsch: uniform, then w = 1 / (1 + (r / median r)^2), twice) is removed; the
//      displacements left are the expression.
//   3. Transfer. Each feature point's displacement is turned into the target's frame by the
//      similarity's rotation (with `align_normals`, then by the smallest rotation that takes the
//      source's vertex normal so rotated onto the target's vertex normal; near the eyes, with
//      `align_lids`, by the rotation between the two faces' lid axes), and scaled by
//      the region's anthropometric ratio target/source: the eyes by the intercanthal width (en-en),
//      the mouth by the mouth width (ch-ch; the face's ratio when a face lacks the cheilia), the
//      nose by the nose length (pronasale to the inner corners' midpoint; times the nose width
//      ratio, square-rooted, when both name alar_curvature_left/right), the rest by the face size
//      (the similarity's scale over all common landmarks). Regions are smooth bumps on the
//      target's neutral (1 within an inner radius, a smoothstep to 0 at the outer one, radii
//      relative to the target's intercanthal or mouth width), blended with the face's ratio.
//   4. Head motion restored: the source's rotation conjugated by the landmark rotation, its
//      translation rotated and scaled by the face size.
//   5. Dense motion of the target from its feature points: RBF interpolation on the target's own
//      geometry (interpolate/rbf.h; the target has no training frames).
// Units: the source in its own units, the target in its own; ratios are target units per source
// unit, so the output is in the target's units (mm_per_unit of the target's landmarks file, else
// the source's).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/landmarks_file.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "core/sequence.h"
#include "export/gltf_export.h"
#include "interpolate/geodesic_cut.h"
#include "interpolate/rbf.h"
#include "select/feature_points_file.h"

namespace facecap {

struct RetargetOptions {
  // Refine the landmark warp of the source neutral onto the target surface by non-rigid ICP
  // (reconstruct/register.h, the landmarks pinned) before projecting the feature points.
  // Measured on the canonical face with other proportions and 7 session landmarks
  // (tests/animate/retarget_test.cc, docs/retarget.md): the feature points' correspondence error
  // is 2.69 mm RMS without, 0.84 mm with it (the warp alone leaves the points 4.3 mm RMS off the
  // target surface), so on by default.
  bool nonrigid_icp = true;
  // Turn each displacement by the rotation between the source's and the target's vertex normals
  // after the landmark rotation. Measured off by default (docs/retarget.md): it turns the lid
  // margins' motion, where the normals change fastest, out of the closing direction. Eye closure
  // agreement with / without: test 0.907 / 0.948 and 0.927 / 0.968, default session 1.006 / 0.996
  // and 0.907 / 0.959 (mouth 1.000 / 0.996 and 1.016 / 1.009); normals averaged over 2-16 mm
  // first did not close the gap (0.913-0.935).
  bool align_normals = false;
  // Turn the eye region's displacements by the rotation taking the source's lid axis
  // (palpebrale inferius to superius, after the landmark rotation) onto the target's, fully
  // within the eye's inner radius and fading out to its outer one, when both faces name those
  // landmarks: a lid closing along its own axis closes the target's along the target's.
  // Measured (docs/retarget.md), eye closure agreement without / with: test 0.948 / 0.962 and
  // 0.968 / 0.971; default session 0.882 / 0.978 and 0.983 / 1.022 (the detected left lid
  // landmarks 1 mm off, the axes turned 13 degrees); the mouth unchanged.
  bool align_lids = true;
  // Region radii (inner: full region ratio; outer: none), relative to the target's intercanthal
  // width (eyes, nose) or mouth width (mouth). Eye regions are centred at the eye (midpoint of
  // endocanthion and exocanthion, or 0.7 en-en outside the inner corner without exocanthia),
  // the mouth at the cheilia's midpoint, the nose at the pronasale.
  double eye_inner = 0.45;
  double eye_outer = 0.9;
  double mouth_inner = 0.55;
  double mouth_outer = 1.1;
  double nose_inner = 0.35;
  double nose_outer = 0.7;
  // Thin-plate regularisation (added to the kernel diagonal, in target units): 0 interpolates
  // the landmarks exactly.
  double tps_regularization = 0.0;
  // A feature point whose warped position lies farther than this from the target surface,
  // relative to the target's intercanthal width, has no counterpart (the target does not cover
  // that part of the face): dropped, and counted in the figures.
  double max_projection = 0.5;
  // The target's dense motion from its feature points, on the target's edges cut along the lip
  // and lid lines (interpolate/geodesic_cut.h) when `cut` is on and the target's landmarks allow it
  // (cheilia and labiale superius / inferius for the mouth, endo- and exocanthia for the eyes;
  // otherwise uncut, said in the figures). Measured on the test target: eye closure kept 52 % of
  // the ratio-scaled source motion without the cut, see docs/retarget.md.
  RbfOptions rbf;
  bool cut = true;
  GeodesicCutOptions cut_options;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<RetargetOptions>& Describe();
};

struct RetargetSource {
  // The tracked sequence (frame 0 is the neutral the correspondence is built on).
  MeshSequence sequence;
  // Its landmarks, resolved (every entry has a vertex and a position).
  LandmarkSet landmarks;
  // The feature points (vertices of the sequence's topology).
  FeaturePointsFile feature_points;
};

struct RetargetTarget {
  Mesh mesh;
  // Resolved landmarks of the mesh.
  LandmarkSet landmarks;
  // Where they came from: "given" (a landmarks.json) or "mesh-only".
  std::string landmarks_origin = "given";
};

struct RetargetRatio {
  std::string region;   // "eyes", "mouth", "nose", "face"
  std::string measure;  // what was compared, "endocanthion_left-endocanthion_right"
  double source = 0;    // length in source units
  double target = 0;    // length in target units
  double ratio = 1;     // target / source (the face's when the measure is missing)
};

// A distance between two target landmarks and the source vertices that correspond to them,
// through the performance: the goal for the mouth opening and the eye closure.
struct RetargetMeasure {
  std::string name;                      // "mouth_opening", "eye_closure_left", ...
  std::string first, second;             // target landmark names
  int source_vertices[2] = {-1, -1};     // of the source topology
  int target_vertices[2] = {-1, -1};
  std::vector<double> source_distance;   // per frame, source units
  std::vector<double> target_distance;   // per frame, target units
  int source_peak_frame = 0;             // largest |d(f) - d(0)|
  int target_peak_frame = 0;
  double source_change = 0;              // d(peak) - d(0)
  double target_change = 0;
  // The peaks agree: the same frame, or a plateau: each curve at the other's peak frame within
  // 1 % of its own peak change (a pose held over frames whose values differ by less, e.g. 27.007
  // and 27.009 mm on the default session, has no meaningful single peak frame).
  bool peaks_agree = false;
  double expected_ratio = 1;             // mean region scale of the two target vertices
  // (target_change / source_change) / expected_ratio: 1 keeps the performance exactly.
  double agreement = 0;
};

// The target's dense motion against the source's, vertex by vertex rather than at the feature
// points: each target vertex whose closest point on the warped source lies within max_projection
// (and not on the source's border) should move as the source does there (barycentric, head
// motion removed), transferred as the feature points are (landmark rotation, region scale, head
// motion restored). RMS over the region's vertices and every frame. It measures what the
// feature points and the target's interpolant lose (the measures' landmarks are feature points
// themselves, so their motion is the transfer's alone).
struct RetargetDenseCheck {
  std::string region;     // "eyes" / "mouth" (within the region's inner radius), "face" (all)
  int vertices = 0;       // covered target vertices in it
  double rms_error = 0;   // target units
  double rms_motion = 0;  // of the expected displacements (head motion removed), target units
  double relative = 0;    // rms_error / rms_motion
};

struct RetargetResult {
  MeshSequence sequence;                 // target topology and every frame (target units)
  std::vector<int> target_feature_vertices;
  std::vector<int> source_feature_vertices;  // the source feature point of each
  std::vector<std::string> feature_names;    // landmark names of feature points ("" else)
  int dropped_features = 0;  // no counterpart on the target (max_projection) or a repeated vertex
  std::vector<std::string> common_landmarks;
  std::vector<RetargetRatio> ratios;
  double face_scale = 1;     // the similarity's scale (target units per source unit)
  // Fit residuals, target units: the similarity at the landmarks (RMS), the warped feature
  // points' distance from the target surface (RMS, max), the feature points' distance from the
  // target vertex they landed on (RMS).
  double similarity_rms = 0;
  double projection_rms = 0, projection_max = 0;
  double snap_rms = 0;
  bool nonrigid_icp = false;
  double icp_rms = 0;        // after ICP (when used): source to target surface, RMS
  // The cut of the target's graph: edges across the lips and the lids, and what was not cut.
  int cut_mouth_edges = 0, cut_eye_edges = 0;
  std::string cut_note;
  // Per target feature point: its region scale (min, mean, max over the points).
  double scale_min = 1, scale_mean = 1, scale_max = 1;
  std::vector<double> lid_turn_degrees;  // per eye with both lid landmarks on both faces
  std::vector<double> feature_scale;
  std::vector<RetargetMeasure> measures;
  std::vector<RetargetDenseCheck> dense_checks;
  std::string landmarks_origin;
  double seconds_correspondence = 0, seconds_transfer = 0, seconds_dense = 0, seconds_total = 0;
  std::string ToText() const;  // the one-screen summary
};

// Runs the method above in memory. Throws InvalidInput for bad options, landmarks that are
// missing on either side (one line naming what is missing), feature points outside the source
// topology; TopologyError from the RBF (a singular system).
RetargetResult Retarget(const RetargetSource& source, const RetargetTarget& target,
                        const RetargetOptions& options);

// `facecap retarget`: files in, the output folder out.
struct RetargetJob {
  std::string source;  // the session folder
  // Overrides of the session's files (empty: SESSION/reconstruct/sequence.ply + .pc2,
  // SESSION/landmarks/landmarks.json, SESSION/select/feature_points.json).
  std::string sequence, cache, source_landmarks, feature_points;
  std::string target;            // mesh (.ply/.obj)
  std::string target_landmarks;  // landmarks.json; empty: the mesh-only landmark path
  // The target mesh's unit for the mesh-only path (mm per unit; unset: from the anthropometric
  // intercanthal width, as `facecap landmarks --mesh`).
  std::optional<double> target_mm_per_unit;
  std::string out_dir;
  // Write into an existing out_dir that holds other files, beside them (core/output_folder.h).
  bool force = false;
  std::string out_flag = "--out";  // the flag that named out_dir, for messages
  double frames_per_second = 0;  // 0: the source sequence's rate
  RetargetOptions options;
  GlbOptions glb;
};

// Reads the inputs, runs Retarget and writes the output folder as a whole (core/files.h
// StagingFolder): target.ply (topology, neutral), target.pc2, target.glb, retarget.json (the
// figures of RetargetResult, with the landmark correspondences and timings) and
// feature_points.json (the target's feature points: vertex, role and name of the source point,
// source_vertex, position). Throws IoError / InvalidInput (a missing input named with what makes
// it: "run facecap select"), nothing written then.
RetargetResult RunRetarget(const RetargetJob& job);

}  // namespace facecap
