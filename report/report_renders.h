// The report's renders of the reconstruction (report/report.h), CPU only (core/render.h):
//
//   render_reference.png       the reference mesh (reconstruct/reference.ply)
//   render_frame_NNNN.png      tracked frames of reconstruct/sequence.ply + .pc2 (NNNN = the
//                              synchronized frame): the first, the one of largest motion and the
//                              last (reconstruct/evaluate_reconstruct.h ShowcaseFrames)
//
// Each picture is kRenderSize x kRenderSize pixels of mesh under a two-line title (what it is and,
// with ground truth, its RMS / p95 / max error in mm) and, with ground truth, a colour bar in mm:
// kRenderSize x (kRenderSize + 48) without ground truth, kRenderSize x (kRenderSize + 48 + 64)
// with it. Every render looks along the rig's mean optical axis (capture/rig.yaml; image up = the
// cameras' mean up; without a rig from +z) and all share one framing (the bounding box of every
// mesh shown), so that the frames compare at a glance.
//
// With ground truth, i.e. when evaluation/reconstruct/vertex_errors.json exists and its vertex
// counts match the meshes: each vertex coloured by its signed distance to the true surface of its
// frame, as the evaluation measured it (blue = inside, white = 0, red = outside, saturated at the
// file's colour_limit_mm, geometry_error.png's scale), and the frames are the ones the evaluation
// chose. Otherwise plain grey shading, and the frames are chosen here the same way.
#pragma once

#include <string>
#include <vector>

#include "core/image.h"

namespace facecap {

inline constexpr int kRenderSize = 560;

struct ReportPicture {
  std::string file;  // name inside report/
  std::string caption;
  Image image;
};

// The pictures above, in order (reference first), for what the session holds. Missing inputs
// leave their picture out; `note` receives one sentence about what was left out or why the
// colours are missing ("" when everything is there). Throws only IoError / InvalidInput for
// files that exist and cannot be read.
std::vector<ReportPicture> ReconstructionRenders(const std::string& session_folder,
                                                 std::string* note);

// A horizontal bar chart (one bar per label, value printed at its end), for the report's small
// tables of figures (stage seconds, calibration RMS per camera, landmark errors). `limit`, when
// positive, draws a dashed goal line there. Throws InvalidInput when labels and values differ in
// length or there are none.
Image BarChart(const std::string& title, const std::vector<std::string>& labels,
               const std::vector<double>& values, const std::string& unit, double limit = 0.0);

}  // namespace facecap
