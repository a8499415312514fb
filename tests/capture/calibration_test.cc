// Multi-camera calibration against ground truth: the ChArUco corners DetectCharuco finds in the
// renderer's images lie where the true cameras project the board's corners (OpenCV's half-pixel
// shift removed); the bundle adjustment recovers a rig exactly from exact projections, and
// despite gross outliers; calibration footage of the default arc rig, rendered as a session
// records it (unequal exposures, sensor noise), gives back the rig's intrinsics, relative poses
// and projections within tolerances derived from measured values; bad options and unusable
// footage are refused naming the field or the camera.
#include "capture/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/charuco_board.h"
#include "capture/rig_renderer.h"
#include "core/error.h"
#include "core/rigid.h"
#include "core/seeded_random.h"
#include "synth/appearance.h"
#include "synth/calibration_trajectory.h"

namespace facecap {
namespace {

constexpr double kDegrees = 180.0 / M_PI;

// Runs `run` and expects InvalidInput whose message contains every one of `parts`.
void ExpectInvalidInput(const std::function<void()>& run, const std::vector<std::string>& parts) {
  try {
    run();
    ADD_FAILURE() << "no InvalidInput thrown; expected one mentioning " << parts[0];
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "message \"" << message << "\" lacks \"" << part << "\"";
    }
  }
}

double RotationErrorDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = 0.5 * ((a.transpose() * b).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0)) * kDegrees;
}

// cam_from_world of a camera.
RigidTransform CamFromWorld(const Camera& camera) {
  RigidTransform t;
  t.rotation = camera.R;
  t.translation = camera.t;
  return t;
}

RigidTransform Compose(const RigidTransform& a_from_b, const RigidTransform& b_from_c) {
  RigidTransform a_from_c;
  a_from_c.rotation = a_from_b.rotation * b_from_c.rotation;
  a_from_c.translation = a_from_b.rotation * b_from_c.translation + a_from_b.translation;
  return a_from_c;
}

// The true rig re-expressed in a new world frame: cam_from_new = cam_from_world * world_from_new.
CameraRig Reexpress(CameraRig rig, const RigidTransform& world_from_new) {
  for (Camera& camera : rig.cameras) {
    const RigidTransform cam_from_new = Compose(CamFromWorld(camera), world_from_new);
    camera.R = cam_from_new.rotation;
    camera.t = cam_from_new.translation;
  }
  return rig;
}

// The truth_from_estimate that best aligns two rigs of the same cameras (Kabsch on every
// camera's centre and the points 100 mm along its three axes, so orientations count as much as
// positions).
RigidTransform AlignRigs(const CameraRig& estimate, const CameraRig& truth) {
  const Eigen::Index n = static_cast<Eigen::Index>(truth.cameras.size());
  PositionsD from(4 * n, 3), to(4 * n, 3);
  for (Eigen::Index c = 0; c < n; ++c) {
    for (int a = 0; a < 4; ++a) {
      const Eigen::Vector3d axis =
          a == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(100.0 * Eigen::Vector3d::Unit(a - 1));
      const Camera& e = estimate.cameras[c];
      const Camera& t = truth.cameras[c];
      from.row(4 * c + a) = (e.Center() + e.R.transpose() * axis).transpose();
      to.row(4 * c + a) = (t.Center() + t.R.transpose() * axis).transpose();
    }
  }
  return FitRigid(from, to);
}

// The errors of a calibrated rig against the truth; worst camera unless it says RMS.
struct RigErrors {
  double focal_relative = 0.0;      // |f / f_true - 1|, fx and fy
  double principal_point_px = 0.0;  // |(cx, cy) - truth|
  double center_mm = 0.0;           // camera centres
  double rotation_degrees = 0.0;    // angle of R^T R_true
  // Points of the face's volume (a 200 x 200 x 120 mm box around the face centre, 11 x 11 x 7
  // points) projected by the estimate and by the truth, where the truth sees them.
  double projection_px = 0.0;
  double projection_rms_px = 0.0;
  // The same points triangulated by the estimate (rays through their true pixels, least-squares
  // intersection) against the truth: what reconstruction inherits from the calibration.
  double triangulation_mm = 0.0;
  double triangulation_rms_mm = 0.0;
  // The triangulated points after the rigid motion that best fits them to the truth: how much
  // the calibration distorts a reconstruction, whatever its world frame.
  double shape_mm = 0.0;
  double shape_rms_mm = 0.0;
  // Distances between camera centres: |d / d_true - 1| (the scale the board gives).
  double baseline_relative = 0.0;
};

// `estimate` is mapped into the truth's world by truth_from_estimate (identity when the truth is
// already expressed in the estimate's world frame); truth_from_face places the face's volume.
RigErrors CompareRigs(const CameraRig& estimate_rig, const CameraRig& truth,
                      const RigidTransform& truth_from_estimate,
                      const RigidTransform& truth_from_face) {
  const CameraRig estimate = Reexpress(estimate_rig, truth_from_estimate.Inverse());
  RigErrors e;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const Camera& a = estimate.cameras[c];
    const Camera& b = truth.cameras[c];
    e.focal_relative = std::max({e.focal_relative, std::abs(a.K(0, 0) / b.K(0, 0) - 1.0),
                                 std::abs(a.K(1, 1) / b.K(1, 1) - 1.0)});
    e.principal_point_px = std::max(
        e.principal_point_px,
        (Eigen::Vector2d(a.K(0, 2), a.K(1, 2)) - Eigen::Vector2d(b.K(0, 2), b.K(1, 2))).norm());
    e.center_mm = std::max(e.center_mm, (a.Center() - b.Center()).norm());
    e.rotation_degrees = std::max(e.rotation_degrees, RotationErrorDegrees(a.R, b.R));
    for (size_t d = 0; d < c; ++d) {
      const double baseline = (estimate.cameras[d].Center() - a.Center()).norm();
      const double true_baseline = (truth.cameras[d].Center() - b.Center()).norm();
      e.baseline_relative = std::max(e.baseline_relative, std::abs(baseline / true_baseline - 1.0));
    }
  }
  std::vector<Eigen::Vector3d> triangulated, true_points;
  double projection_sum = 0.0, triangulation_sum = 0.0;
  int projections = 0, points = 0;
  for (int i = 0; i <= 10; ++i) {
    for (int j = 0; j <= 10; ++j) {
      for (int k = 0; k <= 6; ++k) {
        const Eigen::Vector3d p = truth_from_face.Apply(
            Eigen::Vector3d(-100.0 + 20.0 * i, -130.0 + 20.0 * j, -60.0 + 20.0 * k));
        Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
        Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
        int rays = 0;
        for (size_t c = 0; c < truth.cameras.size(); ++c) {
          const Camera& a = estimate.cameras[c];
          const Camera& b = truth.cameras[c];
          const Eigen::Vector2d pixel = b.Project(p);
          if (!(pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() <= b.width - 1 &&
                pixel.y() <= b.height - 1)) {
            continue;
          }
          const double d = (a.Project(p) - pixel).norm();
          e.projection_px = std::max(e.projection_px, d);
          projection_sum += d * d;
          ++projections;
          const Eigen::Vector2d n = a.PixelToNormalized(pixel);
          const Eigen::Vector3d direction = (a.R.transpose() * n.homogeneous()).normalized();
          const Eigen::Matrix3d across =
              Eigen::Matrix3d::Identity() - direction * direction.transpose();
          A += across;
          rhs += across * a.Center();
          ++rays;
        }
        if (rays < 2) continue;
        const Eigen::Vector3d x = A.ldlt().solve(rhs);
        const double d = (x - p).norm();
        e.triangulation_mm = std::max(e.triangulation_mm, d);
        triangulation_sum += d * d;
        ++points;
        triangulated.push_back(x);
        true_points.push_back(p);
      }
    }
  }
  e.projection_rms_px = std::sqrt(projection_sum / std::max(1, projections));
  e.triangulation_rms_mm = std::sqrt(triangulation_sum / std::max(1, points));
  PositionsD from(points, 3), to(points, 3);
  for (int i = 0; i < points; ++i) {
    from.row(i) = triangulated[i].transpose();
    to.row(i) = true_points[i].transpose();
  }
  const RigidTransform fit = FitRigid(from, to);
  double shape_sum = 0.0;
  for (int i = 0; i < points; ++i) {
    const double d = (fit.Apply(triangulated[i]) - true_points[i]).norm();
    e.shape_mm = std::max(e.shape_mm, d);
    shape_sum += d * d;
  }
  e.shape_rms_mm = std::sqrt(shape_sum / std::max(1, points));
  return e;
}

std::string Describe(const RigErrors& e) {
  char text[480];
  std::snprintf(text, sizeof(text),
                "focal %.4f %%, principal point %.3f px, centre %.3f mm, rotation %.4f deg, "
                "baselines %.4f %%, projection max %.3f px RMS %.3f px, triangulation max %.3f mm "
                "RMS %.3f mm, shape max %.4f mm RMS %.4f mm",
                100.0 * e.focal_relative, e.principal_point_px, e.center_mm, e.rotation_degrees,
                100.0 * e.baseline_relative, e.projection_px, e.projection_rms_px,
                e.triangulation_mm, e.triangulation_rms_mm, e.shape_mm, e.shape_rms_mm);
  return text;
}

// What an ideal detector would report: every corner of the board that projects inside the image,
// on the printed side facing the camera, at its true projection plus Gaussian noise of sigma px
// (Box-Muller on the portable Uniform01).
std::vector<CameraDetections> ProjectedDetections(const CameraRig& rig, const CharucoBoard& board,
                                                  const std::vector<RigidTransform>& poses,
                                                  double sigma_px, uint32_t seed) {
  std::mt19937 random(seed);
  auto gaussian = [&]() {
    const double u = std::max(Uniform01(random), 1e-300), v = Uniform01(random);
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * v);
  };
  std::vector<CameraDetections> detections;
  for (const Camera& camera : rig.cameras) {
    CameraDetections d;
    d.name = camera.name;
    d.width = camera.width;
    d.height = camera.height;
    for (const RigidTransform& pose : poses) {
      std::vector<CharucoCorner> corners;
      const Eigen::Vector3d normal = pose.rotation * Eigen::Vector3d(0, 0, -1);
      for (size_t id = 0; id < board.corners_in_board().size(); ++id) {
        const Eigen::Vector3d p = pose.Apply(board.corners_in_board()[id]);
        if (normal.dot(camera.Center() - p) <= 0.0) continue;
        Eigen::Vector2d pixel = camera.Project(p);
        if (!(pixel.x() > 2 && pixel.y() > 2 && pixel.x() < camera.width - 3 &&
              pixel.y() < camera.height - 3)) {
          continue;
        }
        pixel += sigma_px * Eigen::Vector2d(gaussian(), gaussian());
        corners.push_back({static_cast<int>(id), pixel});
      }
      d.frames.push_back(corners);
    }
    detections.push_back(d);
  }
  return detections;
}

// The true rig in camera 0's frame (the default world frame of the calibration).
CameraRig TruthInCamera0Frame(const CameraRig& truth) {
  return Reexpress(truth, CamFromWorld(truth.cameras[0]).Inverse());
}

TEST(DetectCharucoTest, FindsTheCornersWhereTheCameraProjectsThem) {
  // The board facing camera 1 at 450 mm, slightly tilted: one render, every corner checked.
  const CameraRig rig = MakeArcRig();
  const RigRenderer renderer(rig);
  const CharucoBoard board;
  const Camera& camera = rig.cameras[1];
  RigidTransform pose;
  pose.rotation = camera.R.transpose() *
                  Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  pose.translation =
      camera.Center() + 450.0 * camera.ViewDirection() - pose.rotation * board.CenterInBoard();
  const RenderedFrame frame = renderer.Render(1, board.Mesh(pose), board.texture());
  const std::vector<CharucoCorner> corners = DetectCharuco(frame.image, board);
  ASSERT_EQ(corners.size(), board.corners_in_board().size());
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double worst = 0.0;
  for (size_t i = 0; i < corners.size(); ++i) {
    EXPECT_EQ(corners[i].id, static_cast<int>(i));  // sorted by id
    const Eigen::Vector2d error =
        corners[i].pixel - camera.Project(pose.Apply(board.corners_in_board()[corners[i].id]));
    mean += error / static_cast<double>(corners.size());
    worst = std::max(worst, error.norm());
  }
  // Without the correction the mean would be (+0.5, +0.5) px on OpenCV 4.6.
  EXPECT_LT(mean.norm(), 0.1) << mean.transpose();
  EXPECT_LT(worst, 0.4);
}

TEST(DetectCharucoTest, FindsNothingWithoutABoard) {
  const CharucoBoard board;
  EXPECT_TRUE(DetectCharuco(Image(640, 480, {128, 128, 128}), board).empty());
  // The renderer's backdrop with the board out of view (2 m to the side).
  const RigRenderer renderer(MakeArcRig());
  RigidTransform away;
  away.translation = Eigen::Vector3d(2000.0, 0.0, 0.0);
  const RenderedFrame frame = renderer.Render(0, board.Mesh(away), board.texture());
  EXPECT_TRUE(DetectCharuco(frame.image, board).empty());
  Image broken(4, 4);
  broken.rgb.resize(5);
  EXPECT_THROW(DetectCharuco(broken, board), InvalidInput);
  EXPECT_THROW(DetectCharuco(Image(), board), InvalidInput);
}

TEST(CalibrationOptionsTest, RefusesBadOptionsNamingTheField) {
  EXPECT_NO_THROW(CalibrationOptions().Check());
  const std::vector<std::pair<std::string, std::function<void(CalibrationOptions&)>>> cases = {
      {"min_corners_per_view", [](CalibrationOptions& o) { o.min_corners_per_view = 3; }},
      {"min_views_per_camera", [](CalibrationOptions& o) { o.min_views_per_camera = 2; }},
      {"max_initialization_views", [](CalibrationOptions& o) { o.max_initialization_views = 0; }},
      {"max_rms_px", [](CalibrationOptions& o) { o.max_rms_px = 0.0; }},
      {"max_rms_px", [](CalibrationOptions& o) { o.max_rms_px = NAN; }},
      {"robust_loss_px", [](CalibrationOptions& o) { o.robust_loss_px = -1.0; }},
      {"outlier_px", [](CalibrationOptions& o) { o.outlier_px = -0.5; }},
      {"max_iterations", [](CalibrationOptions& o) { o.max_iterations = 0; }},
      {"world_board_frame", [](CalibrationOptions& o) { o.world_board_frame = -2; }},
      {"marker_mm", [](CalibrationOptions& o) { o.board.marker_mm = 40.0; }},
  };
  for (const auto& [field, spoil] : cases) {
    CalibrationOptions options;
    spoil(options);
    ExpectInvalidInput([&] { options.Check(); }, {field});
    // The calibration checks its options first.
    ExpectInvalidInput([&] { CalibrateRigFromDetections({}, options); }, {field});
  }
}

// The adjustment alone, on exact projections of the true rig: it must give the truth back (to
// the solver's tolerance), whatever detection does.
TEST(CalibrateRigFromDetectionsTest, RecoversTheRigFromExactProjections) {
  const CameraRig truth = MakeArcRig();
  const CharucoBoard board;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board);
  const RigCalibration result =
      CalibrateRigFromDetections(ProjectedDetections(truth, board, poses, 0.0, 1));
  const RigErrors e = CompareRigs(result.rig, TruthInCamera0Frame(truth), RigidTransform(),
                                  CamFromWorld(truth.cameras[0]));
  RecordProperty("exact_projections", Describe(e));
  EXPECT_LT(e.focal_relative, 1e-6) << Describe(e);
  EXPECT_LT(e.principal_point_px, 1e-3) << Describe(e);
  EXPECT_LT(e.center_mm, 1e-3) << Describe(e);
  EXPECT_LT(e.rotation_degrees, 1e-5) << Describe(e);
  EXPECT_LT(e.projection_px, 1e-3) << Describe(e);
  EXPECT_LT(e.triangulation_mm, 1e-3) << Describe(e);
  EXPECT_LT(result.report.rms_px, 1e-6);
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    EXPECT_TRUE(result.rig.cameras[c].distortion.isApprox(truth.cameras[c].distortion, 1e-5))
        << c << ": " << result.rig.cameras[c].distortion.transpose() << " vs "
        << truth.cameras[c].distortion.transpose();
    EXPECT_EQ(result.rig.cameras[c].name, truth.cameras[c].name);
  }
  EXPECT_TRUE(result.rig.cameras[0].R.isIdentity(1e-15));
  EXPECT_TRUE(result.rig.cameras[0].t.isZero(1e-15));
}

// 2 % of the corners moved by 8 to 15 px (misdetections): the robust loss and the outlier pass
// drop exactly those, and the rig comes out as from the footage without them.
TEST(CalibrateRigFromDetectionsTest, DropsGrossOutliers) {
  const CameraRig truth = MakeArcRig();
  const CharucoBoard board;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board);
  std::vector<CameraDetections> spoiled = ProjectedDetections(truth, board, poses, 0.1, 2);
  std::vector<CameraDetections> without = spoiled;  // the same corners, minus the spoiled ones
  std::mt19937 random(7);
  std::vector<int> spoiled_count(truth.cameras.size(), 0);
  for (size_t c = 0; c < spoiled.size(); ++c) {
    for (size_t k = 0; k < poses.size(); ++k) {
      without[c].frames[k].clear();
      for (CharucoCorner& corner : spoiled[c].frames[k]) {
        if (Uniform01(random) < 0.02) {
          const double angle = 2.0 * M_PI * Uniform01(random);
          const double length = 8.0 + 7.0 * Uniform01(random);
          corner.pixel += length * Eigen::Vector2d(std::cos(angle), std::sin(angle));
          ++spoiled_count[c];
        } else {
          without[c].frames[k].push_back(corner);
        }
      }
    }
  }
  CalibrationOptions no_rejection;
  no_rejection.outlier_px = 0.0;
  const RigCalibration reference = CalibrateRigFromDetections(without, no_rejection);
  const RigCalibration result = CalibrateRigFromDetections(spoiled);
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    ASSERT_GT(spoiled_count[c], 5);
    EXPECT_EQ(result.report.cameras[c].corners_rejected, spoiled_count[c]) << c;
    EXPECT_EQ(result.report.cameras[c].corners_used, reference.report.cameras[c].corners_used);
    // 0.1 px of noise per axis: an RMS of 0.1 * sqrt(2) * sqrt(1 - parameters / residuals).
    EXPECT_NEAR(result.report.cameras[c].rms_px, 0.135, 0.01) << c;
  }
  // The same minimum, to the solver's tolerance.
  const RigErrors e =
      CompareRigs(result.rig, reference.rig, RigidTransform(), CamFromWorld(truth.cameras[0]));
  RecordProperty("outliers_against_reference", Describe(e));
  EXPECT_LT(e.projection_px, 1e-3) << Describe(e);
  EXPECT_LT(e.center_mm, 1e-3) << Describe(e);
}

TEST(CalibrateRigFromDetectionsTest, RefusesUnusableFootageNamingTheCamera) {
  const CameraRig truth = MakeArcRig();
  const CharucoBoard board;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board);
  const std::vector<CameraDetections> good = ProjectedDetections(truth, board, poses, 0.1, 3);

  // Camera 2 never sees the board.
  std::vector<CameraDetections> d = good;
  for (auto& frame : d[2].frames) frame.clear();
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); }, {"cam02 has 0", "0 of 50 frames"});

  // Camera 3 sees the board only in frames where no other camera does.
  d = good;
  for (size_t k = 0; k < poses.size(); ++k) {
    for (size_t c = 0; c < d.size(); ++c) {
      if ((c == 3) == (k < 25)) d[c].frames[k].clear();
    }
  }
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); },
                     {"cam03", "never see the board in the same frame"});

  // Camera 1's corners are 10 times noisier than the threshold allows.
  d = good;
  for (auto& frame : d[1].frames) {
    for (CharucoCorner& corner : frame) corner.pixel.x() += (corner.id % 2 ? 0.8 : -0.8);
  }
  CalibrationOptions options;
  options.max_rms_px = 0.5;
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d, options); },
                     {"cam01", "max_rms_px (0.5 px)"});

  // Footage that does not fit together.
  d = good;
  d[1].frames.pop_back();
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); }, {"cam01 has 49 frames"});
  d = good;
  d[3].name = "cam00";
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); }, {"two cameras are named cam00"});
  d = good;
  d[0].frames[3].push_back({24, Eigen::Vector2d(10, 10)});
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); }, {"frame 3 of camera cam00", "24"});
  d = good;
  d[0].width = 0;
  ExpectInvalidInput([&] { CalibrateRigFromDetections(d); }, {"cam00", "image size"});
  ExpectInvalidInput([&] { CalibrateRigFromDetections({}); }, {"no camera"});
  options = CalibrationOptions();
  options.world_board_frame = 50;
  ExpectInvalidInput([&] { CalibrateRigFromDetections(good, options); },
                     {"world_board_frame", "50 frames"});
}

TEST(CalibrateRigTest, RefusesACameraWithoutDetectionsNamingIt) {
  const CameraRig rig = MakeArcRig();
  const RigRenderer renderer(rig);
  const CharucoBoard board;
  CalibrationTrajectoryOptions trajectory;
  trajectory.pose_count = 6;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board, trajectory);
  std::vector<std::vector<Image>> frames(2);
  for (const RigidTransform& pose : poses) {
    frames[0].push_back(renderer.Render(0, board.Mesh(pose), board.texture()).image);
    frames[1].push_back(Image(640, 480, {30, 32, 36}));  // a camera whose lens cap is on
  }
  CalibrationOptions options;
  options.min_views_per_camera = 3;
  try {
    CalibrateRig(frames, {"left", "capped"}, options);
    ADD_FAILURE() << "no InvalidInput";
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("capped has 0 (board found in 0 of 6 frames)"), std::string::npos)
        << message;
    EXPECT_EQ(message.find("left has"), std::string::npos) << message;
  }
  // Inputs that do not fit together.
  ExpectInvalidInput([&] { CalibrateRig(frames, {"left"}, options); }, {"2 cameras", "1 camera"});
  std::vector<std::vector<Image>> uneven = frames;
  uneven[1][4] = Image(320, 240);
  ExpectInvalidInput(
      [&] {
        CalibrateRig(uneven, {"left", "capped"}, options);
      },
      {"frame 4 of camera capped is 320x240"});
  uneven = frames;
  uneven[0].pop_back();
  ExpectInvalidInput(
      [&] {
        CalibrateRig(uneven, {"left", "capped"}, options);
      },
      {"camera capped has 6 frames"});
}

// The whole chain on rendered footage: the default arc rig (4 cameras, 640x480) films 30 poses
// of the calibration trajectory with unequal exposures and sensor noise, as a session records it
// (30 rather than the default 50 poses keeps the test near 15 s; 50 give similar figures, see
// the report of each assertion).
//
// Measured (30 poses; 50 poses in brackets): detection mean offset 0.02 px, RMS 0.12 px;
// reprojection RMS 0.105 px (0.096); focal 0.044 % (0.065 %); principal point 2.1 px (1.9);
// in camera 0's frame centres 0.50 mm (0.47), rotations 0.16 deg (0.14); after a Kabsch
// alignment centres 0.10 mm (0.11), rotations 0.11 deg (0.094); in the board's frame
// projections of the face's volume 0.105 px (0.068), triangulation 0.040 mm (0.037); shape
// 0.031 mm (0.027); baselines 0.027 % (0.052 %).
//
// The principal point is the weakest figure: boards tilted up to 35 degrees that cover part of
// the image fix it to about 2 px (exact projections with 0.1 px of noise give 0.7 to 1.3 px over
// seeds, growing linearly with the noise). Its error comes with a rotation of the camera that
// compensates it (2.1 px / 840 px = 0.14 deg, the rotation error measured), so that projections
// into the face's volume stay right to 0.1 px; the tolerances on rotations are set accordingly and
// the consequences that matter (projections, triangulation, shape) are asserted tightly.
// Tolerances: about twice the measured figure for the noise-driven ones (pose errors, principal
// point), and with a margin for the others. A detector off by OpenCV's half pixel would only move
// the principal points (by 0.7 px) and is caught by the detection check.
TEST(CalibrateRigTest, RecoversTheArcRigFromRenderedFootage) {
  const CameraRig truth = MakeArcRig();
  const RigRenderer renderer(truth);
  const CharucoBoard board;
  CalibrationTrajectoryOptions trajectory;
  trajectory.pose_count = 30;
  const std::vector<RigidTransform> poses = MakeCalibrationTrajectory(board, trajectory);
  const std::vector<double> exposures = MakeExposureGains(4);
  std::vector<std::vector<Image>> frames(truth.cameras.size());
  std::vector<std::string> names;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    names.push_back(truth.cameras[c].name);
    for (size_t k = 0; k < poses.size(); ++k) {
      SensorOptions sensor;
      sensor.exposure = exposures[c];
      sensor.noise_sigma = 1.5;
      sensor.noise_seed = NoiseSeed(1, static_cast<int>(c), static_cast<int>(k));
      frames[c].push_back(
          renderer.Render(static_cast<int>(c), board.Mesh(poses[k]), board.texture(), sensor)
              .image);
    }
  }
  const std::vector<CameraDetections> detections = DetectCalibrationFootage(frames, names, board);

  // The detector against the truth, over all frames.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double sum_squared = 0.0;
  int count = 0;
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    for (size_t k = 0; k < poses.size(); ++k) {
      for (const CharucoCorner& corner : detections[c].frames[k]) {
        const Eigen::Vector2d error =
            corner.pixel -
            truth.cameras[c].Project(poses[k].Apply(board.corners_in_board()[corner.id]));
        mean += error;
        sum_squared += error.squaredNorm();
        ++count;
      }
    }
  }
  ASSERT_GT(count, 0);
  mean /= count;
  const double detection_rms = std::sqrt(sum_squared / count);
  RecordProperty("detection", "corners " + std::to_string(count) + ", mean offset " +
                                  std::to_string(mean.x()) + " " + std::to_string(mean.y()) +
                                  " px, RMS " + std::to_string(detection_rms) + " px");
  // 24 corners x 4 cameras x 30 poses at most; OpenCV's shift would give a mean of 0.7 px.
  EXPECT_GT(count, 2400);
  EXPECT_LT(mean.norm(), 0.05) << mean.transpose();
  EXPECT_LT(detection_rms, 0.2);

  // World = camera 0's frame (the default): the truth expressed there.
  const RigCalibration result = CalibrateRigFromDetections(detections);
  const RigErrors e = CompareRigs(result.rig, TruthInCamera0Frame(truth), RigidTransform(),
                                  CamFromWorld(truth.cameras[0]));
  const RigErrors a =
      CompareRigs(result.rig, truth, AlignRigs(result.rig, truth), RigidTransform());
  RecordProperty("camera0_frame", Describe(e));
  RecordProperty("aligned", Describe(a));
  for (const CameraCalibrationReport& r : result.report.cameras) {
    RecordProperty("report_" + r.name, std::to_string(r.views_used) + " views, " +
                                           std::to_string(r.corners_used) + " corners (" +
                                           std::to_string(r.corners_rejected) + " rejected), RMS " +
                                           std::to_string(r.rms_px) + " px, initial " +
                                           std::to_string(r.initial_rms_px) + " px");
    EXPECT_EQ(r.frames, 30);
    EXPECT_GE(r.views_used, 27) << r.name;  // measured 29 or 30
    EXPECT_LT(r.rms_px, 0.2) << r.name;     // measured 0.085 to 0.126
    EXPECT_LE(r.corners_rejected, 5) << r.name;
  }
  EXPECT_LT(result.report.rms_px, 0.2);
  EXPECT_EQ(result.report.board_poses, 30);
  EXPECT_LT(e.focal_relative, 0.002) << Describe(e);
  EXPECT_LT(e.principal_point_px, 4.0) << Describe(e);
  EXPECT_LT(e.baseline_relative, 0.002) << Describe(e);
  EXPECT_LT(e.center_mm, 1.0) << Describe(e);
  EXPECT_LT(e.rotation_degrees, 0.3) << Describe(e);
  EXPECT_LT(a.center_mm, 0.3) << Describe(a);
  EXPECT_LT(a.rotation_degrees, 0.25) << Describe(a);
  EXPECT_LT(e.shape_mm, 0.08) << Describe(e);
  // In camera 0's frame, camera 0's own principal-point error turns the whole volume about it.
  EXPECT_LT(e.projection_px, 1.2) << Describe(e);
  EXPECT_LT(e.triangulation_mm, 0.8) << Describe(e);
  EXPECT_TRUE(result.rig.cameras[0].R.isIdentity(1e-15));
  EXPECT_TRUE(result.rig.cameras[0].t.isZero(1e-15));

  // World = the board in the frame that every camera sees best: the face frame's axes, origin at
  // the board's centre; the truth re-expressed there directly, no alignment. The board stands in
  // the face's volume, so this is the frame in which projections and triangulation of the face
  // are measured.
  int frame = -1;
  size_t most = 0;
  for (size_t k = 0; k < poses.size(); ++k) {
    size_t seen = detections[0].frames[k].size();
    for (const CameraDetections& d : detections) seen = std::min(seen, d.frames[k].size());
    if (seen > most) {
      most = seen;
      frame = static_cast<int>(k);
    }
  }
  ASSERT_GE(frame, 0);
  CalibrationOptions options;
  options.world_board_frame = frame;
  const RigCalibration in_board = CalibrateRigFromDetections(detections, options);
  RigidTransform board_from_new;
  board_from_new.rotation = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  board_from_new.translation = board.CenterInBoard();
  const RigidTransform world_from_new = Compose(poses[frame], board_from_new);
  const RigErrors b = CompareRigs(in_board.rig, Reexpress(truth, world_from_new), RigidTransform(),
                                  world_from_new.Inverse());
  RecordProperty("board_frame", Describe(b));
  EXPECT_LT(b.center_mm, 0.5) << Describe(b);
  EXPECT_LT(b.rotation_degrees, 0.3) << Describe(b);
  EXPECT_LT(b.projection_px, 0.25) << Describe(b);
  EXPECT_LT(b.triangulation_mm, 0.1) << Describe(b);
  // The intrinsics do not depend on the world frame.
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    EXPECT_TRUE(in_board.rig.cameras[c].K.isApprox(result.rig.cameras[c].K, 1e-9));
  }
  // The board poses come out in the same frame: the chosen one is the new frame's origin, and
  // every board centre is where the truth puts it.
  const RigidTransform new_from_world = world_from_new.Inverse();
  double board_error_mm = 0.0;
  for (const BoardPose& p : in_board.board_poses) {
    const Eigen::Vector3d centre = p.world_from_board.Apply(board.CenterInBoard());
    if (p.frame == frame) {
      EXPECT_LT(centre.norm(), 1e-9);
    }
    board_error_mm = std::max(
        board_error_mm,
        (centre - new_from_world.Apply(poses[p.frame].Apply(board.CenterInBoard()))).norm());
  }
  RecordProperty("board_centre_error_mm", std::to_string(board_error_mm));
  EXPECT_LT(board_error_mm, 0.3);
}

}  // namespace
}  // namespace facecap
