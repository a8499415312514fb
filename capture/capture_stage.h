// The capture stage (`facecap capture SESSION`): from a session's config and videos to a
// synchronized, calibrated rig. Reads SESSION/session.yaml (capture/session.h), checks every
// video before any work, synchronizes both takes (capture/sync.h), detects the ChArUco board in
// the calibration take and calibrates the rig (capture/calibration.h) — or takes the given
// rig.yaml as it is — and writes
//   SESSION/capture/rig.yaml           the cameras, with each one's reprojection RMS
//   SESSION/capture/sync.json          per take: each camera's zero frame, the common range
//   SESSION/capture/calibration.json   the calibration report (views, corners, RMS per camera)
//   SESSION/capture/calibration.png    per camera, the view with most corners: detected corners
//                                      and the calibrated rig's reprojections
// into SESSION/capture only when everything succeeded (written beside it, then renamed).
// World frame: camera 0's (CalibrationOptions::world_board_frame = -1), or the given rig's.
#pragma once

#include <optional>
#include <string>

#include "capture/calibration.h"
#include "capture/session.h"
#include "capture/sync.h"
#include "core/option_table.h"

namespace facecap {

struct CaptureOptions {
  SyncOptions sync;
  // The board comes from session.yaml; the rest of the calibration options from here.
  CalibrationOptions calibration;
  // Use every calibration_stride-th synchronized frame of the calibration take.
  int calibration_stride = 1;

  // Throws InvalidInput naming the field.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<CaptureOptions>& Describe();
};

struct CaptureResult {
  SessionConfig session;
  SessionVideos videos;
  SessionSync sync;
  CameraRig rig;
  bool rig_given = false;
  std::optional<CalibrationReport> calibration;
  double seconds = 0;

  std::string ToText() const;
};

// Throws IoError / InvalidInput (a missing or undecodable video, sizes or frame counts that
// differ, no flash, frames outside the common range, a board never seen by a camera, a
// calibration above max_rms_px: one line naming the camera and the figure); nothing is written
// then.
CaptureResult RunCaptureStage(const std::string& session_or_yaml, const CaptureOptions& options = {});

}  // namespace facecap
