#include "pipeline/run_config.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/yaml_config.h"
#include "export/export_stage.h"

namespace facecap {

namespace {

using Reader = std::function<void(const YamlConfig&, const YAML::Node& map,
                                  const std::string& where, const std::string& leaf, RunConfig*)>;

struct KeyEntry {
  RunConfigKey meta;
  Reader read;
};

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

std::string RangeText(double lo, double hi) {
  const double big = 1e15;
  if (lo <= -big && hi >= big) return "";
  if (hi >= big) return ">= " + FormatNumber(lo);
  if (lo <= -big) return "<= " + FormatNumber(hi);
  return FormatNumber(lo) + " .. " + FormatNumber(hi);
}

constexpr double kAny = 1e300;

template <typename T, typename Access>
KeyEntry Number(const char* section, const char* key, Access access, double lo, double hi,
                const char* comment) {
  KeyEntry e;
  e.meta.section = section;
  e.meta.key = key;
  e.meta.comment = comment;
  e.meta.range = std::is_same_v<T, bool>          ? "true | false"
                 : std::is_same_v<T, std::string> ? ""
                                                  : RangeText(lo, hi);
  e.meta.print = [access](const RunConfig& c) -> std::string {
    const T v = access(const_cast<RunConfig&>(c));
    if constexpr (std::is_same_v<T, bool>) {
      return v ? "true" : "false";
    } else if constexpr (std::is_same_v<T, std::string>) {
      return Quote(v);
    } else {
      return FormatNumber(static_cast<double>(v));
    }
  };
  e.read = [access, lo, hi](const YamlConfig& yaml, const YAML::Node& map, const std::string& where,
                            const std::string& leaf, RunConfig* c) {
    T v{};
    yaml.Get(map, where, leaf, &v);
    if constexpr (!std::is_same_v<T, bool> && !std::is_same_v<T, std::string>) {
      const double d = static_cast<double>(v);
      if (!std::isfinite(d) || d < lo || d > hi) {
        yaml.Fail(map[leaf], YamlConfig::Name(where, leaf),
                  "must be " + RangeText(lo, hi) + ", got " + FormatNumber(d));
      }
    }
    access(*c) = v;
  };
  return e;
}

template <typename E, typename Access>
KeyEntry Choice(const char* section, const char* key, Access access,
                std::vector<std::pair<std::string, E>> names, const char* comment) {
  KeyEntry e;
  e.meta.section = section;
  e.meta.key = key;
  e.meta.comment = comment;
  for (const auto& [name, value] : names) {
    e.meta.range += (e.meta.range.empty() ? "" : " | ") + name;
  }
  e.meta.print = [access, names](const RunConfig& c) -> std::string {
    const E v = access(const_cast<RunConfig&>(c));
    for (const auto& [name, value] : names) {
      if (value == v) return name;
    }
    return "?";
  };
  const std::string range = e.meta.range;
  e.read = [access, names, range](const YamlConfig& yaml, const YAML::Node& map,
                                  const std::string& where, const std::string& leaf, RunConfig* c) {
    std::string text;
    yaml.Get(map, where, leaf, &text);
    for (const auto& [name, value] : names) {
      if (name == text) {
        access(*c) = value;
        return;
      }
    }
    yaml.Fail(map[leaf], YamlConfig::Name(where, leaf), "must be " + range + ", got " + text);
  };
  return e;
}

// A list of numbers or strings: a YAML sequence (flow `[2, 5]` or block), printed in flow style.
template <typename T, typename Access>
KeyEntry List(const char* section, const char* key, Access access, double lo, double hi,
              const char* comment) {
  KeyEntry e;
  e.meta.section = section;
  e.meta.key = key;
  e.meta.comment = comment;
  e.meta.range = std::is_same_v<T, std::string> ? "" : "each " + RangeText(lo, hi);
  e.meta.print = [access](const RunConfig& c) -> std::string {
    std::string out = "[";
    for (const T& v : access(const_cast<RunConfig&>(c))) {
      if (out.size() > 1) out += ", ";
      if constexpr (std::is_same_v<T, std::string>)
        out += v;
      else
        out += FormatNumber(static_cast<double>(v));
    }
    return out + "]";
  };
  e.read = [access, lo, hi](const YamlConfig& yaml, const YAML::Node& map, const std::string& where,
                            const std::string& leaf, RunConfig* c) {
    const YAML::Node node = map[leaf];
    const std::string name = YamlConfig::Name(where, leaf);
    if (!node.IsSequence()) yaml.Fail(node, name, "expected a list ([a, b, ...])");
    std::vector<T> values;
    for (size_t i = 0; i < node.size(); ++i) {
      const std::string item = name + "[" + std::to_string(i) + "]";
      T v{};
      bool ok = node[i].IsScalar();
      if (ok) {
        try {
          v = node[i].as<T>();
        } catch (const YAML::Exception&) {
          ok = false;
        }
      }
      if (!ok) {
        yaml.Fail(node[i], item,
                  std::is_same_v<T, std::string> ? "expected a string" : "expected a number");
      }
      if constexpr (!std::is_same_v<T, std::string>) {
        if (!std::isfinite(static_cast<double>(v)) || v < lo || v > hi) {
          yaml.Fail(node[i], item, "must be " + RangeText(lo, hi) + ", got " + FormatNumber(v));
        }
      }
      values.push_back(v);
    }
    access(*c) = values;
  };
  return e;
}

// One key per field: the key is the field's path in the section's Options struct.
#define FACECAP_NUM(T, SECTION, FIELD, LO, HI, COMMENT) \
  Number<T>(                                            \
      #SECTION, #FIELD, [](RunConfig& c) -> T& { return c.SECTION.FIELD; }, LO, HI, COMMENT)
#define FACECAP_CHOICE(E, SECTION, FIELD, NAMES, COMMENT) \
  Choice<E>(                                              \
      #SECTION, #FIELD, [](RunConfig& c) -> E& { return c.SECTION.FIELD; }, NAMES, COMMENT)
#define FACECAP_LIST(T, SECTION, FIELD, LO, HI, COMMENT)                                         \
  List<T>(                                                                                       \
      #SECTION, #FIELD, [](RunConfig& c) -> std::vector<T>& { return c.SECTION.FIELD; }, LO, HI, \
      COMMENT)
// The export: section lives in RunConfig::export_ (export is a C++ keyword).
#define FACECAP_EXPORT(T, FIELD, LO, HI, COMMENT) \
  Number<T>(                                      \
      "export", #FIELD, [](RunConfig& c) -> T& { return c.export_.FIELD; }, LO, HI, COMMENT)

std::vector<KeyEntry> MakeTable() {
  using P = std::vector<std::pair<std::string, FlowPreset>>;
  using S = std::vector<std::pair<std::string, SgbmMode>>;
  using L = std::vector<std::pair<std::string, LaplacianWeights>>;
  using R = std::vector<std::pair<std::string, SmoothnessReference>>;
  using ST = std::vector<std::pair<std::string, SelectionStrategy>>;
  using Q = std::vector<std::pair<std::string, QuotaMode>>;
  using RM = std::vector<std::pair<std::string, RangeOfMotionMode>>;
  using CF = std::vector<std::pair<std::string, CurvatureFit>>;
  using PA = std::vector<std::pair<std::string, Parameterization>>;
  using RK = std::vector<std::pair<std::string, RbfKernel>>;
  return {
      // capture (capture/capture_stage.h, capture/sync.h, capture/calibration.h)
      FACECAP_NUM(int, capture, calibration_stride, 1, 1000,
                  "use every n-th synchronized frame of the calibration take"),
      FACECAP_NUM(double, capture, sync.min_flash_ratio, 1.0, 100,
                  "a flash is a frame this many times as bright as its brighter neighbour"),
      FACECAP_NUM(double, capture, sync.min_flash_dominance, 1.0, 1000,
                  "... standing out this many times as much as any other frame"),
      FACECAP_NUM(int, capture, sync.max_offset_frames, 0, 100000,
                  "brightness sync: lags searched, +-frames"),
      FACECAP_NUM(double, capture, sync.min_correlation, -1, 1,
                  "brightness sync: the lowest normalised correlation accepted"),
      FACECAP_NUM(int, capture, sync.sample_step, 1, 1000,
                  "brightness is sampled on every step-th pixel of every step-th row"),
      FACECAP_NUM(int, capture, calibration.min_corners_per_view, 4, 100000,
                  "a frame is a view when at least this many board corners are found"),
      FACECAP_NUM(int, capture, calibration.min_views_per_camera, 3, 100000,
                  "views of the board every camera needs"),
      FACECAP_NUM(int, capture, calibration.max_initialization_views, 3, 100000,
                  "views used by cv::calibrateCamera to initialise each camera"),
      FACECAP_NUM(double, capture, calibration.max_rms_px, 0, 1000,
                  "refuse a calibration whose reprojection RMS exceeds this in any camera, px"),
      FACECAP_NUM(double, capture, calibration.robust_loss_px, 0, 1000,
                  "Huber loss scale of the bundle adjustment, px"),
      FACECAP_NUM(double, capture, calibration.outlier_px, 0, 1000,
                  "corners beyond this error are dropped and the adjustment repeated (0 = keep)"),
      FACECAP_NUM(bool, capture, calibration.fix_k3, 0, 0, "hold k3 (the r^6 term) at 0"),
      FACECAP_NUM(bool, capture, calibration.fix_tangential, 0, 0,
                  "hold p1 and p2 (tangential distortion) at 0"),
      FACECAP_NUM(int, capture, calibration.max_iterations, 1, 100000,
                  "iteration limit of each bundle adjustment"),
      FACECAP_NUM(int, capture, calibration.world_board_frame, -1, 1e9,
                  "world frame: -1 = camera 0's; k = the board in calibration frame k"),

      // reconstruct (reconstruct/reconstruct_stage.h and the headers of its steps)
      FACECAP_NUM(int, reconstruct, first_frame, -1, 1e9,
                  "first synchronized frame, the reference (-1 = session frames.first)"),
      FACECAP_NUM(int, reconstruct, frame_count, -1, 1e9,
                  "frames to reconstruct (-1 = session frames.count, else to the end)"),
      FACECAP_NUM(bool, reconstruct, check_rig, 0, 0,
                  "check the rig against the reference frame with COLMAP first"),
      FACECAP_NUM(bool, reconstruct, depth_range_from_sparse, 0, 0,
                  "with the check: depth range of the matching from COLMAP's sparse points"),
      FACECAP_NUM(double, reconstruct, depth_margin_mm, 0, 1e5,
                  "... widened by this on both sides, mm"),
      FACECAP_NUM(int, reconstruct, overlay_camera, -1, 1000,
                  "camera shown in overlay.png (-1 = the middle one)"),
      FACECAP_NUM(int, reconstruct, rig_check.num_threads, -1, 1024,
                  "COLMAP threads for SIFT, matching, triangulation (-1 = all cores)"),
      FACECAP_NUM(int, reconstruct, rig_check.max_features, 100, 1e6,
                  "SIFT features per image at most"),
      FACECAP_NUM(double, reconstruct, rig_check.max_median_error_px, 0, 1000,
                  "every camera's median reprojection error in the check must stay below, px"),
      FACECAP_NUM(int, reconstruct, rig_check.min_points, 1, 1e9,
                  "fewer sparse points than this is an error"),
      FACECAP_NUM(std::string, reconstruct, rig_check.run.executable, 0, 0,
                  "the COLMAP program (a name in PATH or a path), for every COLMAP step"),
      FACECAP_NUM(double, reconstruct, stereo.min_depth_mm, 1, 1e6,
                  "nearest depth of the face, mm (without the rig check)"),
      FACECAP_NUM(double, reconstruct, stereo.max_depth_mm, 1, 1e6,
                  "farthest depth of the face, mm (without the rig check)"),
      FACECAP_NUM(double, reconstruct, stereo.rectified_scale, 0.1, 4,
                  "size of the rectified images relative to the cameras'"),
      FACECAP_CHOICE(SgbmMode, reconstruct, stereo.mode,
                     (S{{"three_way", SgbmMode::kThreeWay},
                        {"hh", SgbmMode::kHH},
                        {"five_path", SgbmMode::kFivePath}}),
                     "semi-global matching mode (cv::StereoSGBM)"),
      FACECAP_NUM(int, reconstruct, stereo.block_size, 1, 11, "matching block side, odd, px"),
      FACECAP_NUM(double, reconstruct, stereo.penalty_small, 0, 1e4,
                  "SGBM P1 per unit of block area (disparity change of one pixel)"),
      FACECAP_NUM(double, reconstruct, stereo.penalty_large, 0, 1e4,
                  "SGBM P2 per unit of block area (larger jumps), > penalty_small"),
      FACECAP_NUM(int, reconstruct, stereo.prefilter_cap, 1, 63, "clip of the prefiltered image"),
      FACECAP_NUM(int, reconstruct, stereo.uniqueness_ratio, 0, 100,
                  "the best match must beat the second best by this percentage (0 = off)"),
      FACECAP_NUM(int, reconstruct, stereo.speckle_window_px, 0, 1e6,
                  "speckle filter region size, px (0 = off)"),
      FACECAP_NUM(int, reconstruct, stereo.speckle_range_px, 0, 1000,
                  "speckle filter disparity variation, px"),
      FACECAP_NUM(double, reconstruct, stereo.min_texture_grey, 0, 255,
                  "no depth where the block's grey level deviation is below this (0 = off)"),
      FACECAP_NUM(int, reconstruct, stereo.subpixel_radius_px, 0, 20,
                  "sub-pixel refinement window radius, px (0 = SGBM's estimate)"),
      FACECAP_NUM(double, reconstruct, stereo.left_right_tolerance_px, 0, 100,
                  "left-right check tolerance, px"),
      FACECAP_NUM(int, reconstruct, stereo.edge_erosion_px, 0, 100,
                  "disparities this close to a pixel without one are removed (0 = off)"),
      FACECAP_NUM(int, reconstruct, stereo.pyramid_levels, 0, 4,
                  "coarse-to-fine matching where the full-resolution one finds no texture: pyramid "
                  "levels (0 = off)"),
      FACECAP_NUM(int, reconstruct, stereo.coarse_block_size, 3, 11,
                  "matching block side at the coarsest level, odd, px"),
      FACECAP_NUM(double, reconstruct, stereo.coarse_penalty_large, 0, 1e4,
                  "smoothness penalty P2 per block area at the coarsest level"),
      FACECAP_NUM(double, reconstruct, stereo.coarse_min_texture_grey, 0, 255,
                  "least grey-level std of a coarse block"),
      FACECAP_NUM(int, reconstruct, stereo.coarse_refine_radius_px, 1, 7,
                  "window radius of the refinement at each finer level, px"),
      FACECAP_NUM(double, reconstruct, stereo.coarse_max_sigma_px, 0, 100,
                  "largest standard error of a refined disparity, px"),
      FACECAP_NUM(double, reconstruct, stereo.agreement_mm, 0, 1e4,
                  "depths of a camera's two pairs agreeing within this are averaged, mm"),
      FACECAP_NUM(bool, reconstruct, stereo.keep_single_pair, 0, 0,
                  "keep depths that only one pair gives"),
      FACECAP_NUM(int, reconstruct, stereo.normal_radius_px, 1, 50,
                  "normals: plane-fit window radius, px"),
      FACECAP_NUM(double, reconstruct, stereo.normal_depth_gap_mm, 0, 1e4,
                  "normals: leave out points whose depth differs by more than this, mm"),
      FACECAP_NUM(int, reconstruct, dense.overlap_step_px, 1, 1000,
                  "fusion's image overlap: every n-th pixel of each view"),
      FACECAP_NUM(double, reconstruct, dense.overlap_depth_tolerance, 0, 1,
                  "fusion's image overlap: relative depth agreement"),
      FACECAP_NUM(int, reconstruct, fusion.min_num_pixels, 1, 1000,
                  "a fused point needs this many consistent pixels"),
      FACECAP_NUM(double, reconstruct, fusion.max_reproj_error_px, 0, 1000,
                  "fusion consistency: reprojection error, px"),
      FACECAP_NUM(double, reconstruct, fusion.max_depth_error, 0, 1,
                  "fusion consistency: relative depth error"),
      FACECAP_NUM(double, reconstruct, fusion.max_normal_error_deg, 0, 180,
                  "fusion consistency: normal angle, degrees"),
      FACECAP_NUM(int, reconstruct, fusion.num_threads, -1, 1024,
                  "fusion threads (-1 = all cores)"),
      FACECAP_NUM(int, reconstruct, poisson.depth, 1, 16, "Poisson octree depth"),
      FACECAP_NUM(double, reconstruct, poisson.trim, 0, 100,
                  "trimming of low-density surface (0 = none)"),
      FACECAP_NUM(int, reconstruct, poisson.num_threads, -1, 1024,
                  "Poisson threads (-1 = all cores)"),
      FACECAP_NUM(double, reconstruct, cleanup.max_distance_mm, 0, 1e4,
                  "keep faces whose vertices lie within this of a fused point, mm"),
      FACECAP_NUM(double, reconstruct, cleanup.fill_distance_mm, 0, 1e4,
                  "keep Poisson's surface as filled within this distance of the points where they "
                  "surround it, mm (0 = off)"),
      FACECAP_NUM(double, reconstruct, cleanup.fill_max_angle_degrees, 0, 180,
                  "points surround a vertex when they leave no empty angle wider than this around "
                  "it, degrees"),
      FACECAP_NUM(double, reconstruct, cleanup.max_hole_perimeter_mm, 0, 1e4,
                  "but keep enclosed gaps of such faces shorter than this around, mm (0 = none)"),
      FACECAP_NUM(bool, reconstruct, cleanup.keep_largest_component, 0, 0,
                  "keep only the connected component of largest area"),
      FACECAP_NUM(int, reconstruct, cleanup.target_vertices, 0, 1e8,
                  "vertex count of the reference mesh (0 = no decimation)"),
      FACECAP_NUM(double, reconstruct, cleanup.boundary_weight, 0, 1e9,
                  "decimation: weight of the boundary quadrics"),
      FACECAP_NUM(double, reconstruct, cleanup.max_normal_deviation_degrees, 1, 180,
                  "decimation: refuse collapses that turn a normal by more, degrees"),
      FACECAP_CHOICE(FlowPreset, reconstruct, tracking.flow_preset,
                     (P{{"fine", FlowPreset::kFine}, {"medium", FlowPreset::kMedium}}),
                     "optical flow: fine (full resolution) or medium (faster)"),
      FACECAP_NUM(int, reconstruct, tracking.flow_margin_px, 0, 10000,
                  "flow box: the face's projection grown by this, px"),
      FACECAP_NUM(double, reconstruct, tracking.min_facing_cosine, -1, 1,
                  "visibility: normal against line of sight, lowest cosine"),
      FACECAP_NUM(double, reconstruct, tracking.depth_tolerance_mm, 0, 1e4,
                  "visibility: occlusion tolerance, mm"),
      FACECAP_NUM(double, reconstruct, tracking.image_margin_px, 0, 1e4,
                  "projections closer to the image border are not used, px"),
      FACECAP_NUM(int, reconstruct, tracking.large_patch_radius_px, 0, 30,
                  "where the flow's patch has too little texture: Lucas-Kanade over windows of "
                  "this radius, px (0 = off)"),
      FACECAP_NUM(bool, reconstruct, tracking.velocity_seed, 0, 0,
                  "seed the frame-to-frame flow with the last frame's motion"),
      FACECAP_NUM(int, reconstruct, tracking.patch_radius_px, 0, 50,
                  "flow check patch radius, px (0 = no test)"),
      FACECAP_NUM(double, reconstruct, tracking.min_gradient, 0, 255,
                  "flow check: lowest texture (RMS gradient, grey levels per px)"),
      FACECAP_NUM(double, reconstruct, tracking.min_correlation, -1, 1,
                  "flow check: lowest normalised cross-correlation"),
      FACECAP_NUM(double, reconstruct, tracking.anchor_weight, 0, 1,
                  "weight of the flow from the reference frame in the blend"),
      FACECAP_NUM(double, reconstruct, tracking.anchor_agreement_px, 0, 1e4,
                  "largest disagreement at which the anchor flow is used, px"),
      FACECAP_NUM(double, reconstruct, tracking.reanchor_margin, -1, 2,
                  "beyond it, the anchor alone where it matches frame 0 better by this (-1 off)"),
      FACECAP_NUM(int, reconstruct, tracking.triangulation.min_views, 2, 64,
                  "tracking targets: views needed"),
      FACECAP_NUM(double, reconstruct, tracking.triangulation.max_residual_px, 0, 1e4,
                  "tracking targets: drop the worst view while its residual exceeds this, px"),
      FACECAP_NUM(int, reconstruct, tracking.triangulation.gauss_newton_iterations, 0, 100,
                  "tracking targets: Gauss-Newton iterations"),
      FACECAP_NUM(double, reconstruct, tracking.residual_scale_px, 0, 1e4,
                  "confidence weight's residual scale, px"),
      FACECAP_NUM(double, reconstruct, tracking.smoothing_length_mm, 0, 1e4,
                  "length over which the displacement is smoothed, mm"),
      FACECAP_CHOICE(
          LaplacianWeights, reconstruct, tracking.laplacian,
          (L{{"cotangent", LaplacianWeights::kCotangent}, {"uniform", LaplacianWeights::kUniform}}),
          "Laplacian weights of the smoothness"),
      FACECAP_CHOICE(SmoothnessReference, reconstruct, tracking.smoothness_reference,
                     (R{{"previous_frame", SmoothnessReference::kPreviousFrame},
                        {"reference_frame", SmoothnessReference::kReferenceFrame}}),
                     "smooth each frame's motion or the displacement from the reference"),
      FACECAP_NUM(double, reconstruct, tracking.membrane_stretch, 0, 100,
                  "triangles stretched beyond this are membranes (0 = off)"),
      FACECAP_NUM(double, reconstruct, tracking.boundary_smoothness, 0, 1,
                  "weight of the boundary vertices' smoothness rows"),
      FACECAP_NUM(double, reconstruct, tracking.temporal_weight, 0, 1e6,
                  "pull towards the previous frame's positions"),
      FACECAP_NUM(double, reconstruct, tracking.robust_scale_mm, 0, 1e4,
                  "robust solve: Cauchy scale, mm"),
      FACECAP_NUM(int, reconstruct, tracking.robust_iterations, 0, 100,
                  "robust solve: reweighting iterations (0 = plain least squares)"),

      // landmarks (landmarks/landmarks_stage.h)
      FACECAP_NUM(int, landmarks, frames, 1, 1e6,
                  "sequence frames used, spread evenly over the sequence"),
      FACECAP_NUM(std::string, landmarks, detector.model_path, 0, 0,
                  "dlib 68-point model file (\"\" = the libdlib-data default)"),
      FACECAP_NUM(int, landmarks, detector.upsample, 0, 4,
                  "double the images this many times before face detection"),
      FACECAP_NUM(double, landmarks, detector.min_score, -10, 10,
                  "lowest face detector score kept"),
      FACECAP_NUM(int, landmarks, multiview.triangulation.min_views, 2, 64,
                  "views a landmark needs"),
      FACECAP_NUM(double, landmarks, multiview.triangulation.max_residual_px, 0, 1e4,
                  "drop the worst view while its reprojection residual exceeds this, px"),
      FACECAP_NUM(int, landmarks, multiview.triangulation.gauss_newton_iterations, 0, 100,
                  "triangulation Gauss-Newton iterations"),
      FACECAP_NUM(double, landmarks, multiview.max_surface_distance_mm, 0, 1e4,
                  "a triangulated point this far from the mesh is not snapped onto it, mm"),
      FACECAP_NUM(double, landmarks, multiview.max_rig_distance_mm, 0, 1e4,
                  "where every frame's point lies off the mesh: from the views and rig alone "
                  "within this distance, mm (0 = off)"),
      FACECAP_NUM(bool, landmarks, multiview.fit_on_surface, 0, 0,
                  "after snapping, fit the surface point to the detections"),
      FACECAP_NUM(double, landmarks, multiview.max_frame_deviation_mm, 0, 1e4,
                  "reject a frame's estimate this far from the median over the frames, mm"),
      FACECAP_NUM(double, landmarks, multiview.max_view_bias_px, 0, 1e4,
                  "leave out a landmark's most biased camera beyond this, px (0 = off)"),
      FACECAP_NUM(std::string, landmarks, anthropometry_path, 0, 0,
                  "anthropometry table (\"\" = configs/anthropometry.yaml)"),
      FACECAP_NUM(std::string, landmarks, population, 0, 0,
                  "population for the intercanthal width (\"\" = the table's default)"),
      FACECAP_NUM(bool, landmarks, mesh_only_check, 0, 0,
                  "cross-check the eye corners with the mesh-only method on frame 0"),
      FACECAP_NUM(double, landmarks, mesh_only_warning_mm, 0, 1e4,
                  "warn when the two disagree by more than this, mm"),

      // select (select/select_stage.h)
      FACECAP_NUM(int, select, selection.num_points, 1, 1e8,
                  "N feature points, including the characteristic points"),
      FACECAP_CHOICE(SelectionStrategy, select, selection.strategy,
                     (ST{{"paper", SelectionStrategy::kPaper},
                         {"fps", SelectionStrategy::kFarthest},
                         {"random", SelectionStrategy::kRandom},
                         {"rom-greedy", SelectionStrategy::kRomGreedy}}),
                     "paper (segments), fps (farthest-point), random or rom-greedy (the layout "
                     "for the training-free interpolant, on the range of motion)"),
      FACECAP_CHOICE(QuotaMode, select, selection.quota,
                     (Q{{"area", QuotaMode::kArea}, {"motion", QuotaMode::kMotion}}),
                     "segment quotas by area (the paper) or by area times motion"),
      FACECAP_NUM(uint32_t, select, selection.seed, 0, 4294967295.0, "seed of the random strategy"),
      FACECAP_NUM(double, select, analysis.curvature.patch_mm, 0.01, 1000,
                  "curvature patch diameter, mm"),
      FACECAP_NUM(int, select, analysis.curvature.max_rings, 1, 50, "largest curvature patch"),
      FACECAP_CHOICE(CurvatureFit, select, analysis.curvature.fit,
                     (CF{{"quadric", CurvatureFit::kQuadric}, {"cubic", CurvatureFit::kCubic}}),
                     "curvature polynomial"),
      FACECAP_CHOICE(Parameterization, select, analysis.curvature.param,
                     (PA{{"projection", Parameterization::kProjection},
                         {"intrinsic", Parameterization::kIntrinsic}}),
                     "curvature parameterization"),
      FACECAP_NUM(double, select, analysis.hk.flat_sagitta_mm, 0, 100,
                  "HK zero bands: curvature whose sagitta over the patch is below this is zero"),
      FACECAP_NUM(double, select, analysis.segmentation.min_area_mm2, 0, 1e6,
                  "segments smaller than this merge into a neighbour, mm^2"),
      FACECAP_CHOICE(RangeOfMotionMode, select, range_of_motion_mode,
                     (RM{{"auto", RangeOfMotionMode::kAuto},
                         {"on", RangeOfMotionMode::kOn},
                         {"off", RangeOfMotionMode::kOff}}),
                     "edge refinement over the frames"),
      FACECAP_NUM(double, select, range_of_motion.min_edge_frequency, 0, 1,
                  "range of motion: fraction of frames an edge must appear in"),
      FACECAP_NUM(double, select, range_of_motion.dbscan_eps_mm, 0, 1e4,
                  "range of motion: DBSCAN radius, mm"),
      FACECAP_NUM(int, select, range_of_motion.dbscan_min_points, 1, 1e6,
                  "range of motion: DBSCAN core points"),
      FACECAP_NUM(double, select, greedy.base_fraction, 0, 1,
                  "rom-greedy: share of N placed as farthest points before the residual rounds"),
      FACECAP_NUM(double, select, greedy.growth, 1.001, 100,
                  "rom-greedy: each round grows the layout by at most this factor"),
      FACECAP_NUM(double, select, greedy.spacing, 0, 100,
                  "rom-greedy: points added in one round at least this many mean spacings apart"),
      FACECAP_NUM(int, select, greedy.max_frames, 1, 1e6,
                  "rom-greedy: frames (denoised, evenly subsampled) its residual is measured on"),
      FACECAP_NUM(bool, select, write_picture, 0, 0, "render selection.png"),

      // evaluate (reconstruct/evaluate_reconstruct.h), with ground truth only
      FACECAP_NUM(double, evaluate, coverage_distance_mm, 0, 1e4,
                  "a seen true point is covered within this distance, mm"),
      FACECAP_NUM(double, evaluate, colour_limit_mm, 0, 1e4,
                  "error at full colour in geometry_error.png (0 = the reference's p95), mm"),
      FACECAP_NUM(double, evaluate, goal_geometry_rms_mm, 0, 1e4, "goal: geometry RMS, mm"),
      FACECAP_NUM(double, evaluate, goal_drift_rms_mm, 0, 1e4, "goal: drift RMS, mm"),

      // animate (animate/animate_stage.h, interpolate/influence.h)
      FACECAP_NUM(int, animate, k, 1, 64,
                  "feature points each vertex depends on (its k geodesically nearest; needs 3k + 1 "
                  "tracked frames)"),
      FACECAP_NUM(double, animate, regularization, 0, 1e6,
                  "relative ridge term of the weights (0 = plain least squares)"),
      FACECAP_NUM(double, animate, stable_fraction, 0.001, 1,
                  "share of the feature points (the least moving) that carry the head pose"),
      FACECAP_NUM(int, animate, holdout_every, 0, 1e6,
                  "fit measured on every r-th tracked frame left out of a first training "
                  "(0 = none, else >= 2); the stored weights use every frame"),
      FACECAP_NUM(double, animate, max_point_offset_mm, 0.001, 1e4,
                  "a feature point this far from its vertex in every frame is of another mesh, mm"),

      // evaluate_animate (animate/evaluate_animate.h), with ground truth and its heldout/ only
      FACECAP_LIST(double, evaluate_animate, percents, 0.001, 100,
                   "N as % of the vertices (the goals are at 2)"),
      FACECAP_LIST(std::string, evaluate_animate, strategies, 0, 0,
                   "any of paper-area, paper-motion, rom-greedy, fps, random, deim"),
      FACECAP_NUM(double, evaluate_animate, noise_mm, 0, 100,
                  "Gaussian noise on every training coordinate, mm (sigma per axis)"),
      FACECAP_NUM(uint32_t, evaluate_animate, seed, 0, 4294967295.0,
                  "seed of the noise and of the random strategy"),
      FACECAP_NUM(int, evaluate_animate, rom_test_every, 0, 1e6,
                  "every r-th range-of-motion frame held out of training (0 = none, else >= 2)"),
      FACECAP_NUM(double, evaluate_animate, mouth_radius_mm, 0.001, 1e4,
                  "mouth region: within this of either mouth corner, mm"),
      FACECAP_NUM(double, evaluate_animate, eye_radius_mm, 0.001, 1e4,
                  "eye region: within this of any eye corner, mm"),
      FACECAP_NUM(bool, evaluate_animate, noisy_selection, 0, 0,
                  "the selections see the noisy training frames (false: the clean ones)"),
      FACECAP_NUM(int, evaluate_animate, animate.k, 1, 64, "weights: feature points per vertex"),
      FACECAP_NUM(double, evaluate_animate, animate.regularization, 0, 1e6,
                  "weights: relative ridge term"),
      FACECAP_NUM(double, evaluate_animate, animate.stable_fraction, 0.001, 1,
                  "weights: share of the points that carry the head pose"),
      FACECAP_CHOICE(RbfKernel, evaluate_animate, rbf.kernel,
                     (RK{{"biharmonic", RbfKernel::kBiharmonic},
                         {"wendland-euclidean", RbfKernel::kWendlandEuclidean},
                         {"wendland-geodesic", RbfKernel::kWendlandGeodesic}}),
                     "training-free interpolant (interpolate/rbf.h)"),
      FACECAP_NUM(double, evaluate_animate, rbf.support, 0.01, 100,
                  "training-free, Wendland kernels only: support radius in mean point spacings"),
      FACECAP_NUM(double, evaluate_animate, rbf.regularization, 0, 1,
                  "training-free, Wendland kernels only: added to the kernel matrix's diagonal"),
      FACECAP_NUM(bool, evaluate_animate, cut.mouth, 0, 0,
                  "geodesics cut along the lip line (interpolate/geodesic_cut.h; measured worse on "
                  "the synthetic face, docs/animate.md)"),
      FACECAP_NUM(bool, evaluate_animate, cut.eyes, 0, 0, "geodesics cut along each lid line"),
      FACECAP_NUM(double, evaluate_animate, deim.energy, 0.001, 1,
                  "deim baseline: PCA modes up to this share of the energy"),
      FACECAP_NUM(double, evaluate_animate, greedy.base_fraction, 0, 1,
                  "rom-greedy: share of N placed as farthest points before the residual rounds"),
      FACECAP_NUM(double, evaluate_animate, greedy.growth, 1.001, 100,
                  "rom-greedy: each round grows the layout by at most this factor"),
      FACECAP_NUM(double, evaluate_animate, greedy.spacing, 0, 100,
                  "rom-greedy: points added in one round at least this many mean spacings apart"),
      FACECAP_NUM(int, evaluate_animate, greedy.max_frames, 1, 1e6,
                  "rom-greedy: training frames (denoised, evenly subsampled) its residual is "
                  "measured on"),

      // export (export/export_stage.h, export/gltf_export.h)
      FACECAP_EXPORT(std::string, formats, 0, 0, "comma-separated: c3d, pc2, glb, obj, ply"),
      Choice<std::string>(
          "export", "sequence", [](RunConfig& c) -> std::string& { return c.export_.sequence; },
          {{"reconstruct", "reconstruct"}, {"animate", "animate"}},
          "the tracked sequence or animate/'s reconstruction from the points"),
      FACECAP_EXPORT(double, max_point_offset_mm, 0.001, 1e4,
                     "c3d: a feature point this far from its vertex in every frame is of another "
                     "mesh, mm"),
      FACECAP_EXPORT(int, glb.frame_stride, 1, 1e6,
                     "glb: every k-th frame (and the last) becomes a morph target"),
      FACECAP_EXPORT(double, glb.sparse_epsilon_mm, 0, 1e4,
                     "glb: displacements shorter than this are dropped (0 = lossless), mm"),
      Choice<std::string>(
          "export", "glb.up", [](RunConfig& c) -> std::string& { return c.export_.glb.up; },
          {{"+y", "+y"}, {"-y", "-y"}, {"+z", "+z"}}, "glb: the world axis that is up"),
      Choice<std::string>(
          "export", "glb.interpolation",
          [](RunConfig& c) -> std::string& { return c.export_.glb.interpolation; },
          {{"linear", "linear"}, {"step", "step"}},
          "glb: linear blends between keys or each frame held"),

      // retarget (animate/retarget.h), when a target is named or SESSION/targets/face.ply exists
      FACECAP_NUM(std::string, retarget, target, 0, 0,
                  "target face mesh, relative to the session (\"\" = targets/face.ply)"),
      FACECAP_NUM(std::string, retarget, target_landmarks, 0, 0,
                  "its landmarks.json (\"\" = targets/landmarks.json with the default target, "
                  "else found on the mesh)"),
      FACECAP_NUM(bool, retarget, options.nonrigid_icp, 0, 0,
                  "refine the landmark warp onto the target surface by non-rigid ICP"),
      FACECAP_NUM(bool, retarget, options.align_normals, 0, 0,
                  "turn displacements by the source-to-target vertex normal rotation"),
      FACECAP_NUM(bool, retarget, options.align_lids, 0, 0,
                  "turn the eyes' displacements by the source-to-target lid axis rotation"),
      FACECAP_NUM(bool, retarget, options.cut, 0, 0,
                  "cut the target's graph along the lips and lids for its dense motion"),
      FACECAP_NUM(double, retarget, options.max_projection, 0.001, 100,
                  "a feature point farther than this from the target surface (x en-en) is dropped"),
      FACECAP_NUM(double, retarget, options.rbf.support, 0.01, 100,
                  "target's dense motion: RBF support in mean feature-point spacings"),
      FACECAP_NUM(int, retarget, glb.frame_stride, 1, 1e6,
                  "glb: every k-th frame (and the last) becomes a morph target"),
  };
}

#undef FACECAP_NUM
#undef FACECAP_CHOICE
#undef FACECAP_LIST
#undef FACECAP_EXPORT

const std::vector<KeyEntry>& Table() {
  static const std::vector<KeyEntry> table = MakeTable();
  return table;
}

// Checks a section's Options; its error gets the section's line.
void CheckSection(const YamlConfig& yaml, const YAML::Node& node, const std::string& section,
                  const RunConfig& c) {
  try {
    if (section == "capture") c.capture.Check();
    if (section == "reconstruct") c.reconstruct.Check();
    if (section == "landmarks") c.landmarks.Check();
    if (section == "select") {
      c.select.analysis.Check();
      c.select.range_of_motion.Check();
      c.select.greedy.Check();
    }
    if (section == "evaluate") c.evaluate.Check();
    if (section == "animate") c.animate.Check();
    if (section == "evaluate_animate") c.evaluate_animate.Check();
    if (section == "export") c.export_.Check();
    if (section == "retarget") c.retarget.Check();
  } catch (const InvalidInput& e) {
    // "FILE:LINE: landmarks: frames must ..." (the stages' Check() messages may already start
    // with their section's name: not twice).
    std::string message = e.what();
    if (message.rfind(section + ": ", 0) == 0) message.erase(0, section.size() + 2);
    yaml.Fail(node, section, message);
  }
}

// Reads the map `node` (dotted name `where`, e.g. "reconstruct.stereo") of section `section`.
void ReadMap(const YamlConfig& yaml, const YAML::Node& node, const std::string& section,
             const std::string& prefix, const std::string& where, RunConfig* c) {
  std::map<std::string, const KeyEntry*> leaves;
  std::set<std::string> groups;
  for (const KeyEntry& e : Table()) {
    if (e.meta.section != section) continue;
    if (e.meta.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = e.meta.key.substr(prefix.size());
    const size_t dot = rest.find('.');
    if (dot == std::string::npos)
      leaves[rest] = &e;
    else
      groups.insert(rest.substr(0, dot));
  }
  std::set<std::string> known = groups;
  for (const auto& [k, e] : leaves) known.insert(k);
  if (node.IsNull()) return;  // "reconstruct:" with nothing under it
  yaml.CheckKeys(node, where, known);
  for (const auto& item : node) {
    const std::string key = item.first.as<std::string>();
    if (const auto it = leaves.find(key); it != leaves.end()) {
      it->second->read(yaml, node, where, key, c);
    } else {
      ReadMap(yaml, item.second, section, prefix + key + ".", where + "." + key, c);
    }
  }
}

bool IsStageSection(const std::string& key) {
  for (const std::string& s : RunConfigSections()) {
    if (s == key) return true;
  }
  return false;
}

RunConfig Parse(const YamlConfig& yaml) {
  RunConfig c;
  const YAML::Node& root = yaml.root();
  if (!root.IsMap()) return c;
  for (const auto& item : root) {
    const std::string section = item.first.as<std::string>();
    if (!IsStageSection(section)) continue;
    ReadMap(yaml, item.second, section, "", section, &c);
    CheckSection(yaml, item.first, section, c);  // at the section's own line
  }
  return c;
}

// Top-level blocks of a YAML text: each starts at a line with a key at column 0 and runs to the
// next; comment and blank lines directly before a key belong to the block before (so that a
// comment above a section stays with what follows only when it is not a stage section's).
struct Block {
  std::string key;  // "" for leading comments / a document marker
  std::string text;
};

std::vector<Block> SplitBlocks(const std::string& text) {
  std::vector<Block> blocks(1);
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const bool top_key = !line.empty() && line[0] != ' ' && line[0] != '#' && line[0] != '-' &&
                         line[0] != '\t' && line.find(':') != std::string::npos &&
                         line.rfind("---", 0) != 0 && line.rfind("...", 0) != 0;
    if (top_key) {
      Block b;
      b.key = line.substr(0, line.find(':'));
      while (!b.key.empty() && b.key.back() == ' ') b.key.pop_back();
      blocks.push_back(b);
    }
    blocks.back().text += line + "\n";
  }
  return blocks;
}

}  // namespace

void SessionExportOptions::Check() const {
  ParseExportFormats(formats);
  if (sequence != "reconstruct" && sequence != "animate") {
    throw InvalidInput("export: sequence must be reconstruct or animate, not '" + sequence + "'");
  }
  if (!(max_point_offset_mm > 0)) {
    throw InvalidInput("export: max_point_offset_mm must be positive, not " +
                       FormatNumber(max_point_offset_mm));
  }
  glb.Check();
}

void SessionRetargetOptions::Check() const {
  options.Check();
  glb.Check();
}

AnimateEvaluationOptions RunAnimateEvaluationDefaults() { return AnimateEvaluationOptions(); }

const std::vector<std::string>& RunConfigSections() {
  static const std::vector<std::string> sections = {"capture",          "reconstruct", "landmarks",
                                                    "select",           "evaluate",    "animate",
                                                    "evaluate_animate", "export",      "retarget"};
  return sections;
}

const std::vector<RunConfigKey>& RunConfigKeys() {
  static const std::vector<RunConfigKey> keys = [] {
    std::vector<RunConfigKey> k;
    for (const KeyEntry& e : Table()) k.push_back(e.meta);
    return k;
  }();
  return keys;
}

RunConfig LoadRunConfig(const std::string& yaml_path) { return Parse(YamlConfig(yaml_path)); }

RunConfig ParseRunConfig(const std::string& path, const std::string& text) {
  return Parse(YamlConfig(path, text));
}

std::string RunConfigSectionYaml(const std::string& section, const RunConfig& config,
                                 bool with_comments) {
  // Nested maps in block style, in the table's order (entries of one group are adjacent).
  std::ostringstream out;
  out << section << ":\n";
  std::vector<std::string> open;  // the groups of the previous key
  for (const KeyEntry& e : Table()) {
    if (e.meta.section != section) continue;
    std::vector<std::string> parts;
    std::stringstream ks(e.meta.key);
    for (std::string p; std::getline(ks, p, '.');) parts.push_back(p);
    const std::vector<std::string> groups(parts.begin(), parts.end() - 1);
    size_t common = 0;
    while (common < open.size() && common < groups.size() && open[common] == groups[common]) {
      ++common;
    }
    for (size_t g = common; g < groups.size(); ++g) {
      out << std::string(2 * (g + 1), ' ') << groups[g] << ":\n";
    }
    open = groups;
    std::string line =
        std::string(2 * parts.size(), ' ') + parts.back() + ": " + e.meta.print(config);
    if (with_comments) {
      if (line.size() < 48) line.resize(48, ' ');
      line += "  # " + e.meta.comment;
      if (!e.meta.range.empty()) line += " [" + e.meta.range + "]";
    }
    out << line << "\n";
  }
  return out.str();
}

std::string RunConfigYaml(const RunConfig& config, bool with_comments) {
  std::string out;
  for (const std::string& s : RunConfigSections()) {
    out += RunConfigSectionYaml(s, config, with_comments);
  }
  return out;
}

std::string ResolvedSessionYaml(const std::string& text, const RunConfig& config) {
  const std::string header =
      "# Stage options, resolved by facecap run: every key with its value (`facecap config\n"
      "# --print-defaults` lists the defaults). Edit and run again: only the stages whose options\n"
      "# or inputs changed run.\n";
  std::string kept;
  for (const Block& b : SplitBlocks(text)) {
    if (!IsStageSection(b.key)) kept += b.text;
  }
  // Drop the header of an earlier resolution (it sits at the end of the block before).
  std::string out;
  std::istringstream in(kept);
  std::set<std::string> header_lines;
  {
    std::istringstream h(header);
    for (std::string l; std::getline(h, l);) header_lines.insert(l);
  }
  for (std::string l; std::getline(in, l);) {
    if (!header_lines.count(l)) out += l + "\n";
  }
  return out + header + RunConfigYaml(config, true);
}

std::string SessionBlocksCanonical(const std::string& path, const std::string& text) {
  const YamlConfig yaml(path, text);
  YAML::Node copy(YAML::NodeType::Map);
  if (yaml.root().IsMap()) {
    for (const auto& item : yaml.root()) {
      const std::string key = item.first.as<std::string>();
      if (!IsStageSection(key)) copy[key] = item.second;
    }
  }
  YAML::Emitter emitter;
  emitter << copy;
  return emitter.c_str();
}

}  // namespace facecap
