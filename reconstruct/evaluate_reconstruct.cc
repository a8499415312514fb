#include "reconstruct/evaluate_reconstruct.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/session.h"
#include "capture/sync.h"
#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/image.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/render.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "core/surface_locator.h"

namespace facecap {

namespace fs = std::filesystem;

const OptionTable<ReconstructEvaluationOptions>& ReconstructEvaluationOptions::Describe() {
  using O = ReconstructEvaluationOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("coverage_distance_mm", &O::coverage_distance_mm, Above(0, 1e4),
               "a seen true point is covered within this distance, mm")
          .Add("colour_limit_mm", &O::colour_limit_mm, Between(0, 1e4),
               "error at full colour in geometry_error.png (0 = the reference's p95), mm")
          .Add("goal_geometry_rms_mm", &O::goal_geometry_rms_mm, Between(0, 1e4),
               "goal: geometry RMS, mm")
          .Add("goal_drift_rms_mm", &O::goal_drift_rms_mm, Between(0, 1e4), "goal: drift RMS, mm");
  return table;
}

void ReconstructEvaluationOptions::Check() const {
  Describe().CheckRanges(*this, "evaluate");
  auto fail = [](const std::string& field, double value, const std::string& rule) {
    throw InvalidInput("evaluation option " + field + " = " + FormatNumber(value) + ": " + rule);
  };
  if (!(axis_length_mm > 0 && std::isfinite(axis_length_mm))) {
    fail("axis_length_mm", axis_length_mm, "must be positive");
  }
  if (!(min_view_cosine >= 0 && min_view_cosine < 1)) {
    fail("min_view_cosine", min_view_cosine, "must be in [0, 1)");
  }
  if (min_visible_cameras < 1) fail("min_visible_cameras", min_visible_cameras, "must be >= 1");
  if (refit_iterations < 0 || refit_iterations > 100) {
    fail("refit_iterations", refit_iterations, "must be in [0, 100]");
  }
  if (!(refit_max_distance_mm > 0 && std::isfinite(refit_max_distance_mm))) {
    fail("refit_max_distance_mm", refit_max_distance_mm, "must be positive");
  }
  const std::pair<const char*, double> goals[] = {
      {"goal_reprojection_rms_px", goal_reprojection_rms_px},
      {"goal_camera_centre_mm", goal_camera_centre_mm},
      {"goal_seconds_per_frame", goal_seconds_per_frame}};
  for (const auto& [name, value] : goals) {
    if (!(value >= 0 && std::isfinite(value))) fail(name, value, "must be >= 0 and finite");
  }
  if (image_width < 400 || image_width > 8192) {
    fail("image_width", image_width, "must be in [400, 8192]");
  }
  if (image_height < 200 || image_height > 8192) {
    fail("image_height", image_height, "must be in [200, 8192]");
  }
}

DistanceStats ComputeDistanceStats(const std::vector<double>& distances_mm,
                                   const std::vector<double>& signed_mm) {
  if (!signed_mm.empty() && signed_mm.size() != distances_mm.size()) {
    throw InvalidInput("ComputeDistanceStats: " + std::to_string(signed_mm.size()) +
                       " signed values for " + std::to_string(distances_mm.size()) + " distances");
  }
  DistanceStats s;
  s.count = static_cast<int>(distances_mm.size());
  if (distances_mm.empty()) return s;
  double sum_squares = 0.0;
  for (const double d : distances_mm) {
    sum_squares += d * d;
    s.max_mm = std::max(s.max_mm, d);
  }
  s.rms_mm = std::sqrt(sum_squares / distances_mm.size());
  std::vector<double> sorted = distances_mm;
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * static_cast<double>(sorted.size()))) - 1;
  std::nth_element(sorted.begin(), sorted.begin() + rank, sorted.end());
  s.p95_mm = sorted[rank];
  if (!signed_mm.empty()) {
    double sum = 0.0;
    for (const double v : signed_mm) sum += v;
    s.mean_signed_mm = sum / signed_mm.size();
  }
  return s;
}

RigidTransform AlignRigs(const CameraRig& calibrated, const CameraRig& truth, double axis_length_mm,
                         double* rms_mm) {
  std::map<std::string, const Camera*> true_by_name;
  for (const Camera& c : truth.cameras) true_by_name[c.name] = &c;
  for (const Camera& c : calibrated.cameras) {
    if (!true_by_name.count(c.name)) {
      throw InvalidInput("camera " + c.name + " of the calibrated rig is not in the true rig");
    }
  }
  if (calibrated.cameras.size() != truth.cameras.size()) {
    std::map<std::string, int> calibrated_names;
    for (const Camera& c : calibrated.cameras) calibrated_names[c.name] = 1;
    for (const Camera& c : truth.cameras) {
      if (!calibrated_names.count(c.name)) {
        throw InvalidInput("camera " + c.name + " of the true rig is not in the calibrated rig");
      }
    }
    throw InvalidInput("the calibrated rig has " + std::to_string(calibrated.cameras.size()) +
                       " cameras, the true rig " + std::to_string(truth.cameras.size()));
  }
  const int n = static_cast<int>(calibrated.cameras.size());
  if (n == 0) throw InvalidInput("AlignRigs: no cameras");
  PositionsD from(3 * n, 3), to(3 * n, 3);
  auto points = [axis_length_mm](const Camera& c, PositionsD& out, int row) {
    const Eigen::Vector3d centre = c.Center();
    out.row(row) = centre.transpose();
    out.row(row + 1) = (centre + axis_length_mm * c.ViewDirection()).transpose();
    out.row(row + 2) = (centre + axis_length_mm * c.R.row(0).transpose()).transpose();
  };
  for (int i = 0; i < n; ++i) {
    const Camera& c = calibrated.cameras[i];
    points(c, from, 3 * i);
    points(*true_by_name[c.name], to, 3 * i);
  }
  const RigidTransform truth_from_calibrated = FitRigid(from, to);
  if (rms_mm) {
    double sum = 0.0;
    for (int r = 0; r < from.rows(); ++r) {
      sum += (truth_from_calibrated.Apply(from.row(r).transpose()) - to.row(r).transpose())
                 .squaredNorm();
    }
    *rms_mm = std::sqrt(sum / from.rows());
  }
  return truth_from_calibrated;
}

std::vector<ShowcaseFrame> ShowcaseFrames(const PointCache& cache, int anchor) {
  const int n = cache.num_samples, v = cache.num_points;
  if (n < 1 || v < 1) throw InvalidInput("ShowcaseFrames: the point cache has no frames");
  if (anchor < 0 || anchor >= n) {
    throw InvalidInput("ShowcaseFrames: anchor frame " + std::to_string(anchor) + " of " +
                       std::to_string(n));
  }
  std::vector<double> motion(n, 0.0);
  const float* a = cache.xyz.data() + static_cast<size_t>(anchor) * v * 3;
  for (int f = 0; f < n; ++f) {
    const float* p = cache.xyz.data() + static_cast<size_t>(f) * v * 3;
    double sum = 0.0;
    for (int k = 0; k < 3 * v; ++k) sum += (double(p[k]) - a[k]) * (double(p[k]) - a[k]);
    motion[f] = std::sqrt(sum / v);
  }
  const int largest =
      static_cast<int>(std::max_element(motion.begin(), motion.end()) - motion.begin());
  std::vector<ShowcaseFrame> out;
  auto add = [&](int index, const std::string& role) {
    for (ShowcaseFrame& f : out) {
      if (f.index == index) {
        f.role += ", " + role;
        return;
      }
    }
    out.push_back({index, role, motion[index]});
  };
  add(0, "first");
  add(largest, "largest motion");
  add(n - 1, "last");
  return out;
}

namespace {

std::string RequireFile(const fs::path& path, const std::string& what) {
  if (!fs::is_regular_file(path)) {
    throw IoError(what + " is missing: " + path.string());
  }
  return path.string();
}

void RequireFolder(const fs::path& path, const std::string& what) {
  if (!fs::is_directory(path)) throw IoError(what + " is missing: " + path.string());
}

std::optional<double> OptionalNumber(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nullopt;
  return j[key].get<double>();
}

std::optional<int> OptionalInteger(const nlohmann::json& j, const std::string& key,
                                   const std::string& path) {
  const std::optional<double> v = OptionalNumber(j, key);
  if (!v) return std::nullopt;
  if (*v != std::round(*v)) {
    throw InvalidInput(path + ": " + key + " = " + FormatNumber(*v) + " is not a whole number");
  }
  return static_cast<int>(std::lround(*v));
}

struct TrueCameraSync {
  int flash_video_frame = -1;
  int first_performance_video_frame = 0;
};

// The "face" take of ground_truth/sync.json, by camera name.
std::map<std::string, TrueCameraSync> ReadTrueSync(const std::string& path) {
  const nlohmann::json j = ReadJsonFile(path, "");
  std::map<std::string, TrueCameraSync> out;
  try {
    for (const nlohmann::json& c : j.at("face").at("cameras")) {
      TrueCameraSync s;
      s.flash_video_frame = c.at("flash_video_frame").get<int>();
      s.first_performance_video_frame = c.at("first_performance_video_frame").get<int>();
      out[c.at("name").get<std::string>()] = s;
    }
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(path +
                       ": expected face.cameras[] with name, flash_video_frame and "
                       "first_performance_video_frame (" +
                       e.what() + ")");
  }
  if (out.empty()) throw InvalidInput(path + ": face.cameras is empty");
  return out;
}

double RotationAngleDegrees(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
}

PositionsD Aligned(const RigidTransform& t, const PositionsD& p) {
  PositionsD out(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    out.row(i) = t.Apply(p.row(i).transpose()).transpose();
  return out;
}

PositionsD ToDouble(const Eigen::Map<const PositionsF>& f) { return f.cast<double>(); }

struct SurfaceDistances {
  std::vector<double> distance;
  std::vector<double> signed_distance;
  std::vector<int> triangle;
  std::vector<Eigen::Vector3d> barycentric;
  std::vector<Eigen::Vector3d> point;  // the closest surface point
};

SurfaceDistances MeasureToSurface(const SurfaceLocator& surface, const PositionsD& points) {
  const Eigen::Index n = points.rows();
  SurfaceDistances d;
  d.distance.resize(n);
  d.signed_distance.resize(n);
  d.triangle.resize(n);
  d.barycentric.resize(n);
  d.point.resize(n);
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 256),
                    [&](const tbb::blocked_range<Eigen::Index>& range) {
                      for (Eigen::Index i = range.begin(); i != range.end(); ++i) {
                        const Eigen::Vector3d p = points.row(i).transpose();
                        const SurfaceLocator::Hit hit = surface.Closest(p);
                        d.distance[i] = hit.distance;
                        d.signed_distance[i] =
                            hit.normal.dot(p - hit.point) >= 0 ? hit.distance : -hit.distance;
                        d.triangle[i] = hit.triangle;
                        d.barycentric[i] = hit.barycentric;
                        d.point[i] = hit.point;
                      }
                    });
  return d;
}

// The tracked sequence: topology from sequence.ply, frames and start frame from sequence.pc2.
struct TrackedSequence {
  Triangles triangles;
  int num_vertices = 0;
  PointCache cache;
  PositionsD Frame(int f) const {
    PositionsD p(num_vertices, 3);
    const float* xyz = cache.xyz.data() + static_cast<size_t>(f) * num_vertices * 3;
    for (int v = 0; v < num_vertices; ++v) {
      p.row(v) << xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2];
    }
    return p;
  }
};

Mesh ReadUncheckedMesh(const std::string& path, VertexProperties* properties = nullptr) {
  MeshReadOptions options;
  options.check = false;  // a reconstruction with a sliver triangle is still measurable
  return ReadMesh(path, options, nullptr, properties);
}

void CheckFinite(const PositionsD& p, const std::string& what) {
  if (!p.allFinite()) throw InvalidInput(what + " has non-finite vertex positions");
}

}  // namespace

ReconstructEvaluation EvaluateReconstruct(const std::string& session_folder,
                                          const ReconstructEvaluationOptions& options) {
  const Stopwatch watch;
  options.Check();
  ReconstructEvaluation r;
  if (!fs::is_directory(session_folder) && !fs::is_regular_file(session_folder)) {
    throw IoError("session folder is missing: " + session_folder);
  }
  const SessionConfig session = LoadSessionConfig(session_folder);
  r.session = session.folder;
  const fs::path folder(session.folder);
  if (session.ground_truth.empty()) {
    throw InvalidInput(session.path +
                       " names no ground_truth folder: evaluation needs a synthetic session");
  }
  const fs::path truth(session.ground_truth);
  RequireFolder(truth, "the ground truth folder");
  RequireFolder(SessionPath(folder.string(), SessionFolder::kCapture),
                "capture's output (run facecap capture first)");
  RequireFolder(SessionPath(folder.string(), SessionFolder::kReconstruct),
                "reconstruct's output (run facecap reconstruct first)");
  const std::string session_dir = folder.string();
  const std::string rig_path =
      RequireFile(SessionPath(session_dir, SessionFile::kRig), "the calibrated rig");
  const std::string sync_path =
      RequireFile(SessionPath(session_dir, SessionFile::kSync), "capture's sync");
  const std::string true_rig_path =
      RequireFile(truth / FileName(SessionFile::kTruthRig), "the true rig");
  const std::string true_sync_path =
      RequireFile(truth / FileName(SessionFile::kTruthSync), "the true sync");
  const std::string true_ply =
      RequireFile(truth / FileName(SessionFile::kTruthSequence), "the true mesh");
  const std::string true_pc2 =
      RequireFile(truth / FileName(SessionFile::kTruthSequenceCache), "the true sequence");
  const std::string reference_path =
      RequireFile(SessionPath(session_dir, SessionFile::kReference), "the reference mesh");
  const std::string tracked_ply =
      RequireFile(SessionPath(session_dir, SessionFile::kSequence), "the tracked topology");
  const std::string tracked_pc2 =
      RequireFile(SessionPath(session_dir, SessionFile::kSequenceCache), "the tracked sequence");
  const std::string report_path = RequireFile(
      SessionPath(session_dir, SessionFile::kReconstructReport), "reconstruct's report");

  // Cameras, alignment, sync.
  const CameraRig rig = ReadRigYaml(rig_path);
  const CameraRig true_rig = ReadRigYaml(true_rig_path);
  try {
    r.truth_from_calibrated = AlignRigs(rig, true_rig, options.axis_length_mm, &r.alignment_rms_mm);
  } catch (const InvalidInput& e) {
    throw InvalidInput(rig_path + " vs " + true_rig_path + ": " + e.what());
  }
  const SessionSync sync = ReadSyncJson(sync_path);
  const std::map<std::string, TrueCameraSync> true_sync = ReadTrueSync(true_sync_path);
  std::map<std::string, int> zero_frames;
  for (const CameraSync& c : sync.face.cameras) zero_frames[c.name] = c.zero_frame;
  std::optional<int> truth_offset;
  for (const Camera& cam : rig.cameras) {
    const Camera* true_cam = nullptr;
    for (const Camera& t : true_rig.cameras) {
      if (t.name == cam.name) true_cam = &t;
    }
    const auto ts = true_sync.find(cam.name);
    if (ts == true_sync.end()) {
      throw InvalidInput(true_sync_path + " has no camera " + cam.name);
    }
    const auto zf = zero_frames.find(cam.name);
    if (zf == zero_frames.end()) throw InvalidInput(sync_path + " has no camera " + cam.name);
    // Without a flash the synchronized frame 0 is video frame 0 (sync method none).
    const int true_zero = std::max(ts->second.flash_video_frame, 0);
    const int offset = ts->second.first_performance_video_frame - true_zero;
    if (truth_offset && *truth_offset != offset) {
      throw InvalidInput(true_sync_path + ": camera " + cam.name +
                         " starts the performance at synchronized frame " + std::to_string(offset) +
                         ", camera " + rig.cameras[0].name + " at " +
                         std::to_string(*truth_offset));
    }
    truth_offset = offset;

    CameraEvaluation e;
    e.name = cam.name;
    e.reprojection_rms_px = cam.reprojection_rms_px;
    e.centre_error_mm = (r.truth_from_calibrated.Apply(cam.Center()) - true_cam->Center()).norm();
    const Eigen::Matrix3d cam_from_true_world =
        cam.R * r.truth_from_calibrated.rotation.transpose();
    e.rotation_error_deg = RotationAngleDegrees(cam_from_true_world * true_cam->R.transpose());
    const double f = 0.5 * (cam.K(0, 0) + cam.K(1, 1));
    const double f_true = 0.5 * (true_cam->K(0, 0) + true_cam->K(1, 1));
    e.focal_error_percent = 100.0 * (f / f_true - 1.0);
    e.principal_point_error_px = (cam.K.block<2, 1>(0, 2) - true_cam->K.block<2, 1>(0, 2)).norm();
    e.sync_error_frames = zf->second - true_zero;
    r.cameras.push_back(e);
  }
  r.truth_offset = *truth_offset;

  // The true sequence.
  const MeshSequence truth_sequence = LoadSequence(true_ply, true_pc2);
  r.truth_frames = truth_sequence.num_frames();
  const Triangles true_triangles = MeshTriangles(truth_sequence.topology());

  // reconstruct/: report, reference, tracked sequence.
  nlohmann::json report = ReadJsonFile(report_path, "");
  if (FileExists(TimingsPathFor(report_path))) {
    MergeTimings(&report, ReadJsonFile(TimingsPathFor(report_path), ""));
  }
  TrackedSequence tracked;
  {
    const Mesh topology = ReadUncheckedMesh(tracked_ply);
    tracked.triangles = MeshTriangles(topology);
    tracked.num_vertices = static_cast<int>(topology.n_vertices());
    tracked.cache = ReadPc2(tracked_pc2);
  }
  if (tracked.cache.num_points != tracked.num_vertices) {
    throw InvalidInput(tracked_pc2 + " has " + std::to_string(tracked.cache.num_points) +
                       " points, " + tracked_ply + " " + std::to_string(tracked.num_vertices) +
                       " vertices");
  }
  if (tracked.cache.num_samples < 1) throw InvalidInput(tracked_pc2 + " has no frames");
  if (tracked.triangles.rows() == 0) throw InvalidInput(tracked_ply + " has no triangles");
  r.tracked_vertices = tracked.num_vertices;
  const int pc2_start = static_cast<int>(std::lround(tracked.cache.start_frame));
  r.first_frame = OptionalInteger(report, "first_frame", report_path).value_or(pc2_start);
  if (r.first_frame != pc2_start) {
    throw InvalidInput(report_path + " says first_frame " + std::to_string(r.first_frame) + ", " +
                       tracked_pc2 + " starts at frame " + std::to_string(pc2_start));
  }
  r.frame_count =
      OptionalInteger(report, "frame_count", report_path).value_or(tracked.cache.num_samples);
  if (r.frame_count != tracked.cache.num_samples) {
    throw InvalidInput(report_path + " says frame_count " + std::to_string(r.frame_count) + ", " +
                       tracked_pc2 + " has " + std::to_string(tracked.cache.num_samples) +
                       " frames");
  }
  r.reference_frame =
      OptionalInteger(report, "reference_frame", report_path).value_or(r.first_frame);
  const int first_truth = r.first_frame - r.truth_offset;
  const int last_truth = first_truth + r.frame_count - 1;
  if (first_truth < 0 || last_truth >= r.truth_frames) {
    throw InvalidInput(tracked_pc2 + ": synchronized frames " + std::to_string(r.first_frame) +
                       " to " + std::to_string(r.first_frame + r.frame_count - 1) +
                       " are outside the ground truth, which has frames " +
                       std::to_string(r.truth_offset) + " to " +
                       std::to_string(r.truth_offset + r.truth_frames - 1));
  }
  const int reference_truth = r.reference_frame - r.truth_offset;
  if (reference_truth < 0 || reference_truth >= r.truth_frames) {
    throw InvalidInput(report_path + ": reference_frame " + std::to_string(r.reference_frame) +
                       " is outside the ground truth, which has frames " +
                       std::to_string(r.truth_offset) + " to " +
                       std::to_string(r.truth_offset + r.truth_frames - 1));
  }
  if (const auto seconds = report.find("seconds");
      seconds != report.end() && seconds->is_object()) {
    r.seconds_reference = OptionalNumber(*seconds, "reference");
    r.seconds_tracking = OptionalNumber(*seconds, "tracking");
    r.seconds_total = OptionalNumber(*seconds, "total");
    r.seconds_per_frame = OptionalNumber(*seconds, "per_frame");
    if (!r.seconds_per_frame && r.seconds_tracking && r.frame_count > 1) {
      r.seconds_per_frame = *r.seconds_tracking / (r.frame_count - 1);
    }
  }

  // The reference frame: geometry and coverage.
  const PositionsD true_reference = ToDouble(truth_sequence.Frame(reference_truth));
  {
    VertexProperties reference_properties;
    const Mesh reference = ReadUncheckedMesh(reference_path, &reference_properties);
    const Triangles reference_triangles = MeshTriangles(reference);
    if (reference_triangles.rows() == 0) throw InvalidInput(reference_path + " has no triangles");
    const PositionsD reference_positions =
        Aligned(r.truth_from_calibrated, MeshPositions(reference));
    CheckFinite(reference_positions, reference_path);
    r.reference_vertices = static_cast<int>(reference_positions.rows());
    const SurfaceLocator true_surface(true_triangles, true_reference);
    const SurfaceDistances d = MeasureToSurface(true_surface, reference_positions);
    r.reference_geometry = ComputeDistanceStats(d.distance, d.signed_distance);
    // Measured and filled vertices apart (reconstruct's `measured` property, when present).
    r.measured_vertices = r.reference_vertices;
    r.measured_geometry = r.reference_geometry;
    if (const std::vector<uint8_t>* measured = reference_properties.Uchar("measured");
        measured && measured->size() == d.distance.size()) {
      std::vector<double> distance[2], signed_distance[2];
      for (size_t v = 0; v < measured->size(); ++v) {
        const int k = (*measured)[v] ? 0 : 1;
        distance[k].push_back(d.distance[v]);
        signed_distance[k].push_back(d.signed_distance[v]);
      }
      r.measured_vertices = static_cast<int>(distance[0].size());
      r.filled_vertices = static_cast<int>(distance[1].size());
      if (!distance[0].empty()) {
        r.measured_geometry = ComputeDistanceStats(distance[0], signed_distance[0]);
      }
      if (!distance[1].empty()) {
        r.filled_geometry = ComputeDistanceStats(distance[1], signed_distance[1]);
      }
    }
    r.reference_signed_error_mm = d.signed_distance;

    // Rigid refit: point-to-point ICP of the reference vertices onto their closest true points.
    RigidTransform refit;
    PositionsD moved = reference_positions;
    SurfaceDistances refit_distances = d;
    for (int iteration = 0; iteration < options.refit_iterations; ++iteration) {
      std::vector<Eigen::Index> kept;
      for (Eigen::Index v = 0; v < moved.rows(); ++v) {
        if (refit_distances.distance[v] <= options.refit_max_distance_mm) kept.push_back(v);
      }
      if (kept.size() < 3) break;
      PositionsD from(kept.size(), 3), to(kept.size(), 3);
      for (size_t k = 0; k < kept.size(); ++k) {
        from.row(k) = moved.row(kept[k]);
        to.row(k) = refit_distances.point[kept[k]].transpose();
      }
      const RigidTransform step = FitRigid(from, to);
      refit.rotation = step.rotation * refit.rotation;
      refit.translation = step.rotation * refit.translation + step.translation;
      moved = Aligned(step, moved);
      refit_distances = MeasureToSurface(true_surface, moved);
    }
    r.reference_geometry_refit =
        ComputeDistanceStats(refit_distances.distance, refit_distances.signed_distance);
    r.refit_rotation_deg = RotationAngleDegrees(refit.rotation);
    // The refit's motion at the reference mesh's centroid (a rotation about a far origin would
    // otherwise read as a large translation).
    const Eigen::Vector3d centroid = reference_positions.colwise().mean().transpose();
    r.refit_translation_mm = (refit.Apply(centroid) - centroid).norm();

    // Coverage over the true reference mesh's area.
    const PositionsD normals = VertexNormals(true_triangles, true_reference);
    const Eigen::VectorXd areas = VertexAreas(true_triangles, true_reference);
    const SurfaceLocator reconstructed(reference_triangles, reference_positions);
    const Eigen::Index n = true_reference.rows();
    std::vector<char> seen(n, 0), covered(n, 0);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 256),
                      [&](const tbb::blocked_range<Eigen::Index>& range) {
                        for (Eigen::Index v = range.begin(); v != range.end(); ++v) {
                          const Eigen::Vector3d p = true_reference.row(v).transpose();
                          const Eigen::Vector3d normal = normals.row(v).transpose();
                          int cameras = 0;
                          for (const Camera& c : true_rig.cameras) {
                            const Eigen::Vector3d to_camera = (c.Center() - p).normalized();
                            if (normal.dot(to_camera) < options.min_view_cosine) continue;
                            const Eigen::Vector2d px = c.Project(p);
                            if (!px.allFinite() || px.x() < -0.5 || px.y() < -0.5 ||
                                px.x() > c.width - 0.5 || px.y() > c.height - 0.5) {
                              continue;
                            }
                            ++cameras;
                          }
                          if (cameras < options.min_visible_cameras) continue;
                          seen[v] = 1;
                          covered[v] =
                              reconstructed.Closest(p).distance <= options.coverage_distance_mm;
                        }
                      });
    double total = 0, seen_area = 0, covered_area = 0;
    for (Eigen::Index v = 0; v < n; ++v) {
      total += areas[v];
      if (seen[v]) seen_area += areas[v];
      if (covered[v]) covered_area += areas[v];
    }
    r.seen_area_fraction = total > 0 ? seen_area / total : 0.0;
    r.coverage = seen_area > 0 ? covered_area / seen_area : 0.0;
  }

  // Tracked frames: geometry and drift. The anchor of drift is the tracked frame at the reference
  // frame (or tracked frame 0 when the reference lies outside the tracked range).
  int anchor = r.reference_frame - r.first_frame;
  if (anchor < 0 || anchor >= r.frame_count) anchor = 0;
  const int anchor_truth = first_truth + anchor;
  SurfaceDistances anchor_hits;
  {
    const SurfaceLocator anchor_surface(true_triangles,
                                        ToDouble(truth_sequence.Frame(anchor_truth)));
    const PositionsD p = Aligned(r.truth_from_calibrated, tracked.Frame(anchor));
    CheckFinite(p, tracked_pc2 + " frame " + std::to_string(anchor));
    anchor_hits = MeasureToSurface(anchor_surface, p);
  }
  std::vector<double> all_geometry, all_signed;
  all_geometry.reserve(static_cast<size_t>(r.frame_count) * tracked.num_vertices);
  all_signed.reserve(all_geometry.capacity());
  const std::vector<ShowcaseFrame> showcase = ShowcaseFrames(tracked.cache, anchor);
  Progress progress("evaluate: tracked frames", r.frame_count);
  for (int i = 0; i < r.frame_count; ++i) {
    FrameEvaluation fe;
    fe.frame = r.first_frame + i;
    fe.truth_frame = first_truth + i;
    const PositionsD true_positions = ToDouble(truth_sequence.Frame(fe.truth_frame));
    const PositionsD p = Aligned(r.truth_from_calibrated, tracked.Frame(i));
    CheckFinite(p, tracked_pc2 + " frame " + std::to_string(i));
    const SurfaceLocator surface(true_triangles, true_positions);
    const SurfaceDistances d = MeasureToSurface(surface, p);
    fe.geometry = ComputeDistanceStats(d.distance, d.signed_distance);
    all_geometry.insert(all_geometry.end(), d.distance.begin(), d.distance.end());
    all_signed.insert(all_signed.end(), d.signed_distance.begin(), d.signed_distance.end());
    for (const ShowcaseFrame& f : showcase) {
      if (f.index == i) r.showcase.push_back({f, d.signed_distance});
    }

    std::vector<double> drift(tracked.num_vertices), footpoint(tracked.num_vertices);
    tbb::parallel_for(0, tracked.num_vertices, [&](int v) {
      const int t = anchor_hits.triangle[v];
      const Eigen::Vector3d a = true_positions.row(true_triangles(t, 0)).transpose();
      const Eigen::Vector3d b = true_positions.row(true_triangles(t, 1)).transpose();
      const Eigen::Vector3d c = true_positions.row(true_triangles(t, 2)).transpose();
      const Eigen::Vector3d& w = anchor_hits.barycentric[v];
      const Eigen::Vector3d carried = w[0] * a + w[1] * b + w[2] * c;
      drift[v] = (p.row(v).transpose() - carried).norm();
      // Where the vertex sits on the skin now against where it started: 0 for a vertex that keeps
      // its footpoint at any distance from the surface.
      footpoint[v] = (d.point[v] - carried).norm();
    });
    fe.drift = ComputeDistanceStats(drift);
    fe.footpoint_drift = ComputeDistanceStats(footpoint);
    r.frames.push_back(fe);
    progress.Advance();
  }
  progress.Finish();
  r.tracked_geometry = ComputeDistanceStats(all_geometry, all_signed);
  r.last_drift = r.frames.back().drift;
  // Back in ShowcaseFrames' order (first, largest motion, last).
  std::vector<ReconstructEvaluation::ShowcaseErrors> ordered;
  for (const ShowcaseFrame& f : showcase) {
    for (auto& e : r.showcase) {
      if (e.frame.index == f.index) ordered.push_back(std::move(e));
    }
  }
  r.showcase = std::move(ordered);
  r.colour_limit_mm = options.colour_limit_mm > 0 ? options.colour_limit_mm
                                                  : std::max(0.05, r.reference_geometry.p95_mm);

  // Goals.
  auto goal = [&r](const std::string& figure, const std::string& unit, double target,
                   std::optional<double> measured) {
    GoalCheck g;
    g.figure = figure;
    g.unit = unit;
    g.goal = target;
    g.reported = measured.has_value();
    g.measured = measured.value_or(0.0);
    g.pass = g.reported && g.measured <= target;
    r.goals.push_back(g);
  };
  std::optional<double> worst_rms;
  double worst_centre = 0.0;
  for (const CameraEvaluation& c : r.cameras) {
    if (c.reprojection_rms_px >= 0)
      worst_rms = std::max(worst_rms.value_or(0.0), c.reprojection_rms_px);
    worst_centre = std::max(worst_centre, c.centre_error_mm);
  }
  goal("reprojection RMS (worst camera)", "px", options.goal_reprojection_rms_px, worst_rms);
  goal("camera centre error (worst camera)", "mm", options.goal_camera_centre_mm, worst_centre);
  goal("geometry RMS, reference frame", "mm", options.goal_geometry_rms_mm,
       r.reference_geometry.rms_mm);
  goal("geometry RMS, all tracked frames", "mm", options.goal_geometry_rms_mm,
       r.tracked_geometry.rms_mm);
  goal("drift RMS, last frame (" + std::to_string(r.frame_count) + " frames)", "mm",
       options.goal_drift_rms_mm, r.last_drift.rms_mm);
  goal("tracking time per frame", "s", options.goal_seconds_per_frame, r.seconds_per_frame);
  r.seconds = watch.Seconds();
  return r;
}

std::string ReconstructEvaluation::ToText() const {
  std::ostringstream s;
  s << "session        " << session << "\n";
  s << "frames         synchronized " << first_frame << " to " << first_frame + frame_count - 1
    << " (ground truth " << first_frame - truth_offset << " to "
    << first_frame - truth_offset + frame_count - 1 << "), reference " << reference_frame << "; "
    << tracked_vertices << " tracked vertices, " << reference_vertices
    << " in the reference mesh\n";
  s << "alignment      RMS " << FormatFixed(alignment_rms_mm, 3) << " mm over " << cameras.size()
    << " cameras\n";
  s << "cameras        name   reproj px  centre mm  rot deg  focal %  pp px  sync frames\n";
  for (const CameraEvaluation& c : cameras) {
    s << "               " << std::left << std::setw(6) << c.name << std::right << std::setw(10)
      << (c.reprojection_rms_px >= 0 ? FormatFixed(c.reprojection_rms_px, 3) : std::string("-"))
      << std::setw(11) << FormatFixed(c.centre_error_mm, 3) << std::setw(9)
      << FormatFixed(c.rotation_error_deg, 3) << std::setw(9) << FormatFixed(c.focal_error_percent, 3)
      << std::setw(7) << FormatFixed(c.principal_point_error_px, 2) << std::setw(13)
      << c.sync_error_frames << "\n";
  }
  s << "geometry       reference RMS " << FormatFixed(reference_geometry.rms_mm, 3) << " mm, p95 "
    << FormatFixed(reference_geometry.p95_mm, 3) << ", max " << FormatFixed(reference_geometry.max_mm, 3)
    << ", mean signed " << FormatFixed(reference_geometry.mean_signed_mm, 3) << "; tracked RMS "
    << FormatFixed(tracked_geometry.rms_mm, 3) << ", p95 " << FormatFixed(tracked_geometry.p95_mm, 3)
    << ", max " << FormatFixed(tracked_geometry.max_mm, 3) << "\n";
  if (filled_vertices > 0) {
    s << "measured/filled " << measured_vertices << " measured vertices RMS "
      << FormatFixed(measured_geometry.rms_mm, 3) << " mm (p95 " << FormatFixed(measured_geometry.p95_mm, 3)
      << "), " << filled_vertices << " filled RMS " << FormatFixed(filled_geometry.rms_mm, 3)
      << " mm (p95 " << FormatFixed(filled_geometry.p95_mm, 3) << ")\n";
  }
  s << "refit          reference RMS " << FormatFixed(reference_geometry_refit.rms_mm, 3)
    << " mm after a rigid refit onto the truth (" << FormatFixed(refit_rotation_deg, 3) << " deg, "
    << FormatFixed(refit_translation_mm, 3) << " mm at the centroid)\n";
  s << "coverage       " << FormatFixed(100.0 * coverage, 1)
    << " % of the seen area (seen: " << FormatFixed(100.0 * seen_area_fraction, 1)
    << " % of the true face)\n";
  s << "drift          last frame RMS " << FormatFixed(last_drift.rms_mm, 3) << " mm, p95 "
    << FormatFixed(last_drift.p95_mm, 3) << ", max " << FormatFixed(last_drift.max_mm, 3) << "; footpoint RMS "
    << FormatFixed(frames.back().footpoint_drift.rms_mm, 3) << "\n";
  s << "timing         "
    << (seconds_per_frame ? FormatFixed(*seconds_per_frame, 3) + " s per frame"
                          : std::string("not reported"))
    << (seconds_total ? ", " + FormatFixed(*seconds_total, 1) + " s in total" : std::string()) << "\n";
  s << "\n"
    << std::left << std::setw(44) << "goal" << std::right << std::setw(10) << "goal"
    << std::setw(12) << "measured"
    << "  result\n";
  for (const GoalCheck& g : goals) {
    s << std::left << std::setw(44) << g.figure << std::right << std::setw(10)
      << ("<= " + FormatNumber(g.goal) + " " + g.unit) << std::setw(12)
      << (g.reported ? FormatFixed(g.measured, 3) + " " + g.unit : "-") << "  "
      << (!g.reported ? "not reported"
          : g.pass    ? "pass"
                      : "FAIL")
      << "\n";
  }
  return s.str();
}

namespace {

nlohmann::json StatsJson(const DistanceStats& s, bool with_signed) {
  nlohmann::json j = {
      {"count", s.count}, {"rms_mm", s.rms_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm}};
  if (with_signed) j["mean_signed_mm"] = s.mean_signed_mm;
  return j;
}

nlohmann::json OptionalJson(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json EvaluationJson(const ReconstructEvaluation& r,
                              const ReconstructEvaluationOptions& options) {
  nlohmann::json j;
  j["session"] = r.session;
  j["units"] = "mm, px, degrees, seconds; positions measured in the true world";
  j["alignment"] = {
      {"rms_mm", r.alignment_rms_mm},
      {"axis_length_mm", options.axis_length_mm},
      {"truth_from_calibrated",
       {{"rotation",
         {{r.truth_from_calibrated.rotation(0, 0), r.truth_from_calibrated.rotation(0, 1),
           r.truth_from_calibrated.rotation(0, 2)},
          {r.truth_from_calibrated.rotation(1, 0), r.truth_from_calibrated.rotation(1, 1),
           r.truth_from_calibrated.rotation(1, 2)},
          {r.truth_from_calibrated.rotation(2, 0), r.truth_from_calibrated.rotation(2, 1),
           r.truth_from_calibrated.rotation(2, 2)}}},
        {"translation_mm",
         {r.truth_from_calibrated.translation.x(), r.truth_from_calibrated.translation.y(),
          r.truth_from_calibrated.translation.z()}}}}};
  j["cameras"] = nlohmann::json::array();
  for (const CameraEvaluation& c : r.cameras) {
    j["cameras"].push_back(
        {{"name", c.name},
         {"reprojection_rms_px",
          c.reprojection_rms_px >= 0 ? nlohmann::json(c.reprojection_rms_px) : nlohmann::json()},
         {"centre_error_mm", c.centre_error_mm},
         {"rotation_error_deg", c.rotation_error_deg},
         {"focal_error_percent", c.focal_error_percent},
         {"principal_point_error_px", c.principal_point_error_px},
         {"sync_error_frames", c.sync_error_frames}});
  }
  j["frames"] = {{"truth_offset", r.truth_offset},
                 {"truth_frames", r.truth_frames},
                 {"first_frame", r.first_frame},
                 {"frame_count", r.frame_count},
                 {"reference_frame", r.reference_frame}};
  j["reference"] = {
      {"vertices", r.reference_vertices},
      {"geometry", StatsJson(r.reference_geometry, true)},
      {"geometry_after_rigid_refit", StatsJson(r.reference_geometry_refit, true)},
      {"measured_vertices", r.measured_vertices},
      {"filled_vertices", r.filled_vertices},
      {"geometry_measured", StatsJson(r.measured_geometry, true)},
      {"geometry_filled", StatsJson(r.filled_geometry, true)},
      {"refit_rotation_deg", r.refit_rotation_deg},
      {"refit_translation_at_centroid_mm", r.refit_translation_mm},
      {"seen_area_fraction", r.seen_area_fraction},
      {"coverage", r.coverage},
      {"coverage_distance_mm", options.coverage_distance_mm},
      {"visibility", "normal facing >= " + std::to_string(options.min_visible_cameras) +
                         " true cameras with cosine >= " + FormatNumber(options.min_view_cosine) +
                         ", inside the image; occlusion ignored"}};
  j["tracked"] = {{"vertices", r.tracked_vertices},
                  {"geometry", StatsJson(r.tracked_geometry, true)},
                  {"last_drift", StatsJson(r.last_drift, false)},
                  {"per_frame", nlohmann::json::array()}};
  for (const FrameEvaluation& f : r.frames) {
    j["tracked"]["per_frame"].push_back({{"frame", f.frame},
                                         {"truth_frame", f.truth_frame},
                                         {"geometry", StatsJson(f.geometry, true)},
                                         {"drift", StatsJson(f.drift, false)},
                                         {"footpoint_drift", StatsJson(f.footpoint_drift, false)}});
  }
  j["seconds"] = {{"reference", OptionalJson(r.seconds_reference)},
                  {"tracking", OptionalJson(r.seconds_tracking)},
                  {"total", OptionalJson(r.seconds_total)},
                  {"per_frame", OptionalJson(r.seconds_per_frame)},
                  {"evaluation", r.seconds}};
  j["goals"] = nlohmann::json::array();
  for (const GoalCheck& g : r.goals) {
    j["goals"].push_back({{"figure", g.figure},
                          {"unit", g.unit},
                          {"goal", g.goal},
                          {"measured", g.reported ? nlohmann::json(g.measured) : nlohmann::json()},
                          {"result", !g.reported ? "not reported"
                                     : g.pass    ? "pass"
                                                 : "FAIL"}});
  }
  return j;
}

// The reference mesh (in the true world, seen from the front) coloured by signed error, a colour
// scale, and a plot of drift and geometry RMS per tracked frame.
Image EvaluationPicture(const ReconstructEvaluation& r, const Mesh& reference,
                        const ReconstructEvaluationOptions& options) {
  const double limit = r.colour_limit_mm;
  std::vector<Rgb> colours(r.reference_signed_error_mm.size());
  for (size_t v = 0; v < colours.size(); ++v) {
    colours[v] = DivergingColour(r.reference_signed_error_mm[v], limit);
  }
  RenderOptions render;
  render.width = options.image_width;
  render.height = options.image_height;
  const PositionsD positions = Aligned(r.truth_from_calibrated, MeshPositions(reference));
  const Image mesh_picture = RenderMesh(MeshTriangles(reference), positions, colours, render);

  const int header = 56, strip = 230;
  const int w = options.image_width;
  Image picture(w, header + options.image_height + strip, {255, 255, 255});
  for (int y = 0; y < mesh_picture.height; ++y) {
    for (int x = 0; x < w; ++x) picture.Set(x, header + y, mesh_picture.At(x, y));
  }
  const Rgb ink = {20, 20, 20};
  DrawText(picture, 12, 10,
           "reference frame " + std::to_string(r.reference_frame) +
               ": signed distance to the true surface (red = outside)",
           ink, 2);
  DrawText(picture, 12, 32,
           "RMS " + FormatFixed(r.reference_geometry.rms_mm, 3) + " mm  p95 " +
               FormatFixed(r.reference_geometry.p95_mm, 3) + "  max " +
               FormatFixed(r.reference_geometry.max_mm, 3) + "  coverage " + FormatFixed(100 * r.coverage, 1) +
               " %",
           ink, 2);

  // Colour scale.
  const int top = header + options.image_height + 20;
  const int bar_x = 40, bar_w = std::min(320, w / 2 - 60), bar_h = 24;
  DrawText(picture, bar_x, top, "signed error, mm", ink, 2);
  for (int i = 0; i < bar_w; ++i) {
    const double value = limit * (2.0 * (i + 0.5) / bar_w - 1.0);
    FillRect(picture, bar_x + i, top + 24, 1, bar_h, DivergingColour(value, limit));
  }
  for (const double value : {-limit, 0.0, limit}) {
    const int x = bar_x + static_cast<int>(std::lround((value / limit + 1.0) / 2.0 * (bar_w - 1)));
    FillRect(picture, x, top + 24 + bar_h, 1, 6, ink);
    const std::string label = (value > 0 ? "+" : "") + FormatFixed(value, 2);
    const int tw = TextSize(label, 2)[0];
    DrawText(picture, std::clamp(x - tw / 2, 0, w - tw), top + 24 + bar_h + 10, label, ink, 2);
  }

  // Drift (red) and geometry (blue) RMS per tracked frame.
  const int px0 = w / 2 + 40, px1 = w - 20, py0 = top + 26,
            py1 = header + options.image_height + strip - 34;
  if (px1 - px0 > 60 && !r.frames.empty()) {
    double y_max = 0.0;
    for (const FrameEvaluation& f : r.frames) {
      y_max = std::max({y_max, f.drift.rms_mm, f.geometry.rms_mm});
    }
    y_max = std::max(1.2 * y_max, 0.01);
    DrawText(picture, px0 - 30, top, "RMS per frame, mm: drift (red), geometry (blue)", ink, 1);
    DrawLine(picture, px0, py0, px0, py1, ink, 1.0);
    DrawLine(picture, px0, py1, px1, py1, ink, 1.0);
    DrawText(picture, px0 - 36, py0 - 3, FormatFixed(y_max, 2), ink, 1);
    DrawText(picture, px0 - 12, py1 - 3, "0", ink, 1);
    DrawText(picture, px0, py1 + 6, std::to_string(r.frames.front().frame), ink, 1);
    const std::string last = std::to_string(r.frames.back().frame);
    DrawText(picture, px1 - TextSize(last)[0], py1 + 6, last, ink, 1);
    const int n = static_cast<int>(r.frames.size());
    auto x_of = [&](int i) {
      return n > 1 ? px0 + (px1 - px0) * double(i) / (n - 1) : px0 + 0.5 * (px1 - px0);
    };
    auto y_of = [&](double v) { return py1 - (py1 - py0) * v / y_max; };
    const Rgb red = {210, 40, 40}, blue = {40, 80, 210};
    for (int i = 0; i < n; ++i) {
      if (i > 0) {
        DrawLine(picture, x_of(i - 1), y_of(r.frames[i - 1].geometry.rms_mm), x_of(i),
                 y_of(r.frames[i].geometry.rms_mm), blue, 1.5);
        DrawLine(picture, x_of(i - 1), y_of(r.frames[i - 1].drift.rms_mm), x_of(i),
                 y_of(r.frames[i].drift.rms_mm), red, 1.5);
      }
      if (n == 1) {
        FillDisc(picture, x_of(i), y_of(r.frames[i].drift.rms_mm), 3, red, red, 0);
        FillDisc(picture, x_of(i), y_of(r.frames[i].geometry.rms_mm), 3, blue, blue, 0);
      }
    }
  }
  return picture;
}

// Per-vertex signed errors, rounded to 0.001 mm (see the header).
nlohmann::json VertexErrorsJson(const ReconstructEvaluation& r) {
  auto rounded = [](const std::vector<double>& values) {
    nlohmann::json a = nlohmann::json::array();
    for (const double v : values) a.push_back(std::round(v * 1000.0) / 1000.0);
    return a;
  };
  nlohmann::json j;
  j["units"] =
      "mm: signed distance of each vertex to the true surface of its frame, along the true "
      "triangle's normal (+ = outside the skin), measured in the true world";
  j["colour_limit_mm"] = r.colour_limit_mm;
  j["reference"] = {{"frame", r.reference_frame},
                    {"vertices", r.reference_vertices},
                    {"geometry", StatsJson(r.reference_geometry, true)},
                    {"signed_error_mm", rounded(r.reference_signed_error_mm)}};
  j["frames"] = nlohmann::json::array();
  for (const auto& e : r.showcase) {
    const FrameEvaluation& fe = r.frames[e.frame.index];
    j["frames"].push_back({{"index", e.frame.index},
                           {"frame", fe.frame},
                           {"truth_frame", fe.truth_frame},
                           {"role", e.frame.role},
                           {"motion_rms_mm", e.frame.motion_rms_mm},
                           {"geometry", StatsJson(fe.geometry, true)},
                           {"signed_error_mm", rounded(e.signed_error_mm)}});
  }
  return j;
}

}  // namespace

ReconstructEvaluation RunReconstructEvaluation(const std::string& session_folder,
                                               const ReconstructEvaluationOptions& options,
                                               const std::string& out_dir, bool force) {
  std::string out_text = out_dir;
  while (out_text.size() > 1 && out_text.back() == '/') out_text.pop_back();
  const fs::path session_path = fs::absolute(session_folder).lexically_normal();
  const fs::path out =
      out_text.empty()
          ? fs::path(SessionPath(session_path.string(), SessionFolder::kEvaluateReconstruct))
          : fs::path(out_text);
  const OutputFolderOptions out_options{
      "evaluate",
      force,
      {SessionPath(session_path.string(), SessionFolder::kReconstruct),
       SessionPath(session_path.string(), SessionFolder::kCapture),
       SessionPath(session_path.string(), SessionFolder::kGroundTruth),
       SessionPath(session_path.string(), SessionFile::kSessionYaml)},
      false,
      out_text.empty() ? "" : "--out"};
  if (fs::is_directory(out.parent_path().empty() ? fs::path(".") : out.parent_path())) {
    CheckOutputFolder(out.string(), out_options);  // before the work
  }
  ReconstructEvaluation r = EvaluateReconstruct(session_folder, options);
  const fs::path parent = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (!fs::is_directory(parent)) {
    throw IoError("cannot create the folder " + parent.string() +
                  (ec ? " (" + ec.message() + ")" : std::string()));
  }
  // Written beside out_dir under a temporary name, renamed over it when complete.
  StagingFolder staging(out.string(), out_options);
  WriteJsonWithTimings(staging.File(FileName(SessionFile::kEvaluateReconstructReport)),
                       EvaluationJson(r, options), 2);
  WriteTextAtomically(staging.File(FileName(SessionFile::kVertexErrors)),
                      VertexErrorsJson(r).dump() + "\n");
  const Mesh reference = ReadUncheckedMesh(SessionPath(r.session, SessionFile::kReference));
  WritePng(staging.File(FileName(SessionFile::kGeometryErrorPicture)),
           EvaluationPicture(r, reference, options));
  staging.Commit();
  return r;
}

}  // namespace facecap
