// The small synthetic session the end-to-end tests of `facecap run` share: 4 cameras at
// 640x480, an 8 k vertex face, a 6-frame jaw drop and lip-corner pull, no held-out take, and the
// stage options that keep the whole chain to tens of seconds. Header-only: include it in tests
// that link facecap_capture.
#pragma once

#include <fstream>
#include <string>

#include "synth/synth_session.h"

namespace facecap::testing {

// Without a calibration take (session.yaml gives the true rig); set calibration_frames for one.
inline SynthOptions SmallSessionOptions() {
  SynthOptions o;
  o.vertices = 8000;
  o.texture_size = 1024;
  o.supersample = 1;
  o.frames = 6;
  o.timeline_yaml =
      "frames: 6\n"
      "keyframes:\n"
      "  - {frame: 0, field: jaw_drop, weight: 0}\n"
      "  - {frame: 5, field: jaw_drop, weight: 0.3}\n"
      "  - {frame: 0, field: lip_corner_puller_left, weight: 0}\n"
      "  - {frame: 5, field: lip_corner_puller_left, weight: 0.5}\n";
  o.heldout_frames = 0;
  o.calibration_frames = 0;
  o.lead_in_frames = 5;
  o.flash_frame = 3;
  o.max_offset_frames = 2;
  o.seed = 5;
  return o;
}

// The smallest session a stage runs on: 2 cameras at 160x120, a 1000-vertex face, `frames`
// frames of `timeline_yaml` (synth/timelines: "builtin: none\n" holds the neutral face),
// `heldout_frames` held-out frames, no calibration take (session.yaml gives the true rig).
inline SynthOptions TinySessionOptions(int frames, const std::string& timeline_yaml,
                                       int heldout_frames = 0) {
  SynthOptions o;
  o.vertices = 1000;
  o.texture_size = 256;
  o.rig.camera_count = 2;
  o.rig.width = 160;
  o.rig.height = 120;
  o.supersample = 1;
  o.frames = frames;
  o.timeline_yaml = timeline_yaml;
  o.heldout_frames = heldout_frames;
  o.calibration_frames = 0;
  o.lead_in_frames = 4;
  o.flash_frame = 2;
  o.max_offset_frames = 1;
  return o;
}

// Appends the small stage options to SESSION/session.yaml; `check_rig` keeps reconstruct's
// COLMAP rig check (off: a few seconds less).
inline void AppendSmallStageOptions(const std::string& session, bool check_rig) {
  std::ofstream(session + "/session.yaml", std::ios::app)
      << "reconstruct:\n"
      << (check_rig ? "" : "  check_rig: false\n")
      << "  cleanup: {target_vertices: 6000}\n"
         "  tracking: {flow_preset: medium}\n"
         "landmarks:\n"
         "  frames: 3\n"
         "  mesh_only_check: false\n"
         "animate:\n"
         "  k: 1\n"  // 3k + 1 = 4 of the 6 frames
         "select:\n"
         "  selection: {num_points: 60}\n";
}

}  // namespace facecap::testing
