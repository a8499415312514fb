// The pictures of docs/method.md, section "Range of motion", and the figures they show: the
// constructed moving crease (tests/support/moving_crease.h) through sequence analysis and the
// range-of-motion refinement (the paper's section "Significance of range of motion"), rendered
// as orthographic top views.
//
//   method_figures [OUTPUT_DIR]     (default: docs/img of the source tree)
//
// Writes rom_frames.png, rom_edge_frequency.png, rom_clusters.png, rom_curve_path.png,
// rom_segments.png and rom_default_bands.png, and prints what the pictures show in numbers.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/image.h"
#include "core/log.h"
#include "core/render.h"
#include "select/hk_classification.h"
#include "select/range_of_motion.h"
#include "select/sequence_analysis.h"
#include "tests/support/moving_crease.h"

namespace facecap {
namespace {

constexpr int kSize = 300;  // pixels per panel side (30 mm sheet: ~9 px/mm)
constexpr Rgb kBlack = {0, 0, 0};
constexpr Rgb kCurve = {20, 90, 200};
constexpr Rgb kPath = {215, 25, 30};
constexpr Rgb kTruth = {120, 210, 120};
constexpr Rgb kChord = {110, 110, 110};

struct Case {
  testing::MovingCrease crease;
  VertexAdjacency adjacency;
  SequenceAnalysis analysis;
  PositionsD frame0;
  std::vector<CharacteristicPoint> ends;
  RangeOfMotionResult result;
};

// The test's scene (tests/select/range_of_motion_test.cc); eps_h = 0 keeps the default band.
Case MakeCase(double eps_h) {
  Case c;
  testing::MovingCreaseOptions options;
  options.noise_mm = 0.01;
  c.crease = testing::MakeMovingCrease(options);
  c.adjacency = BuildAdjacency(c.crease.sequence.topology());
  SequenceAnalysisOptions analysis;
  analysis.hk.eps_h_per_mm = eps_h;
  c.analysis = AnalyzeSequence(c.crease.sequence, c.adjacency, 1.0, analysis);
  c.frame0 = c.crease.sequence.Frame(0).cast<double>();
  c.ends = {{c.crease.end_bottom, "crease_bottom"}, {c.crease.end_top, "crease_top"}};
  c.result = RefineWithRangeOfMotion(c.adjacency, c.frame0, c.analysis.vertex_areas,
                                     c.analysis.base, c.analysis.edge_frequency, c.ends, 1.0, {});
  return c;
}

RenderOptions PanelOptions() {
  RenderOptions o;
  o.width = o.height = kSize;
  o.margin = 0.03;
  o.supersample = 2;
  o.ambient = 0.7;  // a hint of the relief, colours still readable
  return o;
}

Rgb Mix(const Rgb& a, const Rgb& b, double t) {
  Rgb out;
  for (int i = 0; i < 3; ++i) out[i] = static_cast<uint8_t>(std::lround(a[i] + (b[i] - a[i]) * t));
  return out;
}

// White -> orange -> dark red over [0, 0.5]: the share of frames a vertex is on an edge.
Rgb FrequencyColour(double f) {
  const double t = std::clamp(f / 0.5, 0.0, 1.0);
  return t < 0.5 ? Mix({245, 245, 245}, {253, 141, 60}, t / 0.5)
                 : Mix({253, 141, 60}, {128, 0, 38}, (t - 0.5) / 0.5);
}

Rgb ClassColour(uint8_t c) {
  switch (static_cast<HkClass>(c)) {
    case HkClass::kPeak:
      return {170, 30, 40};
    case HkClass::kRidge:
      return {235, 120, 90};
    case HkClass::kSaddleRidge:
      return {250, 200, 120};
    case HkClass::kFlat:
      return {225, 225, 225};
    case HkClass::kMinimal:
      return {150, 190, 90};
    case HkClass::kPit:
      return {40, 50, 140};
    case HkClass::kValley:
      return {70, 130, 210};
    case HkClass::kSaddleValley:
      return {150, 210, 235};
  }
  return {0, 0, 0};
}

// Legend entries for the classes that occur, in HkClass order.
std::vector<std::pair<Rgb, std::string>> ClassLegend(const std::vector<uint8_t>& classes) {
  std::vector<std::pair<Rgb, std::string>> entries;
  for (int c = 1; c <= kNumHkClasses; ++c) {
    if (std::find(classes.begin(), classes.end(), c) != classes.end()) {
      entries.emplace_back(ClassColour(uint8_t(c)), ToString(static_cast<HkClass>(c)));
    }
  }
  return entries;
}

void Polyline(Image& image, const RenderView& view, const std::vector<Eigen::Vector3d>& points,
              const Rgb& colour, double width, bool dashed = false) {
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    if (dashed && i % 2 == 1) continue;
    const Eigen::Vector2d a = ProjectToImage(view, points[i]);
    const Eigen::Vector2d b = ProjectToImage(view, points[i + 1]);
    DrawLine(image, a.x(), a.y(), b.x(), b.y(), colour, width);
  }
}

std::vector<Eigen::Vector3d> MeanCentreLine(const Case& c) {
  std::vector<Eigen::Vector3d> line;
  const double h = c.crease.options.half_size_mm;
  for (int k = 0; k <= 60; ++k) {
    const double y = -h + 2 * h * k / 60.0;
    line.emplace_back(c.crease.MeanCentreX(y), y, 0.5);
  }
  return line;
}

std::vector<Eigen::Vector3d> PathPoints(const Case& c, const RangeOfMotionCurve& curve) {
  std::vector<Eigen::Vector3d> points;
  for (const int v : curve.path) points.push_back(c.frame0.row(v).transpose());
  return points;
}

constexpr int kTitleHeight = 16;

// The panel with a white strip on top carrying `text` (nothing of the render is covered).
Image Titled(const Image& panel, const std::string& text) {
  Image out(panel.width, panel.height + kTitleHeight, {255, 255, 255});
  for (int y = 0; y < panel.height; ++y) {
    for (int x = 0; x < panel.width; ++x) out.Set(x, y + kTitleHeight, panel.At(x, y));
  }
  DrawText(out, 6, 5, text, kBlack, 1);
  return out;
}

void Legend(Image& image, const std::vector<std::pair<Rgb, std::string>>& entries) {
  int y = kSize - 12 * static_cast<int>(entries.size()) - 4;
  int widest = 0;
  for (const auto& e : entries) widest = std::max(widest, TextSize(e.second, 1)[0]);
  FillRect(image, 3, y - 3, widest + 24, 12 * static_cast<int>(entries.size()) + 4,
           {255, 255, 255});
  for (const auto& [colour, text] : entries) {
    FillRect(image, 6, y + 1, 10, 5, colour);
    DrawText(image, 20, y, text, kBlack, 1);
    y += 12;
  }
}

Image SideBySide(const std::vector<Image>& panels) {
  const int w = panels[0].width, h = panels[0].height;
  Image out(w * static_cast<int>(panels.size()) + 4 * (static_cast<int>(panels.size()) - 1), h,
            {255, 255, 255});
  for (size_t p = 0; p < panels.size(); ++p) {
    const int x0 = static_cast<int>(p) * (w + 4);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) out.Set(x0 + x, y, panels[p].At(x, y));
    }
  }
  return out;
}

void Write(const std::string& folder, const std::string& name, const Image& image) {
  WritePng(folder + "/" + name, image);
  std::printf("wrote %s/%s (%d x %d)\n", folder.c_str(), name.c_str(), image.width, image.height);
}

// Per-frame HK classes of frame f (what AnalyzeSequence votes over).
std::vector<uint8_t> FrameClasses(const Case& c, int f, double eps_h) {
  const PositionsD positions = c.crease.sequence.Frame(f).cast<double>();
  CurvatureOptions curvature;
  const VertexCurvatures k = EstimateCurvature(MeshTriangles(c.crease.sequence.topology()),
                                               c.analysis.neighbourhoods, positions, curvature);
  HkOptions hk;
  hk.eps_h_per_mm = eps_h;
  return ClassifyHk(k, 1.0, hk);
}

void PrintFigures(const char* label, const Case& c) {
  const int n = c.crease.sequence.num_vertices();
  double lo = 1e9, hi = -1e9;
  float highest = 0;
  int ever = 0, candidates = 0;
  for (int v = 0; v < n; ++v) {
    const float f = c.analysis.edge_frequency[v];
    highest = std::max(highest, f);
    ever += f > 0;
    candidates += f >= RangeOfMotionOptions().min_edge_frequency;
    if (std::abs(c.frame0(v, 1)) < 1e-6 && f > 0) {
      lo = std::min(lo, c.frame0(v, 0));
      hi = std::max(hi, c.frame0(v, 0));
    }
  }
  std::printf("%s: %d vertices, frame segments %d..%d, base segments %d\n", label, n,
              *std::min_element(c.analysis.frame_segments.begin(), c.analysis.frame_segments.end()),
              *std::max_element(c.analysis.frame_segments.begin(), c.analysis.frame_segments.end()),
              c.analysis.base.num_segments());
  std::printf(
      "  edge frequency > 0: %d vertices; across y = 0 from x = %.2f to %.2f (%.1f mm);"
      " max %.2f; candidates (>= 0.2) %d\n",
      ever, lo, hi, hi - lo, highest, candidates);
  std::printf("  clusters %d, curves %zu, segments after cutting %d\n", c.result.num_clusters,
              c.result.curves.size(), c.result.segments.num_segments());
  for (const RangeOfMotionCurve& curve : c.result.curves) {
    double worst = 0, sum2 = 0, curve_worst = 0;
    for (const int v : curve.path) {
      const double d = c.frame0(v, 0) - c.crease.MeanCentreX(c.frame0(v, 1));
      worst = std::max(worst, std::abs(d));
      sum2 += d * d;
    }
    for (const Eigen::Vector3d& p : curve.samples) {
      curve_worst = std::max(curve_worst, std::abs(p.x() - c.crease.MeanCentreX(p.y())));
    }
    std::printf(
        "  curve %d-%d: RMS fit %.2f mm; curve off the mean centre line by <= %.2f mm;"
        " path %zu vertices, off the line by <= %.2f mm (RMS %.2f), off the curve by"
        " <= %.2f mm\n",
        curve.from_point, curve.to_point, curve.rms_fit_mm, curve_worst, curve.path.size(), worst,
        std::sqrt(sum2 / std::max<size_t>(1, curve.path.size())), curve.max_path_distance_mm);
  }
  for (int s = 0; s < c.result.segments.num_segments(); ++s) {
    std::printf("  segment %d: %.1f mm^2, class %s\n", s, c.result.segments.area[s],
                ToString(static_cast<HkClass>(c.result.segments.segment_class[s])).c_str());
  }
}

int Run(const std::string& folder) {
  SetLogLevel(LogLevel::kQuiet);
  constexpr double kEpsH = 0.075;  // as in the test: the crease's shoulders count as flat
  const Case c = MakeCase(kEpsH);
  PrintFigures("crease alone (eps_H = 0.075 /mm)", c);
  const Triangles triangles = MeshTriangles(c.crease.sequence.topology());
  const int n = c.crease.sequence.num_vertices();
  const RenderOptions options = PanelOptions();
  RenderView view;

  // 1. Three frames' HK classes: the valley strip slides across the sheet.
  {
    std::vector<Image> panels;
    for (const int f : {0, c.crease.options.frames / 2, c.crease.options.frames - 1}) {
      const std::vector<uint8_t> classes = FrameClasses(c, f, kEpsH);
      std::vector<Rgb> colours(n);
      for (int v = 0; v < n; ++v) colours[v] = ClassColour(classes[v]);
      const PositionsD positions = c.crease.sequence.Frame(f).cast<double>();
      Image panel = RenderMesh(triangles, positions, colours, options, &view);
      if (f == 0) Legend(panel, ClassLegend(classes));
      panels.push_back(Titled(panel, "frame " + std::to_string(f) + ": HK classes"));
    }
    Write(folder, "rom_frames.png", SideBySide(panels));
  }
  const std::vector<Eigen::Vector3d> truth = MeanCentreLine(c);

  // 2. Edge frequency over the 20 frames: a band, not a line.
  std::vector<Rgb> frequency(n);
  for (int v = 0; v < n; ++v) frequency[v] = FrequencyColour(c.analysis.edge_frequency[v]);
  {
    Image image = RenderMesh(triangles, c.frame0, frequency, options, &view);
    Polyline(image, view, truth, kTruth, 1.0, /*dashed=*/true);
    Legend(image, {{FrequencyColour(0.1), "0.1"},
                   {FrequencyColour(0.3), "0.3"},
                   {FrequencyColour(0.5), "0.5"},
                   {kTruth, "mean centre line"}});
    Write(folder, "rom_edge_frequency.png", Titled(image, "edge frequency over 20 frames"));
  }

  // 3. DBSCAN clusters of the candidates, grown from the characteristic points.
  {
    std::vector<Rgb> colours(n, {235, 235, 235});
    for (int v = 0; v < n; ++v) {
      if (c.result.cluster[v] >= 0) {
        colours[v] = CategoricalColour(c.result.cluster[v]);
      } else if (c.analysis.edge_frequency[v] >= RangeOfMotionOptions().min_edge_frequency) {
        colours[v] = {90, 90, 90};  // candidate left as noise
      }
    }
    RenderOptions marked = options;
    for (const CharacteristicPoint& p : c.ends) {
      marked.markers.push_back({c.frame0.row(p.vertex).transpose(), {255, 220, 0}, 6.0});
    }
    Image image = RenderMesh(triangles, c.frame0, colours, marked, &view);
    Legend(image, {{CategoricalColour(0), "cluster 0"},
                   {{90, 90, 90}, "noise"},
                   {{255, 220, 0}, "characteristic point"}});
    Write(folder, "rom_clusters.png",
          Titled(image, "DBSCAN of freq >= 0.2 (eps 1.5 mm, minPts 4)"));
  }

  // 4. The fitted curve and the snapped path against the truth and the chord.
  const auto curve_picture = [&](const Case& k, const std::string& caption,
                                 const RenderOptions& options) {
    std::vector<Rgb> faint(n);
    for (int v = 0; v < n; ++v) {
      faint[v] = Mix(FrequencyColour(k.analysis.edge_frequency[v]), {255, 255, 255}, 0.45);
    }
    Image image = RenderMesh(triangles, k.frame0, faint, options, &view);
    const std::vector<Eigen::Vector3d> chord{k.frame0.row(k.crease.end_bottom).transpose(),
                                             k.frame0.row(k.crease.end_top).transpose()};
    std::vector<Eigen::Vector3d> dashes;
    for (int i = 0; i <= 40; ++i) dashes.push_back(chord[0] + (chord[1] - chord[0]) * (i / 40.0));
    Polyline(image, view, dashes, kChord, 1.0, /*dashed=*/true);
    Polyline(image, view, MeanCentreLine(k), kTruth, 5.0);
    for (const RangeOfMotionCurve& curve : k.result.curves) {
      for (const Eigen::Vector3d& p : PathPoints(k, curve)) {
        const Eigen::Vector2d q = ProjectToImage(view, p);
        FillDisc(image, q.x(), q.y(), 2.0, kPath, kPath, 0.0);
      }
      Polyline(image, view, curve.samples, kCurve, 1.5);
    }
    Legend(image, {{kCurve, "fitted B-spline"},
                   {kPath, "snapped path vertices"},
                   {kTruth, "mean centre line (truth)"},
                   {kChord, "chord between the ends"}});
    return Titled(image, caption);
  };
  Write(folder, "rom_curve_path.png", curve_picture(c, "curve fit and snapped path", options));

  // 5. The refined segments.
  {
    std::vector<Rgb> colours(n);
    for (int v = 0; v < n; ++v) {
      colours[v] = c.result.on_path[v] ? Rgb{60, 60, 60}
                                       : CategoricalColour(c.result.segments.segment_of[v] + 2);
    }
    Image image = RenderMesh(triangles, c.frame0, colours, options, &view);
    Legend(image, {{{60, 60, 60}, "path vertices"}});
    Write(folder, "rom_segments.png",
          Titled(image,
                 "segments after cutting: " + std::to_string(c.result.segments.num_segments())));
  }

  // 6. The default zero band: the crease's convex shoulders are ridges, four edges move.
  const Case wide = MakeCase(0.0);
  PrintFigures("default zero band (eps_H = 0.0044 /mm)", wide);
  {
    const std::vector<uint8_t> classes = FrameClasses(wide, 0, 0.0);
    std::vector<Rgb> colours(n);
    for (int v = 0; v < n; ++v) colours[v] = ClassColour(classes[v]);
    // Unshaded and not supersampled: the noisy class map compresses badly otherwise (the PNG
    // stays < 100 KB).
    RenderOptions plain = options;
    plain.supersample = 1;
    plain.ambient = 1.0;
    Image left = RenderMesh(triangles, wide.frame0, colours, plain, &view);
    Legend(left, ClassLegend(classes));
    Write(folder, "rom_default_bands.png",
          SideBySide({Titled(left, "default zero band: frame 0 HK classes"),
                      curve_picture(wide, "default zero band: curve and path", plain)}));
  }
  return 0;
}

}  // namespace
}  // namespace facecap

int main(int argc, char** argv) {
  const std::string folder = argc > 1 ? argv[1] : std::string(FACECAP_SOURCE_DIR) + "/docs/img";
  try {
    return facecap::Run(folder);
  } catch (const facecap::Error& e) {
    std::fprintf(stderr, "method_figures: %s\n", e.what());
    return 1;
  }
}
