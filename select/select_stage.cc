#include "select/select_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/curvature_stage.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/session_layout.h"
#include "select/feature_points_file.h"
#include "select/motion.h"
#include "select/selection_picture.h"

namespace facecap {
using nlohmann::json;

RangeOfMotionMode ParseRangeOfMotionMode(const std::string& text) {
  if (text == "auto") return RangeOfMotionMode::kAuto;
  if (text == "on") return RangeOfMotionMode::kOn;
  if (text == "off") return RangeOfMotionMode::kOff;
  throw InvalidInput("unknown range-of-motion mode '" + text + "' (choose auto, on or off)");
}

const OptionTable<SelectOptions>& SelectOptions::Describe() {
  using O = SelectOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Nest("selection", &O::selection, SelectionOptions::Describe())
          .Nest("analysis", &O::analysis, SequenceAnalysisOptions::Describe())
          .Choice("range_of_motion_mode", &O::range_of_motion_mode,
                  {{"auto", RangeOfMotionMode::kAuto},
                   {"on", RangeOfMotionMode::kOn},
                   {"off", RangeOfMotionMode::kOff}},
                  "edge refinement over the frames")
          .Nest("range_of_motion", &O::range_of_motion, RangeOfMotionOptions::Describe())
          .Nest("greedy", &O::greedy, GreedyPlacementOptions::Describe())
          .Add("write_picture", &O::write_picture, "render selection.png");
  return table;
}

void SelectOptions::Check() const {
  Describe().CheckRanges(*this, "select");
  analysis.Check();
  range_of_motion.Check();
  greedy.Check();
}

void SelectInputs::Check() const {
  if (sequence.empty()) throw InvalidInput("select: no sequence given (--sequence)");
  if (out_dir.empty()) throw InvalidInput("select: no output folder given (--out DIR)");
  if (landmarks.empty() && !mm_per_unit) {
    throw InvalidInput("no scale: give --landmarks L.json (with endocanthion_left/right) or "
                       "--mm-per-unit S");
  }
  if (mm_per_unit && (!(*mm_per_unit > 0) || !std::isfinite(*mm_per_unit))) {
    throw InvalidInput("--mm-per-unit must be positive");
  }
}

namespace {

// The rom-greedy strategy (select_stage.h): the layout of interpolate/greedy_placement.h on every
// frame of `sequence`, as Selection (roles landmark, farthest, greedy) and its summary.
Selection SelectRomGreedy(const SelectOptions& options, const MeshSequence& sequence,
                          const VertexAdjacency& adjacency, const Segmentation& segments,
                          const std::vector<CharacteristicPoint>& characteristic,
                          double mm_per_unit, RomGreedySummary* summary) {
  Stopwatch watch;
  std::vector<PositionsD> frames(sequence.num_frames());
  for (int f = 0; f < sequence.num_frames(); ++f) frames[f] = sequence.Frame(f).cast<double>();
  const PositionsD neutral = frames[0];
  const GreedyFrames selection_frames = PrepareGreedyFrames(neutral, frames, options.greedy);
  frames.clear();
  summary->selection_frames = static_cast<int>(selection_frames.frames.size());
  summary->modes_kept = selection_frames.modes_kept;
  summary->modes_total = selection_frames.modes_total;
  summary->noise_sigma_mm = selection_frames.noise_sigma * mm_per_unit;
  summary->seconds_frames = watch.Seconds();
  LogInfo("select: rom-greedy on " + std::to_string(summary->selection_frames) + " of " +
          std::to_string(sequence.num_frames()) + " frames, " +
          std::to_string(summary->modes_kept) + " of " + std::to_string(summary->modes_total) +
          " PCA modes kept (noise estimated at " + FormatFixed(summary->noise_sigma_mm, 3) +
          " mm per axis)");

  watch = Stopwatch();
  std::vector<int> fixed;
  for (const auto& c : characteristic) fixed.push_back(c.vertex);
  const RbfOptions rbf;  // the evaluation's interpolant
  const GreedyPlacement placement =
      SelectGreedyPoints(sequence.topology(), adjacency, selection_frames, fixed,
                         options.selection.num_points, rbf, options.greedy);
  summary->base_points = placement.base_points;
  summary->round_points = placement.round_points;
  for (const double rms : placement.round_rms) summary->round_rms_mm.push_back(rms * mm_per_unit);
  summary->seconds_rounds = watch.Seconds();

  // The N-point layout's own residual on the selection frames.
  watch = Stopwatch();
  {
    const RbfInterpolator interpolator(sequence.topology(), neutral, placement.vertices, rbf,
                                       adjacency);
    const std::vector<PositionsD> out = interpolator.ReconstructFrames(
        FeatureRows(selection_frames.frames, placement.vertices));
    double sum = 0;
    for (size_t f = 0; f < out.size(); ++f) {
      sum += (out[f] - selection_frames.frames[f]).rowwise().squaredNorm().sum();
    }
    summary->final_rms_mm =
        std::sqrt(sum / (double(out.size()) * double(neutral.rows()))) * mm_per_unit;
  }
  summary->seconds_final = watch.Seconds();
  LogInfo("select: rom-greedy " + std::to_string(placement.vertices.size()) + " points (" +
          std::to_string(placement.base_points) + " base, " +
          std::to_string(placement.round_rms.size()) + " rounds), residual RMS " +
          FormatFixed(summary->round_rms_mm.empty() ? 0.0 : summary->round_rms_mm.front(), 4) +
          " -> " + FormatFixed(summary->final_rms_mm, 4) + " mm on the selection frames");

  Selection selection;
  std::vector<uint8_t> taken(sequence.num_vertices(), 0);
  AddCharacteristicPoints(characteristic, segments, &selection, &taken);
  for (size_t i = 0; i < placement.vertices.size(); ++i) {
    const int v = placement.vertices[i];
    if (taken[v]) continue;
    taken[v] = 1;
    FeaturePoint p;
    p.vertex = v;
    const bool base = static_cast<int>(i) < placement.base_points;
    p.role = base ? PointRole::kFarthest : PointRole::kGreedy;
    selection.points.push_back(p);
  }
  return selection;
}

SelectResult ComputeOn(const SelectInputs& inputs, const SelectOptions& options, const MeshSequence& sequence, double seconds_read) {
  SelectResult r;
  Stopwatch watch;
  r.num_frames = sequence.num_frames();
  r.num_vertices = sequence.num_vertices();
  const Mesh frame0_mesh = sequence.FrameMesh(0);
  r.mm_per_unit = ResolveMmPerUnit(frame0_mesh, inputs.mm_per_unit, inputs.landmarks,
                                   inputs.intercanthal_mm, inputs.population, &r.scale_source);
  std::vector<CharacteristicPoint> characteristic;
  if (!inputs.landmarks.empty()) {
    LandmarkSet landmarks = ReadLandmarks(inputs.landmarks);
    ResolveLandmarks(&landmarks, frame0_mesh, inputs.landmarks);
    for (const auto& l : landmarks.landmarks) characteristic.push_back({l.vertex, l.name});
  }
  options.selection.Check(r.num_vertices, static_cast<int>(characteristic.size()));
  const bool wants_motion = options.selection.quota == QuotaMode::kMotion;
  const bool rom_greedy = options.selection.strategy == SelectionStrategy::kRomGreedy;
  if (r.num_frames < 2 && rom_greedy) {
    throw InvalidInput("the sequence has one frame, but --strategy rom-greedy needs the frames of "
                       "a range of motion (its training frames)");
  }
  if (r.num_frames < 2 && (options.range_of_motion_mode == RangeOfMotionMode::kOn || wants_motion)) {
    throw InvalidInput("the sequence has one frame, but " +
                       std::string(wants_motion ? "--quota motion" : "--range-of-motion on") +
                       " needs the frames of a range of motion");
  }
  if (options.range_of_motion_mode == RangeOfMotionMode::kOn && characteristic.empty()) {
    throw InvalidInput("--range-of-motion on needs characteristic points (--landmarks)");
  }
  r.seconds_read = seconds_read + watch.Seconds();

  watch = Stopwatch();
  const VertexAdjacency adjacency = BuildAdjacency(sequence.topology());
  SequenceAnalysisOptions analysis_options = options.analysis;
  analysis_options.hk.patch_mm = options.analysis.curvature.patch_mm;
  r.analysis = AnalyzeSequence(sequence, adjacency, r.mm_per_unit, analysis_options);
  r.seconds_analysis = watch.Seconds();

  watch = Stopwatch();
  const PositionsD frame0 = sequence.Frame(0).cast<double>();
  r.refined = options.range_of_motion_mode != RangeOfMotionMode::kOff && r.num_frames > 1 &&
              !characteristic.empty();
  if (r.refined) {
    r.range_of_motion = RefineWithRangeOfMotion(adjacency, frame0, r.analysis.vertex_areas,
                                                r.analysis.base, r.analysis.edge_frequency,
                                                characteristic, r.mm_per_unit, options.range_of_motion);
    r.segments = r.range_of_motion.segments;
  } else {
    r.segments = r.analysis.base;
  }
  r.seconds_refine = watch.Seconds();

  watch = Stopwatch();
  if (rom_greedy) {
    r.selection = SelectRomGreedy(options, sequence, adjacency, r.segments, characteristic,
                                  r.mm_per_unit, &r.rom_greedy);
  } else {
    std::vector<double> weights;
    if (wants_motion) {
      weights = SegmentMotionWeights(r.segments, r.analysis.vertex_areas,
                                     VertexMotionRms(sequence, r.analysis.vertex_areas));
    }
    r.selection = SelectFeaturePoints(adjacency, frame0, r.analysis.vertex_areas, r.segments,
                                      characteristic, weights, options.selection);
  }
  std::vector<int> vertices;
  for (const auto& p : r.selection.points) vertices.push_back(p.vertex);
  r.coverage_radius_mm = CoverageRadius(adjacency, frame0, vertices) * r.mm_per_unit;
  r.coverage_bound_mm =
      2.0 * std::sqrt(r.analysis.vertex_areas.sum() / vertices.size()) * r.mm_per_unit;
  r.seconds_select = watch.Seconds();
  return r;
}

MeshSequence LoadInputSequence(const SelectInputs& inputs, const SelectOptions& options) {
  inputs.Check();
  options.Check();
  return LoadSequence(inputs.sequence, inputs.cache, inputs.frames);
}

}  // namespace

SelectResult ComputeSelection(const SelectInputs& inputs, const SelectOptions& options) {
  Stopwatch watch;
  const MeshSequence sequence = LoadInputSequence(inputs, options);
  return ComputeOn(inputs, options, sequence, watch.Seconds());
}

namespace {

// feature_points.json's content (select/feature_points_file.h): the points with their
// positions in the first frame, the segments with their quotas in mm^2.
FeaturePointsFile SelectionFile(const SelectOptions& options, const SelectResult& r,
                                const PositionsD& frame0) {
  FeaturePointsFile file;
  file.requested = options.selection.num_points;
  file.strategy = ToString(options.selection.strategy);
  file.quota = ToString(options.selection.quota);
  file.mm_per_unit = r.mm_per_unit;
  for (const auto& p : r.selection.points) {
    FeaturePointEntry e;
    e.vertex = p.vertex;
    e.role = ToString(p.role);
    e.segment = p.segment;
    e.name = p.name;
    e.position = Eigen::Vector3d(frame0(p.vertex, 0), frame0(p.vertex, 1), frame0(p.vertex, 2));
    file.points.push_back(e);
  }
  file.segments.emplace();
  const double mm2 = r.mm_per_unit * r.mm_per_unit;
  for (const auto& q : r.selection.quotas) {
    file.segments->push_back({q.segment, ToString(HkClass(r.segments.segment_class[q.segment])),
                              q.area * mm2, q.weight, q.vertices, q.landmarks, q.quota});
  }
  return file;
}

std::vector<float> ToVector(const Eigen::VectorXf& x) {
  return std::vector<float>(x.data(), x.data() + x.size());
}

}  // namespace

SelectResult RunSelect(const SelectInputs& inputs_in, const SelectOptions& options) {
  // The output folder is checked before the work and written as a whole (core/output_folder.h).
  const OutputFolderOptions out_options{"select",
                                        inputs_in.force,
                                        {inputs_in.sequence, inputs_in.cache, inputs_in.landmarks},
                                        false,
                                        inputs_in.out_flag};
  CheckOutputFolder(inputs_in.out_dir, out_options);
  Stopwatch read_watch;
  const MeshSequence sequence = LoadInputSequence(inputs_in, options);
  SelectResult r = ComputeOn(inputs_in, options, sequence, read_watch.Seconds());
  Stopwatch watch;
  // Everything is computed: now write into the staging folder.
  {
    const std::filesystem::path parent =
        std::filesystem::absolute(inputs_in.out_dir).lexically_normal().parent_path();
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
    if (ec) throw IoError("cannot create " + parent.string() + ": " + ec.message());
  }
  StagingFolder staging(inputs_in.out_dir, out_options);
  SelectInputs inputs = inputs_in;
  inputs.out_dir = staging.dir();
  const Mesh mesh = sequence.FrameMesh(0);
  const PositionsD frame0 = sequence.Frame(0).cast<double>();

  const FeaturePointsFile points = SelectionFile(options, r, frame0);
  WriteFeaturePoints(inputs.out_dir + "/" + FileName(SessionFile::kFeaturePoints), points);

  VertexProperties curvature;
  curvature.AddFloat("H", ToVector(r.analysis.frame0.H));
  curvature.AddFloat("K", ToVector(r.analysis.frame0.K));
  curvature.AddFloat("k1", ToVector(r.analysis.frame0.k1));
  curvature.AddFloat("k2", ToVector(r.analysis.frame0.k2));
  curvature.AddUchar("hk_class", r.analysis.frame0_class);
  WriteMesh(inputs.out_dir + "/curvature.ply", mesh, curvature);

  VertexProperties segments;
  segments.AddInt("segment", std::vector<int32_t>(r.segments.segment_of.begin(),
                                                  r.segments.segment_of.end()));
  segments.colors = SegmentColours(r.segments);
  WriteMesh(inputs.out_dir + "/segments.ply", mesh, segments);

  if (options.write_picture) {
    WriteSelectionPicture(inputs.out_dir + "/" + FileName(SessionFile::kSelectionPicture), mesh,
                          r.segments, r.selection, r.refined ? &r.range_of_motion : nullptr);
  }
  r.seconds_write = watch.Seconds();

  json report;
  report["input"] = {{"sequence", inputs.sequence}, {"cache", inputs.cache},
                     {"landmarks", inputs.landmarks}, {"frames", r.num_frames},
                     {"vertices", r.num_vertices}};
  report["scale"] = {{"mm_per_unit", r.mm_per_unit}, {"source", r.scale_source}};
  const auto& c = options.analysis.curvature;
  report["parameters"] = {
      {"points", options.selection.num_points},
      {"strategy", ToString(options.selection.strategy)},
      {"quota", ToString(options.selection.quota)},
      {"seed", options.selection.seed},
      {"curvature", {{"patch_mm", c.patch_mm}, {"max_rings", c.max_rings},
                     {"fit", ToString(c.fit)}, {"param", ToString(c.param)}}},
      {"hk", {{"eps_h_per_mm", options.analysis.hk.EpsH()}, {"eps_k_per_mm2", options.analysis.hk.EpsK()}}},
      {"min_segment_area_mm2", options.analysis.segmentation.min_area_mm2},
      {"range_of_motion", r.refined}};
  report["segmentation"] = {{"raw_regions_frame0_modal", r.analysis.base.raw_regions},
                            {"base_segments", r.analysis.base.num_segments()},
                            {"segments", r.segments.num_segments()},
                            {"segments_per_frame", r.analysis.frame_segments},
                            {"range_of_motion_curves", r.range_of_motion.curves.size()}};
  report["range_of_motion_curves"] = nlohmann::json::array();
  for (const auto& c : r.range_of_motion.curves) {
    report["range_of_motion_curves"].push_back(
        {{"cluster", c.cluster}, {"from_point", c.from_point}, {"to_point", c.to_point},
         {"path_vertices", c.path.size()}, {"rms_fit_mm", c.rms_fit_mm},
         {"max_path_distance_mm", c.max_path_distance_mm}, {"rejected", c.rejected}});
  }
  report["coverage"] = {{"radius_mm", r.coverage_radius_mm}, {"bound_mm", r.coverage_bound_mm}};
  if (options.selection.strategy == SelectionStrategy::kRomGreedy) {
    const RomGreedySummary& g = r.rom_greedy;
    json rounds = json::array();
    for (size_t i = 0; i < g.round_points.size(); ++i) {
      rounds.push_back({{"points", g.round_points[i]}, {"residual_rms_mm", g.round_rms_mm[i]}});
    }
    report["rom_greedy"] = {
        {"options", {{"base_fraction", options.greedy.base_fraction}, {"growth", options.greedy.growth},
                     {"spacing", options.greedy.spacing}, {"max_frames", options.greedy.max_frames},
                     {"denoise", options.greedy.denoise}}},
        {"interpolant", RbfKernelName(RbfOptions().kernel)},
        {"selection_frames", g.selection_frames},
        {"pca_modes_kept", g.modes_kept},
        {"pca_modes_total", g.modes_total},
        {"noise_sigma_mm", g.noise_sigma_mm},
        {"base_points", g.base_points},
        {"rounds", rounds},
        {"final_residual_rms_mm", g.final_rms_mm},
        {"timings_s",
         {{"frames", g.seconds_frames}, {"rounds", g.seconds_rounds}, {"final", g.seconds_final}}}};
  }
  report["timings_s"] = {{"read", r.seconds_read}, {"analysis", r.seconds_analysis},
                         {"refine", r.seconds_refine}, {"select", r.seconds_select},
                         {"write", r.seconds_write}};
  // The segments as feature_points.json has them (one writer: select/feature_points_file.h).
  report["segments"] = FeaturePointsJson(points)["segments"];
  WriteJsonWithTimings(inputs.out_dir + "/" + FileName(SessionFile::kSelectReport), report, 1);
  staging.Commit();
  return r;
}

std::string SelectResult::ToText() const {
  std::ostringstream out;
  int counts[6] = {0, 0, 0, 0, 0, 0};
  for (const auto& p : selection.points) ++counts[static_cast<int>(p.role)];
  out << "sequence        " << num_vertices << " vertices x " << num_frames << " frames\n";
  out << "scale           " << mm_per_unit << " mm per unit, from " << scale_source << "\n";
  out << "segments        " << analysis.base.raw_regions << " raw regions -> "
      << analysis.base.num_segments() << " after merging";
  if (refined) {
    int cutting = 0;
    for (const auto& c : range_of_motion.curves) cutting += !c.rejected && !c.path.empty();
    out << " -> " << segments.num_segments() << " after range-of-motion refinement (" << cutting
        << " of " << range_of_motion.curves.size() << " curves cut)";
  }
  out << "\n";
  out << "points          " << selection.points.size() << ": " << counts[0] << " landmarks, "
      << counts[1] << " deepest, " << counts[2] << " edge, " << counts[3] << " farthest";
  if (counts[4] > 0) out << ", " << counts[4] << " sampled";
  if (counts[5] > 0) out << ", " << counts[5] << " greedy";
  out << "\n";
  if (!rom_greedy.round_points.empty()) {
    out << "rom-greedy      " << rom_greedy.base_points << " base points, "
        << rom_greedy.round_points.size() << " rounds on " << rom_greedy.selection_frames
        << " selection frames (" << rom_greedy.modes_kept << " of " << rom_greedy.modes_total
        << " PCA modes); residual RMS " << rom_greedy.round_rms_mm.front() << " -> "
        << rom_greedy.final_rms_mm << " mm\n";
  }
  out << "coverage        every vertex within " << coverage_radius_mm
      << " mm (along edges) of a point; 2 sqrt(area/N) = " << coverage_bound_mm << " mm\n";
  out << "time            read " << seconds_read << " s, curvature+segments " << seconds_analysis
      << " s, refinement " << seconds_refine << " s, selection " << seconds_select << " s, write "
      << seconds_write << " s\n";
  return out.str();
}

}  // namespace facecap
