// Evaluation of the capture and reconstruct stages against a synthetic session's ground truth
// (`facecap evaluate reconstruct SESSION`): how well the rig was calibrated and synchronized, how
// close the reference mesh and every tracked frame lie to the true surface, how much of the seen
// face the reconstruction covers, how far tracked vertices drift from the skin point they started
// on, and how long reconstruction took; each figure against its goal (stated for the
// default synthetic session; other sessions get the same table, read it with that in mind).
//
// Reads
//   SESSION/session.yaml                 frames and the ground_truth folder (capture/session.h)
//   SESSION/capture/rig.yaml, sync.json  the calibrated rig (world = camera 0's frame) and the
//                                        zero frames found by capture
//   GT/rig.yaml, GT/sync.json            the true rig (its own world frame) and, per camera of the
//                                        "face" take, flash_video_frame and
//                                        first_performance_video_frame
//   GT/sequence.ply + GT/sequence.pc2    the true mesh of every performance frame k = 0, 1, ...
//   SESSION/reconstruct/reference.ply    the reference-frame mesh (mm, calibrated world)
//   SESSION/reconstruct/sequence.ply + sequence.pc2   the tracked sequence, one topology; frame
//                                        i is synchronized frame first_frame + i
//   SESSION/reconstruct/reconstruct.json (required) first_frame, frame_count, reference_frame
//                                        and seconds {"reference", "tracking", "total",
//                                        "per_frame"}; every key is optional (a missing one =
//                                        figure not reported; the frames then come from the
//                                        PC2's start frame)
//
// Frames. The true synchronized timeline has the flash at frame 0 (without a flash, video frame
// 0), so ground-truth frame k is synchronized frame s_true + k with
// s_true = first_performance_video_frame(c) - flash_video_frame(c), the same for every camera.
// Capture's sync error of camera c, in frames, is zero_frame(c) - flash_video_frame(c) (- 0
// without a flash).
//
// Alignment. The calibrated world (camera 0's frame) is mapped into the true world by the rigid
// transform (no scale: both are in mm) that best fits, by name, each calibrated camera onto the
// true one through three points: its centre, and the centre plus axis_length_mm along its optical
// axis and along its image x axis (so that the rotation is determined even by two cameras).
// Every reconstructed position is carried into the true world by it before it is measured.
//
// What is measured (millimetres unless stated):
//   cameras    reprojection RMS (rig.yaml's, px), centre error, rotation error (degrees), focal
//              length error (%, mean of fx and fy), principal point error (px), sync error
//   geometry   per vertex of the reference mesh and of every tracked frame, the distance to the
//              true surface of the corresponding true frame (exact closest point on the
//              triangles, core/surface_locator.h); signed along the true
//              triangle's normal (+ = outside the skin) for the mean and the picture
//   refit      the reference geometry once more after the rigid transform that best fits the
//              (aligned) reference mesh onto the true surface (point-to-point ICP over the
//              vertices within refit_max_distance_mm): what is left is the error of the shape;
//              the difference to the geometry figure is the pose error that calibration (the
//              gauge of the alignment) leaves. Reported, not a goal
//   coverage   the true reference-frame mesh's area that the cameras see: a vertex counts as
//              seen when its normal faces at least min_visible_cameras true cameras with
//              cosine >= min_view_cosine and it projects into their images. This simple test
//              ignores occlusion (a nose hiding a cheek counts as seen); seen area within
//              coverage_distance_mm of the (aligned) reference mesh / seen area
//   drift      per tracked vertex, its closest true-surface point at the reference frame (the
//              tracked frame there; tracked frame 0 when the reference lies outside the range) (a
//              triangle and barycentric coordinates) is carried with the true mesh to frame t
//              (the same triangle and barycentrics on true frame t); drift at t is the distance
//              between the tracked vertex and that carried point. It includes the vertex's
//              distance from the surface. Footpoint drift, reported beside it, is the distance
//              between the carried point and the vertex's closest true point at t: sliding
//              along the skin shows in both, an offset off the skin only in drift (footpoint
//              drift is 0 at the reference frame by construction)
//   timing     seconds per tracked frame after the reference: reconstruct.json's
//              seconds.per_frame, else seconds.tracking / (frame_count - 1)
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "core/option_table.h"
#include "core/rigid.h"
#include "core/sequence.h"

namespace facecap {

struct ReconstructEvaluationOptions {
  // Length of the axis segments that fix the rotation of the alignment, mm.
  double axis_length_mm = 100.0;
  // Coverage: a true vertex is seen by a camera when the cosine between its normal and the
  // direction to the camera centre is at least this ...
  double min_view_cosine = 0.3;
  // ... and it is seen when that holds for at least this many cameras.
  int min_visible_cameras = 2;
  // A seen true vertex is covered when the reconstruction passes within this distance, mm.
  double coverage_distance_mm = 1.0;
  // Rigid refit of the reference mesh (see the header comment): iterations, and the distance
  // beyond which a vertex is left out of the fit, mm.
  int refit_iterations = 30;
  double refit_max_distance_mm = 2.0;

  // Goals (for the default synthetic session).
  double goal_reprojection_rms_px = 0.3;  // every camera
  double goal_camera_centre_mm = 0.5;     // every camera
  double goal_geometry_rms_mm = 0.5;      // reference frame and all tracked frames
  double goal_drift_rms_mm = 0.5;         // at the last tracked frame
  double goal_seconds_per_frame = 1.0;    // tracking, per frame after the reference

  // The picture (geometry_error.png): size in pixels, and the error (mm) shown at full colour
  // (0 = the 95th percentile of the reference frame's unsigned error, at least 0.05 mm).
  int image_width = 900;
  int image_height = 900;
  double colour_limit_mm = 0.0;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<ReconstructEvaluationOptions>& Describe();
};

// Statistics of a set of distances, mm. count = 0: nothing measured (the figures are 0).
struct DistanceStats {
  int count = 0;
  double rms_mm = 0.0;
  double p95_mm = 0.0;
  double max_mm = 0.0;
  // Mean of the signed distances, where the figure is signed (geometry); else 0.
  double mean_signed_mm = 0.0;
};

// Of the distances (and optionally signed values, same length, for the mean); throws
// InvalidInput when the lengths differ. The 95th percentile is the nearest-rank one.
DistanceStats ComputeDistanceStats(const std::vector<double>& distances_mm,
                                   const std::vector<double>& signed_mm = {});

struct CameraEvaluation {
  std::string name;
  // rig.yaml's reprojection RMS, px; negative when rig.yaml does not give one.
  double reprojection_rms_px = -1.0;
  double centre_error_mm = 0.0;      // after alignment
  double rotation_error_deg = 0.0;   // after alignment
  double focal_error_percent = 0.0;  // 100 (f / f_true - 1), f the mean of fx and fy (signed)
  double principal_point_error_px = 0.0;
  int sync_error_frames = 0;  // zero_frame - true zero frame (0 when right)
};

struct FrameEvaluation {
  int frame = 0;        // synchronized frame
  int truth_frame = 0;  // ground-truth performance frame
  DistanceStats geometry;
  DistanceStats drift;
  DistanceStats footpoint_drift;
};

// A row of the goal table.
struct GoalCheck {
  std::string figure;
  std::string unit;
  double goal = 0.0;
  // Not reported (e.g. no timing in reconstruct.json): neither passes nor fails.
  bool reported = false;
  double measured = 0.0;
  bool pass = false;
};

// The tracked frames a report shows (tracked indices into a PC2 of num_samples frames), in this
// order and without repeats: "first" (0), "largest motion" (the frame whose vertices lie farthest
// from tracked frame `anchor`, RMS over the vertices) and "last" (num_samples - 1); a frame that is
// two of these carries both names ("largest motion, last"). Throws InvalidInput when the cache is
// empty or `anchor` is not one of its frames.
struct ShowcaseFrame {
  int index = 0;             // tracked frame
  std::string role;          // "first", "largest motion", "last", or two of them
  double motion_rms_mm = 0;  // RMS distance of its vertices from the anchor frame's
};
std::vector<ShowcaseFrame> ShowcaseFrames(const PointCache& cache, int anchor);

struct ReconstructEvaluation {
  std::string session;  // the session folder
  // Calibrated world (camera 0's frame) -> true world, and the RMS residual of the fit, mm.
  RigidTransform truth_from_calibrated;
  double alignment_rms_mm = 0.0;
  std::vector<CameraEvaluation> cameras;

  // Frames: ground-truth frame k is synchronized frame truth_offset + k.
  int truth_offset = 0;
  int truth_frames = 0;
  int first_frame = 0;  // synchronized frame of tracked frame 0
  int frame_count = 0;
  int reference_frame = 0;  // synchronized
  int reference_vertices = 0;
  int tracked_vertices = 0;

  // The reference mesh against the true reference frame; per vertex, the signed distance (mm)
  // to the true surface (the picture's colours).
  DistanceStats reference_geometry;
  std::vector<double> reference_signed_error_mm;
  // The reference's vertices apart by reference.ply's `measured` property (all measured, and
  // filled_vertices 0, when the file has none): stereo-supported and filled surface.
  int measured_vertices = 0;
  int filled_vertices = 0;
  DistanceStats measured_geometry;
  DistanceStats filled_geometry;
  // After the rigid refit; the refit's rotation (degrees) and translation (mm) in the true world.
  DistanceStats reference_geometry_refit;
  double refit_rotation_deg = 0.0;
  double refit_translation_mm = 0.0;
  // Coverage (see the header comment): seen area / true area, covered seen area / seen area.
  double seen_area_fraction = 0.0;
  double coverage = 0.0;

  std::vector<FrameEvaluation> frames;
  // The per-vertex signed distances (mm, as reference_signed_error_mm) of the ShowcaseFrames
  // (anchored at the drift anchor), for the report's renders.
  struct ShowcaseErrors {
    ShowcaseFrame frame;
    std::vector<double> signed_error_mm;
  };
  std::vector<ShowcaseErrors> showcase;
  // The error shown at full colour (options.colour_limit_mm, else the reference's p95, at least
  // 0.05 mm): geometry_error.png's and the report's scale.
  double colour_limit_mm = 0.0;
  // Over every vertex of every tracked frame.
  DistanceStats tracked_geometry;
  // The drift at the last tracked frame.
  DistanceStats last_drift;

  // From reconstruct.json; unset when not reported.
  std::optional<double> seconds_reference, seconds_tracking, seconds_total, seconds_per_frame;

  std::vector<GoalCheck> goals;
  double seconds = 0.0;  // the evaluation's own wall time

  // The goal table and the main figures, for people.
  std::string ToText() const;
};

// The transform (no scale) that maps each camera of `calibrated` onto the camera of the same name
// in `truth` (centre, centre + axis_length_mm along the optical axis and along the image x
// axis); `rms_mm`, when given, receives the RMS residual over those points. Throws InvalidInput
// when the rigs do not have the same camera names (naming the first that lacks its match).
RigidTransform AlignRigs(const CameraRig& calibrated, const CameraRig& truth,
                         double axis_length_mm = 100.0, double* rms_mm = nullptr);

// Measures everything above; writes nothing. Throws IoError for a missing folder or file
// (no ground truth, no reconstruct/ folder, ...) and InvalidInput for inconsistent input
// (camera names that differ, tracked frames outside the ground truth, vertex counts that differ
// between sequence.ply and sequence.pc2, frame counts that disagree with reconstruct.json), with
// one line naming the file and the figures.
ReconstructEvaluation EvaluateReconstruct(const std::string& session_folder,
                                          const ReconstructEvaluationOptions& options = {});

// EvaluateReconstruct, then writes out_dir (default SESSION/evaluation/reconstruct):
//   evaluation.json       every figure, per camera and per frame, and the goal table
//   geometry_error.png    the reference mesh coloured by its signed error, a colour scale, and a
//                         plot of drift RMS per frame
//   vertex_errors.json    per-vertex signed distances to the true surface, mm (rounded to
//                         0.001), for the report's renders (report/report_renders.h):
//                         {"units", "colour_limit_mm",
//                          "reference": {"frame", "vertices", "geometry": {rms_mm, ...},
//                                        "signed_error_mm": [...]},
//                          "frames": [{"index" (tracked), "frame" (synchronized), "truth_frame",
//                                      "role", "motion_rms_mm", "geometry": {rms_mm, ...},
//                                      "signed_error_mm": [...]}, ...]}
//                         (reference: reconstruct/reference.ply's vertices; frames:
//                         reconstruct/sequence.ply's, the ShowcaseFrames)
// The folder is written under a temporary name beside it and renamed when complete (replacing
// an earlier evaluation only then). Throws what EvaluateReconstruct throws, and IoError when the
// folder cannot be written; nothing is left at out_dir then.
ReconstructEvaluation RunReconstructEvaluation(const std::string& session_folder,
                                               const ReconstructEvaluationOptions& options = {},
                                               const std::string& out_dir = "", bool force = false);

}  // namespace facecap
