// SESSION/report/: one static page a person reads, offline (no script or style from elsewhere),
// from what the stages wrote into the session:
//   index.html        the run's stages (when each finished, how long it took), the rig, one frame
//                     per camera, and per stage its picture and its figures as tables
//   rig.png           the camera layout seen from above (capture/rig.yaml, else the true rig)
//   cameras.png       one synchronized frame of every camera, side by side (from the videos)
//   tracking.png      per tracked frame: coverage, visible fraction, mean residual
//                     (reconstruct/reconstruct.json)
//   drift.png         per tracked frame: geometry and drift RMS against the ground truth
//                     (evaluation/reconstruct/evaluation.json)
//   calibration.png, overlay.png, geometry_error.png, landmarks.png, selection.png,
//   error_vs_n.png    the stages' own pictures, copied
// and the figures of animate/animate.json, evaluation/animate/evaluation.json (the table per
// strategy and N, the goals, the findings) and the files of export/ with their sizes.
//   render_reference.png, render_frame_NNNN.png
//                     the reference mesh and tracked frames, with ground-truth error colours
//                     when the evaluation ran (report/report_renders.h)
//   retarget.png      the source and the retargeted face side by side at the source's peak mouth
//                     opening, with retarget/retarget.json's figures (report/retarget_report.h)
//   stage_seconds.png, calibration_rms.png, landmark_errors.png
//                     bar charts of the stages' wall times, the calibration RMS per camera and
//                     the landmark errors against the truth (the tables beside them)
// Missing inputs leave their part out (with a line saying which stage writes it), never a broken
// image. The page carries a tiny load handler that writes the number of images and of images that
// failed to load (naturalWidth 0) into <body data-images data-broken-images>, so that a headless
// browser's --dump-dom shows whether the page is whole.
#pragma once

#include <string>
#include <vector>

namespace facecap {

// Changes when the page's content changes (part of the report stage's fingerprint).
inline constexpr const char* kReportVersion = "facecap report 2";

struct ReportSummary {
  std::string index_html;  // SESSION/report/index.html
  int images = 0;          // <img> elements on the page
  int tables = 0;
};

// The files the report reads (for the report stage's fingerprint).
std::vector<std::string> ReportInputs(const std::string& session_folder);

// Writes SESSION/report/ as a whole (a temporary folder renamed when complete). Throws IoError
// when the session folder does not exist or the report cannot be written.
ReportSummary WriteSessionReport(const std::string& session_folder);

}  // namespace facecap
