// Multi-view triangulation of one point seen by several cameras of a calibrated rig
// (capture/camera_rig.h): the linear (DLT) solution, Gauss-Newton on the distorted pixel
// residuals, and rejection of the view that disagrees most, for the tracker's data term
// (reconstruct/tracking.h) and the landmarks (landmarks/multiview_landmarks.h). World frame, mm;
// pixels in OpenCV's convention.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "capture/camera_rig.h"
#include "core/option_table.h"

namespace facecap {

struct TriangulationOptions {
  // A vertex gets a data term only when at least this many cameras see it (>= 2).
  int min_views = 2;
  // While the largest reprojection residual of a view exceeds this (pixels), that view is dropped
  // and the point re-triangulated (as long as min_views remain; else the vertex gets no target).
  double max_residual_px = 1.5;
  // Gauss-Newton iterations on the pixel residuals after the linear (DLT) solution.
  int gauss_newton_iterations = 5;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<TriangulationOptions>& Describe();
};

// One camera's observation of a point: the distorted pixel (OpenCV convention).
struct PointObservation {
  int camera = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

struct TriangulatedPoint {
  // False when fewer than min_views views remain or the geometry is degenerate (parallel rays,
  // the point behind a camera); the other fields are then meaningless.
  bool valid = false;
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();  // mm
  // RMS over the views used of the pixel residual |Project(point) - pixel|.
  double rms_residual_px = 0.0;
  // Per observation (in input order): whether it was used.
  std::vector<bool> used;
  int views_used = 0;
};

// Multi-view triangulation as described above (DLT, Gauss-Newton, rejection of the worst view).
// Throws InvalidInput for a camera index outside the rig or invalid options.
TriangulatedPoint TriangulatePoint(const CameraRig& rig,
                                   const std::vector<PointObservation>& observations,
                                   const TriangulationOptions& options = {});

}  // namespace facecap
