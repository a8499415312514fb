#include "reconstruct/rig_check.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <unordered_map>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/stats.h"
#include "reconstruct/colmap_internal.h"
#include "reconstruct/feature_matching.h"

namespace facecap {
namespace fs = std::filesystem;

using colmap_internal::Exact;
using colmap_internal::MakeDirectories;
using colmap_internal::Mean;
using colmap_internal::Num;
using colmap_internal::QuaternionOf;
using colmap_internal::RemovePath;
using colmap_internal::Short;
using colmap_internal::WriteTextFile;

// ---------------------------------------------------------------------------------------------
// Workspace

ColmapWorkspace WriteColmapWorkspace(const std::string& root, const CameraRig& rig,
                                     const std::vector<Image>& images) {
  rig.Check();
  if (images.size() != rig.cameras.size()) {
    throw InvalidInput("the COLMAP workspace needs one image per camera: the rig has " +
                       std::to_string(rig.cameras.size()) + " cameras, " +
                       std::to_string(images.size()) + " images were given");
  }
  for (size_t i = 0; i < images.size(); ++i) {
    const Camera& c = rig.cameras[i];
    if (images[i].width != c.width || images[i].height != c.height) {
      throw InvalidInput("the image of camera " + c.name + " is " +
                         std::to_string(images[i].width) + "x" + std::to_string(images[i].height) +
                         ", the camera's size is " + std::to_string(c.width) + "x" +
                         std::to_string(c.height));
    }
  }
  const ColmapModel model = ColmapModelFromRig(rig);
  ColmapWorkspace workspace{root};
  MakeDirectories(root);
  for (const std::string& old : {workspace.ImagesDir(), root + "/sparse", workspace.DatabasePath(),
                                 workspace.LogsDir(), workspace.DenseDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.ImagesDir());
  MakeDirectories(workspace.RigModelDir());
  for (size_t i = 0; i < images.size(); ++i) {
    WritePng(workspace.ImagesDir() + "/" + rig.cameras[i].name + ".png", images[i]);
  }
  WriteColmapTextModel(workspace.RigModelDir(), model);
  return workspace;
}

// ---------------------------------------------------------------------------------------------
// Rig check

const OptionTable<RigCheckOptions>& RigCheckOptions::Describe() {
  using O = RigCheckOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("num_threads", &O::num_threads, Between(-1, 1024),
               "COLMAP threads for SIFT, matching, triangulation (-1 = all cores)")
          .Add("max_features", &O::max_features, Between(100, 1e6),
               "SIFT features per image at most")
          .Add("max_median_error_px", &O::max_median_error_px, Above(0, 1000),
               "every camera's median reprojection error in the check must stay below, px")
          .Add("min_points", &O::min_points, Between(0, 1e9),
               "fewer sparse points than this is an error")
          .Nest("run", &O::run, ColmapRunOptions::Describe());
  return table;
}

void RigCheckOptions::Check() const {
  Describe().CheckRanges(*this, "RigCheckOptions");
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw InvalidInput("RigCheckOptions." + field + " " + rule + ", got " + value);
  };
  if (num_threads == 0) fail("num_threads", "0", "must be -1 (all cores) or positive");
  if (min_features < 0 || min_features > max_features) {
    fail("min_features", std::to_string(min_features), "must be in [0, max_features]");
  }
  if (!(check_max_error_px >= max_median_error_px) || !std::isfinite(check_max_error_px)) {
    fail("check_max_error_px", FormatNumber(check_max_error_px),
         "must be finite and at least max_median_error_px");
  }
  if (!(check_max_angle_error_deg > 0.0 && check_max_angle_error_deg <= 90.0)) {
    fail("check_max_angle_error_deg", FormatNumber(check_max_angle_error_deg),
         "must be in (0, 90]");
  }
  if (!(max_reprojection_error_px > 0.0) || !std::isfinite(max_reprojection_error_px)) {
    fail("max_reprojection_error_px", FormatNumber(max_reprojection_error_px), "must be positive");
  }
  if (!(min_triangulation_angle_deg >= 0.0 && min_triangulation_angle_deg < 90.0)) {
    fail("min_triangulation_angle_deg", FormatNumber(min_triangulation_angle_deg),
         "must be in [0, 90)");
  }
  run.Check();
}

namespace {

// Numbered logs of the steps run in a workspace: logs/01-feature_extractor-cam00.log, ...;
// numbering continues after the logs already there (a later CheckRigPoses keeps the features').
class StepLogs {
 public:
  explicit StepLogs(std::string dir) : dir_(std::move(dir)) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir_, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 3 && std::isdigit(static_cast<unsigned char>(name[0])) &&
          std::isdigit(static_cast<unsigned char>(name[1])) && name[2] == '-') {
        count_ = std::max(count_, std::stoi(name.substr(0, 2)));
      }
    }
  }
  std::string Next(const std::string& label) {
    char prefix[16];
    std::snprintf(prefix, sizeof(prefix), "%02d-", ++count_);
    return dir_ + "/" + prefix + label + ".log";
  }

 private:
  std::string dir_;
  int count_ = 0;
};

std::string JoinParams(const std::vector<double>& params) {
  std::string s;
  for (size_t i = 0; i < params.size(); ++i) s += (i ? "," : "") + Exact(params[i]);
  return s;
}

void ConvertToText(const std::string& folder, StepLogs& logs, const ColmapRunOptions& run) {
  RunColmap("model_converter",
            {{"input_path", folder}, {"output_path", folder}, {"output_type", "TXT"}},
            logs.Next("model_converter"), run);
}

// The rig model of a workspace, checked for what the database needs; its images in id order.
std::vector<ColmapImage> ReadRigImages(const ColmapWorkspace& workspace, ColmapModel* model) {
  *model = ReadColmapTextModel(workspace.RigModelDir());
  if (model->images.size() < 2) {
    throw InvalidInput("the rig model " + workspace.RigModelDir() + " has " +
                       std::to_string(model->images.size()) +
                       " images: checking a rig needs at least two cameras");
  }
  std::vector<ColmapImage> images = model->images;
  std::sort(images.begin(), images.end(),
            [](const ColmapImage& a, const ColmapImage& b) { return a.image_id < b.image_id; });
  for (size_t i = 0; i < images.size(); ++i) {
    if (i > 0 && images[i].name <= images[i - 1].name) {
      throw InvalidInput("the image ids of " + workspace.RigModelDir() +
                         " must follow the sorted file names (COLMAP's database numbers them in "
                         "that order): " +
                         images[i - 1].name + " has a lower id than " + images[i].name);
    }
    if (images[i].camera_id != images[i].image_id) {
      throw InvalidInput("the rig model " + workspace.RigModelDir() + " gives image " +
                         images[i].name + " camera id " + std::to_string(images[i].camera_id) +
                         ": with one camera per image the camera id must equal the image id " +
                         std::to_string(images[i].image_id));
    }
    if (!FileExists(workspace.ImagesDir() + "/" + images[i].name)) {
      throw InvalidInput("the footage " + workspace.ImagesDir() + "/" + images[i].name +
                         " of the rig's camera is missing (write the workspace first)");
    }
    // A model facecap can project (ProjectColmap throws for any other).
    ProjectColmap(*model->FindCamera(images[i].camera_id), Eigen::Vector3d::UnitZ());
  }
  return images;
}

ColmapArguments TriangulatorArguments(const ColmapWorkspace& w, const std::string& output,
                                      const RigCheckOptions& o, double max_error_px,
                                      double max_angle_error_deg) {
  return {{"database_path", w.DatabasePath()},
          {"image_path", w.ImagesDir()},
          {"input_path", w.RigModelDir()},
          {"output_path", output},
          {"Mapper.num_threads", std::to_string(o.num_threads)},
          // Two-view tracks are most of what four cameras on an arc share.
          {"Mapper.tri_ignore_two_view_tracks", "0"},
          {"Mapper.tri_min_angle", Num(o.min_triangulation_angle_deg)},
          {"Mapper.filter_min_tri_angle", Num(o.min_triangulation_angle_deg)},
          {"Mapper.filter_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_merge_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_complete_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_create_max_angle_error", Num(max_angle_error_deg)},
          {"Mapper.tri_continue_max_angle_error", Num(max_angle_error_deg)},
          {"Mapper.tri_re_max_angle_error", Num(std::max(5.0, max_angle_error_deg))}};
}

// The similarity X_to = scale * rotation * X_from + translation.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

Similarity FromMatrix(const Eigen::Matrix4d& T) {
  Similarity s;
  s.scale = T.block<3, 3>(0, 0).col(0).norm();
  s.rotation = T.block<3, 3>(0, 0) / s.scale;
  s.translation = T.block<3, 1>(0, 3);
  return s;
}

// The similarity that brings the adjusted scene back onto the triangulated one, so that camera
// motion is measured against the face the cameras look at. Bundle adjustment may move many points
// far (a wrong camera's two-view points change depth when it turns the camera back), so the fit
// is robust: it starts from the camera centres (Umeyama, when at least three are not on one line),
// then thrice fits Umeyama to the half of the 3D points (same ids in both models) that the current
// estimate maps closest.
Similarity AlignScene(const ColmapModel& adjusted, const ColmapModel& triangulated) {
  Similarity s;
  {
    std::unordered_map<int, const ColmapImage*> given;
    for (const ColmapImage& image : triangulated.images) given[image.image_id] = &image;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> centers;
    for (const ColmapImage& image : adjusted.images) {
      const auto it = given.find(image.image_id);
      if (it != given.end()) centers.emplace_back(image.Center(), it->second->Center());
    }
    Eigen::Matrix3Xd from(3, centers.size()), to(3, centers.size());
    for (size_t i = 0; i < centers.size(); ++i) {
      from.col(i) = centers[i].first;
      to.col(i) = centers[i].second;
    }
    if (centers.size() >= 3) {
      const Eigen::Matrix3Xd centred = from.colwise() - from.rowwise().mean();
      const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
      if (sv[1] > 1e-3 * sv[0]) s = FromMatrix(Eigen::umeyama(from, to, true));
    }
  }
  std::unordered_map<int64_t, const ColmapPoint3D*> before;
  for (const ColmapPoint3D& p : triangulated.points3d) before[p.point3d_id] = &p;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
  for (const ColmapPoint3D& p : adjusted.points3d) {
    const auto it = before.find(p.point3d_id);
    if (it != before.end()) pairs.emplace_back(p.xyz, it->second->xyz);
  }
  if (pairs.size() < 6) {
    throw ExternalToolError("bundle_adjuster kept " + std::to_string(pairs.size()) +
                            " of the triangulated points: its result cannot be compared with "
                            "the rig");
  }
  std::vector<std::pair<double, size_t>> residuals(pairs.size());
  for (int round = 0; round < 3; ++round) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      residuals[i] = {
          (s.scale * s.rotation * pairs[i].first + s.translation - pairs[i].second).squaredNorm(),
          i};
    }
    const size_t half = pairs.size() / 2;
    std::nth_element(residuals.begin(), residuals.begin() + half, residuals.end());
    Eigen::Matrix3Xd from(3, half), to(3, half);
    for (size_t k = 0; k < half; ++k) {
      from.col(k) = pairs[residuals[k].second].first;
      to.col(k) = pairs[residuals[k].second].second;
    }
    s = FromMatrix(Eigen::umeyama(from, to, true));
  }
  return s;
}

// Moves a model by a similarity (points X -> s Q X + u; poses so that every projection stays).
void TransformModel(const Similarity& s, ColmapModel* model) {
  for (ColmapPoint3D& p : model->points3d) p.xyz = s.scale * s.rotation * p.xyz + s.translation;
  for (ColmapImage& image : model->images) {
    const Eigen::Matrix3d R = image.Rotation() * s.rotation.transpose();
    image.tvec = s.scale * image.tvec - R * s.translation;
    image.qvec = QuaternionOf(R);
  }
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a * b.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

// The feature count COLMAP's feature_extractor logs for the one image it read ("Features: N");
// -1 when the log has no such line (another COLMAP version's wording).
int FeatureCountInLog(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  int count = -1;
  while (std::getline(in, line)) {
    const auto at = line.find("Features:");
    if (at == std::string::npos) continue;
    try {
      count = std::stoi(line.substr(at + 9));
    } catch (const std::exception&) {
      count = -1;
    }
  }
  return count;
}

}  // namespace

void ExtractAndMatchFeatures(const ColmapWorkspace& workspace, const RigCheckOptions& options) {
  options.Check();
  ColmapModel rig_model;
  const std::vector<ColmapImage> images = ReadRigImages(workspace, &rig_model);
  // A fresh database: feature_extractor appends, and ids must follow the rig model's.
  for (const std::string& old :
       {workspace.DatabasePath(), workspace.CheckModelDir(), workspace.TriangulatedModelDir(),
        workspace.AdjustedModelDir(), workspace.LogsDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.LogsDir());
  StepLogs logs(workspace.LogsDir());
  const std::string threads = std::to_string(options.num_threads);
  // One feature_extractor per image, in id order: each adds the next image and a camera with
  // that camera's intrinsics, so that database ids equal the rig model's ids.
  for (const ColmapImage& image : images) {
    const ColmapCamera& camera = *rig_model.FindCamera(image.camera_id);
    const std::string stem = fs::path(image.name).stem().string();
    const std::string list = workspace.LogsDir() + "/image-list-" + stem + ".txt";
    WriteTextFile(list, image.name + "\n");
    const std::string log = logs.Next("feature_extractor-" + stem);
    RunColmap("feature_extractor",
              {{"database_path", workspace.DatabasePath()},
               {"image_path", workspace.ImagesDir()},
               {"image_list_path", list},
               {"ImageReader.camera_model", camera.model},
               {"ImageReader.camera_params", JoinParams(camera.params)},
               {"SiftExtraction.use_gpu", "0"},
               {"SiftExtraction.num_threads", threads},
               {"SiftExtraction.max_num_features", std::to_string(options.max_features)}},
              log, options.run);
    // Footage without a face (a lens cap, an empty or dark scene) leaves SIFT next to nothing,
    // and COLMAP's point_triangulator aborts on such a database: refuse it here, by name.
    const int features = FeatureCountInLog(log);
    if (features >= 0 && features < options.min_features) {
      throw InvalidInput("camera " + stem + ": SIFT found " + std::to_string(features) +
                         " features in its image of the reference frame (at least " +
                         std::to_string(options.min_features) +
                         " needed): is the face in view, lit and in focus?");
    }
  }
  // Matching: facecap's own brute force (reconstruct/feature_matching.h: exhaustive_matcher's
  // FLANN trees are randomly seeded), then COLMAP's geometric verification of those matches on
  // one thread (its RANSAC draws from per-thread generators).
  const std::string match_list = workspace.LogsDir() + "/matches.txt";
  WriteMatchList(match_list, MatchDatabaseFeatures(workspace.DatabasePath()));
  RunColmap("matches_importer",
            {{"database_path", workspace.DatabasePath()},
             {"match_list_path", match_list},
             {"match_type", "raw"},
             {"SiftMatching.use_gpu", "0"},
             {"SiftMatching.num_threads", "1"}},
            logs.Next("matches_importer"), options.run);
}

RigCheckReport CheckRigPoses(const ColmapWorkspace& workspace, const RigCheckOptions& options) {
  options.Check();
  ColmapModel rig_model;
  const std::vector<ColmapImage> images = ReadRigImages(workspace, &rig_model);
  if (!FileExists(workspace.DatabasePath())) {
    throw InvalidInput("the workspace " + workspace.root + " has no features yet (" +
                       workspace.DatabasePath() +
                       " is missing): run ExtractAndMatchFeatures "
                       "first");
  }
  for (const std::string& old : {workspace.CheckModelDir(), workspace.TriangulatedModelDir(),
                                 workspace.AdjustedModelDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.LogsDir());
  StepLogs logs(workspace.LogsDir());
  const ColmapRunOptions& run = options.run;

  RigCheckReport report;
  std::unordered_map<int, size_t> index;  // image id -> position in `images`
  report.cameras.resize(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    index[images[i].image_id] = i;
    report.cameras[i].name = fs::path(images[i].name).stem().string();
  }

  // The check: lenient thresholds, so that what does not fit the rig's poses stays in the model
  // with its error instead of being filtered out.
  MakeDirectories(workspace.CheckModelDir());
  RunColmap("point_triangulator",
            TriangulatorArguments(workspace, workspace.CheckModelDir(), options,
                                  options.check_max_error_px, options.check_max_angle_error_deg),
            logs.Next("point_triangulator-check"), run);
  ConvertToText(workspace.CheckModelDir(), logs, run);
  const ColmapModel check = ReadColmapTextModel(workspace.CheckModelDir());
  for (const auto& [image_id, errors] : ComputeReprojectionErrors(check).per_image) {
    const auto it = index.find(image_id);
    if (it == index.end()) continue;
    CameraCheck& c = report.cameras[it->second];
    c.check_observations = static_cast<int>(errors.size());
    c.check_median_error_px = Median(errors);
    c.check_mean_error_px = Mean(errors);
  }
  // A camera fails when its observations' median error is too large, or when hardly any of its
  // features triangulate at all with the rig's poses.
  constexpr int kMinCheckObservations = 10;
  report.fits = true;
  std::string figures;
  for (const CameraCheck& c : report.cameras) {
    if (c.check_observations < kMinCheckObservations ||
        c.check_median_error_px > options.max_median_error_px) {
      report.fits = false;
    }
    figures += (figures.empty() ? "" : ", ") + c.name + " " + Short(c.check_median_error_px, 2) +
               " px (" + std::to_string(c.check_observations) + " obs.)";
  }
  LogInfo("rig check, median reprojection error per camera with the rig's poses: " + figures);

  // The final triangulation with COLMAP's usual filters.
  MakeDirectories(workspace.TriangulatedModelDir());
  RunColmap("point_triangulator",
            TriangulatorArguments(workspace, workspace.TriangulatedModelDir(), options,
                                  options.max_reprojection_error_px, 2.0),
            logs.Next("point_triangulator"), run);
  ConvertToText(workspace.TriangulatedModelDir(), logs, run);
  report.triangulated = ReadColmapTextModel(workspace.TriangulatedModelDir());
  const ReprojectionErrors errors = ComputeReprojectionErrors(report.triangulated);
  report.points3d = static_cast<int>(report.triangulated.points3d.size());
  report.mean_reprojection_error_px = errors.mean_px;
  report.median_reprojection_error_px = errors.median_px;
  {
    std::vector<double> colmap_errors;
    for (const ColmapPoint3D& p : report.triangulated.points3d) colmap_errors.push_back(p.error);
    report.colmap_mean_error_px = Mean(colmap_errors);
  }
  for (const auto& [image_id, e] : errors.per_image) {
    const auto it = index.find(image_id);
    if (it == index.end()) continue;
    report.cameras[it->second].observations = static_cast<int>(e.size());
    report.cameras[it->second].mean_error_px = Mean(e);
  }
  LogInfo("triangulation with the rig's poses: " + std::to_string(report.points3d) +
          " points, mean reprojection error " + Short(errors.mean_px) + " px");
  const bool enough_points = report.points3d >= std::max(options.min_points, 3);

  // Bundle adjustment: how far the footage pulls each camera from the rig's pose. It also names
  // the wrong camera when the check fails: a least-squares triangulation spreads one camera's
  // error over its neighbours, bundle adjustment moves that camera back.
  const bool adjust = options.bundle_adjust && enough_points;
  if (adjust) {
    MakeDirectories(workspace.AdjustedModelDir());
    RunColmap("bundle_adjuster",
              {{"input_path", workspace.TriangulatedModelDir()},
               {"output_path", workspace.AdjustedModelDir()},
               {"BundleAdjustment.refine_focal_length", "0"},
               {"BundleAdjustment.refine_principal_point", "0"},
               {"BundleAdjustment.refine_extra_params", "0"},
               {"BundleAdjustment.refine_extrinsics", "1"}},
              logs.Next("bundle_adjuster"), run);
    ConvertToText(workspace.AdjustedModelDir(), logs, run);
    report.adjusted = ReadColmapTextModel(workspace.AdjustedModelDir());
    // bundle_adjuster holds the first image fixed (and would rescale in other COLMAP versions):
    // bring the result into the rig's frame before measuring how far the cameras moved.
    const Similarity similarity = AlignScene(report.adjusted, report.triangulated);
    TransformModel(similarity, &report.adjusted);
    report.adjusted_scale = similarity.scale;
    report.adjusted_mean_error_px = ComputeReprojectionErrors(report.adjusted).mean_px;
    for (const ColmapImage& image : report.adjusted.images) {
      const auto it = index.find(image.image_id);
      if (it == index.end()) continue;
      const ColmapImage& given = images[it->second];
      CameraCheck& c = report.cameras[it->second];
      c.center_shift_mm = (image.Center() - given.Center()).norm();
      c.rotation_change_deg = RotationAngleDeg(image.Rotation(), given.Rotation());
    }
  } else {
    report.adjusted = report.triangulated;
    report.adjusted_mean_error_px = report.mean_reprojection_error_px;
  }

  if (!report.fits) {
    // The worst camera: one without observations; else the one bundle adjustment moves most (its
    // turn plus the angle its shift subtends at the face); else the largest check error.
    Eigen::Vector3d scene = Eigen::Vector3d::Zero();
    for (const ColmapPoint3D& p : report.triangulated.points3d) scene += p.xyz;
    if (!report.triangulated.points3d.empty()) scene /= report.triangulated.points3d.size();
    auto badness = [&](size_t i) {
      const CameraCheck& c = report.cameras[i];
      if (c.check_observations < kMinCheckObservations) return std::numeric_limits<double>::max();
      if (!adjust) return c.check_median_error_px;
      const double distance = std::max(1.0, (images[i].Center() - scene).norm());
      return c.rotation_change_deg * M_PI / 180.0 + c.center_shift_mm / distance;
    };
    report.worst_camera = 0;
    for (size_t i = 1; i < report.cameras.size(); ++i) {
      if (badness(i) > badness(report.worst_camera)) report.worst_camera = static_cast<int>(i);
    }
    if (options.throw_on_misfit) {
      const CameraCheck& worst = report.cameras[report.worst_camera];
      std::string what;
      if (worst.check_observations == 0) {
        what =
            "none of its features triangulate with the rig's poses: it sees nothing the "
            "other cameras see (does it overlap its neighbours?), or its pose is wrong";
      } else if (worst.check_observations < kMinCheckObservations) {
        what = "only " + std::to_string(worst.check_observations) +
               " of its features triangulate with the rig's poses";
      } else {
        what = "its observations lie " + Short(worst.check_median_error_px, 2) +
               " px (median) from the points triangulated with the rig's poses (limit " +
               FormatNumber(options.max_median_error_px) + " px)";
        if (adjust) {
          double others = 0.0;
          for (size_t i = 0; i < report.cameras.size(); ++i) {
            if (static_cast<int>(i) != report.worst_camera) {
              others = std::max(others, report.cameras[i].rotation_change_deg);
            }
          }
          what += ", and to fit the footage bundle adjustment turns it by " +
                  Short(worst.rotation_change_deg, 2) + " degrees and moves it by " +
                  Short(worst.center_shift_mm, 1) + " mm (the other cameras by at most " +
                  Short(others, 2) + " degrees)";
        }
      }
      throw InvalidInput("the rig does not fit the footage: camera " + worst.name + ": " + what +
                         "; median errors of all cameras: " + figures +
                         ". Recalibrate the rig, or check that camera " + worst.name +
                         "'s video was recorded by that camera");
    }
  }
  if (!enough_points) {
    throw InvalidInput("triangulating the footage with the rig's poses gave " +
                       std::to_string(report.points3d) + " 3D points (at least " +
                       std::to_string(options.min_points) +
                       " needed): the images share too little texture, or the rig does not "
                       "match them; see " +
                       workspace.LogsDir());
  }
  return report;
}

RigCheckReport CheckRigAgainstFootage(const ColmapWorkspace& workspace,
                                      const RigCheckOptions& options) {
  ExtractAndMatchFeatures(workspace, options);
  return CheckRigPoses(workspace, options);
}

}  // namespace facecap
