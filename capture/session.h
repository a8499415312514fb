// A capture session's config (SESSION/session.yaml), as `facecap synth` writes it and as users
// write it for their own footage (configs/session_example.yaml):
//
//   session:
//     name: take_1                    optional, default: the folder's name
//     length_unit: mm                 the only accepted value
//     frames_per_second: 30           optional, default: the videos' rate
//   cameras:                          one entry per camera, in rig order (at least 2)
//     - name: cam00                   unique
//       video: videos/cam00.avi       the face take; relative paths are relative to the folder
//       calibration_video: videos/calibration/cam00.avi   needed unless calibration.rig is set
//   calibration:                      exactly one of:
//     board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 30, marker_mm: 22,
//             dictionary: DICT_5X5_100}
//     rig: path/to/rig.yaml           a calibrated rig (capture/camera_rig.h format), used as is
//   sync:
//     method: flash                   flash | brightness | none
//   frames:                           on the synchronized timeline (the flash is frame 0;
//     first: 4                        with method none, video frame 0)
//     count: 60                       optional, default: to the end of the common range
//   ground_truth: ground_truth        optional: a folder with the synthetic rig's truth
//
// The stages' own sections (capture:, reconstruct:, landmarks:, select:, evaluate:, animate:,
// evaluate_animate:, export:) are accepted here and read by `facecap run` (pipeline/run_config.h);
// any other top-level key is refused with its line.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "capture/charuco_board.h"

namespace facecap {

enum class SyncMethod { kFlash, kBrightness, kNone };
std::string ToString(SyncMethod method);

struct SessionCamera {
  std::string name;
  std::string video;              // absolute path
  std::string calibration_video;  // absolute path; empty when calibration.rig is given
};

struct SessionConfig {
  std::string folder;  // the session folder (absolute)
  std::string path;    // session.yaml (absolute)
  std::string name;
  std::optional<double> frames_per_second;
  std::vector<SessionCamera> cameras;
  // Calibration: a board to calibrate from the calibration videos, or a given rig.yaml.
  std::optional<CharucoBoardOptions> board;
  std::string rig_path;  // absolute; empty when calibrating
  SyncMethod sync = SyncMethod::kFlash;
  int first_frame = 0;
  std::optional<int> frame_count;
  std::string ground_truth;  // absolute; empty when absent

  int camera_count() const { return static_cast<int>(cameras.size()); }
};

// Reads SESSION/session.yaml, or the given .yaml file (its folder is the session folder).
// Throws IoError when it cannot be read and InvalidInput naming the file, the key and its line for
// an unknown key, a wrong type, a missing required key, duplicate camera names, fewer than two
// cameras, both or neither of calibration.board and calibration.rig, or a calibration video
// missing while a board is given. Does not open the videos (see ValidateSessionVideos).
SessionConfig LoadSessionConfig(const std::string& session_or_yaml);

// Checks every video before any work: that it exists and decodes, that all face videos have one
// size and one frame count (likewise the calibration videos), and that there are frames. Throws
// IoError / InvalidInput with one line naming the camera, the file and the figures.
struct SessionVideos {
  int width = 0, height = 0;
  int face_frames = 0;         // frames of every face video
  int calibration_frames = 0;  // frames of every calibration video (0 without)
  double frames_per_second = 0;
};
SessionVideos ValidateSessionVideos(const SessionConfig& session);

}  // namespace facecap
