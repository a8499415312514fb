#include "landmarks/landmarks_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "capture/camera_rig.h"
#include "capture/session.h"
#include "capture/sync.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "core/surface_locator.h"

namespace facecap {

namespace fs = std::filesystem;

const OptionTable<LandmarksStageOptions>& LandmarksStageOptions::Describe() {
  using O = LandmarksStageOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("frames", &O::frames, Between(1, 1e6),
               "sequence frames used, spread evenly over the sequence")
          .Nest("detector", &O::detector, FaceDetectorOptions::Describe())
          .Nest("multiview", &O::multiview, MultiViewLandmarkOptions::Describe())
          .Add("anthropometry_path", &O::anthropometry_path,
               "anthropometry table (\"\" = configs/anthropometry.yaml)")
          .Add("population", &O::population,
               "population for the intercanthal width (\"\" = the table's default)")
          .Add("mesh_only_check", &O::mesh_only_check,
               "cross-check the eye corners with the mesh-only method on frame 0")
          .Add("mesh_only_warning_mm", &O::mesh_only_warning_mm, Above(0, 1e4),
               "warn when the two disagree by more than this, mm");
  return table;
}

void LandmarksStageOptions::Check() const {
  Describe().CheckRanges(*this, "landmarks");
  detector.Check();
  multiview.Check();
}

namespace {

std::string RequireFile(const fs::path& path, const std::string& writer) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw IoError(path.string() + " is missing (" + writer + " writes it)");
  }
  return path.string();
}

// Sequence frames spread evenly over [0, count), first and last included.
std::vector<int> SpreadFrames(int count, int wanted) {
  std::vector<int> frames;
  if (wanted >= count) {
    for (int i = 0; i < count; ++i) frames.push_back(i);
    return frames;
  }
  for (int k = 0; k < wanted; ++k) {
    const int f =
        wanted == 1 ? 0 : static_cast<int>(std::lround(double(k) * (count - 1) / (wanted - 1)));
    if (frames.empty() || frames.back() != f) frames.push_back(f);
  }
  return frames;
}

const Rgb kWhite = {255, 255, 255};
const Rgb kYellow = {255, 230, 0};
const Rgb kCyan = {0, 220, 255};

Rgb ColourOf(const std::string& name) {
  if (name.rfind("endocanthion", 0) == 0) return {230, 40, 40};
  if (name.rfind("exocanthion", 0) == 0) return {255, 150, 0};
  if (name == "pronasale") return {40, 200, 60};
  if (name.rfind("palpebrale", 0) == 0) return {230, 60, 230};
  return {60, 120, 255};
}

void DrawRing(Image& image, double x, double y, double radius, const Rgb& colour) {
  const int segments = 24;
  for (int i = 0; i < segments; ++i) {
    const double a0 = 2 * M_PI * i / segments, a1 = 2 * M_PI * (i + 1) / segments;
    DrawLine(image, x + radius * std::cos(a0), y + radius * std::sin(a0), x + radius * std::cos(a1),
             y + radius * std::sin(a1), colour, 1.5);
  }
}

}  // namespace

std::string LandmarksStageResult::ToText() const {
  std::ostringstream out;
  out << "landmarks of " << session << " -> " << out_dir << "\n";
  out << "  frames tried: " << frames << "; faces found per camera:";
  for (size_t c = 0; c < faces_per_camera.size(); ++c) {
    out << " " << camera_names[c] << " " << faces_per_camera[c];
  }
  out << "\n";
  for (const LandmarkEstimate& l : landmarks) {
    out << "  " << std::left << std::setw(20) << l.name << std::right;
    if (l.from_rig) {
      out << " off the mesh by " << FormatFixed(l.off_mesh_mm, 1) << " mm (views and rig alone)";
    } else {
      out << " vertex " << l.vertex;
    }
    out << "  frames " << l.frames_used << " used, " << l.frames_rejected << " rejected, "
        << l.frames_failed << " failed; spread " << FormatFixed(l.spread_mm, 2) << " mm, "
        << FormatFixed(l.mean_views, 1) << " views, residual " << FormatFixed(l.mean_residual_px, 2)
        << " px";
    for (const std::string& c : l.excluded_cameras) out << "; " << c << " left out (biased)";
    out << "\n";
  }
  if (mesh_only_left_mm >= 0) {
    out << "  mesh-only cross-check: its inner eye corners lie "
        << FormatFixed(mesh_only_left_mm, 2) << " / " << FormatFixed(mesh_only_right_mm, 2)
        << " mm (left / right) from these\n";
  }
  out << "  intercanthal width " << FormatFixed(intercanthal_mm, 2) << " mm (" << population << ": "
      << FormatFixed(population_mean_mm, 1) << " +- " << FormatFixed(population_sd_mm, 1)
      << " mm)\n";
  for (const std::string& w : warnings) out << "  warning: " << w << "\n";
  out << "  " << FormatFixed(seconds, 1) << " s\n";
  return out.str();
}

LandmarksStageResult RunLandmarksStage(const std::string& session_dir,
                                       const LandmarksStageOptions& options) {
  options.Check();
  Stopwatch watch;
  LandmarksStageResult r;
  const SessionConfig session = LoadSessionConfig(session_dir);
  r.session = session.folder;
  const OutputFolderOptions out_options{"landmarks", false, {}, false, ""};
  CheckOutputFolder(SessionPath(session.folder, SessionFolder::kLandmarks), out_options);
  const CameraRig rig =
      ReadRigYaml(RequireFile(SessionPath(session.folder, SessionFile::kRig), "facecap capture"));
  const SessionSync sync =
      ReadSyncJson(RequireFile(SessionPath(session.folder, SessionFile::kSync), "facecap capture"));
  const std::string ply =
      RequireFile(SessionPath(session.folder, SessionFile::kSequence), "facecap reconstruct");
  const std::string pc2 =
      RequireFile(SessionPath(session.folder, SessionFile::kSequenceCache), "facecap reconstruct");
  int first_frame = 0;
  const fs::path reconstruct_json = SessionPath(session.folder, SessionFile::kReconstructReport);
  if (fs::exists(reconstruct_json)) {
    std::ifstream in(reconstruct_json);
    nlohmann::json j;
    try {
      in >> j;
    } catch (const std::exception& e) {
      throw InvalidInput(reconstruct_json.string() + ": not JSON (" + e.what() + ")");
    }
    if (j.contains("first_frame")) {
      if (!j["first_frame"].is_number_integer()) {
        throw InvalidInput(reconstruct_json.string() + ": first_frame must be an integer");
      }
      first_frame = j["first_frame"].get<int>();
    }
  }
  if (rig.cameras.size() != session.cameras.size() ||
      sync.face.cameras.size() != session.cameras.size()) {
    throw InvalidInput("the session has " + std::to_string(session.cameras.size()) +
                       " cameras, capture/rig.yaml " + std::to_string(rig.cameras.size()) +
                       ", capture/sync.json " + std::to_string(sync.face.cameras.size()) +
                       " (run facecap capture again)");
  }
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (rig.cameras[c].name != session.cameras[c].name ||
        sync.face.cameras[c].name != session.cameras[c].name) {
      throw InvalidInput("camera " + std::to_string(c) + " is " + session.cameras[c].name +
                         " in session.yaml, " + rig.cameras[c].name + " in capture/rig.yaml and " +
                         sync.face.cameras[c].name + " in capture/sync.json");
    }
  }
  const MeshSequence sequence = LoadSequence(ply, pc2);
  sync.face.CheckRange(first_frame, sequence.num_frames());
  const std::vector<int> frames = SpreadFrames(sequence.num_frames(), options.frames);
  r.frames = static_cast<int>(frames.size());
  const int cameras = static_cast<int>(rig.cameras.size());

  // Detect, camera by camera (each video read once, in order).
  const FaceDetector detector(options.detector);
  std::vector<FrameDetections> detections(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    detections[i].sequence_frame = frames[i];
    detections[i].views.resize(cameras);
  }
  r.faces_per_camera.assign(cameras, 0);
  std::vector<std::string> missing;  // "cam01 frame 12 (video frame 15)"
  std::vector<Image> first_images(cameras);
  std::vector<int> first_image_frame(cameras, -1);
  for (int c = 0; c < cameras; ++c) {
    const Camera& camera = rig.cameras[c];
    r.camera_names.push_back(camera.name);
    VideoReader video(session.cameras[c].video);
    for (size_t i = 0; i < frames.size(); ++i) {
      const int t = first_frame + frames[i];
      const int video_frame = sync.face.VideoFrame(c, t);
      video.SkipTo(video_frame);
      Image image;
      if (!video.Read(&image)) {
        throw IoError(session.cameras[c].video + ": frame " + std::to_string(video_frame) +
                      " is missing (synchronized frame " + std::to_string(t) + ")");
      }
      // The face is the detection whose box holds the projection of the tracked mesh's centre.
      const Eigen::Vector3d centre =
          sequence.Frame(frames[i]).cast<double>().colwise().mean().transpose();
      const Eigen::Vector2d centre_px = camera.Project(centre);
      const std::string where = camera.name + " frame " + std::to_string(t) + " (video frame " +
                                std::to_string(video_frame) + ")";
      std::optional<FaceDetection2d> chosen;
      const std::vector<FaceDetection2d> faces = detector.Detect(image);
      for (const FaceDetection2d& d : faces) {
        const Eigen::Vector2d lo = d.box_min, hi = d.box_min + d.box_size;
        if (centre_px.x() >= lo.x() && centre_px.y() >= lo.y() && centre_px.x() <= hi.x() &&
            centre_px.y() <= hi.y() && (!chosen || d.score > chosen->score)) {
          chosen = d;
        }
      }
      if (!chosen) {
        missing.push_back(where);
        r.warnings.push_back(where + ": " +
                             (faces.empty() ? std::string("no face found")
                                            : std::to_string(faces.size()) +
                                                  " face(s) found, none around the tracked mesh"));
        continue;
      }
      detections[i].views[c] = chosen;
      ++r.faces_per_camera[c];
      if (first_image_frame[c] < 0) {
        first_images[c] = image;
        first_image_frame[c] = static_cast<int>(i);
      }
    }
  }

  std::vector<std::string> names;
  for (const Named68Point& p : kNamed68Points) names.push_back(p.name);
  std::vector<std::string> failures;
  r.landmarks =
      TriangulateLandmarks(rig, sequence, detections, names, options.multiview, &failures);
  for (const std::string& f : failures) r.warnings.push_back(f);
  for (const LandmarkEstimate& l : r.landmarks) {
    if (l.from_rig) {
      r.warnings.push_back(l.name + ": the tracked mesh does not reach it (" +
                           FormatFixed(l.off_mesh_mm, 1) +
                           " mm off): taken from the views and the rig alone, no vertex");
    }
  }
  const LandmarkEstimate* left = nullptr;
  const LandmarkEstimate* right = nullptr;
  for (const LandmarkEstimate& l : r.landmarks) {
    if (l.name == "endocanthion_left") left = &l;
    if (l.name == "endocanthion_right") right = &l;
  }
  if (!left || !right) {
    std::string list;
    for (size_t k = 0; k < missing.size() && k < 8; ++k) list += (k ? ", " : "") + missing[k];
    if (missing.size() > 8) list += ", ...";
    if (!missing.empty()) {
      throw InvalidInput("no inner eye corners: a face must be found in at least " +
                         std::to_string(options.multiview.triangulation.min_views) +
                         " cameras of a frame; no face found in " + list);
    }
    // Faces were found: say why the eye corners themselves failed (the other landmarks' reasons
    // are in the log).
    std::string why;
    for (const std::string& f : failures) {
      if (f.rfind("endocanthion", 0) == 0) why += (why.empty() ? "" : "; ") + f;
    }
    if (why.empty()) {
      for (const std::string& f : failures) why += (why.empty() ? "" : "; ") + f;
    }
    for (const std::string& f : failures) LogVerbose("landmarks: " + f);
    throw InvalidInput("no inner eye corners: " + why);
  }
  r.intercanthal_mm = (left->surface_point - right->surface_point).norm();
  if (options.mesh_only_check) {
    try {
      MeshLandmarkOptions mesh_options;
      mesh_options.mm_per_unit = 1.0;
      const MeshLandmarks geometric = FindMeshLandmarks(sequence.FrameMesh(0), mesh_options);
      r.mesh_only_left_mm = (geometric.endocanthion_left_position - left->surface_point).norm();
      r.mesh_only_right_mm = (geometric.endocanthion_right_position - right->surface_point).norm();
      if (std::max(r.mesh_only_left_mm, r.mesh_only_right_mm) > options.mesh_only_warning_mm) {
        r.warnings.push_back(
            "the mesh-only inner eye corners lie " + FormatFixed(r.mesh_only_left_mm, 1) + " / " +
            FormatFixed(r.mesh_only_right_mm, 1) + " mm (left / right) from the image-based ones");
      }
    } catch (const Error& e) {
      r.warnings.push_back(std::string("mesh-only cross-check failed: ") + e.what());
    }
  }
  const Anthropometry table =
      ReadAnthropometry(options.anthropometry_path.empty() ? FindConfigFile("anthropometry.yaml")
                                                           : options.anthropometry_path);
  r.population = options.population.empty() ? table.default_population : options.population;
  const Anthropometry::Population& population = table.Get(r.population);
  r.population_mean_mm = population.intercanthal_mean_mm;
  r.population_sd_mm = population.intercanthal_sd_mm;
  if (std::abs(r.intercanthal_mm - r.population_mean_mm) > 4 * r.population_sd_mm) {
    r.warnings.push_back("the measured intercanthal width " + FormatFixed(r.intercanthal_mm, 1) +
                         " mm is more than 4 sd from the " + r.population + " mean " +
                         FormatFixed(r.population_mean_mm, 1) + " mm: check the rig's scale");
  }

  // The picture: the camera that found the face most often (the middle one on a tie).
  int best = 0;
  for (int c = 0; c < cameras; ++c) {
    const int key = r.faces_per_camera[c] * 1000 - std::abs(2 * c - (cameras - 1));
    const int best_key = r.faces_per_camera[best] * 1000 - std::abs(2 * best - (cameras - 1));
    if (key > best_key) best = c;
  }
  r.picture_camera = rig.cameras[best].name;
  Image picture;
  if (first_image_frame[best] >= 0) {
    picture = first_images[best];
    const FrameDetections& f = detections[first_image_frame[best]];
    const FaceDetection2d& d = *f.views[best];
    for (int k = 0; k < 68; ++k) {
      FillDisc(picture, d.points[k].x() + 0.5, d.points[k].y() + 0.5, 1.5, kWhite, kWhite, 0);
    }
    for (const Named68Point& p : kNamed68Points) {
      FillDisc(picture, d.points[p.index].x() + 0.5, d.points[p.index].y() + 0.5, 3.0,
               ColourOf(p.name));
    }
    // The fused 3D landmarks (their vertex in this frame), reprojected: yellow rings; those from
    // the views and the rig alone in cyan, carried from frame 0 by the motion of their nearest
    // surface point, as multiview_landmarks.h carries them.
    const PositionsD positions = sequence.Frame(f.sequence_frame).cast<double>();
    const PositionsD frame0 = sequence.Frame(0).cast<double>();
    const Triangles triangles = MeshTriangles(sequence.topology());
    std::optional<SurfaceLocator> locator0;
    for (const LandmarkEstimate& l : r.landmarks) {
      Eigen::Vector3d x;
      if (l.from_rig) {
        if (!locator0) locator0.emplace(triangles, frame0);
        const SurfaceLocator::Hit hit = locator0->Closest(l.surface_point);
        x = l.surface_point;
        for (int k = 0; k < 3; ++k) {
          const int v = triangles(hit.triangle, k);
          x += hit.barycentric[k] * (positions.row(v) - frame0.row(v)).transpose();
        }
      } else {
        x = positions.row(l.vertex).transpose();
      }
      const Eigen::Vector2d px = rig.cameras[best].Project(x);
      if (px.allFinite()) {
        DrawRing(picture, px.x() + 0.5, px.y() + 0.5, 6.0, l.from_rig ? kCyan : kYellow);
      }
    }
    FillRect(picture, 0, 0, picture.width, 24, {0, 0, 0});
    DrawText(picture, 6, 3,
             "facecap landmarks: " + r.picture_camera + ", frame " +
                 std::to_string(first_frame + f.sequence_frame) +
                 "; dots: dlib's 68 points of this view (colour: the named ones)\n"
                 "rings: the fused 3D landmarks reprojected (cyan: off the mesh, from the "
                 "views alone); intercanthal width " +
                 FormatFixed(r.intercanthal_mm, 2) + " mm",
             kWhite, 1);
  }

  // Publish.
  LandmarkSet set;
  set.mm_per_unit = 1.0;
  for (const LandmarkEstimate& l : r.landmarks) {
    // One from the views and the rig alone has a position and no vertex.
    set.landmarks.push_back({l.name, l.vertex, l.vertex_position});
  }
  nlohmann::json report;
  report["intercanthal_width_mm"] = r.intercanthal_mm;
  report["population"] = r.population;
  report["population_mean_mm"] = r.population_mean_mm;
  report["population_sd_mm"] = r.population_sd_mm;
  report["first_frame"] = first_frame;
  report["frames"] = frames;
  report["picture_camera"] = r.picture_camera;
  report["mesh_only_endocanthion_left_mm"] = r.mesh_only_left_mm;
  report["mesh_only_endocanthion_right_mm"] = r.mesh_only_right_mm;
  nlohmann::json per_camera = nlohmann::json::object();
  for (int c = 0; c < cameras; ++c) per_camera[rig.cameras[c].name] = r.faces_per_camera[c];
  report["faces_per_camera"] = per_camera;
  nlohmann::json list = nlohmann::json::array();
  for (const LandmarkEstimate& l : r.landmarks) {
    list.push_back(
        {{"name", l.name},
         {"vertex", l.vertex},
         {"surface_point", {l.surface_point.x(), l.surface_point.y(), l.surface_point.z()}},
         {"from_rig", l.from_rig},
         {"off_mesh_mm", l.off_mesh_mm},
         {"frames_used", l.frames_used},
         {"frames_rejected", l.frames_rejected},
         {"frames_failed", l.frames_failed},
         {"spread_mm", l.spread_mm},
         {"mean_views", l.mean_views},
         {"mean_residual_px", l.mean_residual_px},
         {"view_bias_px", l.view_bias_px},
         {"excluded_cameras", l.excluded_cameras}});
  }
  report["landmarks"] = list;
  report["warnings"] = r.warnings;
  StagingFolder out(SessionPath(session.folder, SessionFolder::kLandmarks), out_options);
  WriteLandmarks(out.File(FileName(SessionFile::kLandmarks)), set);
  if (picture.width > 0) WritePng(out.File(FileName(SessionFile::kLandmarksPicture)), picture);
  WriteTextAtomically(out.File(FileName(SessionFile::kLandmarksReport)), report.dump(2) + "\n");
  out.Commit();
  r.out_dir = SessionPath(session.folder, SessionFolder::kLandmarks);
  r.seconds = watch.Seconds();
  return r;
}

std::string MeshLandmarksSummary::ToText() const {
  std::ostringstream out;
  const MeshLandmarks& f = found;
  out << "pronasale vertex " << f.pronasale << ", endocanthion left " << f.endocanthion_left
      << ", right " << f.endocanthion_right << "\n";
  const double width_mm = f.intercanthal_units * f.mm_per_unit;
  if (f.scale_known) {
    out << "intercanthal width " << FormatFixed(width_mm, 2) << " mm (measured; " << population
        << " mean " << FormatFixed(population_mean_mm, 1) << " mm)\n";
  } else {
    out << "intercanthal width " << std::setprecision(6) << f.intercanthal_units
        << " mesh units -> mm_per_unit " << f.mm_per_unit << " (" << population << " mean "
        << FormatFixed(population_mean_mm, 1) << " mm)\n";
  }
  out << "checks: nose prominence " << FormatFixed(f.prominence, 3) << ", asymmetry "
      << FormatFixed(f.asymmetry, 3) << ", nose depth / width "
      << FormatFixed(f.nose_depth_ratio, 2) << ", mirror RMS / size "
      << FormatFixed(f.mirror_rms, 4) << "\n";
  return out.str();
}

MeshLandmarksSummary RunMeshLandmarksJob(const MeshLandmarksJob& job) {
  const Anthropometry table =
      ReadAnthropometry(job.anthropometry_path.empty() ? FindConfigFile("anthropometry.yaml")
                                                       : job.anthropometry_path);
  MeshLandmarksSummary summary;
  summary.population = job.population.empty() ? table.default_population : job.population;
  const Anthropometry::Population& population = table.Get(summary.population);
  summary.population_mean_mm = population.intercanthal_mean_mm;
  CheckOutputFile(job.out_path, "landmarks", {job.mesh_path});
  MeshLandmarkOptions options = job.options;
  options.intercanthal_mean_mm = population.intercanthal_mean_mm;
  options.mm_per_unit = job.mm_per_unit;
  const Mesh mesh = ReadMesh(job.mesh_path);
  summary.found = FindMeshLandmarks(mesh, options);
  WriteLandmarks(job.out_path, summary.found.ToLandmarkSet());
  return summary;
}

}  // namespace facecap
