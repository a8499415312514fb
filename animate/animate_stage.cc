#include "animate/animate_stage.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/option_json.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "export/c3d.h"
#include "select/feature_points_file.h"

namespace facecap {

namespace fs = std::filesystem;
using nlohmann::json;

const OptionTable<AnimateStageOptions>& AnimateStageOptions::Describe() {
  using O = AnimateStageOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Inherit(AnimateOptions::Describe())
          .Add("holdout_every", &O::holdout_every, Between(0, 1e6),
               "fit measured on every r-th tracked frame left out of a first training (0 = none, "
               "else >= 2); the stored weights use every frame")
          .Add("max_point_offset_mm", &O::max_point_offset_mm, Above(0, 1e4),
               "a feature point this far from its vertex in every frame is of another mesh, mm");
  return table;
}

void AnimateStageOptions::Check() const {
  Describe().CheckRanges(*this, "animate");
  if (holdout_every == 1) {
    throw InvalidInput("animate: holdout_every must be 0 (none) or at least 2 (got 1)");
  }
}

void AnimateJob::Check() const {
  options.Check();
  if (session.empty()) throw InvalidInput("animate: no session folder");
  RequireFolder(session, "session folder");
  if (!trajectories.empty() && !sequence.empty()) {
    throw InvalidInput("animate: give --trajectories or --sequence, not both");
  }
  if (!cache.empty() && sequence.empty()) {
    throw InvalidInput("animate: --pc2 goes with --sequence (the capture whose frames it holds)");
  }
}

namespace {

void RequireInput(const std::string& path, const std::string& what, const std::string& stage) {
  if (!FileExists(path)) {
    throw IoError("animate needs " + what + ": " + path + " does not exist (" + stage +
                  " writes it)");
  }
}

PositionsD FeatureRows(const Eigen::Map<const PositionsF>& frame, const std::vector<int>& vertices,
                       double scale = 1.0) {
  PositionsD p(vertices.size(), 3);
  for (size_t i = 0; i < vertices.size(); ++i) {
    p.row(i) = frame.row(vertices[i]).cast<double>() * scale;
  }
  return p;
}

AnimateFit Stats(std::vector<float>& distances, int frames) {
  AnimateFit s;
  s.frames = frames;
  if (distances.empty()) return s;
  double sum = 0;
  for (const float d : distances) sum += double(d) * d;
  s.rms_mm = std::sqrt(sum / distances.size());
  const size_t i95 = std::min(distances.size() - 1,
                              static_cast<size_t>(std::ceil(0.95 * distances.size())) - 1);
  std::nth_element(distances.begin(), distances.begin() + i95, distances.end());
  s.p95_mm = distances[i95];
  s.max_mm = *std::max_element(distances.begin(), distances.end());
  return s;
}

// The weights reconstructing frames `frames` of `truth` from its own feature points, against
// its vertices (mm).
AnimateFit Measure(const InfluenceWeights& weights, const MeshSequence& truth,
                   const std::vector<int>& frames, double mm_per_unit) {
  const int n = truth.num_vertices();
  std::vector<float> distances(frames.size() * static_cast<size_t>(n));
  tbb::parallel_for(0, static_cast<int>(frames.size()), [&](int i) {
    const auto frame = truth.Frame(frames[i]);
    const PositionsD x = ReconstructFrame(weights, FeatureRows(frame, weights.feature_vertices));
    for (int v = 0; v < n; ++v) {
      distances[size_t(i) * n + v] = static_cast<float>(
          (x.row(v) - frame.row(v).cast<double>()).norm() * mm_per_unit);
    }
  });
  return Stats(distances, static_cast<int>(frames.size()));
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The C3D's markers in the order of `labels`, in sequence units (1 / mm_per_unit per mm).
struct C3dTrajectories {
  std::vector<PositionsD> frames;
  float frame_rate = 0;
  int first_frame = 1;
};

C3dTrajectories ReadC3dTrajectories(const std::string& path, const std::vector<std::string>& labels,
                                    const std::string& points_path, double mm_per_unit) {
  if (!FileExists(path)) throw IoError("trajectory file " + path + " does not exist");
  const C3dFile c3d = ReadC3d(path);
  const MarkerTrajectories& t = c3d.points;
  std::map<std::string, int> index;
  for (int i = 0; i < t.num_points(); ++i) {
    if (!index.emplace(t.labels[i], i).second) {
      throw InvalidInput(path + ": marker '" + t.labels[i] + "' appears twice");
    }
  }
  const std::string counts = " (" + path + " has " + std::to_string(t.num_points()) +
                             " markers, " + points_path + " " + std::to_string(labels.size()) +
                             " feature points)";
  std::vector<int> order;
  for (const std::string& l : labels) {
    const auto it = index.find(l);
    if (it == index.end()) {
      throw InvalidInput(path + ": its markers are not the feature points: '" + l +
                         "' is missing" + counts);
    }
    order.push_back(it->second);
  }
  if (t.num_points() != static_cast<int>(labels.size())) {
    const std::map<std::string, int> wanted = [&] {
      std::map<std::string, int> m;
      for (size_t i = 0; i < labels.size(); ++i) m[labels[i]] = static_cast<int>(i);
      return m;
    }();
    for (const std::string& l : t.labels) {
      if (!wanted.count(l)) {
        throw InvalidInput(path + ": its markers are not the feature points: '" + l +
                           "' is not one" + counts);
      }
    }
  }
  const std::string units = Lower(t.units);
  const double mm_per_c3d_unit = units == "mm" ? 1.0 : units == "cm" ? 10.0 : units == "m" ? 1000.0
                                                                                           : 0.0;
  if (mm_per_c3d_unit == 0.0) {
    throw InvalidInput(path + ": POINT:UNITS is '" + t.units + "': animate reads mm, cm or m");
  }
  if (t.num_frames < 1) throw InvalidInput(path + " has no frames");
  C3dTrajectories out;
  out.frame_rate = t.frame_rate;
  out.first_frame = t.first_frame;
  const double scale = mm_per_c3d_unit / mm_per_unit;
  const size_t n = static_cast<size_t>(t.num_points());
  for (int f = 0; f < t.num_frames; ++f) {
    PositionsD p(labels.size(), 3);
    for (size_t i = 0; i < labels.size(); ++i) {
      const float* xyz = t.xyz.data() + (size_t(f) * n + size_t(order[i])) * 3;
      if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2])) {
        throw InvalidInput(path + ": marker '" + labels[i] + "' has no valid position in frame " +
                           std::to_string(f) + " (C3D frame " + std::to_string(t.first_frame + f) +
                           "; NaN or flagged invalid): animate needs every marker in every frame");
      }
      p.row(i) << xyz[0] * scale, xyz[1] * scale, xyz[2] * scale;
    }
    out.frames.push_back(std::move(p));
  }
  return out;
}

json FitJson(const AnimateFit& f) {
  return {{"frames", f.frames}, {"rms_mm", f.rms_mm}, {"p95_mm", f.p95_mm}, {"max_mm", f.max_mm}};
}

std::string FitText(const AnimateFit& f) {
  return FormatFixed(f.rms_mm, 3) + " mm RMS, p95 " + FormatFixed(f.p95_mm, 3) + ", max " +
         FormatFixed(f.max_mm, 3);
}

std::string Megabytes(int64_t bytes) { return FormatFixed(bytes / 1e6, 2) + " MB"; }

}  // namespace

AnimateResult RunAnimate(const AnimateJob& job) {
  job.Check();
  Stopwatch total, watch;
  std::string session = fs::path(job.session).lexically_normal().string();
  while (session.size() > 1 && session.back() == '/') session.pop_back();
  const std::string sequence_path = SessionPath(session, SessionFile::kSequence);
  const std::string cache_path = SessionPath(session, SessionFile::kSequenceCache);
  const std::string points_path = SessionPath(session, SessionFile::kFeaturePoints);
  RequireInput(sequence_path, "the tracked sequence", "facecap reconstruct");
  RequireInput(cache_path, "the tracked frames", "facecap reconstruct");
  RequireInput(points_path, "the feature points", "facecap select");
  if (!job.sequence.empty() && !job.cache.empty() && !FileExists(job.cache)) {
    throw IoError("point cache " + job.cache + " does not exist");
  }

  AnimateResult r;
  r.session = session;
  r.options = job.options;
  r.out_dir = job.out_dir.empty() ? SessionPath(session, SessionFolder::kAnimate) : job.out_dir;
  std::vector<std::string> inputs = {SessionPath(session, SessionFolder::kReconstruct),
                                     SessionPath(session, SessionFolder::kSelect),
                                     SessionPath(session, SessionFolder::kLandmarks),
                                     job.trajectories,
                                     job.sequence,
                                     job.cache};
  const OutputFolderOptions out_options{"animate", job.force, inputs, false,
                                        job.out_dir.empty() ? "" : "--out"};
  {
    const fs::path parent = fs::absolute(r.out_dir).lexically_normal().parent_path();
    if (fs::is_directory(parent)) CheckOutputFolder(r.out_dir, out_options);  // before the work
  }

  LogInfo("animate: reading " + sequence_path + " + .pc2 and " + points_path);
  const MeshSequence tracked = LoadSequence(sequence_path, cache_path);
  const FeaturePointsFile points = ReadFeaturePoints(points_path);
  if (points.points.empty()) throw InvalidInput(points_path + " lists no feature points");
  r.mm_per_unit = points.mm_per_unit;
  CheckFeaturePointsFit(points, tracked, job.options.max_point_offset_mm / r.mm_per_unit,
                        points_path, sequence_path);
  std::vector<int> vertices;
  for (const auto& p : points.points) vertices.push_back(p.vertex);
  r.num_vertices = tracked.num_vertices();
  r.num_points = static_cast<int>(vertices.size());
  r.k = std::min(job.options.k, r.num_points);
  r.training_frames = tracked.num_frames();
  if (r.training_frames < 3 * r.k + 1) {
    throw InvalidInput("animate: k = " + std::to_string(r.k) + " needs at least " +
                       std::to_string(3 * r.k + 1) +
                       " training frames (3k + 1 unknowns per coordinate); " + cache_path +
                       " has " + std::to_string(r.training_frames) +
                       " (give a smaller --k or track more frames)");
  }

  // The trajectories to animate, checked before any training.
  FeatureTrajectories trajectories;
  trajectories.vertices = vertices;
  MeshSequence other;
  if (!job.trajectories.empty()) {
    r.source = "c3d";
    r.source_path = job.trajectories;
    C3dTrajectories c3d = ReadC3dTrajectories(job.trajectories, FeaturePointLabels(points),
                                              points_path, r.mm_per_unit);
    trajectories.frames = std::move(c3d.frames);
    trajectories.sample_rate = c3d.frame_rate;
    r.start_frame = static_cast<float>(c3d.first_frame - 1);
  } else if (!job.sequence.empty()) {
    r.source = "sequence";
    r.source_path = job.sequence;
    other = LoadSequence(job.sequence, job.cache);
    const Triangles mine = MeshTriangles(tracked.topology());
    const Triangles theirs = MeshTriangles(other.topology());
    if (other.num_vertices() != tracked.num_vertices() || mine.rows() != theirs.rows() ||
        mine != theirs) {
      throw TopologyError("animate: " + job.sequence + " (" + std::to_string(other.num_vertices()) +
                          " vertices, " + std::to_string(theirs.rows()) +
                          " triangles) is not in the topology of " + sequence_path + " (" +
                          std::to_string(tracked.num_vertices()) + " vertices, " +
                          std::to_string(mine.rows()) +
                          " triangles): another capture must be tracked into the same mesh");
    }
    trajectories = SampleTrajectories(other, vertices);
    r.start_frame = job.cache.empty() ? 0.0f : ReadPc2StartFrame(job.cache);
  } else {
    r.source = "tracked";
    r.source_path = cache_path;
    trajectories = SampleTrajectories(tracked, vertices);
    r.start_frame = ReadPc2StartFrame(cache_path);
  }
  r.frames = trajectories.num_frames();
  r.frame_rate = trajectories.sample_rate;
  r.seconds_read = watch.Seconds();

  // The fit on left-out frames: weights without every r-th frame.
  const int every = job.options.holdout_every;
  std::vector<int> left_out, kept;
  for (int f = 0; f < r.training_frames; ++f) {
    (every > 0 && f % every == every - 1 ? left_out : kept).push_back(f);
  }
  std::vector<PositionsD> frames(r.training_frames);
  for (int f = 0; f < r.training_frames; ++f) frames[f] = tracked.Frame(f).cast<double>();
  watch = Stopwatch();
  if (every == 0) {
    r.left_out_note = "not measured (holdout_every = 0)";
  } else if (left_out.empty()) {
    r.left_out_note = "not measured: fewer than " + std::to_string(every) + " frames";
  } else if (static_cast<int>(kept.size()) < 3 * r.k + 1) {
    r.left_out_note = "not measured: without every " + std::to_string(every) + "th frame " +
                      std::to_string(kept.size()) + " frames remain, k = " +
                      std::to_string(r.k) + " needs " + std::to_string(3 * r.k + 1);
  } else {
    LogInfo("animate: training on " + std::to_string(kept.size()) + " of " +
            std::to_string(r.training_frames) + " frames (every " + std::to_string(every) +
            "th left out) to measure the fit on unseen frames");
    std::vector<PositionsD> subset;
    for (const int f : kept) subset.push_back(frames[f]);
    const InfluenceWeights w =
        TrainInfluenceWeights(tracked.topology(), subset, vertices, job.options);
    r.left_out_training_frames = static_cast<int>(kept.size());
    r.left_out = Measure(w, tracked, left_out, r.mm_per_unit);
  }
  r.seconds_left_out = watch.Seconds();

  // The stored weights: every frame.
  watch = Stopwatch();
  LogInfo("animate: training " + std::to_string(r.num_vertices) + " vertices on " +
          std::to_string(r.num_points) + " feature points (k = " + std::to_string(r.k) + "), " +
          std::to_string(r.training_frames) + " frames");
  const InfluenceWeights trained =
      TrainInfluenceWeights(tracked.topology(), frames, vertices, job.options);
  frames.clear();
  r.seconds_train = watch.Seconds();

  std::error_code ec;
  const fs::path parent = fs::absolute(r.out_dir).lexically_normal().parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw IoError("cannot create " + parent.string() + ": " + ec.message());
  StagingFolder staging(r.out_dir, out_options);
  // Everything below uses the weights as stored (float32), read back.
  WriteInfluenceWeights(staging.File("weights.bin"), trained);
  const InfluenceWeights weights = ReadInfluenceWeights(staging.File("weights.bin"));

  watch = Stopwatch();
  std::vector<int> all(r.training_frames);
  for (int f = 0; f < r.training_frames; ++f) all[f] = f;
  r.fit = Measure(weights, tracked, all, r.mm_per_unit);
  if (r.source == "sequence") {
    std::vector<int> theirs(other.num_frames());
    for (int f = 0; f < other.num_frames(); ++f) theirs[f] = f;
    r.against_sequence = Measure(weights, other, theirs, r.mm_per_unit);
  }
  std::vector<PositionsF> output(r.frames);
  {
    Progress progress("animate: reconstructing", r.frames);
    tbb::parallel_for(0, r.frames, [&](int f) {
      output[f] = ReconstructFrame(weights, trajectories.frames[f]).cast<float>();
      progress.Advance();
    });
  }
  MeshSequence animated(tracked.topology());
  animated.Clear();
  animated.set_sample_rate(static_cast<float>(r.frame_rate));
  for (const auto& p : output) animated.AddFrame(p);
  output.clear();
  r.seconds_reconstruct = watch.Seconds();

  watch = Stopwatch();
  r.weights_bytes = weights.StoredBytes();
  r.trajectory_bytes = int64_t(r.frames) * r.num_points * 12;
  r.full_bytes = int64_t(r.frames) * r.num_vertices * 12;
  r.compression = double(r.full_bytes) / double(r.trajectory_bytes + r.weights_bytes);
  r.compression_per_frame = double(r.num_vertices) / double(r.num_points);
  WriteMesh(staging.File(FileName(SessionFile::kAnimatedSequence)), animated.FrameMesh(0));
  WriteSequencePc2(staging.File(FileName(SessionFile::kAnimatedCache)), animated, r.start_frame);
  for (const char* name : {"weights.bin", FileName(SessionFile::kAnimatedSequence),
                           FileName(SessionFile::kAnimatedCache)}) {
    r.files.push_back({name, static_cast<int64_t>(fs::file_size(staging.File(name)))});
  }
  r.seconds_write = watch.Seconds();
  r.seconds_total = total.Seconds();

  const auto& o = job.options;
  json j;
  j["session"] = session;
  j["options"] = OptionsJson(AnimateStageOptions::Describe(), o);
  j["vertices"] = r.num_vertices;
  j["points"] = r.num_points;
  j["k"] = r.k;
  j["mm_per_unit"] = r.mm_per_unit;
  j["training"] = {{"sequence", sequence_path}, {"cache", cache_path},
                   {"frames", r.training_frames},
                   {"stored_weights", "trained on every training frame"}};
  j["trajectories"] = {{"source", r.source}, {"path", r.source_path}, {"frames", r.frames},
                       {"frame_rate", r.frame_rate}, {"start_frame", r.start_frame}};
  j["fit"]["training_frames"] = FitJson(r.fit);
  j["fit"]["training_frames"]["weights"] = "the stored weights (every frame)";
  if (r.left_out.frames > 0) {
    j["fit"]["left_out_frames"] = FitJson(r.left_out);
    j["fit"]["left_out_frames"]["every"] = every;
    j["fit"]["left_out_frames"]["weights"] =
        "trained on the other " + std::to_string(r.left_out_training_frames) +
        " frames (a measurement only; not stored)";
  } else {
    j["fit"]["left_out_frames"] = {{"frames", 0}, {"note", r.left_out_note}};
  }
  if (r.source == "sequence") j["fit"]["against_sequence"] = FitJson(r.against_sequence);
  j["bytes"] = {{"weights", r.weights_bytes},
                {"trajectories", r.trajectory_bytes},
                {"full_positions", r.full_bytes}};
  j["compression"] = r.compression;
  j["compression_per_frame"] = r.compression_per_frame;
  j["seconds"] = {{"read", r.seconds_read},         {"left_out_fit", r.seconds_left_out},
                  {"train", r.seconds_train},       {"reconstruct", r.seconds_reconstruct},
                  {"write", r.seconds_write},       {"total", r.seconds_total}};
  j["files"] = json::array();
  for (const auto& [name, bytes] : r.files) j["files"].push_back({{"name", name}, {"bytes", bytes}});
  WriteJsonWithTimings(staging.File(FileName(SessionFile::kAnimateReport)), j, 1);
  staging.Commit();
  return r;
}

std::string AnimateResult::ToText() const {
  std::ostringstream out;
  out << "animate         " << num_vertices << " vertices from " << num_points
      << " feature points (k = " << k << ", regularization " << options.regularization
      << "), trained on " << training_frames << " tracked frames\n";
  out << "fit             training frames: " << FitText(fit) << " (the stored weights)\n";
  if (left_out.frames > 0) {
    out << "                left-out frames: " << FitText(left_out) << " (every "
        << options.holdout_every << "th, " << left_out.frames << " frames, weights trained on the "
        << left_out_training_frames << " others)\n";
  } else {
    out << "                left-out frames: " << left_out_note << "\n";
  }
  out << "trajectories    " << source << " (" << source_path << "): " << frames << " frames at "
      << FormatNumber(frame_rate) << " fps\n";
  if (source == "sequence") {
    out << "                against that capture: " << FitText(against_sequence) << "\n";
  }
  out << "stored          weights.bin " << Megabytes(weights_bytes) << "; compression "
      << FormatFixed(compression, 1) << " for these " << frames << " frames (V / N = "
      << FormatFixed(compression_per_frame, 1) << " per frame)\n";
  out << "time            read " << FormatFixed(seconds_read, 1) << " s, left-out fit "
      << FormatFixed(seconds_left_out, 1) << " s, train " << FormatFixed(seconds_train, 1)
      << " s, reconstruct " << FormatFixed(seconds_reconstruct, 1) << " s, write "
      << FormatFixed(seconds_write, 1) << " s, total " << FormatFixed(seconds_total, 1) << " s\n";
  out << "wrote           " << out_dir << "/ (weights.bin, animate.json, sequence.ply, sequence.pc2)\n";
  return out.str();
}

}  // namespace facecap
