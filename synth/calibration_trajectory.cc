#include "synth/calibration_trajectory.h"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "core/error.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

void CalibrationTrajectoryOptions::Check() const {
  auto fail = [](const std::string& what) {
    throw InvalidInput("calibration trajectory option " + what);
  };
  if (pose_count < 1 || pose_count > 10000) {
    fail("pose_count must be in 1..10000, got " + std::to_string(pose_count));
  }
  if (!volume_center.allFinite()) fail("volume_center must be finite");
  if (!volume_half_extent.allFinite() || (volume_half_extent.array() < 0.0).any()) {
    fail("volume_half_extent must be finite and non-negative");
  }
  auto angle = [&](const char* field, double value) {
    if (!(value >= 0.0 && value <= 80.0)) {
      fail(std::string(field) + " must be in [0, 80], got " + FormatNumber(value));
    }
  };
  angle("max_pitch_degrees", max_pitch_degrees);
  angle("max_yaw_degrees", max_yaw_degrees);
  angle("max_roll_degrees", max_roll_degrees);
}

std::vector<RigidTransform> MakeCalibrationTrajectory(const CharucoBoard& board,
                                                      const CalibrationTrajectoryOptions& options) {
  options.Check();
  const double deg = kPi / 180.0;
  // The board facing +z (the cameras) upright: board x = world x, board y = world -y (the
  // drawing's down is the world's down), board z = world -z.
  Eigen::Matrix3d facing;
  facing << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Vector3d center_in_board = board.CenterInBoard();
  std::vector<RigidTransform> poses;
  const int n = options.pose_count;
  for (int k = 0; k < n; ++k) {
    const double s = 2.0 * kPi * k / n;
    const Eigen::Vector3d center =
        options.volume_center +
        options.volume_half_extent.cwiseProduct(
            Eigen::Vector3d(std::sin(s + 0.3), std::sin(2.0 * s + 1.1), std::sin(3.0 * s + 0.7)));
    const double pitch = options.max_pitch_degrees * deg * std::sin(5.0 * s + 0.4);
    const double yaw = options.max_yaw_degrees * deg * std::sin(4.0 * s + 2.0);
    const double roll = options.max_roll_degrees * deg * std::sin(7.0 * s + 1.3);
    RigidTransform pose;
    pose.rotation = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
                        .toRotationMatrix() *
                    facing * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.translation = center - pose.rotation * center_in_board;
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace facecap
