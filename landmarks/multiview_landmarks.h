// Landmarks in 3D from 2D detections in several calibrated views and several frames, snapped
// onto a tracked mesh sequence (one topology).
//
// Per frame and landmark: the detections' pixels (face_detector.h) are triangulated across the
// views with capture/triangulation.h's TriangulatePoint (DLT on undistorted coordinates, then
// Gauss-Newton on the distorted pixel residuals; the worst view is dropped while its residual
// exceeds max_residual_px), and the point is snapped onto that frame's mesh (the nearest surface
// point, core/surface_locator.h; optionally refined to the surface point that
// best fits the detections, see fit_on_surface). Because the sequence is in correspondence, the
// surface point (triangle, barycentric coordinates) carries over to the reference frame 0: every
// frame gives an estimate of the same material point, and the estimates should coincide (the
// inner eye corners barely move on the skin while the lids do). Stability: estimates farther
// than max_frame_deviation_mm from the frames' component-wise median (in frame 0) are rejected,
// the rest averaged, the mean snapped onto frame 0's surface and then to its nearest vertex,
// which the landmark keeps through the sequence.
//
// Measured (tests/landmarks/multiview_landmarks_test.cc: known vertices of a moving mesh projected
// into the 3-camera arc with 0.5 px of noise, one view 25 px off, one frame's corner 4 mm off):
// the true vertices come out 0.08-0.13 mm from the truth, the wrong view dropped, the wrong frame
// rejected. On rendered sessions with dlib's detections see landmarks_stage.h.
//
// Frames and units: world frame of the rig (capture/camera_rig.h), millimetres; pixels OpenCV's.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/triangulation.h"
#include "core/option_table.h"
#include "core/sequence.h"
#include "landmarks/face_detector.h"

namespace facecap {

// Triangulation options for 2D landmarks: dlib's points scatter by 1-2 px in front views and are
// biased by up to 6 px at 35 degrees (the far eye corner), so views above 3 px are dropped.
inline TriangulationOptions LandmarkTriangulationOptions() {
  TriangulationOptions options;
  options.min_views = 2;
  options.max_residual_px = 3.0;
  return options;
}

struct MultiViewLandmarkOptions {
  // Triangulation across views (see LandmarkTriangulationOptions).
  TriangulationOptions triangulation = LandmarkTriangulationOptions();
  // A triangulated point farther than this from the mesh (mm) is not a point of the face (a
  // wrong detection, or views that disagree: dlib's small disagreements between views are
  // amplified along depth, and some frames triangulate 5-9 mm off the surface): rejected.
  double max_surface_distance_mm = 5.0;
  // Where every frame's point lies off the mesh (the reconstruction does not reach the landmark:
  // smooth skin its stereo found no depth on, the shaded side), the landmark comes from the
  // views and the rig alone: the frames' triangulations within this distance of the mesh (mm),
  // each carried to frame 0 by the motion of its nearest surface point, fused as below. Such a
  // landmark is marked (LandmarkEstimate::from_rig) and claims no vertex. 0 = off.
  double max_rig_distance_mm = 25.0;
  // Instead of the nearest surface point, fit the surface point whose projections best match
  // the detections (2 unknowns on the surface instead of 3 in space; leave-one-out dropping of
  // views above max_residual_px). Measured, endocanthion error left / right: on the default
  // synthetic session (4 cameras, 12 frames) 0.49 / 0.97 mm against 0.58 / 0.97 mm for the nearest
  // point; on the 3-camera test session 0.48 / 1.94 against 0.48 / 0.78 mm (with 3 views, one
  // of them the far side's biased corner, 2 remain and their bias moves the point along the
  // surface). So off by default.
  bool fit_on_surface = false;
  // Stability over frames: estimates farther than this from the median (mm, in frame 0) are
  // rejected as bad detections.
  double max_frame_deviation_mm = 1.5;
  // Robust per-view rejection over the frames: after fusing, each camera's median distance
  // (pixels) between its detections and the projections of the fused material point is its
  // bias; the most biased camera is left out of that landmark and the frames fused again when
  // its bias exceeds this and view_bias_ratio times the other cameras' median bias (and
  // min_views cameras remain). dlib
  // puts the far eye's inner corner 4-12 px off at 35 degrees (the nasal bridge hides it) where
  // the other views stay within 2-4 px; per frame that view is not always the worst one, and it
  // pulled the right corner 1.4 mm outwards on the default session. 0 = off.
  double max_view_bias_px = 3.0;
  // See max_view_bias_px: how much more biased than the others' median a view must be.
  double view_bias_ratio = 1.5;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<MultiViewLandmarkOptions>& Describe();
};

// The detections of one frame: per camera of the rig, the face found (none when no face was
// found or it was rejected).
struct FrameDetections {
  int sequence_frame = 0;  // index into the mesh sequence
  std::vector<std::optional<FaceDetection2d>> views;
};

struct LandmarkEstimate {
  std::string name;
  int vertex = -1;                                            // nearest vertex, frame 0
  Eigen::Vector3d vertex_position = Eigen::Vector3d::Zero();  // that vertex in frame 0, mm
  Eigen::Vector3d surface_point = Eigen::Vector3d::Zero();    // the surface point in frame 0, mm
  // From the views and the rig alone (see max_rig_distance_mm): then vertex is -1, and
  // surface_point and vertex_position are the fused triangulation, off_mesh_mm from the mesh.
  bool from_rig = false;
  double off_mesh_mm = 0;
  int frames_used = 0;                                        // frames whose estimate was kept
  int frames_rejected = 0;      // frames whose estimate failed the stability test
  int frames_failed = 0;        // frames without an estimate (too few views, views disagree,
                                // off the mesh unless from_rig)
  double spread_mm = 0;         // RMS distance of the kept estimates from the result (frame 0)
  double mean_views = 0;        // views used per kept frame
  double mean_residual_px = 0;  // RMS reprojection residual, mean over the kept frames
  // Per camera of the rig: the median distance of its detections from the projections of the
  // (first) fused point, pixels; -1 where it saw no face. See max_view_bias_px.
  std::vector<double> view_bias_px;
  std::vector<std::string> excluded_cameras;  // views left out for their bias
};

// Triangulates, snaps and fuses each named landmark (names of kNamed68Points). Landmarks that no
// frame could triangulate are left out of the result, with a warning in `failures`. Throws
// InvalidInput for invalid options, detections whose view count differs from the rig's, a frame
// outside the sequence or an unknown name.
std::vector<LandmarkEstimate> TriangulateLandmarks(const CameraRig& rig,
                                                   const MeshSequence& sequence,
                                                   const std::vector<FrameDetections>& detections,
                                                   const std::vector<std::string>& names,
                                                   const MultiViewLandmarkOptions& options = {},
                                                   std::vector<std::string>* failures = nullptr);

}  // namespace facecap
