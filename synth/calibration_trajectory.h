// Where the synthetic rig's calibration board (capture/charuco_board.h) goes: a deterministic
// trajectory that moves it through the capture volume, so that the cameras record calibration
// footage that is calibrated from video as a user would.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "capture/charuco_board.h"
#include "core/rigid.h"

namespace facecap {

// Where the board goes: a smooth, deterministic path of poses through the capture volume in
// front of the arc rig (capture/camera_rig.h), facing the cameras and tilting, as a person waves
// a board in front of a rig.
struct CalibrationTrajectoryOptions {
  // Number of poses (one per calibration video frame), 1 to 10 000.
  int pose_count = 50;
  // Middle of the volume the board's centre moves through (world frame, mm) and the half-extent
  // of that box: z from -130 to +70, so that the board's centre stays 400 to 650 mm from the
  // cameras of the default arc rig (500 mm from the face centre at y = -30).
  Eigen::Vector3d volume_center = Eigen::Vector3d(0.0, -30.0, -30.0);
  Eigen::Vector3d volume_half_extent = Eigen::Vector3d(75.0, 60.0, 100.0);
  // Tilts of the board away from facing +z (the cameras), about the world's x axis (pitch) and
  // y axis (yaw), reach up to these angles; roll (about the board's normal) up to max_roll.
  double max_pitch_degrees = 35.0;
  double max_yaw_degrees = 35.0;
  double max_roll_degrees = 15.0;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// world_from_board for every pose: the board's centre (CharucoBoard::CenterInBoard) follows a
// Lissajous path over the volume (different frequencies along x, y and z, so the whole box is
// visited), the tilts follow slower sinusoids of other frequencies. Throws InvalidInput for
// invalid options.
std::vector<RigidTransform> MakeCalibrationTrajectory(
    const CharucoBoard& board, const CalibrationTrajectoryOptions& options = {});

}  // namespace facecap
