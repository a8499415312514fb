// The ChArUco calibration board: its frame and texture, the trajectory through the capture
// volume, and calibration footage that OpenCV's ChArUco detector finds in at least 80 % of the
// frames of every camera of the default rig, with corners where the ground truth projects them.
#include "capture/charuco_board.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <memory>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/rig_renderer.h"
#include "core/error.h"
#include "synth/appearance.h"
#include "synth/calibration_trajectory.h"

namespace facecap {
namespace {

TEST(CharucoBoardTest, CornersFollowTheDocumentedBoardFrame) {
  const CharucoBoard board;
  const auto& corners = board.corners_in_board();
  ASSERT_EQ(corners.size(), 24u);  // (7 - 1) x (5 - 1)
  for (int k = 0; k < 24; ++k) {
    EXPECT_TRUE(corners[k].isApprox(Eigen::Vector3d((k % 6 + 1) * 30.0, (k / 6 + 1) * 30.0, 0.0)))
        << k;
  }
  EXPECT_TRUE(board.CenterInBoard().isApprox(Eigen::Vector3d(105, 75, 0)));
}

TEST(CharucoBoardTest, TextureIsTheSheetWithItsMargin) {
  const CharucoBoard board;
  const Image& image = board.image();
  // 8 texels per mm: 240 per square, a 96-texel margin.
  EXPECT_EQ(image.width, 7 * 240 + 2 * 96);
  EXPECT_EQ(image.height, 5 * 240 + 2 * 96);
  EXPECT_EQ(image.At(10, 10)[0], 228);                  // paper
  EXPECT_EQ(image.At(96 + 120, 96 + 120)[0], 28);       // square (0, 0) is black
  EXPECT_EQ(image.At(96 + 240 + 10, 96 + 10)[0], 228);  // square (1, 0) is white around its marker
  EXPECT_EQ(board.texture().width(), image.width);
}

TEST(CharucoBoardTest, MeshMapsTheTextureOntoTheBoardFrame) {
  const CharucoBoard board;
  RigidTransform pose;
  pose.rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  pose.translation = Eigen::Vector3d(10, 20, 30);
  const TexturedMesh mesh = board.Mesh(pose);
  ASSERT_EQ(mesh.positions_mm.rows(), 4);
  ASSERT_EQ(mesh.triangles.rows(), 2);
  EXPECT_NO_THROW(mesh.Check());
  // The sheet's corners: 12 mm beyond the squares.
  EXPECT_TRUE(mesh.positions_mm.row(0).transpose().isApprox(pose.Apply({-12, -12, 0})));
  EXPECT_TRUE(mesh.positions_mm.row(2).transpose().isApprox(pose.Apply({222, 162, 0})));
  EXPECT_EQ(mesh.uv(2, 0), 1.0f);
  // Normals out of the printed side (-z of the board), and the triangles wind counter-clockwise
  // seen from there.
  const Eigen::Vector3d normal = pose.rotation * Eigen::Vector3d(0, 0, -1);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(mesh.normals.row(i).transpose().isApprox(normal));
  for (int f = 0; f < 2; ++f) {
    const Eigen::Vector3d a = mesh.positions_mm.row(mesh.triangles(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.positions_mm.row(mesh.triangles(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.positions_mm.row(mesh.triangles(f, 2)).transpose();
    EXPECT_GT((b - a).cross(c - a).dot(normal), 0.0);
  }
}

TEST(CharucoBoardTest, RejectsInvalidOptions) {
  CharucoBoardOptions options;
  options.dictionary = "DICT_9X9_1";
  EXPECT_THROW(CharucoBoard{options}, InvalidInput);
  options = CharucoBoardOptions();
  options.dictionary = "DICT_4X4_50";
  options.squares_x = options.squares_y = 11;  // 60 markers
  EXPECT_THROW(CharucoBoard{options}, InvalidInput);
  options = CharucoBoardOptions();
  options.marker_mm = 30.0;
  EXPECT_THROW(CharucoBoard{options}, InvalidInput);
  CalibrationTrajectoryOptions trajectory;
  trajectory.pose_count = 0;
  EXPECT_THROW(MakeCalibrationTrajectory(CharucoBoard(), trajectory), InvalidInput);
}

TEST(CalibrationTrajectoryTest, MovesTheBoardThroughTheVolumeFacingTheCameras) {
  const CharucoBoard board;
  const CalibrationTrajectoryOptions options;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board, options);
  ASSERT_EQ(poses.size(), 50u);
  const CameraRig rig = MakeArcRig();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  double max_tilt = 0.0;
  for (const RigidTransform& pose : poses) {
    EXPECT_TRUE((pose.rotation * pose.rotation.transpose()).isIdentity(1e-12));
    EXPECT_NEAR(pose.rotation.determinant(), 1.0, 1e-12);
    const Eigen::Vector3d centre = pose.Apply(board.CenterInBoard());
    EXPECT_TRUE(((centre - options.volume_center).cwiseAbs().array() <=
                 options.volume_half_extent.array() + 1e-9)
                    .all());
    lo = lo.cwiseMin(centre);
    hi = hi.cwiseMax(centre);
    const Eigen::Vector3d normal = pose.rotation * Eigen::Vector3d(0, 0, -1);
    max_tilt = std::max(max_tilt, std::acos(normal.z()) * 180.0 / M_PI);
    for (const Camera& camera : rig.cameras) {
      const double distance = (camera.Center() - centre).norm();
      EXPECT_GT(distance, 400.0);
      EXPECT_LT(distance, 650.0);
    }
  }
  // The path covers most of the volume and tilts substantially.
  EXPECT_TRUE(((hi - lo).array() > 1.6 * options.volume_half_extent.array()).all());
  EXPECT_GT(max_tilt, 30.0);
  EXPECT_LT(max_tilt, 50.0);
}

// What OpenCV detects in one frame of the calibration footage.
struct Detection {
  int corners = 0;
  // Sums over the detected ChArUco corners of (detected - ground truth projection), and of its
  // squared norm after removing OpenCV 4.6's known shift of (0.5, 0.5) px (see below).
  Eigen::Vector2d sum_error = Eigen::Vector2d::Zero();
  double sum_squared_error = 0.0;
  double sum_squared_error_unshifted = 0.0;
  // The same for the corners of the detected ArUco markers (no refinement, no shift).
  int marker_corners = 0;
  Eigen::Vector2d sum_marker_error = Eigen::Vector2d::Zero();
  double sum_squared_marker_error = 0.0;
};

// Renders the calibration trajectory with every camera of the default rig and detects the board
// in every frame as a user's calibration would: detections[camera][pose].
std::vector<std::vector<Detection>> DetectFootage() {
  const CharucoBoard board;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board);
  const RigRenderer renderer(MakeArcRig());
  const CharucoBoardOptions& o = board.options();
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100);
  const cv::Ptr<cv::aruco::CharucoBoard> cv_board =
      cv::aruco::CharucoBoard::create(o.squares_x, o.squares_y, static_cast<float>(o.square_mm),
                                      static_cast<float>(o.marker_mm), dictionary);
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  const std::vector<double> exposures = MakeExposureGains(4);
  std::vector<std::vector<Detection>> detections(renderer.rig().cameras.size(),
                                                 std::vector<Detection>(poses.size()));
  for (size_t c = 0; c < renderer.rig().cameras.size(); ++c) {
    const Camera& camera = renderer.rig().cameras[c];
    for (size_t k = 0; k < poses.size(); ++k) {
      // As a session records it: unequal exposures and sensor noise.
      SensorOptions sensor;
      sensor.exposure = exposures[c];
      sensor.noise_sigma = 1.5;
      sensor.noise_seed = NoiseSeed(1, static_cast<int>(c), static_cast<int>(k));
      const RenderedFrame frame =
          renderer.Render(static_cast<int>(c), board.Mesh(poses[k]), board.texture(), sensor);
      cv::Mat grey(frame.image.height, frame.image.width, CV_8UC1);
      for (int y = 0; y < grey.rows; ++y) {
        for (int x = 0; x < grey.cols; ++x) {
          const Rgb p = frame.image.At(x, y);
          grey.at<uint8_t>(y, x) = static_cast<uint8_t>((p[0] + p[1] + p[2] + 1) / 3);
        }
      }
      std::vector<std::vector<cv::Point2f>> marker_corners;
      std::vector<int> marker_ids;
      cv::aruco::detectMarkers(grey, dictionary, marker_corners, marker_ids, parameters);
      if (marker_ids.empty()) continue;
      std::vector<cv::Point2f> corners;
      std::vector<int> ids;
      cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, cv_board, corners,
                                           ids);
      Detection& detection = detections[c][k];
      detection.corners = static_cast<int>(ids.size());
      for (size_t i = 0; i < ids.size(); ++i) {
        const Eigen::Vector2d truth =
            camera.Project(poses[k].Apply(board.corners_in_board()[ids[i]]));
        const Eigen::Vector2d error = Eigen::Vector2d(corners[i].x, corners[i].y) - truth;
        detection.sum_error += error;
        detection.sum_squared_error += error.squaredNorm();
        detection.sum_squared_error_unshifted += (error - Eigen::Vector2d(0.5, 0.5)).squaredNorm();
      }
      for (size_t m = 0; m < marker_ids.size(); ++m) {
        for (int j = 0; j < 4; ++j) {
          const cv::Point3f& p = cv_board->objPoints[marker_ids[m]][j];
          const Eigen::Vector2d truth =
              camera.Project(poses[k].Apply(Eigen::Vector3d(p.x, p.y, p.z)));
          const Eigen::Vector2d error =
              Eigen::Vector2d(marker_corners[m][j].x, marker_corners[m][j].y) - truth;
          detection.sum_marker_error += error;
          detection.sum_squared_marker_error += error.squaredNorm();
          ++detection.marker_corners;
        }
      }
    }
  }
  return detections;
}

// OpenCV 4.6's interpolateCornersCharuco shifts every corner by (+0.5, +0.5) px: it moves the
// estimates by -0.5 before cv::cornerSubPix, which works in absolute coordinates, and by +0.5
// after (opencv/opencv#25539, fixed upstream by opencv/opencv#28380). The test accepts either that
// shift or none, and compares the corners with the shift removed. The marker corners, which
// detectMarkers finds without that step (unrefined, so scattered by about a pixel), check the
// renderer's pixel convention independently: on average they sit where the truth projects.
//
// One test for both properties, because both need the whole trajectory rendered by every camera
// (about 10 s; ctest runs each test in its own process).
TEST(CharucoFootageTest, IsDetectedInMostFramesWhereTheGroundTruthProjects) {
  const std::vector<std::vector<Detection>> detections = DetectFootage();
  ASSERT_EQ(detections.size(), 4u);
  for (size_t c = 0; c < detections.size(); ++c) {
    // OpenCV finds the board (at least 6 ChArUco corners) in at least 80 % of the frames.
    int found = 0;
    for (const Detection& d : detections[c]) found += d.corners >= 6;
    const double rate = static_cast<double>(found) / detections[c].size();
    ::testing::Test::RecordProperty("detection_rate_cam" + std::to_string(c), std::to_string(rate));
    EXPECT_GE(rate, 0.8) << "camera " << c << ": " << found << " of " << detections[c].size();

    Eigen::Vector2d sum_error = Eigen::Vector2d::Zero(), sum_marker_error = sum_error;
    double sum = 0.0, sum_unshifted = 0.0, sum_marker = 0.0;
    int count = 0, marker_count = 0;
    for (const Detection& d : detections[c]) {
      sum_error += d.sum_error;
      sum += d.sum_squared_error;
      sum_unshifted += d.sum_squared_error_unshifted;
      count += d.corners;
      sum_marker += d.sum_squared_marker_error;
      sum_marker_error += d.sum_marker_error;
      marker_count += d.marker_corners;
    }
    ASSERT_GT(count, 0);
    const Eigen::Vector2d mean_error = sum_error / count;
    const bool opencv_shift = (mean_error - Eigen::Vector2d(0.5, 0.5)).norm() < 0.15;
    EXPECT_TRUE(opencv_shift || mean_error.norm() < 0.15)
        << "camera " << c << ": mean corner offset " << mean_error.transpose();
    const double rms = std::sqrt((opencv_shift ? sum_unshifted : sum) / count);
    const double marker_rms = std::sqrt(sum_marker / marker_count);
    ::testing::Test::RecordProperty("corner_rms_px_cam" + std::to_string(c), std::to_string(rms));
    ::testing::Test::RecordProperty("corner_raw_rms_px_cam" + std::to_string(c),
                                    std::to_string(std::sqrt(sum / count)));
    ::testing::Test::RecordProperty("marker_corner_rms_px_cam" + std::to_string(c),
                                    std::to_string(marker_rms));
    EXPECT_LT(rms, 0.5) << "camera " << c << " over " << count << " corners";
    const Eigen::Vector2d marker_mean = sum_marker_error / marker_count;
    EXPECT_LT(marker_mean.norm(), 0.15)
        << "camera " << c << ": mean marker corner offset " << marker_mean.transpose();
    EXPECT_LT(marker_rms, 1.5) << "camera " << c << " over " << marker_count << " marker corners";
  }
}

}  // namespace
}  // namespace facecap
