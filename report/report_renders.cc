#include "report/report_renders.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "capture/camera_rig.h"
#include "core/error.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/render.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "reconstruct/evaluate_reconstruct.h"

namespace facecap {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const Rgb kWhite{255, 255, 255}, kInk{40, 40, 40}, kPlain{200, 200, 200};
const int kTitleHeight = 48, kBarHeight = 64;

bool IsFile(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// One mesh to show.
struct Shown {
  std::string file, caption, title, figures;
  Triangles triangles;
  PositionsD positions;
  std::vector<double> errors;  // per vertex, mm; empty = plain shading
};

// The rig's mean optical axis and image up (capture/rig.yaml); from +z without it.
void RigView(const std::string& session, RenderOptions* o) {
  const std::string path = SessionPath(session, SessionFile::kRig);
  if (!IsFile(path)) return;
  try {
    const CameraRig rig = ReadRigYaml(path);
    Eigen::Vector3d forward = Eigen::Vector3d::Zero(), up = Eigen::Vector3d::Zero();
    for (const Camera& c : rig.cameras) {
      forward += c.ViewDirection();
      up -= c.R.row(1).transpose();  // image y points down
    }
    if (forward.norm() > 1e-9 && up.cross(forward).norm() > 1e-9) {
      o->view_direction = forward.normalized();
      o->up = up.normalized();
    }
  } catch (const Error& e) {
    LogWarning("report: renders from +z: " + std::string(e.what()));
  }
}

// The errors of a vertex_errors.json entry, when their count matches.
std::vector<double> Errors(const json& entry, Eigen::Index vertices) {
  std::vector<double> e;
  if (!entry.contains("signed_error_mm")) return e;
  const json& a = entry["signed_error_mm"];
  if (!a.is_array() || static_cast<Eigen::Index>(a.size()) != vertices) return e;
  e.reserve(a.size());
  for (const json& v : a) e.push_back(v.is_number() ? v.get<double>() : std::nan(""));
  return e;
}

std::string StatsText(const json& geometry) {
  if (!geometry.is_object() || !geometry.contains("rms_mm")) return "";
  auto f = [&](const char* k) {
    return geometry.contains(k) && geometry[k].is_number()
               ? FormatFixed(geometry[k].get<double>(), 3)
               : std::string("-");
  };
  return "error to the true surface: RMS " + f("rms_mm") + " mm, p95 " + f("p95_mm") + ", max " +
         f("max_mm");
}

Image Compose(const Shown& s, const RenderOptions& render, double limit, bool with_bar) {
  std::vector<Rgb> colours(s.positions.rows(), kPlain);
  if (!s.errors.empty()) {
    for (size_t v = 0; v < s.errors.size(); ++v) colours[v] = DivergingColour(s.errors[v], limit);
  }
  const Image mesh = RenderMesh(s.triangles, s.positions, colours, render);
  const int w = render.width;
  Image out(w, kTitleHeight + render.height + (with_bar ? kBarHeight : 0), kWhite);
  for (int y = 0; y < mesh.height; ++y) {
    for (int x = 0; x < w; ++x) out.Set(x, kTitleHeight + y, mesh.At(x, y));
  }
  DrawText(out, 10, 8, s.title, kInk, 2);
  DrawText(out, 10, 30, s.figures, kInk, 1);
  if (with_bar) {
    const int top = kTitleHeight + render.height + 6, x0 = 40, bar_w = w - 80, bar_h = 16;
    const std::string label = "signed distance to the true surface, mm (red = outside)";
    DrawText(out, x0, top, label, kInk, 1);
    for (int i = 0; i < bar_w; ++i) {
      const double value = limit * (2.0 * (i + 0.5) / bar_w - 1.0);
      FillRect(out, x0 + i, top + 14, 1, bar_h, DivergingColour(value, limit));
    }
    for (int k = -2; k <= 2; ++k) {
      const double value = limit * k / 2.0;
      const int x = x0 + static_cast<int>(std::lround((k + 2) / 4.0 * (bar_w - 1)));
      FillRect(out, x, top + 14 + bar_h, 1, 5, kInk);
      const std::string t = (value > 0 ? "+" : "") + FormatFixed(value, 2);
      const int tw = TextSize(t)[0];
      DrawText(out, std::clamp(x - tw / 2, 0, w - tw), top + 14 + bar_h + 8, t, kInk, 1);
    }
  }
  return out;
}

}  // namespace

std::vector<ReportPicture> ReconstructionRenders(const std::string& session, std::string* note) {
  note->clear();
  std::vector<ReportPicture> pictures;
  const std::string rec = SessionPath(session, SessionFolder::kReconstruct);
  const std::string reference_path = rec + "/" + FileName(SessionFile::kReference),
                    topology_path = rec + "/" + FileName(SessionFile::kSequence),
                    cache_path = rec + "/" + FileName(SessionFile::kSequenceCache);
  std::optional<json> errors;
  const std::string errors_path = SessionPath(session, SessionFile::kVertexErrors);
  if (IsFile(errors_path)) {
    try {
      errors = ReadJsonFile(errors_path, "");
    } catch (const std::exception& e) {
      *note = "evaluation/reconstruct/vertex_errors.json could not be read (" +
              std::string(e.what()) + "): plain renders.";
    }
  }
  MeshReadOptions unchecked;
  unchecked.check = false;  // a reconstruction with a sliver triangle is still shown

  std::vector<Shown> shown;
  if (IsFile(reference_path)) {
    const Mesh m = ReadMesh(reference_path, unchecked);
    Shown s;
    s.file = "render_reference.png";
    s.triangles = MeshTriangles(m);
    s.positions = MeshPositions(m);
    s.title = "reference mesh";
    s.caption = "the reference mesh (reconstruct/reference.ply, " +
                std::to_string(s.positions.rows()) + " vertices)";
    if (errors && errors->contains("reference")) {
      const json& r = (*errors)["reference"];
      s.errors = Errors(r, s.positions.rows());
      if (!s.errors.empty()) {
        const int frame = r.value("frame", -1);
        s.title = "reference mesh, frame " + std::to_string(frame);
        s.figures = StatsText(r.value("geometry", json()));
      }
    }
    shown.push_back(std::move(s));
  }
  if (IsFile(topology_path) && IsFile(cache_path)) {
    const Mesh topology = ReadMesh(topology_path, unchecked);
    const PointCache cache = ReadPc2(cache_path);
    const Triangles triangles = MeshTriangles(topology);
    const int n = static_cast<int>(topology.n_vertices());
    if (cache.num_points != n || cache.num_samples < 1) {
      throw InvalidInput(cache_path + " has " + std::to_string(cache.num_points) + " points, " +
                         topology_path + " " + std::to_string(n) + " vertices");
    }
    const int start = static_cast<int>(std::lround(cache.start_frame));
    // The frames: the evaluation's when it measured this sequence, else chosen the same way.
    std::vector<std::pair<ShowcaseFrame, const json*>> frames;
    if (errors && (*errors)["frames"].is_array()) {
      for (const json& f : (*errors)["frames"]) {
        const int index = f.value("index", -1);
        if (index < 0 || index >= cache.num_samples || f.value("frame", -1) != start + index) {
          frames.clear();
          break;
        }
        ShowcaseFrame sf;
        sf.index = index;
        sf.role = f.value("role", "");
        sf.motion_rms_mm = f.value("motion_rms_mm", 0.0);
        frames.push_back({sf, &f});
      }
    }
    if (frames.empty()) {
      for (const ShowcaseFrame& f : ShowcaseFrames(cache, 0)) frames.push_back({f, nullptr});
    }
    for (const auto& [f, entry] : frames) {
      Shown s;
      const int frame = start + f.index;
      char name[64];
      std::snprintf(name, sizeof name, "render_frame_%04d.png", frame);
      s.file = name;
      s.triangles = triangles;
      s.positions.resize(n, 3);
      const float* xyz = cache.xyz.data() + static_cast<size_t>(f.index) * n * 3;
      for (int v = 0; v < n; ++v) s.positions.row(v) << xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2];
      s.title = "tracked frame " + std::to_string(frame) + " (" + f.role + ")";
      s.caption = "tracked frame " + std::to_string(frame) + " (" + f.role + "; tracked frame " +
                  std::to_string(f.index) + " of " + std::to_string(cache.num_samples) +
                  ", vertices " + FormatFixed(f.motion_rms_mm, 2) + " mm RMS from " +
                  (entry ? "the reference frame" : "the first frame") + ")";
      if (entry) {
        s.errors = Errors(*entry, n);
        if (!s.errors.empty()) s.figures = StatsText(entry->value("geometry", json()));
      }
      shown.push_back(std::move(s));
    }
  }
  if (shown.empty()) {
    *note =
        "reconstruct/reference.ply and reconstruct/sequence.ply + .pc2 are missing: "
        "`facecap reconstruct` writes them.";
    return pictures;
  }
  bool coloured = false, plain = false;
  for (const Shown& s : shown) (s.errors.empty() ? plain : coloured) = true;
  if (note->empty() && coloured && plain) {
    *note =
        "evaluation/reconstruct/vertex_errors.json does not match every mesh (reconstruct ran "
        "after the evaluation?): the meshes it does not match are shaded plain.";
  } else if (note->empty() && !coloured) {
    *note = errors ? "evaluation/reconstruct/vertex_errors.json does not match the meshes "
                     "(reconstruct ran after the evaluation?): plain renders."
                   : "no ground truth evaluation (evaluation/reconstruct/vertex_errors.json): "
                     "plain renders.";
  }
  double limit = 1.0;
  if (errors && errors->contains("colour_limit_mm") && (*errors)["colour_limit_mm"].is_number() &&
      (*errors)["colour_limit_mm"].get<double>() > 0) {
    limit = (*errors)["colour_limit_mm"].get<double>();
  }

  RenderOptions render;
  render.width = render.height = kRenderSize;
  RigView(session, &render);
  // One framing for all: two extra vertices that no triangle uses (FitView fits all vertices;
  // unused ones are not drawn) at the corners of the extent of every mesh shown, in the camera
  // plane.
  const RenderView axes = FitView(shown[0].positions, render);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Shown& s : shown) {
    for (Eigen::Index v = 0; v < s.positions.rows(); ++v) {
      const Eigen::Vector3d p = s.positions.row(v).transpose();
      const Eigen::Vector3d q(axes.right.dot(p), axes.up.dot(p), axes.forward.dot(p));
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
  const double depth = 0.5 * (lo.z() + hi.z());
  const Eigen::Vector3d corner_lo = lo.x() * axes.right + lo.y() * axes.up + depth * axes.forward;
  const Eigen::Vector3d corner_hi = hi.x() * axes.right + hi.y() * axes.up + depth * axes.forward;
  Progress progress("report: renders", static_cast<int64_t>(shown.size()));
  for (Shown& s : shown) {
    const Eigen::Index n = s.positions.rows();
    s.positions.conservativeResize(n + 2, 3);
    s.positions.row(n) = corner_lo.transpose();
    s.positions.row(n + 1) = corner_hi.transpose();
    if (!s.errors.empty()) s.errors.resize(n + 2, 0.0);
    ReportPicture p;
    p.file = s.file;
    p.caption = s.caption + (s.errors.empty() ? ", shaded"
                                              : ", coloured by its signed distance to the true "
                                                "surface of that frame (mm, colour bar)");
    p.image = Compose(s, render, limit, coloured);
    pictures.push_back(std::move(p));
    progress.Advance();
  }
  return pictures;
}

Image BarChart(const std::string& title, const std::vector<std::string>& labels,
               const std::vector<double>& values, const std::string& unit, double limit) {
  if (labels.empty() || labels.size() != values.size()) {
    throw InvalidInput("BarChart: " + std::to_string(labels.size()) + " labels, " +
                       std::to_string(values.size()) + " values");
  }
  int label_w = 0;
  for (const std::string& l : labels) label_w = std::max(label_w, TextSize(l)[0]);
  const int w = 700, row = 20, top = 34, left = label_w + 20, right = 90;
  const int h = top + row * static_cast<int>(labels.size()) + 16;
  Image img(w, h, kWhite);
  double vmax = limit > 0 ? limit : 0.0;
  for (double v : values) {
    if (std::isfinite(v)) vmax = std::max(vmax, v);
  }
  if (!(vmax > 0)) vmax = 1.0;
  const double scale = (w - left - right) / (1.08 * vmax);
  DrawText(img, 10, 10, title, kInk, 1);
  const Rgb bar{31, 119, 180};
  for (size_t i = 0; i < labels.size(); ++i) {
    const int y = top + row * static_cast<int>(i);
    DrawText(img, left - 8 - TextSize(labels[i])[0], y + 5, labels[i], kInk);
    const double v = values[i];
    if (!std::isfinite(v)) {
      DrawText(img, left + 4, y + 5, "-", kInk);
      continue;
    }
    const int len = std::max(1, static_cast<int>(std::lround(std::max(0.0, v) * scale)));
    FillRect(img, left, y + 3, len, row - 6, bar);
    DrawText(img, left + len + 6, y + 5, FormatFixed(v, v >= 10 ? 1 : 3) + " " + unit, kInk);
  }
  DrawLine(img, left, top - 2, left, h - 12, kInk, 1);
  if (limit > 0) {
    const double x = left + limit * scale;
    for (int y = top - 4; y < h - 12; y += 8) DrawLine(img, x, y, x, y + 4, {214, 39, 40}, 1.5);
    DrawText(img, static_cast<int>(x) + 4, top - 14, "goal " + FormatNumber(limit) + " " + unit,
             {214, 39, 40});
  }
  return img;
}

}  // namespace facecap
