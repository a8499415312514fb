#include "capture/calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/error.h"
#include "core/log.h"

namespace facecap {
namespace {

// See DetectCharuco in the header: the offset OpenCV's ChArUco corner refinement adds on the
// versions that carry opencv_contrib#3024's shift, removed again by opencv/opencv#28380 (merged
// in January 2026, so first in a release after 4.12; tests/capture/calibration_test.cc checks the
// OpenCV this is built with).
constexpr int kOpenCvVersion =
    CV_VERSION_MAJOR * 10000 + CV_VERSION_MINOR * 100 + CV_VERSION_REVISION;
constexpr double kOpenCvCharucoShiftPx =
    (kOpenCvVersion >= 40504 && kOpenCvVersion < 41300) ? 0.5 : 0.0;

constexpr int kMaxImageSide = 16384;

// A figure for a message, fixed decimals ("0.123").
std::string Figure(double value, int decimals = 3) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(decimals);
  out << value;
  return out.str();
}


void CheckImage(const Image& image, const std::string& what) {
  if (image.width <= 0 || image.height <= 0) throw InvalidInput(what + " is empty");
  if (image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw InvalidInput(what + ": its pixel buffer holds " + std::to_string(image.rgb.size()) +
                       " bytes, " + std::to_string(image.width) + "x" +
                       std::to_string(image.height) + " RGB needs " +
                       std::to_string(static_cast<size_t>(image.width) * image.height * 3));
  }
}

std::vector<CharucoCorner> Detect(const Image& image, const CharucoBoard& board,
                                  const std::string& what) {
  CheckImage(image, what);
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);

  const CharucoBoardOptions& o = board.options();
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(ArucoDictionaryId(o.dictionary));
  const cv::Ptr<cv::aruco::CharucoBoard> cv_board =
      cv::aruco::CharucoBoard::create(o.squares_x, o.squares_y, static_cast<float>(o.square_mm),
                                      static_cast<float>(o.marker_mm), dictionary);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, dictionary, marker_corners, marker_ids,
                           cv::aruco::DetectorParameters::create());
  std::vector<CharucoCorner> corners;
  if (marker_ids.empty()) return corners;
  std::vector<cv::Point2f> points;
  std::vector<int> ids;
  // Local homographies of the markers around each corner (no camera model yet), then
  // cv::cornerSubPix with windows sized to stay clear of the markers.
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, cv_board, points, ids);
  const int corner_count = static_cast<int>(board.corners_in_board().size());
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] >= corner_count) continue;
    corners.push_back({ids[i], Eigen::Vector2d(points[i].x - kOpenCvCharucoShiftPx,
                                               points[i].y - kOpenCvCharucoShiftPx)});
  }
  std::sort(corners.begin(), corners.end(),
            [](const CharucoCorner& a, const CharucoCorner& b) { return a.id < b.id; });
  return corners;
}

// --- Rigid transforms as 6 numbers (angle-axis rotation, then translation) for Ceres. ---

struct Pose6 {
  double v[6] = {0, 0, 0, 0, 0, 0};
};

Pose6 ToPose6(const RigidTransform& t) {
  Pose6 p;
  const Eigen::AngleAxisd aa(t.rotation);
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  for (int i = 0; i < 3; ++i) {
    p.v[i] = r[i];
    p.v[3 + i] = t.translation[i];
  }
  return p;
}

RigidTransform FromPose6(const Pose6& p) {
  RigidTransform t;
  const Eigen::Vector3d r(p.v[0], p.v[1], p.v[2]);
  const double angle = r.norm();
  t.rotation = angle > 0.0 ? Eigen::AngleAxisd(angle, r / angle).toRotationMatrix()
                           : Eigen::Matrix3d::Identity();
  t.translation = Eigen::Vector3d(p.v[3], p.v[4], p.v[5]);
  return t;
}

RigidTransform Compose(const RigidTransform& a_from_b, const RigidTransform& b_from_c) {
  RigidTransform a_from_c;
  a_from_c.rotation = a_from_b.rotation * b_from_c.rotation;
  a_from_c.translation = a_from_b.rotation * b_from_c.translation + a_from_b.translation;
  return a_from_c;
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = 0.5 * ((a.transpose() * b).trace() - 1.0);
  return std::acos(std::clamp(c, -1.0, 1.0));
}

// The candidate with the smallest summed distance to the others (robust to a few bad
// candidates): distance = |translation difference| + length_per_radian * rotation angle.
RigidTransform Medoid(const std::vector<RigidTransform>& candidates, double length_per_radian) {
  size_t best = 0;
  double best_sum = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < candidates.size(); ++i) {
    double sum = 0.0;
    for (size_t j = 0; j < candidates.size() && sum < best_sum; ++j) {
      sum += (candidates[i].translation - candidates[j].translation).norm() +
             length_per_radian * RotationAngle(candidates[i].rotation, candidates[j].rotation);
    }
    if (sum < best_sum) {
      best_sum = sum;
      best = i;
    }
  }
  return candidates[best];
}

// --- The bundle adjustment's residual: one board corner seen by one camera. ---

// Parameters: intrinsics [fx fy cx cy], distortion [k1 k2 p1 p2 k3] (OpenCV's model, as
// Camera::Project), cam_from_world and world_from_board (angle-axis, translation in mm).
struct CornerResidual {
  CornerResidual(const Eigen::Vector3d& in_board, const Eigen::Vector2d& observed)
      : in_board(in_board), observed(observed) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* cam_from_world,
                  const T* world_from_board, T* residual) const {
    const T p_board[3] = {T(in_board.x()), T(in_board.y()), T(in_board.z())};
    T p_world[3], p_cam[3];
    ceres::AngleAxisRotatePoint(world_from_board, p_board, p_world);
    for (int i = 0; i < 3; ++i) p_world[i] += world_from_board[3 + i];
    ceres::AngleAxisRotatePoint(cam_from_world, p_world, p_cam);
    for (int i = 0; i < 3; ++i) p_cam[i] += cam_from_world[3 + i];
    if (!(p_cam[2] > T(0))) return false;
    const T x = p_cam[0] / p_cam[2], y = p_cam[1] / p_cam[2];
    const T &k1 = distortion[0], &k2 = distortion[1], &p1 = distortion[2], &p2 = distortion[3],
            &k3 = distortion[4];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    const T xd = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
    const T yd = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
    residual[0] = intrinsics[0] * xd + intrinsics[2] - T(observed.x());
    residual[1] = intrinsics[1] * yd + intrinsics[3] - T(observed.y());
    return true;
  }

  Eigen::Vector3d in_board;
  Eigen::Vector2d observed;
};

// One corner observation in the adjustment.
struct Observation {
  int camera = 0;
  int frame = 0;
  int id = 0;
  Eigen::Vector2d pixel;
};

// What the adjustment estimates.
struct Estimate {
  struct CameraParameters {
    double intrinsics[4] = {0, 0, 0, 0};
    double distortion[5] = {0, 0, 0, 0, 0};
    Pose6 cam_from_world;
  };
  std::vector<CameraParameters> cameras;
  std::map<int, Pose6> world_from_board;  // by frame
};

double ReprojectionError(const Estimate& estimate, const Observation& o,
                         const std::vector<Eigen::Vector3d>& corners_in_board) {
  const Estimate::CameraParameters& c = estimate.cameras[o.camera];
  double r[2];
  if (!CornerResidual(corners_in_board[o.id], o.pixel)(
          c.intrinsics, c.distortion, c.cam_from_world.v, estimate.world_from_board.at(o.frame).v,
          r)) {
    return std::numeric_limits<double>::infinity();
  }
  return std::hypot(r[0], r[1]);
}

// Refines `estimate` in place over `observations`; returns Ceres's iteration count. Camera 0's
// pose is held (the gauge: the world is camera 0's frame), and k3 / p1 p2 as the options say.
int Adjust(const std::vector<Observation>& observations,
           const std::vector<Eigen::Vector3d>& corners_in_board, const CalibrationOptions& options,
           Estimate& estimate) {
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.robust_loss_px);
  // Ceres orders the blocks of an ordering group by address (ParameterBlockOrdering is a
  // std::set<double*> per group), and that order is the order of the Schur elimination's sums.
  // The map's nodes lie wherever the heap put them (which depends on what ran before, and on
  // which threads), so the board poses are adjusted in one array in frame order instead: the
  // same problem then gives the same digits every run.
  std::vector<int> frames;
  std::vector<Pose6> boards;
  for (const auto& [frame, pose] : estimate.world_from_board) {
    frames.push_back(frame);
    boards.push_back(pose);
  }
  auto board = [&](int frame) -> double* {
    const auto it = std::lower_bound(frames.begin(), frames.end(), frame);
    if (it == frames.end() || *it != frame) {
      throw std::logic_error("calibration: no board pose for frame " + std::to_string(frame));
    }
    return boards[it - frames.begin()].v;
  };
  for (const Observation& o : observations) {
    Estimate::CameraParameters& c = estimate.cameras[o.camera];
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CornerResidual, 2, 4, 5, 6, 6>(
                                 new CornerResidual(corners_in_board[o.id], o.pixel)),
                             &loss, c.intrinsics, c.distortion, c.cam_from_world.v, board(o.frame));
  }
  std::vector<int> held;
  if (options.fix_tangential) {
    held.push_back(2);
    held.push_back(3);
  }
  if (options.fix_k3) held.push_back(4);
  std::unique_ptr<ceres::SubsetManifold> held_distortion;
  if (!held.empty()) held_distortion = std::make_unique<ceres::SubsetManifold>(5, held);
  for (Estimate::CameraParameters& c : estimate.cameras) {
    if (!problem.HasParameterBlock(c.intrinsics)) continue;
    if (held_distortion) problem.SetManifold(c.distortion, held_distortion.get());
  }
  if (problem.HasParameterBlock(estimate.cameras[0].cam_from_world.v)) {
    problem.SetParameterBlockConstant(estimate.cameras[0].cam_from_world.v);
  }

  // Board poses first: the Schur complement eliminates them, leaving a small dense system of
  // 15 parameters per camera.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (Pose6& pose : boards) {
    if (problem.HasParameterBlock(pose.v)) ordering->AddElementToGroup(pose.v, 0);
  }
  for (Estimate::CameraParameters& c : estimate.cameras) {
    for (double* block : {c.intrinsics, c.distortion, c.cam_from_world.v}) {
      if (problem.HasParameterBlock(block)) ordering->AddElementToGroup(block, 1);
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.linear_solver_ordering = ordering;
  solver.max_num_iterations = options.max_iterations;
  solver.function_tolerance = 1e-10;
  solver.parameter_tolerance = 1e-10;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const Stopwatch stopwatch;
  ceres::Solve(solver, &problem, &summary);
  for (size_t i = 0; i < frames.size(); ++i) estimate.world_from_board[frames[i]] = boards[i];
  LogVerbose("calibration: bundle adjustment of " + std::to_string(observations.size()) +
             " corners, " + std::to_string(summary.iterations.size()) + " iterations, " +
             Figure(stopwatch.Seconds()) + " s");
  if (summary.termination_type == ceres::FAILURE || !summary.IsSolutionUsable()) {
    throw InvalidInput("calibration: the bundle adjustment failed (" + summary.message +
                       "): check the board options against the printed board");
  }
  return static_cast<int>(summary.iterations.size());
}

// The corners of a view do not lie on one line: the smaller principal spread of their board
// positions is at least a quarter square.
bool SpansTwoDimensions(const std::vector<CharucoCorner>& corners,
                        const std::vector<Eigen::Vector3d>& corners_in_board, double square_mm) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const CharucoCorner& c : corners) mean += corners_in_board[c.id].head<2>();
  mean /= static_cast<double>(corners.size());
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  for (const CharucoCorner& c : corners) {
    const Eigen::Vector2d d = corners_in_board[c.id].head<2>() - mean;
    covariance += d * d.transpose();
  }
  covariance /= static_cast<double>(corners.size());
  const double smallest =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(covariance).eigenvalues()[0];
  return std::sqrt(std::max(0.0, smallest)) >= 0.25 * square_mm;
}

void CheckDetections(const std::vector<CameraDetections>& detections, int corner_count) {
  if (detections.empty()) throw InvalidInput("calibration: there is no camera");
  std::set<std::string> names;
  const size_t frame_count = detections[0].frames.size();
  for (size_t c = 0; c < detections.size(); ++c) {
    const CameraDetections& d = detections[c];
    if (d.name.empty())
      throw InvalidInput("calibration: camera " + std::to_string(c) + " has no name");
    if (!names.insert(d.name).second) {
      throw InvalidInput("calibration: two cameras are named " + d.name);
    }
    if (d.width < 1 || d.height < 1 || d.width > kMaxImageSide || d.height > kMaxImageSide) {
      throw InvalidInput("calibration: camera " + d.name + " has an image size of " +
                         std::to_string(d.width) + "x" + std::to_string(d.height) +
                         " (each side must be in 1.." + std::to_string(kMaxImageSide) + ")");
    }
    if (d.frames.empty()) throw InvalidInput("calibration: camera " + d.name + " has no frames");
    if (d.frames.size() != frame_count) {
      throw InvalidInput("calibration: camera " + d.name + " has " +
                         std::to_string(d.frames.size()) + " frames, camera " + detections[0].name +
                         " has " + std::to_string(frame_count) +
                         ": the footage must be synchronized frame by frame");
    }
    for (size_t k = 0; k < d.frames.size(); ++k) {
      std::set<int> ids;
      for (const CharucoCorner& corner : d.frames[k]) {
        const std::string where =
            "calibration: frame " + std::to_string(k) + " of camera " + d.name;
        if (corner.id < 0 || corner.id >= corner_count) {
          throw InvalidInput(where + " has corner id " + std::to_string(corner.id) +
                             ", the board has corners 0.." + std::to_string(corner_count - 1) +
                             ": check the board options");
        }
        if (!ids.insert(corner.id).second) {
          throw InvalidInput(where + " has corner " + std::to_string(corner.id) + " twice");
        }
        if (!corner.pixel.allFinite()) {
          throw InvalidInput(where + " has a non-finite position for corner " +
                             std::to_string(corner.id));
        }
      }
    }
  }
}

}  // namespace

std::vector<CharucoCorner> DetectCharuco(const Image& image, const CharucoBoard& board) {
  return Detect(image, board, "the image");
}

std::vector<CameraDetections> DetectCalibrationFootage(
    const std::vector<std::vector<Image>>& frames, const std::vector<std::string>& camera_names,
    const CharucoBoard& board) {
  if (frames.size() != camera_names.size()) {
    throw InvalidInput("calibration footage: " + std::to_string(frames.size()) +
                       " cameras of frames but " + std::to_string(camera_names.size()) +
                       " camera names");
  }
  if (frames.empty()) throw InvalidInput("calibration footage: there is no camera");
  std::set<std::string> names;
  for (size_t c = 0; c < frames.size(); ++c) {
    const std::string& name = camera_names[c];
    if (name.empty()) {
      throw InvalidInput("calibration footage: camera " + std::to_string(c) + " has no name");
    }
    if (!names.insert(name).second) {
      throw InvalidInput("calibration footage: two cameras are named " + name);
    }
    if (frames[c].empty())
      throw InvalidInput("calibration footage: camera " + name + " has no frames");
    if (frames[c].size() != frames[0].size()) {
      throw InvalidInput("calibration footage: camera " + name + " has " +
                         std::to_string(frames[c].size()) + " frames, camera " + camera_names[0] +
                         " has " + std::to_string(frames[0].size()) +
                         ": the footage must be synchronized frame by frame");
    }
    for (size_t k = 0; k < frames[c].size(); ++k) {
      const std::string what = "frame " + std::to_string(k) + " of camera " + name;
      CheckImage(frames[c][k], what);
      if (frames[c][k].width != frames[c][0].width || frames[c][k].height != frames[c][0].height) {
        throw InvalidInput(what + " is " + std::to_string(frames[c][k].width) + "x" +
                           std::to_string(frames[c][k].height) + ", its frame 0 is " +
                           std::to_string(frames[c][0].width) + "x" +
                           std::to_string(frames[c][0].height));
      }
    }
  }
  std::vector<CameraDetections> detections(frames.size());
  for (size_t c = 0; c < frames.size(); ++c) {
    detections[c].name = camera_names[c];
    detections[c].width = frames[c][0].width;
    detections[c].height = frames[c][0].height;
    detections[c].frames.resize(frames[c].size());
  }
  const size_t per_camera = frames[0].size();
  tbb::parallel_for(tbb::blocked_range<size_t>(0, frames.size() * per_camera),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i != range.end(); ++i) {
                        const size_t c = i / per_camera, k = i % per_camera;
                        detections[c].frames[k] =
                            Detect(frames[c][k], board,
                                   "frame " + std::to_string(k) + " of camera " + camera_names[c]);
                      }
                    });
  return detections;
}

const OptionTable<CalibrationOptions>& CalibrationOptions::Describe() {
  using O = CalibrationOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_corners_per_view", &O::min_corners_per_view, Between(4, 100000),
               "a frame is a view when at least this many board corners are found")
          .Add("min_views_per_camera", &O::min_views_per_camera, Between(3, 100000),
               "views of the board every camera needs")
          .Add("max_initialization_views", &O::max_initialization_views, Between(3, 100000),
               "views used by cv::calibrateCamera to initialise each camera")
          .Add("max_rms_px", &O::max_rms_px, Above(0, 1000),
               "refuse a calibration whose reprojection RMS exceeds this in any camera, px")
          .Add("robust_loss_px", &O::robust_loss_px, Above(0, 1000),
               "Huber loss scale of the bundle adjustment, px")
          .Add("outlier_px", &O::outlier_px, Between(0, 1000),
               "corners beyond this error are dropped and the adjustment repeated (0 = keep)")
          .Add("fix_k3", &O::fix_k3, "hold k3 (the r^6 term) at 0")
          .Add("fix_tangential", &O::fix_tangential, "hold p1 and p2 (tangential distortion) at 0")
          .Add("max_iterations", &O::max_iterations, Between(1, 100000),
               "iteration limit of each bundle adjustment")
          .Add("world_board_frame", &O::world_board_frame, Between(-1, 1e9),
               "world frame: -1 = camera 0's; k = the board in calibration frame k");
  return table;
}

void CalibrationOptions::Check() const {
  board.Check();
  Describe().CheckRanges(*this, "calibration");
}

RigCalibration CalibrateRigFromDetections(const std::vector<CameraDetections>& detections,
                                          const CalibrationOptions& options) {
  options.Check();
  const CharucoBoard board(options.board);
  const std::vector<Eigen::Vector3d>& corners_in_board = board.corners_in_board();
  CheckDetections(detections, static_cast<int>(corners_in_board.size()));
  const int camera_count = static_cast<int>(detections.size());
  const int frame_count = static_cast<int>(detections[0].frames.size());
  if (options.world_board_frame >= frame_count) {
    throw InvalidInput("calibration option world_board_frame is " +
                       std::to_string(options.world_board_frame) + ", the footage has " +
                       std::to_string(frame_count) + " frames");
  }

  const Stopwatch stopwatch;
  RigCalibration result;
  CalibrationReport& report = result.report;
  report.cameras.resize(camera_count);

  // Views: frames with enough corners, not on one line.
  std::vector<std::vector<int>> views(camera_count);  // frame indices, ascending
  std::string too_few;
  for (int c = 0; c < camera_count; ++c) {
    CameraCalibrationReport& r = report.cameras[c];
    r.name = detections[c].name;
    r.frames = frame_count;
    for (int k = 0; k < frame_count; ++k) {
      const std::vector<CharucoCorner>& corners = detections[c].frames[k];
      r.frames_with_board += !corners.empty();
      if (static_cast<int>(corners.size()) >= options.min_corners_per_view &&
          SpansTwoDimensions(corners, corners_in_board, options.board.square_mm)) {
        views[c].push_back(k);
      }
    }
    r.views_used = static_cast<int>(views[c].size());
    if (r.views_used < options.min_views_per_camera) {
      too_few += (too_few.empty() ? "" : "; ") + r.name + " has " + std::to_string(r.views_used) +
                 " (board found in " + std::to_string(r.frames_with_board) + " of " +
                 std::to_string(frame_count) + " frames)";
    }
  }
  if (!too_few.empty()) {
    throw InvalidInput("calibration: every camera needs at least " +
                       std::to_string(options.min_views_per_camera) + " views of the board (" +
                       std::to_string(options.min_corners_per_view) +
                       " or more corners, not on one line): " + too_few +
                       "; film the board where those cameras see it");
  }

  // Per camera: intrinsics from cv::calibrateCamera on an even spread of its views, then every
  // view's board pose by cv::solvePnP with them. cam_from_board[c][frame].
  Estimate estimate;
  estimate.cameras.resize(camera_count);
  std::vector<std::map<int, RigidTransform>> cam_from_board(camera_count);
  std::vector<double> median_distance(camera_count);
  auto object_points = [&](const std::vector<CharucoCorner>& corners) {
    std::vector<cv::Point3f> out;
    for (const CharucoCorner& corner : corners) {
      const Eigen::Vector3d& p = corners_in_board[corner.id];
      out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                       static_cast<float>(p.z()));
    }
    return out;
  };
  auto image_points = [](const std::vector<CharucoCorner>& corners) {
    std::vector<cv::Point2f> out;
    for (const CharucoCorner& corner : corners) {
      out.emplace_back(static_cast<float>(corner.pixel.x()), static_cast<float>(corner.pixel.y()));
    }
    return out;
  };
  // Cameras in parallel (each is independent and deterministic); the first failure in rig order
  // is reported.
  std::vector<std::string> failures(camera_count);
  auto initialize = [&](int c) {
    const CameraDetections& d = detections[c];
    const int n = static_cast<int>(views[c].size());
    const int m = std::min(n, options.max_initialization_views);
    std::vector<std::vector<cv::Point3f>> objects;
    std::vector<std::vector<cv::Point2f>> images;
    for (int i = 0; i < m; ++i) {
      const int view = m == 1 ? 0 : static_cast<int>(std::lround(double(i) * (n - 1) / (m - 1)));
      objects.push_back(object_points(d.frames[views[c][view]]));
      images.push_back(image_points(d.frames[views[c][view]]));
    }
    cv::Mat K, distortion;
    std::vector<cv::Mat> rvecs, tvecs;
    int flags = 0;
    if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
    if (options.fix_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
    try {
      report.cameras[c].initial_rms_px = cv::calibrateCamera(
          objects, images, cv::Size(d.width, d.height), K, distortion, rvecs, tvecs, flags);
    } catch (const cv::Exception& e) {
      throw InvalidInput("calibration: OpenCV could not initialise camera " + d.name + " (" +
                         e.msg + "): check the board options against the printed board");
    }
    K.convertTo(K, CV_64F);
    distortion.convertTo(distortion, CV_64F);
    if (!cv::checkRange(K) || !cv::checkRange(distortion) || !(K.at<double>(0, 0) > 0.0) ||
        !(K.at<double>(1, 1) > 0.0)) {
      throw InvalidInput("calibration: OpenCV's initial calibration of camera " + d.name +
                         " is not finite: its views may all show the board at one angle");
    }
    Estimate::CameraParameters& p = estimate.cameras[c];
    p.intrinsics[0] = K.at<double>(0, 0);
    p.intrinsics[1] = K.at<double>(1, 1);
    p.intrinsics[2] = K.at<double>(0, 2);
    p.intrinsics[3] = K.at<double>(1, 2);
    for (int i = 0; i < 5 && i < static_cast<int>(distortion.total()); ++i) {
      p.distortion[i] = distortion.at<double>(i);
    }
    std::vector<double> distances;
    for (int k : views[c]) {
      cv::Mat rvec, tvec;
      cv::solvePnP(object_points(d.frames[k]), image_points(d.frames[k]), K, distortion, rvec, tvec,
                   false, cv::SOLVEPNP_IPPE);
      cv::Mat R;
      cv::Rodrigues(rvec, R);
      RigidTransform pose;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) pose.rotation(i, j) = R.at<double>(i, j);
        pose.translation[i] = tvec.at<double>(i);
      }
      if (!pose.rotation.allFinite() || !pose.translation.allFinite() ||
          !(pose.translation.z() > 0.0)) {
        continue;  // not a usable view; the adjustment does without it
      }
      cam_from_board[c][k] = pose;
      distances.push_back(pose.translation.norm());
    }
    if (static_cast<int>(cam_from_board[c].size()) < options.min_views_per_camera) {
      throw InvalidInput("calibration: the board's pose could be found in only " +
                         std::to_string(cam_from_board[c].size()) + " views of camera " + d.name +
                         ", at least " + std::to_string(options.min_views_per_camera) +
                         " are needed");
    }
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    median_distance[c] = distances[distances.size() / 2];
  };
  tbb::parallel_for(0, camera_count, [&](int c) {
    try {
      initialize(c);
    } catch (const InvalidInput& e) {
      failures[c] = e.what();
    } catch (const cv::Exception& e) {
      failures[c] = "calibration: OpenCV failed on camera " + detections[c].name + ": " + e.msg;
    }
  });
  for (const std::string& failure : failures) {
    if (!failure.empty()) throw InvalidInput(failure);
  }

  LogVerbose("calibration: cameras initialised in " + Figure(stopwatch.Seconds()) + " s");

  // Chain the cameras into camera 0's frame: repeatedly place the camera that shares the most
  // frames with board poses already known (the medoid of world_from_board * board_from_cam over
  // those frames), then take the board poses of the frames it sees first.
  std::vector<bool> placed(camera_count, false);
  std::vector<RigidTransform> world_from_cam(camera_count);
  std::map<int, RigidTransform> world_from_board;
  placed[0] = true;
  for (const auto& [k, pose] : cam_from_board[0]) world_from_board[k] = pose;
  for (int step = 1; step < camera_count; ++step) {
    int best = -1, best_shared = 0;
    for (int c = 0; c < camera_count; ++c) {
      if (placed[c]) continue;
      int shared = 0;
      for (const auto& entry : cam_from_board[c]) shared += world_from_board.count(entry.first) > 0;
      if (shared > best_shared) {
        best_shared = shared;
        best = c;
      }
    }
    if (best < 0) {
      std::string unplaced, chained;
      for (int c = 0; c < camera_count; ++c) {
        std::string& list = placed[c] ? chained : unplaced;
        list += (list.empty() ? "" : ", ") + detections[c].name;
      }
      throw InvalidInput("calibration: camera(s) " + unplaced +
                         " never see the board in the same frame as " + chained +
                         ": film the board where neighbouring cameras see it together");
    }
    std::vector<RigidTransform> candidates;
    for (const auto& [k, pose] : cam_from_board[best]) {
      const auto it = world_from_board.find(k);
      if (it != world_from_board.end()) candidates.push_back(Compose(it->second, pose.Inverse()));
    }
    world_from_cam[best] = Medoid(candidates, median_distance[best]);
    placed[best] = true;
    for (const auto& [k, pose] : cam_from_board[best]) {
      if (!world_from_board.count(k)) world_from_board[k] = Compose(world_from_cam[best], pose);
    }
  }
  for (int c = 0; c < camera_count; ++c) {
    estimate.cameras[c].cam_from_world = ToPose6(world_from_cam[c].Inverse());
  }
  for (const auto& [k, pose] : world_from_board) estimate.world_from_board[k] = ToPose6(pose);

  // The observations of every usable view; adjust; drop outliers (and views left with too few
  // corners), adjust again.
  std::vector<Observation> observations;
  for (int c = 0; c < camera_count; ++c) {
    for (const auto& entry : cam_from_board[c]) {
      for (const CharucoCorner& corner : detections[c].frames[entry.first]) {
        observations.push_back({c, entry.first, corner.id, corner.pixel});
      }
    }
  }
  report.iterations = Adjust(observations, corners_in_board, options, estimate);
  if (options.outlier_px > 0.0) {
    std::map<std::pair<int, int>, int> kept_per_view;
    std::vector<bool> keep(observations.size());
    for (size_t i = 0; i < observations.size(); ++i) {
      const Observation& o = observations[i];
      keep[i] = ReprojectionError(estimate, o, corners_in_board) <= options.outlier_px;
      if (keep[i]) ++kept_per_view[{o.camera, o.frame}];
    }
    std::vector<Observation> kept;
    for (size_t i = 0; i < observations.size(); ++i) {
      const Observation& o = observations[i];
      const int view_corners = kept_per_view[{o.camera, o.frame}];
      if (keep[i] && view_corners >= options.min_corners_per_view) {
        kept.push_back(o);
      } else {
        ++report.cameras[o.camera].corners_rejected;
      }
    }
    if (kept.size() != observations.size()) {
      observations = std::move(kept);
      std::set<int> seen;
      for (const Observation& o : observations) seen.insert(o.frame);
      for (auto it = estimate.world_from_board.begin(); it != estimate.world_from_board.end();) {
        it = seen.count(it->first) ? std::next(it) : estimate.world_from_board.erase(it);
      }
      report.iterations = Adjust(observations, corners_in_board, options, estimate);
    }
  }

  // The report, and the refusal of a camera whose reprojection RMS is too large.
  std::vector<double> sum_squared(camera_count, 0.0);
  std::vector<std::set<int>> used_views(camera_count);
  for (const Observation& o : observations) {
    const double e = ReprojectionError(estimate, o, corners_in_board);
    CameraCalibrationReport& r = report.cameras[o.camera];
    sum_squared[o.camera] += e * e;
    r.max_error_px = std::max(r.max_error_px, e);
    ++r.corners_used;
    used_views[o.camera].insert(o.frame);
  }
  double total_squared = 0.0;
  std::string too_large;
  for (int c = 0; c < camera_count; ++c) {
    CameraCalibrationReport& r = report.cameras[c];
    r.views_used = static_cast<int>(used_views[c].size());
    r.rms_px = r.corners_used > 0 ? std::sqrt(sum_squared[c] / r.corners_used) : 0.0;
    total_squared += sum_squared[c];
    report.corners_used += r.corners_used;
    if (r.views_used < options.min_views_per_camera) {
      throw InvalidInput("calibration: camera " + r.name + " keeps only " +
                         std::to_string(r.views_used) + " views after dropping corners beyond " +
                         FormatNumber(options.outlier_px) + " px (at least " +
                         std::to_string(options.min_views_per_camera) +
                         " needed): the board options may not match the printed board");
    }
    if (r.rms_px > options.max_rms_px) {
      too_large += (too_large.empty() ? "" : ", ") + r.name + " " + Figure(r.rms_px) + " px";
    }
  }
  report.rms_px = std::sqrt(total_squared / std::max(1, report.corners_used));
  report.board_poses = static_cast<int>(estimate.world_from_board.size());
  if (!too_large.empty()) {
    throw InvalidInput("calibration: reprojection RMS above max_rms_px (" +
                       FormatNumber(options.max_rms_px) + " px): " + too_large +
                       "; check the board options, focus and motion blur of those cameras");
  }

  // The world frame: camera 0's (as adjusted), or the board in a chosen frame (see the header).
  RigidTransform world_from_adjusted;  // identity for camera 0's frame
  if (options.world_board_frame >= 0) {
    const auto it = estimate.world_from_board.find(options.world_board_frame);
    if (it == estimate.world_from_board.end()) {
      throw InvalidInput(
          "calibration option world_board_frame: the board is not in a view of "
          "frame " +
          std::to_string(options.world_board_frame) +
          " (no camera found enough of its corners): choose another frame");
    }
    RigidTransform board_from_world;  // origin at the middle of the squares, y up, z out
    board_from_world.rotation = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
    board_from_world.translation = board.CenterInBoard();
    world_from_adjusted = Compose(FromPose6(it->second), board_from_world).Inverse();
  }
  const RigidTransform adjusted_from_world = world_from_adjusted.Inverse();
  for (int c = 0; c < camera_count; ++c) {
    const Estimate::CameraParameters& p = estimate.cameras[c];
    Camera camera;
    camera.name = detections[c].name;
    camera.width = detections[c].width;
    camera.height = detections[c].height;
    camera.K << p.intrinsics[0], 0.0, p.intrinsics[2], 0.0, p.intrinsics[1], p.intrinsics[3], 0.0,
        0.0, 1.0;
    for (int i = 0; i < 5; ++i) camera.distortion[i] = p.distortion[i];
    const RigidTransform cam_from_world = Compose(FromPose6(p.cam_from_world), adjusted_from_world);
    camera.R = cam_from_world.rotation;
    camera.t = cam_from_world.translation;
    result.rig.cameras.push_back(camera);
  }
  for (const auto& [k, pose] : estimate.world_from_board) {
    result.board_poses.push_back({k, Compose(world_from_adjusted, FromPose6(pose))});
  }
  result.rig.Check();
  return result;
}

RigCalibration CalibrateRig(const std::vector<std::vector<Image>>& frames,
                            const std::vector<std::string>& camera_names,
                            const CalibrationOptions& options) {
  options.Check();
  const CharucoBoard board(options.board);
  return CalibrateRigFromDetections(DetectCalibrationFootage(frames, camera_names, board), options);
}

}  // namespace facecap
