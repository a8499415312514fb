// Synchronizing the cameras of a take: each camera started recording at its own time; find, per
// camera, the video frame that shows synchronized frame 0, from a flash (a frame much brighter
// than the rest, seen by every camera) or, without one, from the cross-correlation of the
// frame-to-frame brightness changes. Whole frames only: cameras genlocked or free-running at one
// rate, as the synthetic rig's are (sub-frame offsets are not modelled). The brightness method
// needs changes that every camera sees alike (lights, a face filling the view): on the synthetic
// face take it agrees with the flash; on a short calibration take, where each camera sees a white
// board turn to the light differently, it found a wrong lag. Record a flash.
//
// capture/sync.json, one entry per take ("face", and "calibration" when there is one):
//   {"face": {"method": "flash", "first": -4, "last": 63,   the common synchronized range
//             "cameras": [{"name": "cam00",                  (inclusive)
//                          "zero_frame": 4,                  video frame of synchronized frame 0
//                          "frames": 68,                     frames of the video
//                          "score": 1.52}, ...]},            flash: its brightness / its neighbours';
//    "calibration": {...}}                                   brightness: the correlation
// Video frame of synchronized frame t in camera c: t + zero_frame(c).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "capture/session.h"
#include "core/option_table.h"

namespace facecap {

struct SyncOptions {
  // A flash is a frame at least this many times as bright (mean grey) as the brighter of its two
  // neighbours (the synthetic flash, 3x the exposure, gives 1.4-1.6 through the sRGB tone curve)
  double min_flash_ratio = 1.15;
  // ... standing out at least this many times as much (ratio - 1) as any other frame (its
  // neighbours excepted), so that flicker or a second flash is not taken for it.
  double min_flash_dominance = 2.0;
  // Brightness method: lags searched, +-frames.
  int max_offset_frames = 30;
  // Brightness method: the lowest normalised correlation accepted.
  double min_correlation = 0.5;
  // Brightness is sampled on every step-th pixel of every step-th row.
  int sample_step = 4;

  // Throws InvalidInput naming the field.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SyncOptions>& Describe();
};

struct CameraSync {
  std::string name;
  int zero_frame = 0;
  int frames = 0;
  double score = 0;
};

struct SyncResult {
  SyncMethod method = SyncMethod::kNone;
  std::vector<CameraSync> cameras;
  // The synchronized frames every camera recorded (inclusive).
  int first = 0;
  int last = -1;

  int VideoFrame(int camera, int t) const { return t + cameras[camera].zero_frame; }
  // Throws InvalidInput unless [first_frame, first_frame + count) lies in [first, last], naming
  // the camera that lacks a frame and what it has.
  void CheckRange(int first_frame, int count) const;
};

// The brightness of every frame of a video: the mean and the median grey level (0-255) of the
// sampled pixels. A flash lifts every pixel, so it lifts the median; a bright object moving
// through part of the view (a white calibration board) changes the mean but hardly the median:
// flashes are found in the median, brightness is correlated in the mean.
struct BrightnessProfile {
  std::vector<double> mean;
  std::vector<double> median;
};
// Throws as VideoReader.
BrightnessProfile ReadBrightnessProfile(const std::string& video, int sample_step = 4);

// From per-camera brightness profiles. Flash: throws InvalidInput naming the camera whose video
// shows no flash (with its brightest frame's ratio) or a flash in its first frame (nothing to
// compare with). Brightness: camera 0 is the reference (zero_frame 0); throws when a camera's best
// correlation is below min_correlation. None: zero_frame 0 everywhere.
SyncResult Synchronize(SyncMethod method, const std::vector<std::string>& names,
                       const std::vector<BrightnessProfile>& brightness,
                       const SyncOptions& options = {});

struct SessionSync {
  SyncResult face;
  std::optional<SyncResult> calibration;
};
// Writes atomically; throws IoError.
void WriteSyncJson(const std::string& path, const SessionSync& sync);
// Throws IoError / InvalidInput naming the file and the entry.
SessionSync ReadSyncJson(const std::string& path);

}  // namespace facecap
