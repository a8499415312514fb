// Multi-camera calibration from ChArUco footage: every camera of a rig films the same ChArUco
// board (capture/charuco_board.h) moved through the capture volume, in synchronized frames; the
// board's corners are detected in every frame (OpenCV's ArUco/ChArUco detector), each camera's
// intrinsics are initialised on its own (cv::calibrateCamera), the cameras are chained into one
// frame through the frames they share (board poses from cv::solvePnP), and one bundle adjustment
// (Ceres, robust loss) refines every camera's intrinsics (fx fy cx cy k1 k2 p1 p2 [k3]), every
// camera's pose and every board pose together.
//
// Frames, units, pixels: as capture/camera_rig.h (millimetres; camera frames and pixel
// coordinates follow OpenCV, the centre of pixel (i, j) at (i, j)). A calibration cannot know the
// face frame of the synthetic rig: the world frame of its output is, by choice
// (CalibrationOptions::world_board_frame),
//   - camera 0's frame (the default): origin at camera 0's centre, x to its image's right, y down
//     its image, z along its optical axis; camera 0 gets R = I, t = 0; or
//   - the board as it stood in one chosen frame: origin at the middle of its squares
//     (CharucoBoard::CenterInBoard), x along the rows of squares, y up the printed board, z out of
//     its printed side. A board held upright, facing the cameras, where the face will be gives
//     the axes of the face frame (+x the face's left, +y up, +z towards the cameras).
// The scale comes from the board: lengths are millimetres as CharucoBoardOptions::square_mm says.
//
// Accuracy on the synthetic rig (tests/capture/calibration_test.cc: the default arc rig of 4
// cameras at 640x480 filming 30 poses of the default trajectory, rendered with sensor noise):
// reprojection RMS 0.1 px, focal lengths within 0.05 %, baselines within 0.03 %, principal points
// within about 2 px (boards tilted up to 35 degrees over part of the image fix them no better; each
// camera's rotation, 0.1 to 0.16 degrees off, compensates), so that the face's volume projects
// within 0.1 px of the truth and triangulates within 0.04 mm.
//
// The stages are separate so that detection can run per frame range (on a cluster) and the
// adjustment merges the detections: DetectCharuco (one image) -> DetectCalibrationFootage (all
// frames of all cameras) -> CalibrateRigFromDetections; CalibrateRig does all three.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/charuco_board.h"
#include "core/image.h"
#include "core/option_table.h"
#include "core/rigid.h"

namespace facecap {

// One chessboard corner of the ChArUco board found in an image.
struct CharucoCorner {
  // OpenCV's ChArUco corner id: the index into CharucoBoard::corners_in_board().
  int id = 0;
  // Where it is, pixels, in facecap's convention (capture/camera_rig.h: the centre of pixel (i, j)
  // at (i, j)), subpixel.
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

// The chessboard corners of `board` visible in `image` (8-bit RGB, converted to grey), sorted by
// id: ArUco markers (cv::aruco::detectMarkers), the chessboard corners between them
// (cv::aruco::interpolateCornersCharuco: local homographies of the markers, at least two markers
// next to each corner, then cv::cornerSubPix), moved into facecap's pixel convention. Empty when
// the board is not in the image. Throws InvalidInput for an empty image or one whose pixel buffer
// does not match its size.
//
// OpenCV 4.5.4 to 4.12 return every ChArUco corner (+0.5, +0.5) px off: they shift the estimates
// by -0.5 px before cv::cornerSubPix, which already works in absolute pixel coordinates, and by
// +0.5 px after (opencv_contrib#3024 introduced it, opencv/opencv#28380 removed it). Measured on
// Debian's OpenCV 4.6 with facecap's renderer against Camera::Project of the true corners (the
// default arc rig filming the default trajectory, sensor noise 1.5 grey levels): OpenCV's
// corners are off by (+0.486, +0.484) px on average over 4370 corners (50 poses), while the
// unrefined ArUco marker corners are off by (0.000, 0.004) px, so the renderer and Camera::Project
// agree and the shift is OpenCV's. DetectCharuco subtracts 0.5 px on those versions: the mean
// offset is then (-0.016, -0.016) px and the RMS error 0.12 px (2618 corners, 30 poses, as
// tests/capture/calibration_test.cc checks on the OpenCV it is built with). Re-refining OpenCV's
// corners with cv::cornerSubPix instead would not need the version, but fixed windows (3 to 8 px)
// gave 0.15 to 0.28 px RMS against the 0.12 px of OpenCV's windows sized to the markers.
std::vector<CharucoCorner> DetectCharuco(const Image& image, const CharucoBoard& board);

// What the detector found in the calibration footage of one camera.
struct CameraDetections {
  // The camera's name (unique in the rig, non-empty) and its image size in pixels.
  std::string name;
  int width = 0;
  int height = 0;
  // frames[k]: the corners found in frame k (empty when the board was not found). Frame k of
  // every camera is the same instant.
  std::vector<std::vector<CharucoCorner>> frames;
};

// Detects the board in every frame of every camera: frames[camera][frame], frame k of every
// camera taken at the same instant (every camera has the same number of frames, all of one
// camera's frames have one size). Frames are detected in parallel (deterministic). Throws
// InvalidInput when the sizes of `frames` and `camera_names` differ, there is no camera, cameras
// have different frame counts, a camera has no frames, a frame is empty or differs in size from
// that camera's first frame (naming camera and frame), or a name is empty or repeated.
std::vector<CameraDetections> DetectCalibrationFootage(
    const std::vector<std::vector<Image>>& frames, const std::vector<std::string>& camera_names,
    const CharucoBoard& board);

struct CalibrationOptions {
  // The board that was filmed (its geometry; the texture is not used).
  CharucoBoardOptions board;
  // A frame of a camera is a view (used) when at least this many corners are found in it, and
  // they do not lie on one line (at least 4; a ChArUco view with 6 corners fixes a homography
  // with some redundancy).
  int min_corners_per_view = 6;
  // Every camera needs at least this many views (at least 3: intrinsics from a planar board need
  // several orientations); else the calibration is refused naming the camera.
  int min_views_per_camera = 8;
  // Each camera's intrinsics are initialised by cv::calibrateCamera on at most this many of its
  // views, spread evenly over the footage: it is slow (1.3 s per camera for 40 views, 0.06 s for
  // 10), and the bundle adjustment, which uses every view, reaches the same result from it.
  int max_initialization_views = 12;
  // Refuse the calibration when a camera's reprojection RMS after the adjustment exceeds this,
  // px (the figure and the camera in the message). Synthetic footage gives about 0.12 px.
  double max_rms_px = 1.0;
  // Huber loss scale of the bundle adjustment, px: residuals beyond it count linearly, so a
  // misdetected corner pulls less.
  double robust_loss_px = 1.0;
  // After a first adjustment, corners whose reprojection error exceeds this (px) are dropped and
  // the adjustment is repeated (0 = keep every corner).
  double outlier_px = 2.0;
  // Hold k3 (the r^6 term) at 0: it is poorly constrained unless the board reaches the image
  // corners, and it trades off against k1 and k2.
  bool fix_k3 = true;
  // Hold p1 and p2 (tangential distortion) at 0.
  bool fix_tangential = false;
  // Iteration limit of each bundle adjustment (Levenberg-Marquardt).
  int max_iterations = 100;
  // The world frame of the result (see the top of this file): -1 = camera 0's frame; k >= 0 = the
  // board as it stood in frame k (the board must be in a view of frame k).
  int world_board_frame = -1;

  // Throws InvalidInput naming the field and the bad value (and for invalid board options).
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<CalibrationOptions>& Describe();
};

// How the calibration went, per camera.
struct CameraCalibrationReport {
  std::string name;
  // Frames of the footage, frames in which any corner was found, views used (frames with
  // min_corners_per_view corners not on one line).
  int frames = 0;
  int frames_with_board = 0;
  int views_used = 0;
  // Corners in the adjustment, and corners dropped as outliers (beyond outlier_px).
  int corners_used = 0;
  int corners_rejected = 0;
  // Reprojection error after the adjustment over the corners used, px: RMS and largest.
  double rms_px = 0.0;
  double max_error_px = 0.0;
  // cv::calibrateCamera's RMS on this camera alone (the initialisation), px.
  double initial_rms_px = 0.0;
};

struct CalibrationReport {
  // In rig order.
  std::vector<CameraCalibrationReport> cameras;
  // Frames in which the board's pose was estimated (seen in a view of at least one camera).
  int board_poses = 0;
  // Corners in the final adjustment and their reprojection RMS, px.
  int corners_used = 0;
  double rms_px = 0.0;
  // Iterations of the final bundle adjustment.
  int iterations = 0;
};

// The board's pose in one frame of the footage.
struct BoardPose {
  int frame = 0;
  RigidTransform world_from_board;
};

struct RigCalibration {
  // The calibrated rig, in the input's camera order, world frame as CalibrationOptions says.
  CameraRig rig;
  CalibrationReport report;
  // Every frame in which the board was seen in a view, ascending.
  std::vector<BoardPose> board_poses;
};

// Calibrates the rig from what DetectCalibrationFootage found (see the top of this file). Throws
// InvalidInput for invalid options; for detections that do not fit together (no camera, unequal
// frame counts, a bad image size, a corner id not on the board, a repeated or empty name); naming
// the camera, when a camera has fewer than min_views_per_camera views, when a camera never sees
// the board in the same frame as the cameras already chained, or when a camera's reprojection RMS
// after the adjustment exceeds max_rms_px (with the figure); when world_board_frame is beyond the
// footage or not a view; and when the adjustment fails.
RigCalibration CalibrateRigFromDetections(const std::vector<CameraDetections>& detections,
                                          const CalibrationOptions& options = {});

// DetectCalibrationFootage with the options' board, then CalibrateRigFromDetections. Throws as
// those do.
RigCalibration CalibrateRig(const std::vector<std::vector<Image>>& frames,
                            const std::vector<std::string>& camera_names,
                            const CalibrationOptions& options = {});

}  // namespace facecap
