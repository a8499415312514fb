#include "report/report.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "capture/camera_rig.h"
#include "capture/session.h"
#include "capture/video.h"
#include "core/error.h"
#include "core/files.h"
#include "core/image.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/output_folder.h"
#include "core/session_layout.h"
#include "report/report_renders.h"
#include "report/retarget_report.h"

namespace facecap {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const Rgb kWhite{255, 255, 255}, kInk{40, 40, 40}, kGrid{220, 220, 220};
const std::vector<Rgb> kSeries = {
    {31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}, {255, 127, 14}};

bool Exists(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

// A stage's JSON with its timings (core/json_file.h: X.timings.json) merged back in.
std::optional<json> ReadJson(const std::string& path) {
  if (!Exists(path)) return std::nullopt;
  try {
    std::ifstream in(path);
    json j;
    in >> j;
    const std::string timings = TimingsPathFor(path);
    if (Exists(timings)) {
      std::ifstream t(timings);
      json tj;
      t >> tj;
      MergeTimings(&j, tj);
    }
    return j;
  } catch (const std::exception& e) {
    LogWarning("report: cannot read " + path + ": " + e.what());
    return std::nullopt;
  }
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Num(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  if (v == std::floor(v) && std::fabs(v) < 1e9) return std::to_string(static_cast<long long>(v));
  return FormatFixed(v, digits);
}

std::string Cell(const json& v) {
  if (v.is_null()) return "-";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number()) return Num(v.get<double>());
  if (v.is_string()) return Escape(v.get<std::string>());
  if (v.is_array()) {
    bool scalars = v.size() <= 8;
    for (const json& e : v) scalars = scalars && (e.is_number() || e.is_string());
    if (scalars) {
      std::string s;
      for (const json& e : v) s += (s.empty() ? "" : ", ") + Cell(e);
      return s;
    }
    return std::to_string(v.size()) + " entries";
  }
  if (v.is_object() && v.size() <= 8) {  // {"cam00": 6, ...} as "cam00 6, ..."
    std::string s;
    for (const auto& [k, e] : v.items()) {
      if (e.is_object() || e.is_array()) return "{...}";
      s += (s.empty() ? "" : ", ") + Escape(k) + " " + Cell(e);
    }
    return s;
  }
  return "{...}";
}

// Value at a dotted path ("seconds.total"), or null.
json At(const json& j, const std::string& path) {
  const json* p = &j;
  std::stringstream ks(path);
  for (std::string k; std::getline(ks, k, '.');) {
    if (!p->is_object() || !p->contains(k)) return nullptr;
    p = &(*p)[k];
  }
  return *p;
}

class Page {
 public:
  void Raw(const std::string& html) { html_ += html; }
  void Heading(const std::string& id, const std::string& title) {
    html_ += "<h2 id=\"" + id + "\">" + Escape(title) + "</h2>\n";
    toc_ += "<a href=\"#" + id + "\">" + Escape(title) + "</a> ";
  }
  void Para(const std::string& text) { html_ += "<p>" + Escape(text) + "</p>\n"; }
  void Missing(const std::string& what, const std::string& stage) {
    html_ += "<p class=\"missing\">" + Escape(what) + " is missing: `" + Escape(stage) +
             "` writes it.</p>\n";
  }
  void Picture(const std::string& file, const std::string& caption) {
    html_ += "<figure><img src=\"" + Escape(file) + "\" alt=\"" + Escape(caption) +
             "\"><figcaption>" + Escape(caption) + "</figcaption></figure>\n";
    ++images_;
  }
  // A table of rows (first row = header).
  void Table(const std::vector<std::vector<std::string>>& rows, const std::string& caption = "") {
    if (rows.empty()) return;
    html_ += "<table>";
    if (!caption.empty()) html_ += "<caption>" + Escape(caption) + "</caption>";
    for (size_t r = 0; r < rows.size(); ++r) {
      html_ += "<tr>";
      for (const std::string& c : rows[r])
        html_ += r == 0 ? "<th>" + c + "</th>" : "<td>" + c + "</td>";
      html_ += "</tr>";
    }
    html_ += "</table>\n";
    ++tables_;
  }
  // Key/value rows for dotted paths that exist in j.
  void Figures(const json& j, const std::vector<std::pair<std::string, std::string>>& keys,
               const std::string& caption) {
    std::vector<std::vector<std::string>> rows = {{"figure", "value"}};
    for (const auto& [path, label] : keys) {
      const json v = At(j, path);
      if (!v.is_null()) rows.push_back({Escape(label), Cell(v)});
    }
    if (rows.size() > 1) Table(rows, caption);
  }
  // An array of objects as a table, with the given columns (dotted paths) or all scalar keys.
  void Rows(const json& array, std::vector<std::string> columns, const std::string& caption,
            size_t max_rows = 40) {
    if (!array.is_array() || array.empty()) return;
    if (columns.empty()) {
      for (const json& e : array) {
        if (!e.is_object()) continue;
        for (const auto& [k, v] : e.items()) {
          if (!v.is_object() && std::find(columns.begin(), columns.end(), k) == columns.end()) {
            columns.push_back(k);
          }
        }
      }
    }
    std::vector<std::vector<std::string>> rows;
    std::vector<std::string> header;
    for (const auto& c : columns) header.push_back(Escape(c));
    rows.push_back(header);
    for (size_t i = 0; i < array.size() && i < max_rows; ++i) {
      std::vector<std::string> row;
      for (const auto& c : columns) row.push_back(Cell(At(array[i], c)));
      rows.push_back(row);
    }
    Table(rows, caption + (array.size() > max_rows ? " (first " + std::to_string(max_rows) +
                                                         " of " + std::to_string(array.size()) + ")"
                                                   : ""));
  }
  // Every scalar of a JSON file, flattened, folded away.
  void AllFigures(const json& j, const std::string& file) {
    std::vector<std::vector<std::string>> rows = {{"key", "value"}};
    std::function<void(const json&, const std::string&)> walk = [&](const json& v,
                                                                    const std::string& path) {
      if (v.is_object()) {
        for (const auto& [k, e] : v.items()) walk(e, path.empty() ? k : path + "." + k);
      } else if (v.is_array() && !v.empty() && (v[0].is_object() || v[0].is_array())) {
        rows.push_back({Escape(path), std::to_string(v.size()) + " entries"});
      } else {
        rows.push_back({Escape(path), Cell(v)});
      }
    };
    walk(j, "");
    html_ += "<details><summary>every figure of " + Escape(file) + "</summary>";
    Table(rows);
    html_ += "</details>\n";
  }

  std::string Html(const std::string& title, const std::string& generated) const {
    std::string page =
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + Escape(title) +
        "</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:1em auto;"
        "padding:0 1em;color:#222}table{border-collapse:collapse;margin:.5em 0 1em}"
        "td,th{border:1px solid #ccc;padding:2px 8px;text-align:right;font-size:90%}"
        "th{background:#eee}caption{text-align:left;font-weight:bold;padding:4px 0}"
        "td:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd}"
        "figure{margin:.5em 0}figcaption{color:#555;font-size:90%}.missing{color:#a33}"
        "nav a{margin-right:1em}pre{background:#f6f6f6;padding:.5em;overflow:auto;"
        "font-size:85%}</style>\n"
        // The broken-image check (see report.h): counts after the load event.
        "<script>window.addEventListener('load',function(){var im=document.images,b=0;"
        "for(var i=0;i<im.length;i++){if(!im[i].complete||im[i].naturalWidth===0)b++;}"
        "document.body.setAttribute('data-images',im.length);"
        "document.body.setAttribute('data-broken-images',b);});</script>\n"
        "</head><body>\n<h1>" +
        Escape(title) + "</h1>\n<p>" + Escape(generated) + "</p>\n<nav>" + toc_ + "</nav>\n";
    return page + html_ + "</body></html>\n";
  }
  int images() const { return images_; }
  int tables() const { return tables_; }

 private:
  std::string html_, toc_;
  int images_ = 0, tables_ = 0;
};

// ---- pictures drawn here ----

struct Series {
  std::string name;
  std::vector<double> y;
};

// A line plot of series over x, with axes, ticks and a legend.
Image Plot(const std::string& title, const std::vector<double>& x,
           const std::vector<Series>& series, const std::string& x_label,
           const std::string& y_label) {
  const int w = 900, h = 340, left = 70, right = 20, top = 36, bottom = 50;
  Image img(w, h, kWhite);
  double x0 = 0, x1 = 1, y0 = 0, y1 = 0;
  if (!x.empty()) {
    x0 = *std::min_element(x.begin(), x.end());
    x1 = *std::max_element(x.begin(), x.end());
  }
  if (x1 <= x0) x1 = x0 + 1;
  for (const Series& s : series) {
    for (double v : s.y) {
      if (std::isfinite(v)) y1 = std::max(y1, v);
    }
  }
  if (y1 <= y0) y1 = 1;
  y1 *= 1.08;
  auto px = [&](double v) { return left + (v - x0) / (x1 - x0) * (w - left - right); };
  auto py = [&](double v) { return h - bottom - (v - y0) / (y1 - y0) * (h - top - bottom); };
  DrawText(img, left, 10, title, kInk, 2);
  for (int t = 0; t <= 5; ++t) {
    const double v = y0 + (y1 - y0) * t / 5;
    DrawLine(img, left, py(v), w - right, py(v), kGrid, 1);
    const std::string label = FormatFixed(v, v < 10 ? 2 : 0);
    DrawText(img, left - 6 - TextSize(label)[0], static_cast<int>(py(v)) - 3, label, kInk);
  }
  for (int t = 0; t <= 6; ++t) {
    const double v = x0 + (x1 - x0) * t / 6;
    const std::string label = Num(std::round(v));
    DrawText(img, static_cast<int>(px(v)) - TextSize(label)[0] / 2, h - bottom + 6, label, kInk);
  }
  DrawLine(img, left, h - bottom, w - right, h - bottom, kInk, 1);
  DrawLine(img, left, top, left, h - bottom, kInk, 1);
  DrawText(img, (w - TextSize(x_label)[0]) / 2, h - 18, x_label, kInk);
  DrawText(img, 6, top - 12, y_label, kInk);
  int legend_x = w - right - 10;
  for (size_t k = 0; k < series.size(); ++k) {
    const Rgb colour = kSeries[k % kSeries.size()];
    const Series& s = series[k];
    for (size_t i = 0; i + 1 < s.y.size() && i + 1 < x.size(); ++i) {
      if (std::isfinite(s.y[i]) && std::isfinite(s.y[i + 1])) {
        DrawLine(img, px(x[i]), py(s.y[i]), px(x[i + 1]), py(s.y[i + 1]), colour, 2);
      }
    }
    for (size_t i = 0; i < s.y.size() && i < x.size(); ++i) {
      if (std::isfinite(s.y[i])) FillDisc(img, px(x[i]), py(s.y[i]), 2.5, colour, colour, 0);
    }
    legend_x -= TextSize(s.name)[0] + 30;
    FillRect(img, legend_x, 14, 14, 4, colour);
    DrawText(img, legend_x + 18, 12, s.name, kInk);
  }
  return img;
}

// The cameras seen from above (world x to the right, world z up the picture: the direction the
// rig looks), with each camera's optical axis and name, and the point nearest every axis.
Image RigTopView(const CameraRig& rig) {
  const int w = 700, h = 520, margin = 60;
  Image img(w, h, kWhite);
  std::vector<Eigen::Vector3d> centres, axes;
  for (const Camera& c : rig.cameras) {
    centres.push_back(c.Center());
    axes.push_back(c.ViewDirection());
  }
  // The point nearest all optical axes (least squares): where the rig looks.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - axes[i] * axes[i].transpose();
    A += P;
    b += P * centres[i];
  }
  Eigen::Vector3d target = centres.empty() ? Eigen::Vector3d::Zero() : centres[0];
  if (centres.size() >= 2 && std::fabs(A.determinant()) > 1e-9) target = A.ldlt().solve(b);
  double xmin = target.x(), xmax = target.x(), zmin = target.z(), zmax = target.z();
  for (const auto& c : centres) {
    xmin = std::min(xmin, c.x()), xmax = std::max(xmax, c.x());
    zmin = std::min(zmin, c.z()), zmax = std::max(zmax, c.z());
  }
  const double span = std::max({xmax - xmin, zmax - zmin, 1.0});
  const double scale = std::min(w - 2 * margin, h - 2 * margin) / span;
  const double cx = (xmin + xmax) / 2, cz = (zmin + zmax) / 2;
  auto X = [&](double x) { return w / 2.0 + (x - cx) * scale; };
  auto Y = [&](double z) { return h / 2.0 - (z - cz) * scale; };
  DrawText(img, 10, 10, "rig seen from above (world x right, z up; mm)", kInk, 1);
  for (size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Vector3d& c = centres[i];
    DrawLine(img, X(c.x()), Y(c.z()), X(target.x()), Y(target.z()), kGrid, 1);
    const Eigen::Vector3d tip = c + axes[i] * 0.25 * span;
    DrawLine(img, X(c.x()), Y(c.z()), X(tip.x()), Y(tip.z()), kSeries[0], 2);
    FillDisc(img, X(c.x()), Y(c.z()), 7, {255, 200, 80}, kInk, 1.5);
    DrawText(img, static_cast<int>(X(c.x())) + 10, static_cast<int>(Y(c.z())) + 6,
             rig.cameras[i].name, kInk, 2);
  }
  FillDisc(img, X(target.x()), Y(target.z()), 6, kSeries[1], kInk, 1);
  DrawText(img, static_cast<int>(X(target.x())) + 9, static_cast<int>(Y(target.z())) - 4,
           "where the axes meet", kSeries[1]);
  // Scale bar: 100 mm.
  const double bar = 100 * scale;
  DrawLine(img, 20, h - 24, 20 + bar, h - 24, kInk, 2);
  DrawText(img, 20, h - 18, "100 mm", kInk);
  return img;
}

// One frame of each camera, side by side (two per row beyond two cameras), with the names.
std::optional<Image> CameraFrames(const std::string& session, std::string* caption) {
  SessionConfig s;
  try {
    s = LoadSessionConfig(session);
  } catch (const Error&) {
    return std::nullopt;
  }
  std::map<std::string, int> zero;
  if (const auto sync = ReadJson(SessionPath(session, SessionFile::kSync))) {
    for (const json& c : At(*sync, "face.cameras"))
      zero[c.value("name", "")] = c.value("zero_frame", 0);
  }
  std::vector<Image> frames;
  std::vector<std::string> names;
  for (const SessionCamera& cam : s.cameras) {
    try {
      VideoReader reader(cam.video);
      const int index =
          std::clamp(zero[cam.name] + s.first_frame, 0, std::max(0, reader.info().frame_count - 1));
      reader.SkipTo(index);
      Image frame;
      if (!reader.Read(&frame)) continue;
      frames.push_back(std::move(frame));
      names.push_back(cam.name);
    } catch (const Error& e) {
      LogWarning("report: no frame of " + cam.name + ": " + e.what());
    }
  }
  if (frames.empty()) return std::nullopt;
  // Scale every frame to 320 px wide.
  const int tile_w = 320;
  const int tile_h = static_cast<int>(
      std::lround(tile_w * static_cast<double>(frames[0].height) / frames[0].width));
  const int cols = std::min<int>(4, static_cast<int>(frames.size()));
  const int rows = (static_cast<int>(frames.size()) + cols - 1) / cols;
  Image out(cols * tile_w, rows * (tile_h + 16), kWhite);
  for (size_t k = 0; k < frames.size(); ++k) {
    const int ox = static_cast<int>(k % cols) * tile_w,
              oy = static_cast<int>(k / cols) * (tile_h + 16);
    const Image& f = frames[k];
    for (int y = 0; y < tile_h; ++y) {
      for (int x = 0; x < tile_w; ++x) {
        const int sx = std::min(f.width - 1, x * f.width / tile_w);
        const int sy = std::min(f.height - 1, y * f.height / tile_h);
        out.Set(ox + x, oy + 16 + y, f.At(sx, sy));
      }
    }
    DrawText(out, ox + 4, oy + 4, names[k], kInk);
  }
  *caption = "synchronized frame " + std::to_string(s.first_frame) +
             " (the first of the session) of every camera";
  return out;
}

// Copies SESSION/<from> into the report as `name`; false when it is not there.
bool CopyPicture(const std::string& session, const std::string& from, const StagingFolder& out,
                 const std::string& name) {
  const std::string src = session + "/" + from;
  if (!Exists(src)) return false;
  std::ifstream in(src, std::ios::binary);
  if (!in) throw IoError("cannot copy " + src + " into the report: cannot read it");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  WriteTextAtomically(out.File(name), bytes.str());
  return true;
}

std::vector<double> Column(const json& array, const std::string& path) {
  std::vector<double> v;
  if (!array.is_array()) return v;
  for (const json& e : array) {
    const json x = At(e, path);
    v.push_back(x.is_number() ? x.get<double>() : std::numeric_limits<double>::quiet_NaN());
  }
  return v;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  return buffer;
}

// The stages whose output the report lists (every stage of the run but the report), as
// (name, folder relative to the session).
std::vector<std::pair<std::string, std::string>> StageFolders() {
  std::vector<std::pair<std::string, std::string>> folders;
  for (const SessionStage& stage : SessionStages()) {
    if (stage.folder != SessionFolder::kReport) {
      folders.emplace_back(stage.name, RelativePath(stage.folder));
    }
  }
  return folders;
}

}  // namespace

std::vector<std::string> ReportInputs(const std::string& session_folder) {
  std::vector<std::string> files;
  for (const SessionFile f : {SessionFile::kRig,
                              SessionFile::kCalibration,
                              SessionFile::kSync,
                              SessionFile::kCalibrationPicture,
                              SessionFile::kReconstructReport,
                              SessionFile::kOverlay,
                              SessionFile::kLandmarks,
                              SessionFile::kLandmarksReport,
                              SessionFile::kLandmarksPicture,
                              SessionFile::kSelectReport,
                              SessionFile::kSelectionPicture,
                              SessionFile::kFeaturePoints,
                              SessionFile::kEvaluateReconstructReport,
                              SessionFile::kGeometryErrorPicture,
                              SessionFile::kAnimateReport,
                              SessionFile::kEvaluateAnimateReport,
                              SessionFile::kErrorVsPointsPicture,
                              SessionFile::kRetargetReport,
                              SessionFile::kTargetCache,
                              SessionFile::kVertexErrors,
                              SessionFile::kReference,
                              SessionFile::kSequence,
                              SessionFile::kSequenceCache,
                              SessionFile::kTruthRig,
                              SessionFile::kTruthLandmarks,
                              SessionFile::kTruthCameras}) {
    files.push_back(SessionPath(session_folder, f));
  }
  // The stages' fingerprints stand for their inputs (the videos, for cameras.png).
  for (const auto& [stage, folder] : StageFolders()) {
    files.push_back(session_folder + "/" + folder + "/" + kFingerprintFileName);
  }
  return files;
}

namespace {

// ---- the page's sections, in order ----

// The run: what each stage wrote into the session, when it finished and its wall time.
void RunSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("run", "Stages");
  std::vector<std::vector<std::string>> rows = {{"stage", "output", "finished", "seconds"}};
  std::vector<std::string> labels;
  std::vector<double> seconds;
  for (const auto& [stage, folder] : StageFolders()) {
    const auto fp = ReadJson(session + "/" + folder + "/" + kFingerprintFileName);
    if (fp && fp->contains("seconds") && (*fp)["seconds"].is_number()) {
      labels.push_back(stage);
      seconds.push_back((*fp)["seconds"].get<double>());
    }
    const bool present = fs::is_directory(session + "/" + folder);
    rows.push_back({stage, folder + "/",
                    fp        ? Escape(fp->value("finished", ""))
                    : present ? "(run alone)"
                              : "not run",
                    fp ? Num(fp->value("seconds", 0.0), 1) : "-"});
  }
  page.Table(rows, "what each stage wrote into the session (seconds: wall time in facecap run)");
  if (!labels.empty()) {
    WritePng(out.File("stage_seconds.png"),
             BarChart("wall time per stage in facecap run, s", labels, seconds, "s"));
    page.Picture("stage_seconds.png", "wall time per stage (the table's seconds)");
  }
}

// The rig: the camera layout from above, the cameras' figures and one frame of each camera.
void RigSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("rig", "Rig");
  std::string rig_path = SessionPath(session, SessionFile::kRig),
              which = "calibrated (capture/rig.yaml)";
  if (!Exists(rig_path))
    rig_path = SessionPath(session, SessionFile::kTruthRig), which = "true (ground_truth/rig.yaml)";
  if (Exists(rig_path)) {
    try {
      const CameraRig rig = ReadRigYaml(rig_path);
      WritePng(out.File("rig.png"), RigTopView(rig));
      page.Picture("rig.png", "camera layout, " + which);
      std::vector<std::vector<std::string>> rows = {{"camera", "size px", "fx px", "fy px",
                                                     "centre x mm", "y mm", "z mm", "k1",
                                                     "reprojection RMS px"}};
      for (const Camera& c : rig.cameras) {
        const Eigen::Vector3d o = c.Center();
        rows.push_back({Escape(c.name), std::to_string(c.width) + "x" + std::to_string(c.height),
                        Num(c.K(0, 0), 1), Num(c.K(1, 1), 1), Num(o.x(), 1), Num(o.y(), 1),
                        Num(o.z(), 1), Num(c.distortion(0), 4),
                        c.reprojection_rms_px >= 0 ? Num(c.reprojection_rms_px) : "-"});
      }
      page.Table(rows, "cameras (" + which + ")");
    } catch (const Error& e) {
      page.Para("the rig could not be read: " + std::string(e.what()));
    }
  } else {
    page.Missing(RelativePath(SessionFile::kRig), "facecap capture");
  }
  std::string caption;
  if (auto frames = CameraFrames(session, &caption)) {
    WritePng(out.File("cameras.png"), *frames);
    page.Picture("cameras.png", caption);
  } else if (CopyPicture(session, RelativePath(SessionFile::kTruthCameras), out, "cameras.png")) {
    page.Picture("cameras.png", "one frame of every camera (ground_truth/cameras.png)");
  }
}

// Capture: each camera's synchronization and the calibration, with its pictures.
void CaptureSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("capture", "Capture: synchronization and calibration");
  if (const auto sync = ReadJson(SessionPath(session, SessionFile::kSync))) {
    page.Rows(At(*sync, "face.cameras"), {"name", "zero_frame", "score", "frames"},
              "face take: each camera's zero frame (the flash), video frames");
    page.Figures(*sync,
                 {{"face.method", "method"},
                  {"face.first", "first common frame"},
                  {"face.last", "last common frame"}},
                 "face take: common range");
  } else {
    page.Missing(RelativePath(SessionFile::kSync), "facecap capture");
  }
  if (const auto cal = ReadJson(SessionPath(session, SessionFile::kCalibration))) {
    page.Figures(*cal,
                 {{"rms_px", "reprojection RMS, all cameras (px)"},
                  {"corners_used", "corners used"},
                  {"board_poses", "board poses"},
                  {"iterations", "bundle adjustment iterations"},
                  {"world_frame", "world frame"}},
                 "calibration");
    page.Rows((*cal)["cameras"],
              {"name", "rms_px", "initial_rms_px", "max_error_px", "corners_used",
               "corners_rejected", "views_used"},
              "calibration per camera (px)");
    if (cal->contains("cameras") && (*cal)["cameras"].is_array() && !(*cal)["cameras"].empty()) {
      std::vector<std::string> labels;
      std::vector<double> rms;
      for (const json& c : (*cal)["cameras"]) {
        labels.push_back(c.value("name", "?"));
        rms.push_back(At(c, "rms_px").is_number() ? At(c, "rms_px").get<double>()
                                                  : std::numeric_limits<double>::quiet_NaN());
      }
      WritePng(
          out.File("calibration_rms.png"),
          BarChart("reprojection RMS per camera after bundle adjustment, px", labels, rms, "px"));
      page.Picture("calibration_rms.png", "reprojection RMS per camera (the table's rms_px)");
    }
    if (CopyPicture(session, RelativePath(SessionFile::kCalibrationPicture), out,
                    "calibration.png")) {
      page.Picture("calibration.png", "detected board corners and the calibrated reprojections");
    }
    page.AllFigures(*cal, RelativePath(SessionFile::kCalibration));
  } else if (fs::is_directory(SessionPath(session, SessionFolder::kCapture))) {
    page.Para("no calibration.json: the session gives its rig (calibration.rig), used as is.");
  }
}

// Reconstruct: the reference frame's figures, the tracking, timings and pictures.
void ReconstructSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("reconstruct", "Reconstruction and tracking");
  if (const auto rec = ReadJson(SessionPath(session, SessionFile::kReconstructReport))) {
    page.Figures(*rec,
                 {{"first_frame", "first frame (synchronized)"},
                  {"frame_count", "frames"},
                  {"reference_frame", "reference frame"},
                  {"cameras", "cameras"},
                  {"stereo.min_depth_mm", "depth range from, mm"},
                  {"stereo.max_depth_mm", "depth range to, mm"},
                  {"rig_check.points3d", "rig check: sparse points"},
                  {"rig_check.median_reprojection_error_px",
                   "rig check: median reprojection error with the rig's poses, px"},
                  {"rig_check.adjusted_mean_error_px", "rig check: mean error after BA, px"},
                  {"stereo.valid_pixels", "stereo: valid pixels per camera"},
                  {"fused_points", "fused points"},
                  {"poisson_vertices", "Poisson vertices"},
                  {"vertices", "reference mesh vertices"},
                  {"faces", "reference mesh faces"}},
                 "reference frame");
    // The means `facecap reconstruct` prints ("tracking  159 frames, mean coverage 99.2 %").
    if (rec->contains("frames") && (*rec)["frames"].is_array() && !(*rec)["frames"].empty()) {
      double coverage = 0, residual = 0;
      for (const json& f : (*rec)["frames"]) {
        coverage += f.value("coverage", 0.0);
        residual += f.value("mean_residual_px", 0.0);
      }
      const double n = static_cast<double>((*rec)["frames"].size());
      page.Table({{"figure", "value"},
                  {"tracked frames", Num(n)},
                  {"mean coverage, %", FormatFixed(100.0 * coverage / n, 1)},
                  {"mean residual, px", FormatFixed(residual / n, 3)}},
                 "tracking");
    }
    page.Figures(*rec,
                 {{"seconds.decode", "decode"},
                  {"seconds.rig_check", "rig check (COLMAP)"},
                  {"seconds.stereo", "dense stereo"},
                  {"seconds.fusion", "fusion (COLMAP)"},
                  {"seconds.poisson", "Poisson (COLMAP)"},
                  {"seconds.cleanup", "cleanup"},
                  {"seconds.reference", "reference frame in all"},
                  {"seconds.tracking", "tracking"},
                  {"seconds.per_frame", "per tracked frame"},
                  {"seconds.total", "total"},
                  {"seconds.cpu", "CPU"}},
                 "timings, seconds");
    page.Rows(At(*rec, "rig_check.cameras"), {}, "rig check per camera");
    if (CopyPicture(session, RelativePath(SessionFile::kOverlay), out, "overlay.png")) {
      page.Picture("overlay.png",
                   "the tracked mesh over a camera's image: reference and last frame");
    }
    const json& frames = (*rec)["frames"];
    if (frames.is_array() && frames.size() > 1) {
      const std::vector<double> x = Column(frames, "synchronized_frame");
      WritePng(out.File("tracking.png"), Plot("tracking quality per frame", x,
                                              {{"coverage", Column(frames, "coverage")},
                                               {"visible", Column(frames, "visible_fraction")},
                                               {"anchored", Column(frames, "anchored_fraction")},
                                               {"residual px", Column(frames, "mean_residual_px")}},
                                              "synchronized frame", "fraction / px"));
      page.Picture("tracking.png",
                   "per tracked frame: fractions of vertices with data, and the "
                   "mean reprojection residual (px)");
    }
    page.AllFigures(*rec, RelativePath(SessionFile::kReconstructReport));
  } else {
    page.Missing(RelativePath(SessionFile::kReconstructReport), "facecap reconstruct");
  }
}

// Evaluation against the ground truth: goals, the cameras, geometry and drift. Returns the
// evaluation (the landmarks section aligns with it), or nothing when it did not run.
std::optional<json> EvaluationSection(const std::string& session, const StagingFolder& out,
                                      Page& page) {
  std::optional<json> eval =
      ReadJson(SessionPath(session, SessionFile::kEvaluateReconstructReport));
  if (eval) {
    page.Heading("evaluation", "Against the ground truth");
    page.Rows((*eval)["goals"], {"figure", "unit", "goal", "measured", "result"}, "goals");
    page.Rows((*eval)["cameras"], {}, "cameras against the true rig");
    page.Figures(
        *eval,
        {{"reference.geometry.rms_mm", "reference mesh: RMS distance to the true surface, mm"},
         {"reference.geometry.p95_mm", "reference mesh: p95, mm"},
         {"reference.geometry.max_mm", "reference mesh: max, mm"},
         {"reference.geometry.mean_signed_mm", "reference mesh: mean signed, mm"},
         {"reference.geometry_after_rigid_refit.rms_mm", "after a rigid refit: RMS, mm"},
         {"reference.refit_rotation_deg", "the refit's rotation, degrees"},
         {"reference.refit_translation_at_centroid_mm",
          "the refit's translation at the centroid, mm"},
         {"reference.coverage", "coverage of the seen face (fraction)"},
         {"reference.seen_area_fraction", "seen part of the true face (fraction)"},
         {"tracked.geometry.rms_mm", "tracked frames: RMS distance, mm"},
         {"tracked.geometry.p95_mm", "tracked frames: p95, mm"},
         {"tracked.geometry.max_mm", "tracked frames: max, mm"},
         {"tracked.last_drift.rms_mm", "drift at the last frame: RMS, mm"},
         {"tracked.last_drift.p95_mm", "drift at the last frame: p95, mm"},
         {"tracked.last_drift.max_mm", "drift at the last frame: max, mm"},
         {"alignment.rms_mm", "rig alignment residual, mm"}},
        "geometry and drift");
    if (CopyPicture(session, RelativePath(SessionFile::kGeometryErrorPicture), out,
                    "geometry_error.png")) {
      page.Picture("geometry_error.png",
                   "the reference mesh coloured by its signed distance to the true surface");
    }
    const json per_frame = At(*eval, "tracked.per_frame");
    if (per_frame.is_array() && !per_frame.empty()) {
      WritePng(out.File("drift.png"),
               Plot("geometry and drift per tracked frame (RMS, mm)", Column(per_frame, "frame"),
                    {{"geometry", Column(per_frame, "geometry.rms_mm")},
                     {"drift", Column(per_frame, "drift.rms_mm")},
                     {"footpoint drift", Column(per_frame, "footpoint_drift.rms_mm")}},
                    "synchronized frame", "mm"));
      page.Picture("drift.png",
                   "per tracked frame: RMS distance to the true surface, and drift "
                   "from the true skin point each vertex started on");
    }
    page.AllFigures(*eval, RelativePath(SessionFile::kEvaluateReconstructReport));
  }
  return eval;
}

// The reference mesh and tracked frames, rendered (report/report_renders.h).
void MeshesSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("meshes", "Meshes");
  std::string note;
  for (const ReportPicture& p : ReconstructionRenders(session, &note)) {
    WritePng(out.File(p.file), p.image);
    page.Picture(p.file, p.caption);
  }
  if (!note.empty()) page.Para(note);
}

// Landmarks: the scale, each landmark and, with the evaluation, the errors against the truth.
void LandmarksSection(const std::string& session, const std::optional<json>& eval,
                      const StagingFolder& out, Page& page) {
  page.Heading("landmarks", "Landmarks and scale");
  const auto lm = ReadJson(SessionPath(session, SessionFile::kLandmarks));
  if (const auto lr = ReadJson(SessionPath(session, SessionFile::kLandmarksReport))) {
    page.Figures(*lr,
                 {{"intercanthal_width_mm", "intercanthal width, mm"},
                  {"population", "population"},
                  {"population_mean_mm", "population mean, mm"},
                  {"population_sd_mm", "population standard deviation, mm"},
                  {"faces_per_camera", "faces found per camera"},
                  {"mesh_only_endocanthion_left_mm", "mesh-only cross-check, left, mm"},
                  {"mesh_only_endocanthion_right_mm", "mesh-only cross-check, right, mm"},
                  {"frames", "frames"}},
                 "scale");
    page.Rows((*lr)["landmarks"], {}, "per landmark");
    if (CopyPicture(session, RelativePath(SessionFile::kLandmarksPicture), out, "landmarks.png")) {
      page.Picture("landmarks.png", "the 68-point detections in the camera that saw the face best");
    }
    // Errors against the true landmarks, in the true world (the evaluation's alignment), when
    // tracked frame 0 is the true frame 0's synchronized frame.
    const auto truth = ReadJson(SessionPath(session, SessionFile::kTruthLandmarks));
    if (lm && truth && eval) {
      const json rot = At(*eval, "alignment.truth_from_calibrated.rotation");
      const json tra = At(*eval, "alignment.truth_from_calibrated.translation_mm");
      const int first = At(*eval, "frames.first_frame").is_number()
                            ? At(*eval, "frames.first_frame").get<int>()
                            : -1;
      const int offset = At(*eval, "frames.truth_offset").is_number()
                             ? At(*eval, "frames.truth_offset").get<int>()
                             : -2;
      if (rot.is_array() && tra.is_array() && first == offset) {
        Eigen::Matrix3d R;
        Eigen::Vector3d t;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) R(r, c) = rot[r][c].get<double>();
          t(r) = tra[r].get<double>();
        }
        std::map<std::string, Eigen::Vector3d> true_pos;
        for (const json& l : (*truth)["landmarks"]) {
          if (l.contains("position")) {
            true_pos[l.value("name", "")] =
                Eigen::Vector3d(l["position"][0].get<double>(), l["position"][1].get<double>(),
                                l["position"][2].get<double>());
          }
        }
        std::vector<std::vector<std::string>> rows = {{"landmark", "error mm", "dx", "dy", "dz"}};
        std::vector<std::string> labels;
        std::vector<double> errors;
        for (const json& l : (*lm)["landmarks"]) {
          const auto it = true_pos.find(l.value("name", ""));
          if (it == true_pos.end() || !l.contains("position")) continue;
          const Eigen::Vector3d p(l["position"][0].get<double>(), l["position"][1].get<double>(),
                                  l["position"][2].get<double>());
          const Eigen::Vector3d d = R * p + t - it->second;
          rows.push_back({Escape(it->first), Num(d.norm()), Num(d.x()), Num(d.y()), Num(d.z())});
          labels.push_back(it->first);
          errors.push_back(d.norm());
        }
        page.Table(rows, "against the true landmarks (frame " + std::to_string(first) +
                             ", in the true world through the rig alignment), mm");
        if (!labels.empty()) {
          WritePng(out.File("landmark_errors.png"),
                   BarChart("landmark error against the truth, mm", labels, errors, "mm"));
          page.Picture("landmark_errors.png",
                       "distance of each landmark to the true one (the "
                       "table's error column)");
        }
      } else if (rot.is_array()) {
        page.Para("landmark errors not shown: tracked frame 0 (synchronized " +
                  std::to_string(first) + ") is not the true sequence's frame 0 (" +
                  std::to_string(offset) + ")");
      }
    }
    page.AllFigures(*lr, RelativePath(SessionFile::kLandmarksReport));
  } else {
    page.Missing(RelativePath(SessionFile::kLandmarksReport), "facecap landmarks");
  }
}

// Selection: the feature points' figures, the points by role and the selection picture.
void SelectSection(const std::string& session, const StagingFolder& out, Page& page) {
  page.Heading("select", "Feature points");
  if (const auto sel = ReadJson(SessionPath(session, SessionFile::kSelectReport))) {
    std::vector<std::pair<std::string, std::string>> keys;
    for (const auto& [k, v] : sel->items()) {
      if (!v.is_object() && !v.is_array()) keys.push_back({k, k});
    }
    page.Figures(*sel, keys, "selection");
    for (const auto& [k, v] : sel->items()) {
      if (v.is_object()) {
        std::vector<std::pair<std::string, std::string>> sub;
        for (const auto& [k2, v2] : v.items()) {
          if (!v2.is_object() && !v2.is_array()) sub.push_back({k + "." + k2, k2});
        }
        page.Figures(*sel, sub, k);
      }
    }
    // The points by role (what `facecap select` prints: "500: 7 landmarks, 297 deepest, ...").
    if (const auto fp = ReadJson(SessionPath(session, SessionFile::kFeaturePoints));
        fp && fp->contains("points") && (*fp)["points"].is_array()) {
      std::map<std::string, int> roles;
      for (const json& p : (*fp)["points"]) ++roles[p.value("role", "?")];
      std::vector<std::vector<std::string>> rows = {{"role", "points"}};
      for (const auto& [role, count] : roles) rows.push_back({Escape(role), std::to_string(count)});
      rows.push_back({"all", std::to_string((*fp)["points"].size())});
      page.Table(rows, "feature points by role (select/feature_points.json)");
    }
    for (const char* list : {"range_of_motion_curves", "segments", "roles"}) {
      if (sel->contains(list)) page.Rows((*sel)[list], {}, list, 25);
    }
    if (CopyPicture(session, RelativePath(SessionFile::kSelectionPicture), out, "selection.png")) {
      page.Picture("selection.png", "segments and the selected feature points");
    }
    page.AllFigures(*sel, RelativePath(SessionFile::kSelectReport));
  } else {
    page.Missing(RelativePath(SessionFile::kSelectReport), "facecap select");
  }
}

// Animate: the weights, their fit and the dense sequence (animate/animate_stage.h).
void AnimateSection(const std::string& session, Page& page) {
  page.Heading("animate", "Animation from the feature points");
  if (const auto an = ReadJson(SessionPath(session, SessionFile::kAnimateReport))) {
    page.Figures(*an,
                 {{"vertices", "vertices"},
                  {"points", "feature points N"},
                  {"k", "k (points per vertex)"},
                  {"options.regularization", "regularization"},
                  {"training.frames", "training frames (tracked)"},
                  {"trajectories.source", "trajectories"},
                  {"trajectories.frames", "frames animated"},
                  {"trajectories.frame_rate", "frame rate, fps"}},
                 "weights and trajectories");
    std::vector<std::vector<std::string>> rows = {
        {"reconstruction against", "frames", "RMS mm", "p95 mm", "max mm", "weights"}};
    for (const auto& [key, label] : std::vector<std::pair<std::string, std::string>>{
             {"training_frames", "the tracked training frames"},
             {"left_out_frames", "left-out tracked frames"},
             {"against_sequence", "the given capture"}}) {
      const json f = At(*an, "fit." + key);
      if (!f.is_object()) continue;
      if (f.value("frames", 0) == 0) {
        rows.push_back({Escape(label), "0", "-", "-", "-", Escape(f.value("note", ""))});
        continue;
      }
      rows.push_back({Escape(label), Cell(At(f, "frames")), Cell(At(f, "rms_mm")),
                      Cell(At(f, "p95_mm")), Cell(At(f, "max_mm")),
                      Escape(f.value("weights", ""))});
    }
    page.Table(rows, "fit: per vertex and frame, the distance to the tracked vertex");
    page.Figures(*an,
                 {{"bytes.weights", "weights.bin, bytes"},
                  {"bytes.trajectories", "trajectories (N x 3 float32 per frame), bytes"},
                  {"bytes.full_positions", "full positions (V x 3 float32 per frame), bytes"},
                  {"compression", "compression (full / (trajectories + weights))"},
                  {"compression_per_frame", "per frame alone (V / N)"},
                  {"seconds.train", "training, s"},
                  {"seconds.left_out_fit", "left-out fit, s"},
                  {"seconds.reconstruct", "reconstruction, s"},
                  {"seconds.total", "total, s"}},
                 "storage and time");
    page.AllFigures(*an, RelativePath(SessionFile::kAnimateReport));
  } else {
    page.Missing(RelativePath(SessionFile::kAnimateReport), "facecap animate");
  }
}

// The evaluation of animate on the held-out performance (animate/evaluate_animate.h).
void EvaluateAnimateSection(const std::string& session, const StagingFolder& out, Page& page) {
  if (const auto ea = ReadJson(SessionPath(session, SessionFile::kEvaluateAnimateReport))) {
    page.Heading("evaluate-animate", "Animation against the ground truth");
    page.Para("Trained on the true range of motion (" + Cell(At(*ea, "frames.training")) +
              " frames, +" + Cell(At(*ea, "options.noise_mm")) +
              " mm noise), tested on the held-out speech take (" + Cell(At(*ea, "frames.heldout")) +
              " frames) from its true feature-point trajectories; rom = the " +
              Cell(At(*ea, "frames.rom_test")) + " left-out range-of-motion frames.");
    {
      // What ran (the session's evaluate_animate: section may ask for less than the full table).
      std::vector<std::string> percents, strategies;
      const json all = At(*ea, "rows");
      for (const json& r : all.is_array() ? all : json::array()) {
        const std::string p = Cell(At(r, "percent")), st = r.value("strategy", "");
        if (std::find(percents.begin(), percents.end(), p) == percents.end()) percents.push_back(p);
        if (std::find(strategies.begin(), strategies.end(), st) == strategies.end()) {
          strategies.push_back(st);
        }
      }
      std::string text = "Run: N =";
      for (const auto& p : percents) text += " " + p + (&p == &percents.back() ? " %" : ",");
      text += " of the vertices; strategies";
      for (const auto& st : strategies) text += " " + st + (&st == &strategies.back() ? "." : ",");
      if (percents.size() < 4) {
        text +=
            " (the full table, facecap run's default, is evaluate_animate.percents: "
            "[0.5, 1, 2, 5].)";
      }
      if (!percents.empty()) page.Para(text);
    }
    std::vector<std::vector<std::string>> rows = {
        {"strategy", "N %", "N", "trained RMS mm", "p95", "mouth", "eyes", "training-free RMS",
         "p95", "mouth", "eyes", "compression", "rom trained", "rom training-free"}};
    const json table = At(*ea, "rows");
    if (table.is_array()) {
      for (const json& r : table) {
        rows.push_back(
            {Escape(r.value("strategy", "")), Cell(At(r, "percent")), Cell(At(r, "points")),
             Cell(At(r, "trained.face.rms_mm")), Cell(At(r, "trained.face.p95_mm")),
             Cell(At(r, "trained.mouth.rms_mm")), Cell(At(r, "trained.eyes.rms_mm")),
             Cell(At(r, "training_free.face.rms_mm")), Cell(At(r, "training_free.face.p95_mm")),
             Cell(At(r, "training_free.mouth.rms_mm")), Cell(At(r, "training_free.eyes.rms_mm")),
             Cell(At(r, "compression_trained")), Cell(At(r, "trained_rom_frames.face.rms_mm")),
             Cell(At(r, "training_free_rom_frames.face.rms_mm"))});
      }
    }
    page.Table(rows, "per strategy and N: RMS vertex error on the speech take, mm");
    std::vector<std::vector<std::string>> goals = {{"goal", "measured", "limit", "result"}};
    const json goal_list = At(*ea, "goals");
    if (goal_list.is_array()) {
      for (const json& g : goal_list) {
        goals.push_back({Escape(g.value("name", "")),
                         Cell(At(g, "value")) + " " + Escape(g.value("unit", "")),
                         "&le; " + Cell(At(g, "limit")), g.value("pass", false) ? "pass" : "FAIL"});
      }
    }
    page.Table(goals, "goals");
    const json findings = At(*ea, "findings");
    if (findings.is_array()) {
      for (const json& f : findings) {
        if (f.is_string()) page.Para(f.get<std::string>());
      }
    }
    if (CopyPicture(session, RelativePath(SessionFile::kErrorVsPointsPicture), out,
                    "error_vs_n.png")) {
      page.Picture("error_vs_n.png",
                   "RMS error against N, trained (left) and training-free "
                   "(right); dashed: the goals");
    }
    page.AllFigures(*ea, RelativePath(SessionFile::kEvaluateAnimateReport));
  }
}

// Export: what was written (export/export_stage.h).
void ExportSection(const std::string& session, Page& page) {
  page.Heading("export", "Export");
  if (fs::is_directory(SessionPath(session, SessionFolder::kExport))) {
    std::vector<std::vector<std::string>> rows = {{"file", "bytes"}};
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(SessionPath(session, SessionFolder::kExport)))
      entries.push_back(e.path());
    std::sort(entries.begin(), entries.end());
    for (const fs::path& p : entries) {
      const std::string name = p.filename().string();
      if (name.empty() || name[0] == '.') continue;
      std::error_code ec;
      if (fs::is_directory(p, ec)) {
        uintmax_t bytes = 0, count = 0;
        for (const auto& f : fs::recursive_directory_iterator(p)) {
          if (f.is_regular_file()) bytes += f.file_size(), ++count;
        }
        rows.push_back(
            {Escape(name) + "/ (" + std::to_string(count) + " files)", std::to_string(bytes)});
      } else {
        rows.push_back({Escape(name), std::to_string(fs::file_size(p, ec))});
      }
    }
    page.Table(rows, "SESSION/export/");
  } else {
    page.Missing(std::string(RelativePath(SessionFolder::kExport)) + "/", "facecap export");
  }
}

// Retarget: the source and the target side by side, and retarget.json's figures
// (report/retarget_report.h, animate/retarget.h).
void RetargetSection(const std::string& session, const StagingFolder& out, Page& page) {
  if (const std::optional<json> rt = ReadJson(SessionPath(session, SessionFile::kRetargetReport))) {
    page.Heading("retarget", "Retarget");
    std::string caption;
    if (const std::optional<Image> picture = RetargetPicture(session, &caption)) {
      WritePng(out.File("retarget.png"), *picture);
      page.Picture("retarget.png", caption);
    }
    std::vector<std::vector<std::string>> rows = {{"measure", "source peak frame",
                                                   "target peak frame", "source change",
                                                   "target change", "expected ratio", "agreement"}};
    for (const json& m : rt->value("measures", json::array())) {
      rows.push_back({Escape(m.value("name", "")), Cell(m["source_peak_frame"]),
                      Cell(m["target_peak_frame"]), Cell(m["source_change"]),
                      Cell(m["target_change"]), Cell(m["expected_ratio"]), Cell(m["agreement"])});
    }
    page.Table(rows,
               "the performance kept (agreement = (target / source change) / ratio; "
               "the goal: same peak frames, agreement within 0.9 .. 1.1)");
    std::vector<std::vector<std::string>> ratios = {{"region", "measure", "ratio"}};
    for (const json& r : rt->value("ratios", json::array())) {
      ratios.push_back(
          {Escape(r.value("region", "")), Escape(r.value("measure", "")), Cell(r["ratio"])});
    }
    page.Table(ratios, "anthropometric ratios, target / source");
    std::vector<std::vector<std::string>> dense = {
        {"region", "vertices", "RMS error", "RMS motion", "relative"}};
    for (const json& d : rt->value("dense_check", json::array())) {
      dense.push_back({Escape(d.value("region", "")), Cell(d["vertices"]), Cell(d["rms_error"]),
                       Cell(d["rms_motion"]), Cell(d["relative"])});
    }
    if (dense.size() > 1) {
      page.Table(dense,
                 "dense check: the target's motion against the source's, vertex by vertex "
                 "(target units; what the feature points and the interpolant lose)");
    }
    page.Figures(*rt,
                 {{"fit.similarity_rms", "landmark similarity residual RMS"},
                  {"fit.projection_rms", "feature points to the target surface, RMS"},
                  {"fit.projection_max", "... max"},
                  {"fit.feature_points", "feature points transferred"},
                  {"fit.dropped_feature_points", "feature points without a counterpart"},
                  {"seconds.total", "seconds"}},
                 "SESSION/retarget/retarget.json");
  }
}

// The config: session.yaml as resolved, folded away.
void ConfigSection(const std::string& session, Page& page) {
  page.Heading("config", "Session config");
  std::ifstream in(SessionPath(session, SessionFile::kSessionYaml));
  std::stringstream text;
  text << in.rdbuf();
  page.Raw("<details><summary>session.yaml (resolved)</summary><pre>" + Escape(text.str()) +
           "</pre></details>\n");
}

// The page itself: writes index.html, commits the report folder and sums up the page.
ReportSummary WritePage(const std::string& session, StagingFolder& out, const Page& page) {
  const std::string name = fs::path(session).filename().string();
  const std::string html =
      page.Html("facecap session " + name, "generated " + UtcNow() + " from " + session);
  WriteTextAtomically(out.File(FileName(SessionFile::kReportPage)), html);
  out.Commit();
  ReportSummary s;
  s.index_html = SessionPath(session, SessionFile::kReportPage);
  s.images = page.images();
  s.tables = page.tables();
  return s;
}

}  // namespace

ReportSummary WriteSessionReport(const std::string& session_folder) {
  const std::string session = fs::absolute(session_folder).lexically_normal().string();
  RequireFolder(session, "session folder");
  StagingFolder out(SessionPath(session, SessionFolder::kReport),
                    OutputFolderOptions{"report", false, {}, false, ""});
  Page page;

  RunSection(session, out, page);
  RigSection(session, out, page);
  CaptureSection(session, out, page);
  ReconstructSection(session, out, page);
  const std::optional<json> eval = EvaluationSection(session, out, page);
  MeshesSection(session, out, page);
  LandmarksSection(session, eval, out, page);
  SelectSection(session, out, page);
  AnimateSection(session, page);
  EvaluateAnimateSection(session, out, page);
  ExportSection(session, page);
  RetargetSection(session, out, page);
  ConfigSection(session, page);
  return WritePage(session, out, page);
}

}  // namespace facecap
