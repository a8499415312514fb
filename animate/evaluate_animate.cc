#include "animate/evaluate_animate.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "core/error.h"
#include "core/option_json.h"
#include "core/files.h"
#include "core/image.h"
#include "core/json_file.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/seeded_random.h"
#include "core/session_layout.h"
#include "select/motion.h"
#include "select/selection.h"

namespace facecap {
using nlohmann::json;

namespace {

const char* const kStrategies[] = {"paper-area", "paper-motion", "rom-greedy",
                                   "fps",        "random",       "deim"};

bool IsFacecapStrategy(const std::string& s) {
  return s == "paper-area" || s == "paper-motion" || s == "rom-greedy";
}

}  // namespace

const OptionTable<AnimateEvaluationOptions>& AnimateEvaluationOptions::Describe() {
  using O = AnimateEvaluationOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("percents", &O::percents, Above(0, 100),
               "N as % of the vertices (the goals are at 2)")
          .Add("strategies", &O::strategies,
               "any of paper-area, paper-motion, rom-greedy, fps, random, deim")
          .Add("noise_mm", &O::noise_mm, Between(0, 100),
               "Gaussian noise on every training coordinate, mm (sigma per axis)")
          .Add("seed", &O::seed, Between(0, 4294967295.0),
               "seed of the noise and of the random strategy")
          .Add("rom_test_every", &O::rom_test_every, Between(0, 1e6),
               "every r-th range-of-motion frame held out of training (0 = none, else >= 2)")
          .Add("mouth_radius_mm", &O::mouth_radius_mm, Above(0, 1e4),
               "mouth region: within this of either mouth corner, mm")
          .Add("eye_radius_mm", &O::eye_radius_mm, Above(0, 1e4),
               "eye region: within this of any eye corner, mm")
          .Add("noisy_selection", &O::noisy_selection,
               "the selections see the noisy training frames (false: the clean ones)")
          .Nest("animate", &O::animate, AnimateOptions::Describe())
          .Nest("rbf", &O::rbf, RbfOptions::Describe())
          .Nest("cut", &O::cut, GeodesicCutOptions::Describe())
          .Nest("deim", &O::deim, DeimOptions::Describe())
          .Nest("greedy", &O::greedy, GreedyPlacementOptions::Describe());
  return table;
}

void AnimateEvaluationOptions::Check() const {
  Describe().CheckRanges(*this, "evaluate_animate");
  animate.Check();
  rbf.Check();
  cut.Check();
  deim.Check();
  greedy.Check();
  analysis.Check();
  range_of_motion.Check();
  if (percents.empty()) throw InvalidInput("evaluate animate: no point counts (percents)");
  if (strategies.empty()) throw InvalidInput("evaluate animate: no strategies");
  for (const auto& s : strategies) {
    if (std::find(std::begin(kStrategies), std::end(kStrategies), s) == std::end(kStrategies)) {
      throw InvalidInput("evaluate animate: unknown strategy '" + s +
                         "' (choose paper-area, paper-motion, rom-greedy, fps, random, deim)");
    }
  }
  if (rom_test_every == 1) {
    throw InvalidInput("evaluate animate: rom_test_every must be 0 or at least 2 (got 1)");
  }
}

namespace {

// Reference frames of one test set and what the error statistics need of them.
struct TestSet {
  std::vector<PositionsD> truth;  // #frames of #V by 3
  // Per region (face, mouth, eyes): squared Frobenius norm of truth - its per-vertex mean.
  double spread[3] = {0, 0, 0};
};

struct Regions {
  std::vector<int> members[3];  // face (all), mouth, eyes
};

TestSet MakeTestSet(std::vector<PositionsD> frames, const Regions& regions) {
  TestSet t;
  t.truth = std::move(frames);
  if (t.truth.empty()) return t;
  PositionsD mean = PositionsD::Zero(t.truth[0].rows(), 3);
  for (const auto& f : t.truth) mean += f;
  mean /= static_cast<double>(t.truth.size());
  for (int r = 0; r < 3; ++r) {
    for (const auto& f : t.truth) {
      for (const int v : regions.members[r]) t.spread[r] += (f.row(v) - mean.row(v)).squaredNorm();
    }
  }
  return t;
}

ErrorStats Stats(std::vector<float>& errors, double spread) {
  ErrorStats s;
  if (errors.empty()) return s;
  double sum = 0;
  for (const float e : errors) sum += double(e) * e;
  s.rms_mm = std::sqrt(sum / errors.size());
  s.kg = spread > 0 ? 100.0 * std::sqrt(sum / spread) : 0.0;
  const size_t i95 = std::min(errors.size() - 1, static_cast<size_t>(0.95 * errors.size()));
  std::nth_element(errors.begin(), errors.begin() + i95, errors.end());
  s.p95_mm = errors[i95];
  s.max_mm = *std::max_element(errors.begin(), errors.end());
  return s;
}

// Errors of a reconstruction (a function frame index -> #V by 3) over a test set.
template <typename Reconstruct>
RegionErrors Measure(const TestSet& test, const std::vector<PositionsD>& inputs,
                     const Regions& regions, const Reconstruct& reconstruct) {
  RegionErrors result;
  const int frames = static_cast<int>(test.truth.size());
  if (frames == 0) return result;
  const int n = static_cast<int>(test.truth[0].rows());
  std::vector<float> error(static_cast<size_t>(frames) * n);
  tbb::parallel_for(0, frames, [&](int f) {
    const PositionsD x = reconstruct(inputs[f]);
    for (int v = 0; v < n; ++v) {
      error[static_cast<size_t>(f) * n + v] =
          static_cast<float>((x.row(v) - test.truth[f].row(v)).norm());
    }
  });
  ErrorStats* out[3] = {&result.face, &result.mouth, &result.eyes};
  for (int r = 0; r < 3; ++r) {
    std::vector<float> e;
    e.reserve(static_cast<size_t>(frames) * regions.members[r].size());
    for (int f = 0; f < frames; ++f) {
      for (const int v : regions.members[r]) e.push_back(error[static_cast<size_t>(f) * n + v]);
    }
    *out[r] = Stats(e, test.spread[r]);
  }
  return result;
}

// Coverage (geodesic distance to the nearest point along `graph`) and separation of a layout.
void LayoutStats(const VertexAdjacency& graph, const PositionsD& neutral,
                 const std::vector<int>& points, double mm_per_unit, AnimateEvaluationRow* row) {
  const std::vector<double> d = GeodesicDistances(graph, neutral, points);
  double sum = 0, worst = 0;
  int count = 0;
  for (const double x : d) {
    if (!std::isfinite(x)) continue;
    sum += x, worst = std::max(worst, x), ++count;
  }
  row->coverage_mean_mm = count > 0 ? sum / count * mm_per_unit : 0.0;
  row->coverage_max_mm = worst * mm_per_unit;
  std::vector<double> nearest(points.size(), std::numeric_limits<double>::infinity());
  tbb::parallel_for(size_t(0), points.size(), [&](size_t i) {
    for (size_t j = 0; j < points.size(); ++j) {
      if (j != i) {
        nearest[i] = std::min(nearest[i], (neutral.row(points[i]) - neutral.row(points[j])).norm());
      }
    }
  });
  row->separation_min_mm = *std::min_element(nearest.begin(), nearest.end()) * mm_per_unit;
}

std::vector<PositionsD> ToDouble(const MeshSequence& s) {
  std::vector<PositionsD> out(s.num_frames());
  for (int f = 0; f < s.num_frames(); ++f) out[f] = s.Frame(f).cast<double>();
  return out;
}

// Box-Muller on the portable uniform of core/seeded_random.h.
void AddNoise(std::vector<PositionsD>* frames, double sigma, uint32_t seed) {
  if (sigma <= 0) return;
  std::mt19937 random(seed);
  for (auto& f : *frames) {
    for (Eigen::Index i = 0; i < f.size(); ++i) {
      const double u1 = 1.0 - Uniform01(random), u2 = Uniform01(random);
      f.data()[i] += sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    }
  }
}

json StatsJson(const ErrorStats& s) {
  return {{"rms_mm", s.rms_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm}, {"kg", s.kg}};
}
json RegionJson(const RegionErrors& r) {
  return {{"face", StatsJson(r.face)}, {"mouth", StatsJson(r.mouth)}, {"eyes", StatsJson(r.eyes)}};
}

const AnimateEvaluationRow* FindRow(const std::vector<AnimateEvaluationRow>& rows,
                                    const std::string& strategy, double percent) {
  for (const auto& r : rows) {
    if (r.strategy == strategy && std::abs(r.percent - percent) < 1e-9) return &r;
  }
  return nullptr;
}

void AddGoalsAndFindings(AnimateEvaluation* e) {
  const double goal_percent = 2.0;
  const auto& rows = e->rows;
  auto best = [&](bool facecap, bool trained, double percent) -> const AnimateEvaluationRow* {
    const AnimateEvaluationRow* b = nullptr;
    for (const auto& r : rows) {
      if (std::abs(r.percent - percent) > 1e-9 || IsFacecapStrategy(r.strategy) != facecap)
        continue;
      const double v = trained ? r.trained.face.rms_mm : r.rbf.face.rms_mm;
      if (!b || v < (trained ? b->trained.face.rms_mm : b->rbf.face.rms_mm)) b = &r;
    }
    return b;
  };
  const AnimateEvaluationRow* ft = best(true, true, goal_percent);
  const AnimateEvaluationRow* fr = best(true, false, goal_percent);
  const AnimateEvaluationRow* br = best(false, false, goal_percent);
  if (ft) {
    e->goals.push_back({"trained RMS, speech take, N = 2 % (" + ft->strategy + ")",
                        ft->trained.face.rms_mm, 0.15, ft->trained.face.rms_mm <= 0.15, "mm"});
    const double near = std::max(ft->trained.mouth.rms_mm, ft->trained.eyes.rms_mm);
    e->goals.push_back({"trained RMS near mouth / eyes, N = 2 % (" + ft->strategy + ", worse)",
                        near, 0.3, near <= 0.3, "mm"});
  }
  if (fr) {
    e->goals.push_back({"training-free RMS, N = 2 % (" + fr->strategy + ")", fr->rbf.face.rms_mm,
                        0.25, fr->rbf.face.rms_mm <= 0.25, "mm"});
  }
  if (fr && br) {
    const double ratio = fr->rbf.face.rms_mm / br->rbf.face.rms_mm;
    e->goals.push_back(
        {"training-free " + fr->strategy + " / best baseline (" + br->strategy + "), N = 2 %",
         ratio, 0.8, ratio <= 0.8, "x"});
  }
  // Plain findings: does the paper's own strategy (area quotas) beat every baseline? And
  // facecap's other layouts.
  for (const std::string strategy : {"paper-area", "paper-motion", "rom-greedy"}) {
    for (const double p : e->options.percents) {
      const AnimateEvaluationRow* mine = FindRow(rows, strategy, p);
      const AnimateEvaluationRow* bt = best(false, true, p);
      const AnimateEvaluationRow* bf = best(false, false, p);
      if (!mine || !bt || !bf) continue;
      std::ostringstream s;
      s << strategy << " at " << p << " %: trained " << FormatFixed(mine->trained.face.rms_mm, 3)
        << " mm vs best baseline " << bt->strategy << " " << FormatFixed(bt->trained.face.rms_mm, 3)
        << " (" << (mine->trained.face.rms_mm < bt->trained.face.rms_mm ? "wins" : "loses")
        << "); training-free " << FormatFixed(mine->rbf.face.rms_mm, 3) << " vs " << bf->strategy
        << " " << FormatFixed(bf->rbf.face.rms_mm, 3) << " ("
        << (mine->rbf.face.rms_mm < bf->rbf.face.rms_mm ? "wins" : "loses") << ")";
      e->findings.push_back(s.str());
    }
  }
  // Each facecap layout at 2 % against the best baseline training-free: the mouth and eyes, the
  // points there, the holes (where the paper's layouts lose).
  for (const std::string strategy : {"paper-area", "paper-motion", "rom-greedy"}) {
    const AnimateEvaluationRow* mine = FindRow(rows, strategy, goal_percent);
    if (!mine || !br) continue;
    std::ostringstream s;
    s << strategy << " at 2 %, training-free near the mouth "
      << FormatFixed(mine->rbf.mouth.rms_mm, 3) << " mm vs " << br->strategy << " "
      << FormatFixed(br->rbf.mouth.rms_mm, 3) << ", eyes " << FormatFixed(mine->rbf.eyes.rms_mm, 3)
      << " vs " << FormatFixed(br->rbf.eyes.rms_mm, 3) << "; points in the mouth region "
      << mine->points_mouth << " vs " << br->points_mouth << ", eyes " << mine->points_eyes
      << " vs " << br->points_eyes << "; farthest vertex from a point "
      << FormatFixed(mine->coverage_max_mm, 1) << " mm vs " << FormatFixed(br->coverage_max_mm, 1);
    e->findings.push_back(s.str());
  }
  // The best strategy of all at each N.
  for (const double p : e->options.percents) {
    const AnimateEvaluationRow* bt = nullptr;
    const AnimateEvaluationRow* bf = nullptr;
    for (const auto& r : rows) {
      if (std::abs(r.percent - p) > 1e-9) continue;
      if (!bt || r.trained.face.rms_mm < bt->trained.face.rms_mm) bt = &r;
      if (!bf || r.rbf.face.rms_mm < bf->rbf.face.rms_mm) bf = &r;
    }
    if (!bt || !bf) continue;
    std::ostringstream s;
    s << "best at " << p << " %: trained " << bt->strategy << " "
      << FormatFixed(bt->trained.face.rms_mm, 3) << " mm, training-free " << bf->strategy << " "
      << FormatFixed(bf->rbf.face.rms_mm, 3) << " mm";
    e->findings.push_back(s.str());
  }
}

json EvaluationJson(const AnimateEvaluation& e) {
  json j;
  j["session"] = e.session;
  j["vertices"] = e.vertices;
  j["frames"] = {{"training", e.training_frames},
                 {"rom_test", e.rom_test_frames},
                 {"heldout", e.heldout_frames}};
  j["regions"] = {{"mouth_vertices", e.mouth_vertices},
                  {"eye_vertices", e.eye_vertices},
                  {"mouth_radius_mm", e.options.mouth_radius_mm},
                  {"eye_radius_mm", e.options.eye_radius_mm},
                  {"mouth", "within the radius of cheilion_left or cheilion_right (neutral)"},
                  {"eyes", "within the radius of any endocanthion / exocanthion (neutral)"}};
  j["geodesic_cut"] = {{"mouth_edges", e.cut_mouth_edges}, {"eye_edges", e.cut_eye_edges}};
  const auto& o = e.options;
  j["options"] = OptionsJson(AnimateEvaluationOptions::Describe(), o);
  j["options"]["cut"]["reach"] = o.cut.reach;
  j["options"]["training_data"] = "ground truth (ground_truth/sequence.pc2) + noise";
  j["rows"] = json::array();
  for (const auto& r : e.rows) {
    j["rows"].push_back({{"strategy", r.strategy},
                         {"percent", r.percent},
                         {"points", r.points},
                         {"trained", RegionJson(r.trained)},
                         {"trained_rom_frames", RegionJson(r.trained_rom)},
                         {"training_free", RegionJson(r.rbf)},
                         {"training_free_rom_frames", RegionJson(r.rbf_rom)},
                         {"compression_trained", r.compression_trained},
                         {"compression_training_free", r.compression_rbf},
                         {"weights_bytes", r.weights_bytes},
                         {"layout",
                          {{"coverage_mean_mm", r.coverage_mean_mm},
                           {"coverage_max_mm", r.coverage_max_mm},
                           {"separation_min_mm", r.separation_min_mm},
                           {"points_mouth", r.points_mouth},
                           {"points_eyes", r.points_eyes}}},
                         {"seconds",
                          {{"select", r.seconds_select},
                           {"train", r.seconds_train},
                           {"reconstruct", r.seconds_reconstruct},
                           {"rbf_setup", r.seconds_rbf_setup},
                           {"rbf", r.seconds_rbf}}}});
  }
  j["goals"] = json::array();
  for (const auto& g : e.goals) {
    j["goals"].push_back({{"name", g.name},
                          {"value", g.value},
                          {"limit", g.limit},
                          {"pass", g.pass},
                          {"unit", g.detail}});
  }
  j["findings"] = e.findings;
  j["seconds"] = {{"analysis", e.seconds_analysis}, {"total", e.seconds_total}};
  return j;
}

// Error against N: trained (left) and training-free (right), RMS over the whole face of the
// speech take, log-scaled axes; one colour per strategy.
Image Plot(const AnimateEvaluation& e) {
  const int panel_w = 560, h = 460, margin_l = 70, margin_b = 60, margin_t = 40, margin_r = 20;
  cv::Mat image(h, 2 * panel_w, CV_8UC3, cv::Scalar(255, 255, 255));
  const std::map<std::string, cv::Scalar> colours = {
      {"paper-area", {40, 40, 220}}, {"paper-motion", {30, 140, 250}},
      {"fps", {200, 120, 30}},       {"random", {120, 120, 120}},
      {"deim", {60, 170, 60}},       {"rom-greedy", {180, 40, 160}}};
  double lo = 1e9, hi = 0;
  for (const auto& r : e.rows) {
    for (const double v : {r.trained.face.rms_mm, r.rbf.face.rms_mm}) {
      if (v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  if (!(hi > 0)) lo = 0.01, hi = 1;
  lo = std::pow(10.0, std::floor(std::log10(lo)));
  hi = std::pow(10.0, std::ceil(std::log10(hi)));
  if (hi <= lo) hi = lo * 10;
  const double p_lo = *std::min_element(e.options.percents.begin(), e.options.percents.end());
  double p_hi = *std::max_element(e.options.percents.begin(), e.options.percents.end());
  if (p_hi <= p_lo) p_hi = p_lo * 2;
  for (int panel = 0; panel < 2; ++panel) {
    const int x0 = panel * panel_w + margin_l, x1 = (panel + 1) * panel_w - margin_r;
    const int y0 = h - margin_b, y1 = margin_t;
    auto px = [&](double p) {
      return x0 + static_cast<int>((x1 - x0) * std::log(p / p_lo) / std::log(p_hi / p_lo));
    };
    auto py = [&](double v) {
      v = std::max(v, lo);
      return y0 - static_cast<int>((y0 - y1) * std::log(v / lo) / std::log(hi / lo));
    };
    cv::rectangle(image, {x0, y1}, {x1, y0}, cv::Scalar(0, 0, 0), 1);
    for (double d = lo; d <= hi * 1.0001; d *= 10) {
      for (const double m : {1.0, 2.0, 5.0}) {
        const double v = d * m;
        if (v > hi * 1.0001) break;
        cv::line(image, {x0, py(v)}, {x1, py(v)}, cv::Scalar(225, 225, 225), 1);
        std::ostringstream label;
        label << v;
        cv::putText(image, label.str(), {x0 - 55, py(v) + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
    }
    for (const double p : e.options.percents) {
      std::ostringstream label;
      label << p << "%";
      cv::putText(image, label.str(), {px(p) - 12, y0 + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::putText(image, panel == 0 ? "trained (influence weights)" : "training-free (RBF)",
                {x0 + 5, y1 - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::putText(image, "N (% of vertices)", {(x0 + x1) / 2 - 60, h - 15}, cv::FONT_HERSHEY_SIMPLEX,
                0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    if (panel == 0) {
      cv::putText(image, "RMS mm", {5, y1 - 26}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0),
                  1, cv::LINE_AA);
    }
    int legend = 0;
    for (const auto& strategy : e.options.strategies) {
      const cv::Scalar colour = colours.at(strategy);
      std::vector<cv::Point> points;
      for (const double p : e.options.percents) {
        const AnimateEvaluationRow* r = FindRow(e.rows, strategy, p);
        if (!r) continue;
        points.emplace_back(px(p), py(panel == 0 ? r->trained.face.rms_mm : r->rbf.face.rms_mm));
      }
      for (size_t i = 1; i < points.size(); ++i) {
        cv::line(image, points[i - 1], points[i], colour, 2, cv::LINE_AA);
      }
      for (const auto& q : points) cv::circle(image, q, 4, colour, -1, cv::LINE_AA);
      if (panel == 1) {
        const int ly = y1 + 18 + 18 * legend++;
        cv::line(image, {x1 - 130, ly - 4}, {x1 - 105, ly - 4}, colour, 2, cv::LINE_AA);
        cv::putText(image, strategy, {x1 - 100, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                    cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
    }
    // The goals at 2 %.
    const int g = py(panel == 0 ? 0.15 : 0.25);
    for (int x = x0; x < x1; x += 12) {
      cv::line(image, {x, g}, {std::min(x + 6, x1), g}, cv::Scalar(0, 0, 200), 1);
    }
  }
  Image out(image.cols, image.rows);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b bgr = image.at<cv::Vec3b>(y, x);
      out.Set(x, y, {bgr[2], bgr[1], bgr[0]});
    }
  }
  return out;
}

}  // namespace

AnimateEvaluation EvaluateAnimate(const std::string& session_in,
                                  const AnimateEvaluationOptions& options) {
  options.Check();
  Stopwatch total;
  std::string session = session_in;
  while (session.size() > 1 && session.back() == '/') session.pop_back();
  const std::string gt = SessionPath(session, SessionFolder::kGroundTruth);
  for (const std::string f :
       {"/sequence.ply", "/sequence.pc2", "/heldout/sequence.pc2", "/landmarks.json"}) {
    if (!FileExists(gt + f)) {
      throw IoError(gt + f +
                    " is missing: evaluate animate needs a synthetic session's ground "
                    "truth with a held-out performance (facecap synth, heldout_frames > 0)");
    }
  }
  AnimateEvaluation e;
  e.session = session;
  e.options = options;
  const MeshSequence rom = LoadSequence(gt + "/sequence.ply", gt + "/sequence.pc2");
  const MeshSequence speech = LoadSequence(gt + "/sequence.ply", gt + "/heldout/sequence.pc2");
  const Mesh topology = rom.FrameMesh(0);
  const PositionsD neutral = rom.Frame(0).cast<double>();  // the neutral: true frame 0
  const int num_vertices = rom.num_vertices();
  e.vertices = num_vertices;

  // Characteristic points and regions.
  LandmarkSet landmarks = ReadLandmarks(gt + "/landmarks.json");
  ResolveLandmarks(&landmarks, topology, gt + "/landmarks.json");
  std::vector<CharacteristicPoint> characteristic;
  std::vector<int> fixed;
  for (const auto& l : landmarks.landmarks) {
    characteristic.push_back({l.vertex, l.name});
    fixed.push_back(l.vertex);
  }
  const double mm_per_unit = landmarks.mm_per_unit.value_or(1.0);
  Regions regions;
  {
    std::vector<Eigen::Vector3d> mouth, eyes;
    for (const char* name : {"cheilion_left", "cheilion_right"}) {
      const Landmark* l = landmarks.Find(name);
      if (!l) throw InvalidInput(gt + "/landmarks.json has no " + name + " (the mouth region)");
      mouth.push_back(neutral.row(l->vertex).transpose());
    }
    for (const char* name :
         {"endocanthion_left", "endocanthion_right", "exocanthion_left", "exocanthion_right"}) {
      const Landmark* l = landmarks.Find(name);
      if (!l) throw InvalidInput(gt + "/landmarks.json has no " + name + " (the eye region)");
      eyes.push_back(neutral.row(l->vertex).transpose());
    }
    auto near = [&](const std::vector<Eigen::Vector3d>& centres, double radius_mm, int v) {
      for (const auto& c : centres) {
        if ((neutral.row(v).transpose() - c).norm() * mm_per_unit <= radius_mm) return true;
      }
      return false;
    };
    for (int v = 0; v < num_vertices; ++v) {
      regions.members[0].push_back(v);
      if (near(mouth, options.mouth_radius_mm, v)) regions.members[1].push_back(v);
      if (near(eyes, options.eye_radius_mm, v)) regions.members[2].push_back(v);
    }
  }
  e.mouth_vertices = static_cast<int>(regions.members[1].size());
  e.eye_vertices = static_cast<int>(regions.members[2].size());
  // The geodesic graph of the weights and the training-free interpolant: the neutral's edges
  // without those across the closed mouth and eyes.
  const GeodesicCut cut = FindMouthAndEyeCut(topology, neutral, landmarks, options.cut);
  const VertexAdjacency graph = CutAdjacency(BuildAdjacency(topology), cut);
  e.cut_mouth_edges = cut.mouth_edges;
  e.cut_eye_edges = cut.eye_edges;

  // Training / test split of the range of motion; noise on the training frames.
  std::vector<PositionsD> training, rom_test;
  for (int f = 0; f < rom.num_frames(); ++f) {
    const bool test =
        options.rom_test_every > 0 && f % options.rom_test_every == options.rom_test_every - 1;
    (test ? rom_test : training).push_back(rom.Frame(f).cast<double>());
  }
  std::vector<PositionsD> clean_training = training;
  AddNoise(&training, options.noise_mm / mm_per_unit, options.seed);
  e.training_frames = static_cast<int>(training.size());
  e.rom_test_frames = static_cast<int>(rom_test.size());
  e.heldout_frames = speech.num_frames();
  const TestSet speech_test = MakeTestSet(ToDouble(speech), regions);
  const TestSet rom_test_set = MakeTestSet(rom_test, regions);
  LogInfo("evaluate animate: " + std::to_string(num_vertices) + " vertices, training on " +
          std::to_string(e.training_frames) + " range-of-motion frames (+" +
          FormatFixed(options.noise_mm, 2) + " mm noise), testing on " +
          std::to_string(e.heldout_frames) + " speech frames and " +
          std::to_string(e.rom_test_frames) + " left-out range-of-motion frames");

  // Selection's analysis, once: on what a capture would give (noisy unless asked otherwise).
  Stopwatch watch;
  const std::vector<PositionsD>& select_frames =
      options.noisy_selection ? training : clean_training;
  MeshSequence select_sequence(topology);
  select_sequence.Clear();
  for (const auto& f : select_frames) select_sequence.AddFrame(f.cast<float>());
  const Mesh select_mesh = select_sequence.FrameMesh(0);
  const VertexAdjacency adjacency = BuildAdjacency(select_mesh);
  const PositionsD select_frame0 = select_frames[0];
  bool wants_paper = false, wants_motion = false;
  for (const auto& s : options.strategies) {
    wants_paper |= s == "paper-area" || s == "paper-motion";
    wants_motion |= s == "paper-motion";
  }
  SequenceAnalysis analysis;
  Segmentation segments;
  std::vector<double> motion_weights;
  if (wants_paper) {
    SequenceAnalysisOptions analysis_options = options.analysis;
    analysis_options.hk.patch_mm = options.analysis.curvature.patch_mm;
    analysis = AnalyzeSequence(select_sequence, adjacency, mm_per_unit, analysis_options);
    segments = RefineWithRangeOfMotion(adjacency, select_frame0, analysis.vertex_areas,
                                       analysis.base, analysis.edge_frequency, characteristic,
                                       mm_per_unit, options.range_of_motion)
                   .segments;
    if (wants_motion) {
      motion_weights = SegmentMotionWeights(
          segments, analysis.vertex_areas, VertexMotionRms(select_sequence, analysis.vertex_areas));
    }
  } else {
    segments.segment_of.assign(num_vertices, 0);
    segments.segment_class.assign(1, 0);
    segments.area.assign(1, SurfaceArea(MeshTriangles(select_mesh), select_frame0));
    segments.is_edge.assign(num_vertices, 0);
  }
  const Eigen::VectorXd vertex_areas =
      wants_paper ? analysis.vertex_areas : VertexAreas(MeshTriangles(select_mesh), select_frame0);
  e.seconds_analysis = watch.Seconds();

  const int64_t full_bytes = static_cast<int64_t>(e.heldout_frames) * num_vertices * 12;
  std::unique_ptr<DeimPivots> deim_pivots;  // the PCA and QR of the training frames, for every N
  // rom-greedy: its layouts for every N at once (nested: each continues the rounds of the one
  // before), by point count, made at its first row.
  std::map<int, GreedyPlacement> greedy_layouts;
  auto point_count = [&](double percent) {
    return std::max(static_cast<int>(fixed.size()),
                    static_cast<int>(std::lround(percent / 100.0 * num_vertices)));
  };
  for (const double percent : options.percents) {
    const int n = point_count(percent);
    for (const auto& strategy : options.strategies) {
      AnimateEvaluationRow row;
      row.strategy = strategy;
      row.percent = percent;
      watch = Stopwatch();
      std::vector<int> points;
      if (strategy == "deim") {
        if (!deim_pivots) {
          deim_pivots =
              std::make_unique<DeimPivots>(ComputeDeimPivots(select_frames, options.deim));
        }
        points = SelectDeimPoints(*deim_pivots, adjacency, select_frame0, fixed, n).vertices;
      } else if (strategy == "rom-greedy") {
        if (greedy_layouts.empty()) {
          const GreedyFrames frames = PrepareGreedyFrames(neutral, select_frames, options.greedy);
          LogInfo("  rom-greedy: " + std::to_string(frames.frames.size()) + " selection frames, " +
                  std::to_string(frames.modes_kept) + " of " + std::to_string(frames.modes_total) +
                  " PCA modes kept (noise estimated at " +
                  FormatFixed(frames.noise_sigma * mm_per_unit, 3) + " mm per axis)");
          std::vector<int> counts;
          for (const double p : options.percents) counts.push_back(point_count(p));
          std::sort(counts.begin(), counts.end());
          counts.erase(std::unique(counts.begin(), counts.end()), counts.end());
          const std::vector<GreedyPlacement> layouts = SelectGreedyLayouts(
              topology, graph, frames, fixed, counts, options.rbf, options.greedy);
          for (size_t i = 0; i < counts.size(); ++i) greedy_layouts[counts[i]] = layouts[i];
          // The smallest N carries the frames' preparation; each N its own rounds.
          greedy_layouts.begin()->second.seconds += watch.Seconds() - [&] {
            double sum = 0;
            for (const auto& l : layouts) sum += l.seconds;
            return sum;
          }();
        }
        const GreedyPlacement& placement = greedy_layouts.at(n);
        points = placement.vertices;
      } else {
        SelectionOptions so;
        so.num_points = n;
        so.seed = options.seed;
        so.strategy = strategy == "fps"      ? SelectionStrategy::kFarthest
                      : strategy == "random" ? SelectionStrategy::kRandom
                                             : SelectionStrategy::kPaper;
        so.quota = strategy == "paper-motion" ? QuotaMode::kMotion : QuotaMode::kArea;
        so.Check(num_vertices, static_cast<int>(characteristic.size()));
        const Selection selection = SelectFeaturePoints(
            adjacency, select_frame0, vertex_areas, segments, characteristic,
            strategy == "paper-motion" ? motion_weights : std::vector<double>(), so);
        for (const auto& p : selection.points) points.push_back(p.vertex);
      }
      row.points = static_cast<int>(points.size());
      row.seconds_select =
          strategy == "rom-greedy" ? greedy_layouts.at(n).seconds : watch.Seconds();

      watch = Stopwatch();
      const InfluenceWeights weights =
          TrainInfluenceWeights(topology, training, points, options.animate, graph);
      row.seconds_train = watch.Seconds();
      row.weights_bytes = weights.StoredBytes();

      watch = Stopwatch();
      const auto trained = [&](const PositionsD& q) { return ReconstructFrame(weights, q); };
      row.trained = Measure(speech_test, FeatureRows(speech_test.truth, points), regions, trained);
      row.trained_rom =
          Measure(rom_test_set, FeatureRows(rom_test_set.truth, points), regions, trained);
      row.seconds_reconstruct = watch.Seconds();
      watch = Stopwatch();
      const RbfInterpolator rbf(topology, neutral, points, options.rbf, graph);
      row.seconds_rbf_setup = watch.Seconds();
      watch = Stopwatch();
      // Every frame at once (the biharmonic solve shares passes over its factor between frames).
      const auto done = [](const PositionsD& x) { return x; };
      row.rbf = Measure(speech_test, rbf.ReconstructFrames(FeatureRows(speech_test.truth, points)),
                        regions, done);
      row.rbf_rom =
          Measure(rom_test_set, rbf.ReconstructFrames(FeatureRows(rom_test_set.truth, points)),
                  regions, done);
      row.seconds_rbf = watch.Seconds();
      LayoutStats(graph, neutral, points, mm_per_unit, &row);
      for (const int v : points) {
        row.points_mouth +=
            std::binary_search(regions.members[1].begin(), regions.members[1].end(), v);
        row.points_eyes +=
            std::binary_search(regions.members[2].begin(), regions.members[2].end(), v);
      }

      const int64_t trajectory_bytes = static_cast<int64_t>(e.heldout_frames) * row.points * 12;
      row.compression_trained = double(full_bytes) / double(trajectory_bytes + row.weights_bytes);
      row.compression_rbf =
          double(full_bytes) / double(trajectory_bytes + int64_t(num_vertices) * 12);
      LogInfo("  " + strategy + " " + FormatFixed(percent, 1) + " % (" +
              std::to_string(row.points) + " points): trained " +
              FormatFixed(row.trained.face.rms_mm, 4) + " mm, training-free " +
              FormatFixed(row.rbf.face.rms_mm, 4) + " mm RMS");
      e.rows.push_back(std::move(row));
    }
  }
  AddGoalsAndFindings(&e);
  e.seconds_total = total.Seconds();
  return e;
}

AnimateEvaluation RunAnimateEvaluation(const std::string& session,
                                       const AnimateEvaluationOptions& options,
                                       const std::string& out_dir, bool force) {
  const std::string session_abs = std::filesystem::absolute(session).lexically_normal().string();
  const std::string out =
      out_dir.empty() ? SessionPath(session_abs, SessionFolder::kEvaluateAnimate) : out_dir;
  const std::filesystem::path parent =
      std::filesystem::absolute(out).lexically_normal().parent_path();
  {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
    if (ec) throw IoError("cannot create " + parent.string() + ": " + ec.message());
  }
  const OutputFolderOptions out_options{"evaluate-animate",
                                        force,
                                        {SessionPath(session_abs, SessionFolder::kReconstruct),
                                         SessionPath(session_abs, SessionFolder::kSelect),
                                         SessionPath(session_abs, SessionFolder::kLandmarks),
                                         SessionPath(session_abs, SessionFolder::kGroundTruth),
                                         SessionPath(session_abs, SessionFile::kSessionYaml)},
                                        false,
                                        out_dir.empty() ? "" : "--out"};
  CheckOutputFolder(out, out_options);  // before the work
  AnimateEvaluation e = EvaluateAnimate(session, options);
  StagingFolder staging(out, out_options);
  WriteJsonWithTimings(staging.File(FileName(SessionFile::kEvaluateAnimateReport)),
                       EvaluationJson(e), 1);
  WritePng(staging.File(FileName(SessionFile::kErrorVsPointsPicture)), Plot(e));
  staging.Commit();
  return e;
}

std::string AnimateEvaluation::ToText() const {
  std::ostringstream out;
  out << "session         " << session << ": " << vertices << " vertices; training "
      << training_frames << " range-of-motion frames + " << FormatFixed(options.noise_mm, 2)
      << " mm noise; held out: " << heldout_frames << " speech frames (main), " << rom_test_frames
      << " range-of-motion frames\n";
  out << "regions         mouth " << mouth_vertices << " vertices (" << options.mouth_radius_mm
      << " mm of the mouth corners), eyes " << eye_vertices << " (" << options.eye_radius_mm
      << " mm of the eye corners)\n";
  out << "weights         k = " << options.animate.k << ", regularization "
      << options.animate.regularization << "; training-free " << RbfKernelName(options.rbf.kernel);
  if (options.rbf.kernel != RbfKernel::kBiharmonic) {
    out << ", support " << options.rbf.support << " x spacing";
  }
  out << "; geodesics "
      << (cut_mouth_edges + cut_eye_edges > 0
              ? "cut across the mouth and eyes (" + std::to_string(cut_mouth_edges) + " + " +
                    std::to_string(cut_eye_edges) + " edges)"
              : std::string("not cut"))
      << "\n\n";
  out << "held-out speech take, mm (KG in %); rom = left-out range-of-motion frames\n";
  char line[512];
  std::snprintf(line, sizeof line, "%-13s %5s %5s | %-28s | %-13s | %-28s | %-13s | %6s\n",
                "strategy", "N%", "N", "trained RMS p95 max KG", "mouth eyes",
                "train-free RMS p95 max KG", "mouth eyes", "compr");
  out << line;
  for (const auto& r : rows) {
    std::snprintf(
        line, sizeof line,
        "%-13s %5.1f %5d | %6.3f %6.3f %6.3f %6.2f | %6.3f %6.3f | %6.3f %6.3f %6.3f "
        "%6.2f | %6.3f %6.3f | %6.1f  rom %.3f / %.3f\n",
        r.strategy.c_str(), r.percent, r.points, r.trained.face.rms_mm, r.trained.face.p95_mm,
        r.trained.face.max_mm, r.trained.face.kg, r.trained.mouth.rms_mm, r.trained.eyes.rms_mm,
        r.rbf.face.rms_mm, r.rbf.face.p95_mm, r.rbf.face.max_mm, r.rbf.face.kg, r.rbf.mouth.rms_mm,
        r.rbf.eyes.rms_mm, r.compression_trained, r.trained_rom.face.rms_mm, r.rbf_rom.face.rms_mm);
    out << line;
  }
  out << "\ngoals\n";
  for (const auto& g : goals) {
    std::snprintf(line, sizeof line, "  %-62s %8.3f %-2s (goal <= %.2f)  %s\n", g.name.c_str(),
                  g.value, g.detail.c_str(), g.limit, g.pass ? "pass" : "FAIL");
    out << line;
  }
  out << "\nfindings\n";
  for (const auto& f : findings) out << "  " << f << "\n";
  out << "time            analysis " << FormatFixed(seconds_analysis, 1) << " s, total "
      << FormatFixed(seconds_total, 1) << " s\n";
  return out.str();
}

}  // namespace facecap
