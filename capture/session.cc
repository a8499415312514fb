#include "capture/session.h"

#include <filesystem>
#include <set>

#include "capture/video.h"
#include "core/error.h"
#include "core/session_layout.h"
#include "core/yaml_config.h"

namespace facecap {

namespace fs = std::filesystem;

std::string ToString(SyncMethod method) {
  switch (method) {
    case SyncMethod::kFlash:
      return "flash";
    case SyncMethod::kBrightness:
      return "brightness";
    case SyncMethod::kNone:
      return "none";
  }
  return "?";
}

SessionConfig LoadSessionConfig(const std::string& session_or_yaml) {
  std::error_code ec;
  fs::path yaml = fs::absolute(session_or_yaml).lexically_normal();
  if (fs::is_directory(yaml, ec)) yaml /= RelativePath(SessionFile::kSessionYaml);
  if (!fs::is_regular_file(yaml, ec)) {
    throw IoError("session config " + yaml.string() + " does not exist");
  }
  const YamlConfig c(yaml.string());
  const YAML::Node& root = c.root();
  SessionConfig s;
  s.path = yaml.string();
  s.folder = yaml.parent_path().string();
  auto resolve = [&](const std::string& p) {
    return fs::path(p).is_absolute() ? p : (yaml.parent_path() / p).lexically_normal().string();
  };
  if (root.IsNull()) throw InvalidInput(s.path + ": the session config is empty");
  // The stage sections (capture:, reconstruct:, ...) are the stages' options, read and checked by
  // `facecap run` (pipeline/run_config.h).
  c.CheckKeys(root, "", {"session", "cameras", "calibration", "sync", "frames", "ground_truth",
                         "capture", "reconstruct", "landmarks", "select", "evaluate", "animate",
                         "evaluate_animate", "export", "retarget"});

  s.name = yaml.parent_path().filename().string();
  if (const YAML::Node n = root["session"]) {
    c.CheckKeys(n, "session", {"name", "length_unit", "frames_per_second"});
    c.Get(n, "session", "name", &s.name);
    std::string unit = "mm";
    c.Get(n, "session", "length_unit", &unit);
    if (unit != "mm") c.Fail(n["length_unit"], "session.length_unit", "must be mm, got " + unit);
    double fps = 0;
    if (c.Get(n, "session", "frames_per_second", &fps)) {
      if (!(fps > 0 && fps <= 1000)) {
        c.Fail(n["frames_per_second"], "session.frames_per_second", "must be in (0, 1000]");
      }
      s.frames_per_second = fps;
    }
  }

  // Calibration first: whether calibration videos are required depends on it.
  const YAML::Node calibration = root["calibration"];
  if (!calibration) c.Fail(root, "calibration", "is required (a board or a rig)");
  c.CheckKeys(calibration, "calibration", {"board", "rig"});
  if (calibration["board"] && calibration["rig"]) {
    c.Fail(calibration, "calibration", "give either board or rig, not both");
  }
  if (const YAML::Node b = calibration["board"]) {
    c.CheckKeys(b, "calibration.board",
                {"type", "squares_x", "squares_y", "square_mm", "marker_mm", "dictionary"});
    std::string type = "charuco";
    c.Get(b, "calibration.board", "type", &type);
    if (type != "charuco") {
      c.Fail(b["type"], "calibration.board.type", "only charuco boards are supported, got " + type);
    }
    CharucoBoardOptions board;
    c.Require(b, "calibration.board", "squares_x", &board.squares_x);
    c.Require(b, "calibration.board", "squares_y", &board.squares_y);
    c.Require(b, "calibration.board", "square_mm", &board.square_mm);
    c.Require(b, "calibration.board", "marker_mm", &board.marker_mm);
    c.Require(b, "calibration.board", "dictionary", &board.dictionary);
    try {
      board.Check();
    } catch (const InvalidInput& e) {
      c.Fail(b, "calibration.board", e.what());
    }
    s.board = board;
  } else if (calibration["rig"]) {
    std::string rig;
    c.Get(calibration, "calibration", "rig", &rig);
    s.rig_path = resolve(rig);
  } else {
    c.Fail(calibration, "calibration", "give a board (to calibrate from video) or a rig");
  }

  const YAML::Node cameras = root["cameras"];
  if (!cameras) c.Fail(root, "cameras", "is required");
  if (!cameras.IsSequence()) c.Fail(cameras, "cameras", "expected a list of cameras");
  std::set<std::string> names;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const YAML::Node cam = cameras[i];
    const std::string where = "cameras[" + std::to_string(i) + "]";
    c.CheckKeys(cam, where, {"name", "video", "calibration_video"});
    SessionCamera camera;
    c.Require(cam, where, "name", &camera.name);
    if (camera.name.empty()) c.Fail(cam["name"], where + ".name", "must not be empty");
    if (!names.insert(camera.name).second) {
      c.Fail(cam["name"], where + ".name", "camera " + camera.name + " is listed twice");
    }
    c.Require(cam, where, "video", &camera.video);
    camera.video = resolve(camera.video);
    if (c.Get(cam, where, "calibration_video", &camera.calibration_video)) {
      camera.calibration_video = resolve(camera.calibration_video);
    }
    if (s.board && camera.calibration_video.empty()) {
      c.Fail(cam, where + ".calibration_video",
             "is required for camera " + camera.name + " (calibration from a board)");
    }
    if (!s.board) camera.calibration_video.clear();  // a given rig: not used
    s.cameras.push_back(camera);
  }
  if (s.cameras.size() < 2) c.Fail(cameras, "cameras", "at least two cameras are needed");

  if (const YAML::Node n = root["sync"]) {
    c.CheckKeys(n, "sync", {"method"});
    std::string method = "flash";
    c.Get(n, "sync", "method", &method);
    if (method == "flash") s.sync = SyncMethod::kFlash;
    else if (method == "brightness") s.sync = SyncMethod::kBrightness;
    else if (method == "none") s.sync = SyncMethod::kNone;
    else c.Fail(n["method"], "sync.method", "must be flash, brightness or none, got " + method);
  }
  if (const YAML::Node n = root["frames"]) {
    c.CheckKeys(n, "frames", {"first", "count"});
    c.Get(n, "frames", "first", &s.first_frame);
    int count = 0;
    if (c.Get(n, "frames", "count", &count)) {
      if (count < 1) c.Fail(n["count"], "frames.count", "must be at least 1");
      s.frame_count = count;
    }
  }
  if (root["ground_truth"]) {
    std::string truth;
    c.Get(root, "", "ground_truth", &truth);
    s.ground_truth = resolve(truth);
  }
  return s;
}

namespace {

struct TakeFigures {
  int width = 0, height = 0, frames = 0;
  double fps = 0;
};

TakeFigures CheckTake(const SessionConfig& session, bool calibration) {
  TakeFigures t;
  const SessionCamera* first = nullptr;
  for (const SessionCamera& camera : session.cameras) {
    const std::string& path = calibration ? camera.calibration_video : camera.video;
    const char* what = calibration ? "calibration video" : "video";
    VideoInfo info;
    try {
      info = ProbeVideo(path);
    } catch (const Error& e) {
      throw IoError("camera " + camera.name + ": " + e.what());
    }
    if (!first) {
      first = &camera;
      t = {info.width, info.height, info.frame_count, info.frames_per_second};
      continue;
    }
    if (info.width != t.width || info.height != t.height) {
      throw InvalidInput("camera " + camera.name + ": " + what + " " + path + " is " +
                         std::to_string(info.width) + "x" + std::to_string(info.height) +
                         ", camera " + first->name + "'s is " + std::to_string(t.width) + "x" +
                         std::to_string(t.height) + " (every camera must have one size)");
    }
    if (info.frame_count != t.frames) {
      throw InvalidInput("camera " + camera.name + ": " + what + " " + path + " has " +
                         std::to_string(info.frame_count) + " frames, camera " + first->name +
                         "'s has " + std::to_string(t.frames) +
                         " (the cameras of a take must record the same number of frames)");
    }
  }
  return t;
}

}  // namespace

SessionVideos ValidateSessionVideos(const SessionConfig& session) {
  SessionVideos v;
  const TakeFigures face = CheckTake(session, false);
  v.width = face.width;
  v.height = face.height;
  v.face_frames = face.frames;
  v.frames_per_second = session.frames_per_second.value_or(face.fps);
  if (session.board) {
    const TakeFigures calibration = CheckTake(session, true);
    if (calibration.width != face.width || calibration.height != face.height) {
      throw InvalidInput("camera " + session.cameras[0].name + ": the calibration video is " +
                         std::to_string(calibration.width) + "x" +
                         std::to_string(calibration.height) + ", the face video " +
                         std::to_string(face.width) + "x" + std::to_string(face.height) +
                         " (calibrate with the capture's resolution)");
    }
    v.calibration_frames = calibration.frames;
  }
  return v;
}

}  // namespace facecap
