#include "reconstruct/reconstruct_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/rig_renderer.h"
#include "capture/session.h"
#include "capture/sync.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "core/session_layout.h"

namespace facecap {

namespace fs = std::filesystem;

const OptionTable<ReconstructOptions>& ReconstructOptions::Describe() {
  using O = ReconstructOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("first_frame", &O::first_frame, Between(-1, 1e9),
               "first synchronized frame, the reference (-1 = session frames.first)")
          .Add("frame_count", &O::frame_count, Between(-1, 1e9),
               "frames to reconstruct (-1 = session frames.count, else to the end)")
          .Add("check_rig", &O::check_rig,
               "check the rig against the reference frame with COLMAP first")
          .Add("depth_range_from_sparse", &O::depth_range_from_sparse,
               "with the check: depth range of the matching from COLMAP's sparse points")
          .Add("depth_margin_mm", &O::depth_margin_mm, OptionRange{0, 1e4, false, true},
               "... widened by this on both sides, mm")
          .Add("overlay_camera", &O::overlay_camera, Between(-1, 1000),
               "camera shown in overlay.png (-1 = the middle one)")
          .Nest("rig_check", &O::rig_check, RigCheckOptions::Describe())
          .Nest("stereo", &O::stereo, StereoOptions::Describe())
          .Nest("dense", &O::dense, DenseWorkspaceOptions::Describe())
          .Nest("fusion", &O::fusion, FusionOptions::Describe())
          .Nest("poisson", &O::poisson, PoissonOptions::Describe())
          .Nest("cleanup", &O::cleanup, MeshCleanupOptions::Describe())
          .Nest("tracking", &O::tracking, TrackingOptions::Describe());
  return table;
}

void ReconstructOptions::Check() const {
  Describe().CheckRanges(*this, "reconstruct");
  if (frame_count == 0) throw InvalidInput("reconstruct.frame_count must be >= 1 (or -1)");
  rig_check.Check();
  stereo.Check();
  dense.Check();
  fusion.Check();
  poisson.Check();
  cleanup.Check();
  tracking.Check();
}

double ReconstructResult::ReferenceSeconds() const {
  return decode_seconds + rig_check_seconds + stereo_seconds + fusion_seconds + poisson_seconds +
         cleanup_seconds;
}

double ReconstructResult::SecondsPerTrackedFrame() const {
  return frame_count > 1 ? tracking_seconds / (frame_count - 1) : 0.0;
}

namespace {

// Percentile (0..1) of `values` (copied, partially sorted).
double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::nan("");
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

// Decodes the synchronized frames of every camera in increasing order.
class SessionFrames {
 public:
  SessionFrames(const SessionConfig& session, const CameraRig& rig, const SyncResult& sync,
                int first_frame)
      : session_(session), sync_(sync), first_frame_(first_frame) {
    for (int c = 0; c < session.camera_count(); ++c) {
      readers_.push_back(std::make_unique<VideoReader>(session.cameras[c].video));
      const VideoInfo& info = readers_.back()->info();
      const Camera& camera = rig.cameras[c];
      if (info.width != camera.width || info.height != camera.height) {
        throw InvalidInput("camera " + camera.name + ": the video " + session.cameras[c].video +
                           " is " + std::to_string(info.width) + "x" +
                           std::to_string(info.height) + ", capture/rig.yaml says " +
                           std::to_string(camera.width) + "x" + std::to_string(camera.height));
      }
    }
  }

  // Frame `index` of the range (synchronized frame first_frame + index) of camera `camera`;
  // indices must not decrease per camera.
  Image Frame(int camera, int index) {
    VideoReader& reader = *readers_[camera];
    const int video_frame = sync_.VideoFrame(camera, first_frame_ + index);
    if (video_frame < reader.position()) {
      throw InvalidInput("reconstruct: frame " + std::to_string(index) + " of camera " +
                         session_.cameras[camera].name + " requested twice");
    }
    reader.SkipTo(video_frame);
    Image image;
    if (!reader.Read(&image)) {
      throw IoError("camera " + session_.cameras[camera].name + ": " +
                    session_.cameras[camera].video + " ends before video frame " +
                    std::to_string(video_frame) + " (synchronized frame " +
                    std::to_string(first_frame_ + index) + ")");
    }
    return image;
  }

 private:
  const SessionConfig& session_;
  const SyncResult& sync_;
  int first_frame_;
  std::vector<std::unique_ptr<VideoReader>> readers_;
};

// The depth range of the sparse points: 2nd to 98th percentile of their depth in every camera
// that observes them.
bool SparseDepthRange(const CameraRig& rig, const ColmapModel& model, double* near_mm,
                      double* far_mm) {
  std::vector<double> depths;
  for (const ColmapPoint3D& point : model.points3d) {
    for (const Camera& camera : rig.cameras) {
      const double z = camera.PointInCamera(point.xyz).z();
      if (z > 0.0) depths.push_back(z);
    }
  }
  if (depths.size() < 20) return false;
  *near_mm = Percentile(depths, 0.02);
  *far_mm = Percentile(depths, 0.98);
  return true;
}

// The reference mesh (`positions` of `mesh`'s topology) shaded over `image` of `camera`.
Image OverlayPanel(const Camera& camera, const Image& image, const Mesh& mesh,
                   const PositionsD& positions) {
  CameraRig rig;
  rig.cameras.push_back(camera);
  RigRenderOptions render;
  render.supersample = 1;
  render.backdrop = {0, 0, 0};
  render.backdrop_variation = 0.0;
  // A light at the camera: every surface the camera sees is lit.
  render.lighting.lights = {{-camera.ViewDirection(), Eigen::Vector3d(0.75, 0.75, 0.75)}};
  render.lighting.ambient = Eigen::Vector3d(0.2, 0.2, 0.2);
  const RigRenderer renderer(rig, render);
  TexturedMesh textured;
  textured.positions_mm = positions;
  textured.triangles = MeshTriangles(mesh);
  textured.uv = TextureCoordinates::Constant(positions.rows(), 2, 0.5f);
  const Texture texture(Image(4, 4, Rgb{120, 200, 255}));
  const RenderedFrame shaded = renderer.Render(0, textured, texture);
  Image out = image;
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      if (std::isfinite(shaded.Depth(x, y))) out.Blend(x, y, shaded.image.At(x, y), 0.6);
    }
  }
  return out;
}

// overlay.png: [image | mesh over it] at the reference frame and at the last frame.
Image OverlayPicture(const Camera& camera, const Image& first_image, const Image& last_image,
                     const MeshSequence& sequence, int first_frame) {
  const int w = camera.width, h = camera.height, title = 16;
  const int rows = sequence.num_frames() > 1 ? 2 : 1;
  Image picture(2 * w, rows * (h + title), Rgb{255, 255, 255});
  const Mesh& mesh = sequence.topology();
  for (int row = 0; row < rows; ++row) {
    const int f = row == 0 ? 0 : sequence.num_frames() - 1;
    const Image& image = row == 0 ? first_image : last_image;
    const PositionsD positions = sequence.Frame(f).cast<double>();
    const Image overlay = OverlayPanel(camera, image, mesh, positions);
    const int y0 = row * (h + title);
    for (int y = 0; y < h; ++y) {
      std::copy_n(&image.rgb[static_cast<size_t>(y) * w * 3], w * 3,
                  &picture.rgb[(static_cast<size_t>(y0 + title + y) * 2 * w) * 3]);
      std::copy_n(&overlay.rgb[static_cast<size_t>(y) * w * 3], w * 3,
                  &picture.rgb[(static_cast<size_t>(y0 + title + y) * 2 * w + w) * 3]);
    }
    const std::string label = camera.name + ", frame " + std::to_string(first_frame + f) +
                              (row == 0 ? " (reference)" : " (tracked)");
    DrawText(picture, 4, y0 + 4, label, Rgb{0, 0, 0});
    DrawText(picture, w + 4, y0 + 4, "mesh over the image", Rgb{0, 0, 0});
  }
  return picture;
}

nlohmann::json ResultJson(const ReconstructResult& r, const SessionConfig& session) {
  nlohmann::json j;
  j["session"] = session.name;
  j["first_frame"] = r.first_frame;
  j["frame_count"] = r.frame_count;
  j["reference_frame"] = r.first_frame;
  j["cameras"] = r.cameras;
  j["units"] = "mm";
  j["world_frame"] = RelativePath(SessionFile::kRig);
  if (r.rig_checked) {
    nlohmann::json c;
    c["points3d"] = r.rig_check.points3d;
    c["mean_reprojection_error_px"] = r.rig_check.mean_reprojection_error_px;
    c["median_reprojection_error_px"] = r.rig_check.median_reprojection_error_px;
    c["adjusted_mean_error_px"] = r.rig_check.adjusted_mean_error_px;
    c["cameras"] = nlohmann::json::array();
    for (const CameraCheck& cc : r.rig_check.cameras) {
      c["cameras"].push_back({{"name", cc.name},
                              {"check_median_error_px", cc.check_median_error_px},
                              {"observations", cc.observations},
                              {"mean_error_px", cc.mean_error_px},
                              {"ba_center_shift_mm", cc.center_shift_mm},
                              {"ba_rotation_change_deg", cc.rotation_change_deg}});
    }
    j["rig_check"] = c;
  }
  j["stereo"] = {{"min_depth_mm", r.min_depth_mm},
                 {"max_depth_mm", r.max_depth_mm},
                 {"valid_pixels", r.stereo_valid_pixels}};
  j["fused_points"] = r.fused_points;
  j["poisson_vertices"] = r.poisson_vertices;
  j["cleanup"] = {{"input_vertices", r.cleanup.input_vertices},
                  {"far_faces", r.cleanup.far_faces},
                  {"filled_faces", r.cleanup.filled_faces},
                  {"filled_area_mm2", r.cleanup.filled_area_mm2},
                  {"bridged_gaps", r.cleanup.bridged_gaps},
                  {"bridged_faces", r.cleanup.bridged_faces},
                  {"bridged_area_mm2", r.cleanup.bridged_area_mm2},
                  {"holes", r.cleanup.holes},
                  {"holes_area_mm2", r.cleanup.holes_area_mm2},
                  {"largest_hole_perimeter_mm", r.cleanup.largest_hole_perimeter_mm},
                  {"smallest_hole_perimeter_mm", r.cleanup.smallest_hole_perimeter_mm},
                  {"components", r.cleanup.components},
                  {"small_component_faces", r.cleanup.small_component_faces},
                  {"vertices_before_decimation", r.cleanup.vertices_before_decimation},
                  {"output_vertices", r.cleanup.output_vertices},
                  {"output_faces", r.cleanup.output_faces}};
  j["vertices"] = r.vertices;
  j["faces"] = r.faces;
  // Vertices farther than cleanup.max_distance_mm from every fused point: Poisson's surface
  // spanning a gap of the stereo (reference.ply's vertex property `measured` = 0).
  j["filled_vertices"] = r.filled_vertices;
  j["filled_area_fraction"] = r.filled_area_fraction;
  j["frames"] = nlohmann::json::array();
  for (const TrackingFrameQuality& q : r.quality) {
    j["frames"].push_back({{"frame", q.frame},
                           {"synchronized_frame", r.first_frame + q.frame},
                           {"coverage", q.coverage},
                           {"mean_residual_px", q.mean_residual_px},
                           {"visible_fraction", q.visible_fraction},
                           {"smoothness_only_fraction", q.smoothness_only_fraction},
                           {"anchored_fraction", q.anchored_fraction},
                           {"reanchored_fraction", q.reanchored_fraction},
                           {"rejected_views", q.rejected_views},
                           {"outlier_fraction", q.outlier_fraction}});
  }
  j["seconds"] = {{"decode", r.decode_seconds},       {"rig_check", r.rig_check_seconds},
                  {"stereo", r.stereo_seconds},       {"fusion", r.fusion_seconds},
                  {"poisson", r.poisson_seconds},     {"cleanup", r.cleanup_seconds},
                  {"reference", r.ReferenceSeconds()}, {"tracking", r.tracking_seconds},
                  {"per_frame", r.SecondsPerTrackedFrame()}, {"total", r.total_seconds},
                  {"cpu", r.cpu_seconds}};
  return j;
}

}  // namespace

std::string ReconstructResult::ToText() const {
  std::ostringstream s;
  s << "range           synchronized frames " << first_frame << " to "
    << first_frame + frame_count - 1 << " (" << frame_count << " frames, " << cameras
    << " cameras)\n";
  if (rig_checked) {
    s << "rig check       " << rig_check.points3d << " points, median reprojection error "
      << FormatFixed(rig_check.median_reprojection_error_px, 3) << " px\n";
  }
  s << "stereo          depth " << FormatFixed(min_depth_mm, 0) << " to " << FormatFixed(max_depth_mm, 0)
    << " mm; valid pixels";
  for (int v : stereo_valid_pixels) s << " " << v;
  s << "\n";
  s << "reference mesh  " << fused_points << " fused points, Poisson " << poisson_vertices
    << " vertices, cleaned to " << vertices << " vertices / " << faces << " faces ("
    << filled_vertices << " filled, " << FormatFixed(100.0 * filled_area_fraction, 1)
    << " % of the area)\n";
  if (!quality.empty()) {
    double coverage = 0.0, residual = 0.0;
    for (const TrackingFrameQuality& q : quality) {
      coverage += q.coverage;
      residual += q.mean_residual_px;
    }
    s << "tracking        " << quality.size() << " frames, mean coverage "
      << FormatFixed(100.0 * coverage / quality.size(), 1) << " %, mean residual "
      << FormatFixed(residual / quality.size(), 3) << " px\n";
  }
  s << "time            reference " << FormatFixed(ReferenceSeconds(), 1) << " s (stereo "
    << FormatFixed(stereo_seconds, 1) << ", fusion " << FormatFixed(fusion_seconds, 1) << ", Poisson "
    << FormatFixed(poisson_seconds, 1) << ", rig check " << FormatFixed(rig_check_seconds, 1)
    << "), tracking " << FormatFixed(SecondsPerTrackedFrame(), 2) << " s/frame, total "
    << FormatFixed(total_seconds, 1) << " s wall, " << FormatFixed(cpu_seconds, 1) << " CPU-s\n";
  return s.str();
}

namespace {

// Copies every COLMAP log of a failed reconstruction from the staging folder into SESSION/logs/
// (a folder of its own, replaced at the next failure) and points the message's "full log: "
// there. Returns the message unchanged when nothing could be kept.
std::string KeepColmapLogs(const std::string& message, const std::string& staging,
                           const std::string& session) {
  try {
    std::vector<fs::path> logs;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(staging, ec), end; !ec && it != end;
         it.increment(ec)) {
      if (it->is_regular_file(ec) && it->path().extension() == ".log") logs.push_back(it->path());
    }
    if (logs.empty()) return message;
    std::sort(logs.begin(), logs.end());
    const std::string folder = (fs::path(session) / "logs").string();
    StagingFolder out(folder, OutputFolderOptions{"logs", false, {}, false, ""});
    std::string text = message;
    for (const fs::path& log : logs) {
      const std::string name = log.filename().string();
      std::ifstream in(log, std::ios::binary);
      std::stringstream content;
      content << in.rdbuf();
      WriteTextAtomically(out.File(name), content.str());
      const size_t at = text.find(log.string());
      if (at != std::string::npos) text.replace(at, log.string().size(), folder + "/" + name);
    }
    out.Commit();
    return text;
  } catch (const std::exception&) {
    return message;
  }
}

}  // namespace

ReconstructResult RunReconstructStage(const std::string& session_or_yaml,
                                      const ReconstructOptions& options) {
  const Stopwatch total;
  const double cpu_start = ProcessCpuSeconds(/*include_children=*/true);
  options.Check();
  ReconstructResult r;
  const SessionConfig session = LoadSessionConfig(session_or_yaml);
  r.session_folder = session.folder;
  r.output_folder = SessionPath(session.folder, SessionFolder::kReconstruct);
  r.cameras = session.camera_count();
  const OutputFolderOptions out_options{"reconstruct", false, {}, false, ""};
  CheckOutputFolder(r.output_folder, out_options);

  const std::string capture_dir = SessionPath(session.folder, SessionFolder::kCapture);
  const std::string rig_path = SessionPath(session.folder, SessionFile::kRig);
  const std::string sync_path = SessionPath(session.folder, SessionFile::kSync);
  if (!FileExists(rig_path) || !FileExists(sync_path)) {
    throw IoError(session.folder + ": no capture output (" +
                  (FileExists(rig_path) ? sync_path : rig_path) + " is missing): run `facecap " +
                  "capture " + session.folder + "` first");
  }
  const CameraRig rig = ReadRigYaml(rig_path);
  const SyncResult sync = ReadSyncJson(sync_path).face;
  if (static_cast<int>(rig.cameras.size()) != r.cameras ||
      static_cast<int>(sync.cameras.size()) != r.cameras) {
    throw InvalidInput(capture_dir + ": " + std::to_string(rig.cameras.size()) +
                       " cameras in rig.yaml and " + std::to_string(sync.cameras.size()) +
                       " in sync.json, but the session has " + std::to_string(r.cameras) +
                       ": run `facecap capture` again");
  }
  for (int c = 0; c < r.cameras; ++c) {
    const std::string& name = session.cameras[c].name;
    if (rig.cameras[c].name != name || sync.cameras[c].name != name) {
      throw InvalidInput(capture_dir + ": camera " + std::to_string(c) + " is " +
                         rig.cameras[c].name + " in rig.yaml and " + sync.cameras[c].name +
                         " in sync.json, but " + name + " in session.yaml: run `facecap capture` "
                         "again");
    }
  }

  r.first_frame = options.first_frame >= 0 ? options.first_frame : session.first_frame;
  r.frame_count = options.frame_count > 0
                      ? options.frame_count
                      : session.frame_count.value_or(sync.last - r.first_frame + 1);
  if (r.frame_count < 1) {
    throw InvalidInput(session.path + ": frames: first frame " + std::to_string(r.first_frame) +
                       " lies after the last common frame " + std::to_string(sync.last));
  }
  try {
    sync.CheckRange(r.first_frame, r.frame_count);
  } catch (const InvalidInput& e) {
    throw InvalidInput(session.path + ": frames: " + e.what());
  }
  if (options.overlay_camera >= r.cameras) {
    throw InvalidInput("reconstruct: overlay_camera " + std::to_string(options.overlay_camera) +
                       " is not a camera of the session (" + std::to_string(r.cameras) + ")");
  }
  LogInfo("reconstruct: " + std::to_string(r.cameras) + " cameras, synchronized frames " +
          std::to_string(r.first_frame) + " to " +
          std::to_string(r.first_frame + r.frame_count - 1));

  StagingFolder out(r.output_folder, out_options);
  try {
    SessionFrames frames(session, rig, sync, r.first_frame);

    // 1. The reference frame.
    Stopwatch step;
    std::vector<Image> reference_images;
    for (int c = 0; c < r.cameras; ++c) reference_images.push_back(frames.Frame(c, 0));
    r.decode_seconds = step.Seconds();

    // 2. The rig against the footage.
    StereoOptions stereo = options.stereo;
    const std::string workspace_root = out.File("colmap");
    if (options.check_rig) {
      step = Stopwatch();
      LogInfo("reconstruct: checking the rig against the reference frame with COLMAP");
      const ColmapWorkspace workspace = WriteColmapWorkspace(workspace_root, rig, reference_images);
      r.rig_check = CheckRigAgainstFootage(workspace, options.rig_check);
      r.rig_checked = true;
      r.rig_check_seconds = step.Seconds();
      double near_mm = 0.0, far_mm = 0.0;
      if (options.depth_range_from_sparse &&
          SparseDepthRange(rig, r.rig_check.triangulated, &near_mm, &far_mm)) {
        stereo.min_depth_mm = std::max(1.0, near_mm - options.depth_margin_mm);
        stereo.max_depth_mm = far_mm + options.depth_margin_mm;
      }
    }
    r.min_depth_mm = stereo.min_depth_mm;
    r.max_depth_mm = stereo.max_depth_mm;

    // 3. Dense geometry of the reference frame.
    step = Stopwatch();
    LogInfo("reconstruct: dense stereo, depth " + FormatFixed(stereo.min_depth_mm, 0) + " to " +
            FormatFixed(stereo.max_depth_mm, 0) + " mm");
    const StereoDepth depth = ComputeStereoDepth(rig, reference_images, stereo);
    std::vector<DenseView> views;
    for (int c = 0; c < r.cameras; ++c) {
      const CameraDepth& d = depth.cameras[c];
      r.stereo_valid_pixels.push_back(d.ValidCount());
      if (d.pair_count == 0 || d.ValidCount() == 0) continue;
      views.push_back(
          {d.camera, UndistortFootage(rig.cameras[c], reference_images[c]), d.depth_mm, d.normals});
    }
    r.stereo_seconds = step.Seconds();
    if (views.size() < 2) {
      throw InvalidInput("reconstruct: stereo found depth in " + std::to_string(views.size()) +
                         " camera(s) of the reference frame (need 2): do neighbouring cameras "
                         "overlap, and is the face within the depth range " +
                         FormatFixed(stereo.min_depth_mm, 0) + " to " +
                         FormatFixed(stereo.max_depth_mm, 0) + " mm?");
    }
    step = Stopwatch();
    const std::string dense_dir = workspace_root + "/dense";
    fs::create_directories(workspace_root);
    WriteDenseWorkspace(dense_dir, views, options.dense);
    const std::string fused_path = RunStereoFusion(dense_dir, options.fusion);
    const FusedPoints fused = ReadFusedPly(fused_path);
    r.fused_points = static_cast<int>(fused.positions_mm.rows());
    r.fusion_seconds = step.Seconds();

    step = Stopwatch();
    const std::string poisson_path = dense_dir + "/meshed-poisson.ply";
    RunPoissonMesher(fused_path, poisson_path, options.poisson);
    MeshReadOptions read;
    read.check = false;
    const Mesh poisson = ReadMesh(poisson_path, read);
    r.poisson_vertices = static_cast<int>(poisson.n_vertices());
    r.poisson_seconds = step.Seconds();

    step = Stopwatch();
    const Mesh reference =
        CleanupMesh(poisson, fused.positions_mm.cast<float>(), options.cleanup, &r.cleanup);
    r.vertices = static_cast<int>(reference.n_vertices());
    r.faces = static_cast<int>(reference.n_faces());
    // Which vertices stereo measured and which the cleanup's filling spans (written beside the
    // positions, so that nothing downstream mistakes a filled region for a measured one).
    VertexProperties measured_property;
    {
      std::vector<uint8_t> measured = MeasuredVertices(reference, fused.positions_mm.cast<float>(),
                                                       options.cleanup.max_distance_mm);
      const Eigen::VectorXd areas =
          VertexAreas(MeshTriangles(reference), MeshPositions(reference));
      double total_area = 0.0, filled_area = 0.0;
      for (size_t v = 0; v < measured.size(); ++v) {
        total_area += areas[v];
        if (!measured[v]) {
          ++r.filled_vertices;
          filled_area += areas[v];
        }
      }
      r.filled_area_fraction = total_area > 0.0 ? filled_area / total_area : 0.0;
      measured_property.AddUchar("measured", std::move(measured));
    }
    r.cleanup_seconds = step.Seconds();
    LogInfo("reconstruct: reference mesh: " + r.cleanup.Summary());

    // 4. Tracking.
    step = Stopwatch();
    std::vector<Image> last_images = reference_images;
    CallbackFrameSource source(std::vector<int>(r.cameras, r.frame_count),
                               [&](int camera, int frame) {
                                 if (frame == 0) return reference_images[camera];
                                 Image image = frames.Frame(camera, frame);
                                 if (frame == r.frame_count - 1) last_images[camera] = image;
                                 return image;
                               });
    TrackingResult tracked = TrackMesh(rig, source, reference, options.tracking);
    tracked.sequence.set_sample_rate(static_cast<float>(session.frames_per_second.value_or(30.0)));
    r.quality = tracked.quality;
    r.tracking_seconds = step.Seconds();

    // 5. Outputs.
    WriteMesh(out.File(FileName(SessionFile::kReference)), reference, measured_property);
    WriteMesh(out.File(FileName(SessionFile::kSequence)), tracked.sequence.FrameMesh(0),
              measured_property);
    WriteSequencePc2(out.File(FileName(SessionFile::kSequenceCache)), tracked.sequence,
                     r.first_frame);
    const int overlay_camera = options.overlay_camera >= 0 ? options.overlay_camera : r.cameras / 2;
    WritePng(out.File(FileName(SessionFile::kOverlay)),
             OverlayPicture(rig.cameras[overlay_camera], reference_images[overlay_camera],
                            last_images[overlay_camera], tracked.sequence, r.first_frame));
    r.total_seconds = total.Seconds();
    r.cpu_seconds = ProcessCpuSeconds(/*include_children=*/true) - cpu_start;
    WriteJsonWithTimings(out.File(FileName(SessionFile::kReconstructReport)),
                         ResultJson(r, session), 2);
    out.Commit();
  } catch (const ExternalToolError& e) {
    // The COLMAP logs live in the staging folder, which goes when the stage fails: keep them.
    throw ExternalToolError(KeepColmapLogs(e.what(), out.dir(), session.folder));
  }
  return r;
}

}  // namespace facecap
