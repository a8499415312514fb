#include "capture/capture_stage.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/video.h"
#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "core/log.h"
#include "core/output_folder.h"
#include "core/session_layout.h"

namespace facecap {

namespace fs = std::filesystem;

const OptionTable<CaptureOptions>& CaptureOptions::Describe() {
  using O = CaptureOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("calibration_stride", &O::calibration_stride, Between(1, 1000),
               "use every n-th synchronized frame of the calibration take")
          .Nest("sync", &O::sync, SyncOptions::Describe())
          .Nest("calibration", &O::calibration, CalibrationOptions::Describe());
  return table;
}

void CaptureOptions::Check() const {
  Describe().CheckRanges(*this, "capture");
  sync.Check();
  calibration.Check();
}

std::string CaptureResult::ToText() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  s << "session         " << session.folder << ": " << session.camera_count() << " cameras, "
    << videos.width << "x" << videos.height << ", " << videos.face_frames << " frames per video\n";
  s << "sync            " << ToString(sync.face.method) << ": zero frames";
  for (const CameraSync& c : sync.face.cameras) s << " " << c.name << "=" << c.zero_frame;
  s << "; common frames " << sync.face.first << " to " << sync.face.last << "\n";
  if (rig_given) {
    s << "rig             given: " << session.rig_path << "\n";
  } else if (calibration) {
    s << "calibration     RMS " << calibration->rms_px << " px over " << calibration->corners_used
      << " corners, " << calibration->board_poses << " board poses;";
    for (const CameraCalibrationReport& c : calibration->cameras) {
      s << " " << c.name << " " << c.rms_px << " px (" << c.views_used << " views)";
    }
    s << "\n";
  }
  s.precision(1);
  s << "time            " << seconds << " s\n";
  return s.str();
}

namespace {

SyncResult SyncTake(const SessionConfig& session, bool calibration, const SyncOptions& options) {
  const int n = session.camera_count();
  std::vector<std::string> names(n);
  std::vector<BrightnessProfile> profiles(n);
  tbb::parallel_for(0, n, [&](int c) {
    names[c] = session.cameras[c].name;
    const SessionCamera& camera = session.cameras[c];
    profiles[c] = ReadBrightnessProfile(calibration ? camera.calibration_video : camera.video,
                                        options.sample_step);
  });
  try {
    return Synchronize(session.sync, names, profiles, options);
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string(calibration ? "calibration take: " : "face take: ") + e.what());
  }
}

// Detected corners of every camera over the synchronized frames [first, last] of the calibration
// take (every stride-th), streamed from the videos.
std::vector<CameraDetections> DetectInTake(const SessionConfig& session, const SyncResult& sync,
                                           const CharucoBoard& board, int stride,
                                           std::vector<Image>* best_view) {
  const int n = session.camera_count();
  std::vector<CameraDetections> detections(n);
  best_view->assign(n, Image());
  const int frames = (sync.last - sync.first) / stride + 1;
  Progress progress("capture: detecting the board", static_cast<int64_t>(n) * frames);
  tbb::parallel_for(0, n, [&](int c) {
    VideoReader reader(session.cameras[c].calibration_video);
    CameraDetections& d = detections[c];
    d.name = session.cameras[c].name;
    d.width = reader.info().width;
    d.height = reader.info().height;
    size_t most = 0;
    Image frame;
    for (int i = 0; i < frames; ++i) {
      reader.SkipTo(sync.VideoFrame(c, sync.first + i * stride));
      if (!reader.Read(&frame)) {
        throw IoError("camera " + d.name + ": calibration video ends early");
      }
      d.frames.push_back(DetectCharuco(frame, board));
      if (d.frames.back().size() > most) {
        most = d.frames.back().size();
        (*best_view)[c] = frame;
      }
      progress.Advance();
    }
  });
  return detections;
}

nlohmann::json ReportJson(const CalibrationReport& r) {
  nlohmann::json j;
  j["rms_px"] = r.rms_px;
  j["board_poses"] = r.board_poses;
  j["corners_used"] = r.corners_used;
  j["iterations"] = r.iterations;
  j["cameras"] = nlohmann::json::array();
  for (const CameraCalibrationReport& c : r.cameras) {
    j["cameras"].push_back({{"name", c.name},
                            {"frames", c.frames},
                            {"frames_with_board", c.frames_with_board},
                            {"views_used", c.views_used},
                            {"corners_used", c.corners_used},
                            {"corners_rejected", c.corners_rejected},
                            {"rms_px", c.rms_px},
                            {"max_error_px", c.max_error_px},
                            {"initial_rms_px", c.initial_rms_px}});
  }
  return j;
}

// Per camera, its view with most corners: detected corners (green rings) and the calibrated
// reprojections (red dots); the residuals are too small to see, so each is also drawn 50 times
// enlarged as a line from the detection.
Image CalibrationPicture(const std::vector<Image>& views, const std::vector<CameraDetections>& d,
                         const RigCalibration& calibration, const CharucoBoard& board) {
  const int n = static_cast<int>(views.size());
  const int columns = std::min(n, 4), rows = (n + columns - 1) / columns;
  const int w = views[0].width, h = views[0].height, gap = 4;
  Image mosaic(columns * w + (columns - 1) * gap, rows * h + (rows - 1) * gap, {255, 255, 255});
  for (int c = 0; c < n; ++c) {
    const int x0 = (c % columns) * (w + gap), y0 = (c / columns) * (h + gap);
    Image tile = views[c];
    // Which frame is it: the one with most corners.
    int best = 0;
    for (size_t f = 0; f < d[c].frames.size(); ++f) {
      if (d[c].frames[f].size() > d[c].frames[best].size()) best = static_cast<int>(f);
    }
    const BoardPose* pose = nullptr;
    for (const BoardPose& p : calibration.board_poses) {
      if (p.frame == best) pose = &p;
    }
    const Camera& camera = calibration.rig.cameras[c];
    for (const CharucoCorner& corner : d[c].frames[best]) {
      // core/image.h puts pixel centres at +0.5.
      const double x = corner.pixel.x() + 0.5, y = corner.pixel.y() + 0.5;
      FillDisc(tile, x, y, 4.0, {60, 220, 60}, {0, 90, 0}, 1.0);
      if (pose) {
        const Eigen::Vector2d p =
            camera.Project(pose->world_from_board.Apply(board.corners_in_board()[corner.id]));
        DrawLine(tile, x, y, x + 50 * (p.x() + 0.5 - x), y + 50 * (p.y() + 0.5 - y),
                 {230, 40, 40}, 1.5);
        FillDisc(tile, p.x() + 0.5, p.y() + 0.5, 1.5, {230, 40, 40}, {230, 40, 40}, 0.0);
      }
    }
    std::ostringstream title;
    title.setf(std::ios::fixed);
    title.precision(3);
    title << camera.name << "  RMS " << calibration.report.cameras[c].rms_px
          << " px  (residuals x50)";
    FillRect(tile, 0, 0, w, 22, {0, 0, 0});
    DrawText(tile, 6, 4, title.str(), {255, 255, 255}, 2);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) mosaic.Set(x0 + x, y0 + y, tile.At(x, y));
    }
  }
  return mosaic;
}

void WriteJsonFile(const std::string& path, const nlohmann::json& j) {
  WriteTextAtomically(path, j.dump(2) + "\n");
}

}  // namespace

CaptureResult RunCaptureStage(const std::string& session_or_yaml, const CaptureOptions& options) {
  const Stopwatch watch;
  options.Check();
  CaptureResult r;
  r.session = LoadSessionConfig(session_or_yaml);
  const std::string out_folder = SessionPath(r.session.folder, SessionFolder::kCapture);
  const OutputFolderOptions out_options{"capture", false, {}, false, ""};
  CheckOutputFolder(out_folder, out_options);
  r.videos = ValidateSessionVideos(r.session);
  LogInfo("capture: " + std::to_string(r.session.camera_count()) + " cameras, " +
          std::to_string(r.videos.width) + "x" + std::to_string(r.videos.height) + ", " +
          std::to_string(r.videos.face_frames) + " frames per video");

  r.sync.face = SyncTake(r.session, false, options.sync);
  const int count = r.session.frame_count.value_or(r.sync.face.last - r.session.first_frame + 1);
  try {
    r.sync.face.CheckRange(r.session.first_frame, count);
  } catch (const InvalidInput& e) {
    throw InvalidInput(r.session.path + ": frames: " + e.what());
  }

  std::optional<RigCalibration> calibration;
  std::vector<CameraDetections> detections;
  std::vector<Image> views;
  std::optional<CharucoBoard> board;
  if (!r.session.rig_path.empty()) {
    r.rig = ReadRigYaml(r.session.rig_path);
    r.rig_given = true;
    if (r.rig.cameras.size() != r.session.cameras.size()) {
      throw InvalidInput(r.session.rig_path + " has " + std::to_string(r.rig.cameras.size()) +
                         " cameras, the session " + std::to_string(r.session.camera_count()));
    }
    for (int c = 0; c < r.session.camera_count(); ++c) {
      const Camera& camera = r.rig.cameras[c];
      if (camera.name != r.session.cameras[c].name) {
        throw InvalidInput(r.session.rig_path + ": camera " + std::to_string(c) + " is " +
                           camera.name + ", the session's is " + r.session.cameras[c].name +
                           " (list the cameras in the same order)");
      }
      if (camera.width != r.videos.width || camera.height != r.videos.height) {
        throw InvalidInput("camera " + camera.name + ": the rig says " +
                           std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                           ", the video is " + std::to_string(r.videos.width) + "x" +
                           std::to_string(r.videos.height));
      }
    }
  } else {
    r.sync.calibration = SyncTake(r.session, true, options.sync);
    CalibrationOptions calibration_options = options.calibration;
    calibration_options.board = *r.session.board;
    board.emplace(calibration_options.board);
    detections =
        DetectInTake(r.session, *r.sync.calibration, *board, options.calibration_stride, &views);
    calibration = CalibrateRigFromDetections(detections, calibration_options);
    r.rig = calibration->rig;
    for (size_t c = 0; c < r.rig.cameras.size(); ++c) {
      r.rig.cameras[c].reprojection_rms_px = calibration->report.cameras[c].rms_px;
    }
    r.calibration = calibration->report;
  }

  // Publish: everything into a temporary folder, renamed over SESSION/capture when complete.
  StagingFolder out(out_folder, out_options);
  WriteRigYaml(out.File(FileName(SessionFile::kRig)), r.rig);
  WriteSyncJson(out.File(FileName(SessionFile::kSync)), r.sync);
  if (calibration) {
    nlohmann::json j = ReportJson(calibration->report);
    j["world_frame"] = options.calibration.world_board_frame < 0
                           ? std::string("camera 0")
                           : "the board in calibration frame " +
                                 std::to_string(options.calibration.world_board_frame);
    j["calibration_stride"] = options.calibration_stride;
    WriteJsonFile(out.File(FileName(SessionFile::kCalibration)), j);
    WritePng(out.File(FileName(SessionFile::kCalibrationPicture)),
             CalibrationPicture(views, detections, *calibration, *board));
  }
  out.Commit();
  r.seconds = watch.Seconds();
  return r;
}

}  // namespace facecap
