#include "synth/synth_session.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <system_error>

#include "capture/rig_renderer.h"
#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/json_file.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/sequence.h"
#include "core/session_layout.h"
#include "core/session_lock.h"
#include "core/yaml_config.h"
#include "synth/appearance.h"
#include "synth/calibration_trajectory.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/target_face.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {

void Require(bool ok, const std::string& field, const std::string& rule, double value) {
  if (!ok) {
    throw InvalidInput("synth option " + field + " = " + FormatNumber(value) + ": " + rule);
  }
}

// The timeline the options describe, `frames` frames at the video rate.
Timeline BuildTimeline(const SynthOptions& options) {
  YAML::Node node;
  if (options.timeline_yaml.empty()) {
    node["builtin"] = "range_of_motion";
  } else {
    try {
      node = YAML::Load(options.timeline_yaml);
    } catch (const YAML::Exception& e) {
      throw InvalidInput(std::string("synth performance: not valid YAML: ") + e.what());
    }
    if (!node.IsMap()) throw InvalidInput("synth performance: expected a map of timeline keys");
  }
  // The synthetic sessions' range of motion is the compact one unless the config names poses.
  if (node["builtin"] && node["builtin"].as<std::string>() == "range_of_motion" && !node["poses"]) {
    node["poses"] = "compact";
  }
  node["frames"] = options.frames;
  node["frames_per_second"] = options.frames_per_second;
  // The speech-like performance follows the session's seed unless the timeline gives its own.
  if (node["builtin"] && node["builtin"].as<std::string>() == "speech" && !node["seed"]) {
    node["seed"] = options.seed;
  }
  YAML::Emitter out;
  out << node;
  try {
    return ParseTimeline(out.c_str());
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string("synth performance: ") + e.what());
  }
}

}  // namespace

void SynthOptions::Check() const {
  Require(vertices >= 468 && vertices <= 5000000, "vertices", "must be in [468, 5000000]",
          vertices);
  Require(relief_mm_min >= 0 && std::isfinite(relief_mm_min), "relief_mm_min", "must be >= 0",
          relief_mm_min);
  Require(relief_mm_max >= relief_mm_min && relief_mm_max <= 5 && std::isfinite(relief_mm_max),
          "relief_mm_max", "must be in [relief_mm_min, 5]", relief_mm_max);
  Require(frames >= 1 && frames <= 100000, "frames", "must be in [1, 100000]", frames);
  Require(heldout_frames >= 0 && heldout_frames <= 100000, "heldout_frames",
          "must be in [0, 100000]", heldout_frames);
  Require(supersample >= 1 && supersample <= 4, "supersample", "must be in [1, 4]", supersample);
  Require(texture_size >= 256 && texture_size <= 8192, "texture_size", "must be in [256, 8192]",
          texture_size);
  Require(noise_sigma >= 0 && noise_sigma <= 50, "noise_sigma", "must be in [0, 50] grey levels",
          noise_sigma);
  Require(exposure_stops >= 0 && exposure_stops <= 3, "exposure_stops", "must be in [0, 3]",
          exposure_stops);
  try {
    skin.Check();
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string("synth option skin: ") + e.what());
  }
  Require(white_balance_stops >= 0 && white_balance_stops <= 1, "white_balance_stops",
          "must be in [0, 1]", white_balance_stops);
  if (lighting != "studio" && lighting != "key") {
    throw InvalidInput("synth option lighting = '" + lighting + "': must be studio or key");
  }
  Require(specular >= 0 && specular <= 1, "specular", "must be in [0, 1]", specular);
  Require(specular_exponent >= 1 && specular_exponent <= 10000, "specular_exponent",
          "must be in [1, 10000]", specular_exponent);
  Require(shutter >= 0 && shutter <= 1, "shutter", "must be in [0, 1] (a fraction of a frame)",
          shutter);
  Require(shutter_samples >= 2 && shutter_samples <= 32, "shutter_samples", "must be in [2, 32]",
          shutter_samples);
  Require(calibration_frames >= 0 && calibration_frames <= 10000, "calibration_frames",
          "must be in [0, 10000]", calibration_frames);
  Require(lead_in_frames >= 0 && lead_in_frames <= 1000, "lead_in_frames", "must be in [0, 1000]",
          lead_in_frames);
  Require(max_offset_frames >= 0 && max_offset_frames <= 100, "max_offset_frames",
          "must be in [0, 100]", max_offset_frames);
  if (flash) {
    // Every camera must see a frame before the flash (a jump in brightness is what is found) and
    // the flash must come before the performance, which every camera must record from its start.
    Require(flash_frame > max_offset_frames, "flash_frame",
            "must be after max_offset_frames (" + std::to_string(max_offset_frames) +
                ") so that every camera records a frame before the flash",
            flash_frame);
    Require(lead_in_frames > flash_frame, "lead_in_frames",
            "must be after flash_frame (" + std::to_string(flash_frame) +
                "): the performance starts after the flash",
            lead_in_frames);
    Require(flash_gain >= 1.5 && flash_gain <= 20, "flash_gain", "must be in [1.5, 20]",
            flash_gain);
  }
  Require(frames_per_second > 0 && frames_per_second <= 1000, "frames_per_second",
          "must be in (0, 1000]", frames_per_second);
  Require(rig.width % 2 == 0 && rig.height % 2 == 0, "rig width/height",
          "must be even (video codecs need even sizes)", rig.width % 2 ? rig.width : rig.height);
  if (rig.width < 64 || rig.height < 48 || rig.width > 4096 || rig.height > 4096) {
    throw InvalidInput("synth option size = " + std::to_string(rig.width) + "x" +
                       std::to_string(rig.height) + ": must be within 64x48 .. 4096x4096");
  }
  rig.Check();
  board.Check();
  BuildTimeline(*this);  // throws for an invalid timeline, e.g. a range of motion < 58 frames
}

std::vector<int> SynthStartOffsets(const SynthOptions& options, int take) {
  const int n = options.rig.camera_count;
  std::vector<int> offsets(n, 0);
  if (!options.flash || options.max_offset_frames == 0 || n == 0) return offsets;
  std::mt19937 random(options.seed * 7919u + 104729u * static_cast<uint32_t>(take + 1));
  std::uniform_int_distribution<int> draw(0, options.max_offset_frames);
  for (int& s : offsets) s = draw(random);
  const int lowest = *std::min_element(offsets.begin(), offsets.end());
  for (int& s : offsets) s -= lowest;  // the first camera to start defines the clock
  return offsets;
}

// ---------------------------------------------------------------------------------------------
// Config file

SynthOptions LoadSynthConfig(const std::string& path, const SynthOptions& defaults) {
  const YamlConfig r(path);
  const YAML::Node& root = r.root();
  SynthOptions o = defaults;
  if (root.IsNull()) return o;
  r.CheckKeys(root, "",
              {"seed", "face", "performance", "rig", "render", "appearance", "calibration", "sync",
               "video"});
  r.Get(root, "", "seed", &o.seed);
  if (const YAML::Node s = root["face"]) {
    r.CheckKeys(s, "face", {"vertices", "relief_mm_min", "relief_mm_max"});
    r.Get(s, "face", "vertices", &o.vertices);
    r.Get(s, "face", "relief_mm_min", &o.relief_mm_min);
    r.Get(s, "face", "relief_mm_max", &o.relief_mm_max);
  }
  if (const YAML::Node s = root["performance"]) {
    r.CheckKeys(s, "performance",
                {"frames", "heldout_frames", "builtin", "keyframes", "seed", "name", "poses"});
    r.Get(s, "performance", "frames", &o.frames);
    r.Get(s, "performance", "heldout_frames", &o.heldout_frames);
    // The timeline keys go to ParseTimeline (synth/expressions.h), which checks them.
    YAML::Node timeline;
    for (const char* key : {"builtin", "keyframes", "seed", "poses"}) {
      if (s[key]) timeline[key] = s[key];
    }
    if (s["name"]) timeline["performance"] = s["name"];
    if (timeline.size() > 0) {
      YAML::Emitter out;
      out << timeline;
      o.timeline_yaml = out.c_str();
    }
  }
  if (const YAML::Node s = root["rig"]) {
    r.CheckKeys(s, "rig",
                {"cameras", "width", "height", "distance_mm", "arc_degrees", "elevation_degrees",
                 "face_fill", "k1_max", "k2_max"});
    r.Get(s, "rig", "cameras", &o.rig.camera_count);
    r.Get(s, "rig", "width", &o.rig.width);
    r.Get(s, "rig", "height", &o.rig.height);
    r.Get(s, "rig", "distance_mm", &o.rig.distance_mm);
    r.Get(s, "rig", "arc_degrees", &o.rig.arc_degrees);
    r.Get(s, "rig", "elevation_degrees", &o.rig.elevation_degrees);
    r.Get(s, "rig", "face_fill", &o.rig.face_fill);
    r.Get(s, "rig", "k1_max", &o.rig.k1_max);
    r.Get(s, "rig", "k2_max", &o.rig.k2_max);
  }
  if (const YAML::Node s = root["render"]) {
    r.CheckKeys(s, "render",
                {"supersample", "lighting", "specular", "specular_exponent", "shadows", "shutter",
                 "shutter_samples"});
    r.Get(s, "render", "supersample", &o.supersample);
    r.Get(s, "render", "lighting", &o.lighting);
    r.Get(s, "render", "specular", &o.specular);
    r.Get(s, "render", "specular_exponent", &o.specular_exponent);
    r.Get(s, "render", "shadows", &o.shadows);
    r.Get(s, "render", "shutter", &o.shutter);
    r.Get(s, "render", "shutter_samples", &o.shutter_samples);
  }
  if (const YAML::Node s = root["appearance"]) {
    r.CheckKeys(s, "appearance",
                {"texture_size", "noise_sigma", "exposure_stops", "white_balance_stops",
                 "speckle_coverage", "speckle_diameter_min_mm", "speckle_diameter_max_mm",
                 "pore_diameter_mm", "pores_per_mm2", "pore_darkness", "mottle", "freckles_per_cm2",
                 "freckle_darkness", "stubble_per_mm2", "subsurface_mm", "subsurface_mix"});
    r.Get(s, "appearance", "texture_size", &o.texture_size);
    r.Get(s, "appearance", "noise_sigma", &o.noise_sigma);
    r.Get(s, "appearance", "exposure_stops", &o.exposure_stops);
    r.Get(s, "appearance", "white_balance_stops", &o.white_balance_stops);
    r.Get(s, "appearance", "speckle_coverage", &o.skin.speckle_coverage);
    r.Get(s, "appearance", "speckle_diameter_min_mm", &o.skin.speckle_diameter_min_mm);
    r.Get(s, "appearance", "speckle_diameter_max_mm", &o.skin.speckle_diameter_max_mm);
    r.Get(s, "appearance", "pore_diameter_mm", &o.skin.pore_diameter_mm);
    r.Get(s, "appearance", "pores_per_mm2", &o.skin.pores_per_mm2);
    r.Get(s, "appearance", "pore_darkness", &o.skin.pore_darkness);
    r.Get(s, "appearance", "mottle", &o.skin.mottle);
    r.Get(s, "appearance", "freckles_per_cm2", &o.skin.freckles_per_cm2);
    r.Get(s, "appearance", "freckle_darkness", &o.skin.freckle_darkness);
    r.Get(s, "appearance", "stubble_per_mm2", &o.skin.stubble_per_mm2);
    r.Get(s, "appearance", "subsurface_mm", &o.skin.subsurface_mm);
    r.Get(s, "appearance", "subsurface_mix", &o.skin.subsurface_mix);
  }
  if (const YAML::Node s = root["calibration"]) {
    r.CheckKeys(s, "calibration",
                {"frames", "squares_x", "squares_y", "square_mm", "marker_mm", "dictionary"});
    r.Get(s, "calibration", "frames", &o.calibration_frames);
    r.Get(s, "calibration", "squares_x", &o.board.squares_x);
    r.Get(s, "calibration", "squares_y", &o.board.squares_y);
    r.Get(s, "calibration", "square_mm", &o.board.square_mm);
    r.Get(s, "calibration", "marker_mm", &o.board.marker_mm);
    r.Get(s, "calibration", "dictionary", &o.board.dictionary);
  }
  if (const YAML::Node s = root["sync"]) {
    r.CheckKeys(s, "sync",
                {"flash", "lead_in_frames", "flash_frame", "max_offset_frames", "flash_gain"});
    r.Get(s, "sync", "flash", &o.flash);
    r.Get(s, "sync", "lead_in_frames", &o.lead_in_frames);
    r.Get(s, "sync", "flash_frame", &o.flash_frame);
    r.Get(s, "sync", "max_offset_frames", &o.max_offset_frames);
    r.Get(s, "sync", "flash_gain", &o.flash_gain);
  }
  if (const YAML::Node s = root["video"]) {
    r.CheckKeys(s, "video", {"codec", "fps"});
    std::string codec = ToString(o.codec);
    r.Get(s, "video", "codec", &codec);
    try {
      o.codec = ParseVideoCodec(codec);
    } catch (const InvalidInput& e) {
      r.Fail(s["codec"], "video.codec", e.what());
    }
    r.Get(s, "video", "fps", &o.frames_per_second);
  }
  try {
    o.Check();
  } catch (const InvalidInput& e) {
    throw InvalidInput(path + ": " + e.what());
  }
  return o;
}

// ---------------------------------------------------------------------------------------------
// The session

std::string SynthSummary::ToText() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "session         " << out_dir << "\n"
    << "face            " << vertices << " vertices, performance '" << performance << "', "
    << frames << " frames, peak vertex speed " << peak_speed_mm_per_s << " mm/s (frame "
    << peak_speed_frame << ")\n"
    << "cameras         " << cameras << " x " << width << "x" << height << ", " << video_frames
    << " frames per face video, " << calibration_frames << " per calibration video\n";
  auto list = [](const std::vector<int>& v) {
    std::string t;
    for (int x : v) t += (t.empty() ? "" : " ") + std::to_string(x);
    return t;
  };
  s << "start offsets   face take: " << list(face_offsets)
    << " frames; calibration take: " << list(calibration_offsets) << " frames\n"
    << "time            face " << seconds_face << " s, texture " << seconds_texture
    << " s, performance " << seconds_perform << " s, face videos " << seconds_face_video
    << " s, calibration videos " << seconds_calibration_video << " s, ground truth "
    << seconds_ground_truth << " s; total " << seconds_total << " s wall, " << cpu_seconds
    << " s CPU\n";
  return s.str();
}

namespace {

// Box-downsamples by an integer factor.
Image Downsample(const Image& image, int factor) {
  if (factor <= 1) return image;
  Image out(image.width / factor, image.height / factor);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      int sum[3] = {0, 0, 0};
      for (int j = 0; j < factor; ++j) {
        for (int i = 0; i < factor; ++i) {
          const Rgb c = image.At(x * factor + i, y * factor + j);
          for (int k = 0; k < 3; ++k) sum[k] += c[k];
        }
      }
      const int n = factor * factor;
      out.Set(
          x, y,
          {static_cast<uint8_t>((sum[0] + n / 2) / n), static_cast<uint8_t>((sum[1] + n / 2) / n),
           static_cast<uint8_t>((sum[2] + n / 2) / n)});
    }
  }
  return out;
}

// One image of every camera in a grid, each at most 640 pixels wide, labelled with its name.
Image CameraMosaic(const std::vector<Image>& images, const CameraRig& rig) {
  const int n = static_cast<int>(images.size());
  const int columns = n <= 4 ? n : (n + 1) / 2 <= 4 ? (n + 1) / 2 : 4;
  const int rows = (n + columns - 1) / columns;
  const int factor = std::max(1, (images[0].width + 639) / 640);
  const int w = images[0].width / factor, h = images[0].height / factor, gap = 4;
  Image mosaic(columns * w + (columns - 1) * gap, rows * h + (rows - 1) * gap, {255, 255, 255});
  for (int c = 0; c < n; ++c) {
    const Image tile = Downsample(images[c], factor);
    const int x0 = (c % columns) * (w + gap), y0 = (c / columns) * (h + gap);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) mosaic.Set(x0 + x, y0 + y, tile.At(x, y));
    }
    DrawText(mosaic, x0 + 6, y0 + 6, rig.cameras[c].name, {255, 255, 255}, 2);
  }
  return mosaic;
}

}  // namespace

// tests/synth/synth_session_test.cc checks that each lies where its anthropometric definition
// puts it.
const std::vector<std::pair<std::string, int>>& SynthCanonicalLandmarks() {
  static const std::vector<std::pair<std::string, int>> landmarks = {
      {"endocanthion_left", kCanonicalEndocanthionLeft},
      {"endocanthion_right", kCanonicalEndocanthionRight},
      {"exocanthion_left", 263},
      {"exocanthion_right", 33},
      {"pronasale", kCanonicalPronasale},
      {"subnasale", 2},
      {"sellion", 168},
      {"cheilion_left", 291},
      {"cheilion_right", 61},
      {"labiale_superius", 0},
      {"labiale_inferius", 17},
      {"gnathion", 152},
      {"palpebrale_superius_left", 386},
      {"palpebrale_inferius_left", 374},
      {"palpebrale_superius_right", 159},
      {"palpebrale_inferius_right", 145},
  };
  return landmarks;
}

namespace {

nlohmann::json TimelineJson(const Timeline& timeline) {
  nlohmann::json j;
  j["performance"] = timeline.performance;
  j["frames_per_second"] = timeline.frames_per_second;
  j["frames"] = timeline.num_frames();
  j["fields"] = ExpressionNames();
  j["weights"] = timeline.weights;  // frames x fields
  return j;
}

void WriteJson(const std::string& path, const nlohmann::json& j) {
  WriteTextAtomically(path, j.dump(2) + "\n");
}

// The session config the later stages read.
void WriteSessionYaml(const std::string& path, const SynthOptions& o, const CameraRig& rig,
                      const std::string& name) {
  YAML::Emitter e;
  e << YAML::Comment("facecap session, written by facecap synth (seed " + std::to_string(o.seed) +
                     "). Paths are relative to this file's folder.");
  e << YAML::BeginMap;
  e << YAML::Key << "session" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << name;
  e << YAML::Key << "length_unit" << YAML::Value << "mm";
  e << YAML::Key << "frames_per_second" << YAML::Value << o.frames_per_second;
  e << YAML::EndMap;
  e << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const Camera& camera : rig.cameras) {
    e << YAML::BeginMap;
    e << YAML::Key << "name" << YAML::Value << camera.name;
    e << YAML::Key << "video" << YAML::Value
      << std::string(RelativePath(SessionFolder::kVideos)) + "/" + camera.name + ".avi";
    if (o.calibration_frames > 0) {
      e << YAML::Key << "calibration_video" << YAML::Value
        << std::string(RelativePath(SessionFolder::kCalibrationVideos)) + "/" + camera.name +
               ".avi";
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "calibration" << YAML::Value << YAML::BeginMap;
  if (o.calibration_frames > 0) {
    e << YAML::Key << "board" << YAML::Value << YAML::Flow << YAML::BeginMap;
    e << YAML::Key << "type" << YAML::Value << "charuco";
    e << YAML::Key << "squares_x" << YAML::Value << o.board.squares_x;
    e << YAML::Key << "squares_y" << YAML::Value << o.board.squares_y;
    e << YAML::Key << "square_mm" << YAML::Value << o.board.square_mm;
    e << YAML::Key << "marker_mm" << YAML::Value << o.board.marker_mm;
    e << YAML::Key << "dictionary" << YAML::Value << o.board.dictionary;
    e << YAML::EndMap;
  } else {
    e << YAML::Key << "rig" << YAML::Value << RelativePath(SessionFile::kTruthRig);
  }
  e << YAML::EndMap;
  e << YAML::Key << "sync" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "method" << YAML::Value << (o.flash ? "flash" : "none");
  e << YAML::EndMap;
  // Frames of the synchronized timeline (the flash is frame 0; without one, video frame 0).
  e << YAML::Key << "frames" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "first" << YAML::Value << o.lead_in_frames - (o.flash ? o.flash_frame : 0);
  e << YAML::Key << "count" << YAML::Value << o.frames;
  e << YAML::EndMap;
  e << YAML::Key << "ground_truth" << YAML::Value << RelativePath(SessionFolder::kGroundTruth);
  e << YAML::EndMap;
  WriteTextAtomically(path, std::string(e.c_str()) + "\n");
}

// The lighting of `lighting: key`: a strong key light from the face's upper right (the viewer's
// upper left), a weak cool fill from the other side and little ambient light.
Lighting KeyLighting() {
  Lighting l;
  l.lights = {{Eigen::Vector3d(-0.65, 0.55, 0.75), Eigen::Vector3d(0.95, 0.92, 0.86)},
              {Eigen::Vector3d(0.8, 0.0, 0.6), Eigen::Vector3d(0.16, 0.17, 0.19)}};
  l.ambient = Eigen::Vector3d(0.08, 0.08, 0.085);
  return l;
}

// The average of `meshes` rendered by camera c (motion blur: the poses the face takes while the
// shutter is open), averaged in linear light; one mesh = a plain render.
Image RenderExposure(const RigRenderer& renderer, int c, const std::vector<TexturedMesh>& meshes,
                     const Texture& texture, const SensorOptions& sensor) {
  SensorOptions clean = sensor;
  clean.noise_sigma = 0.0;
  if (meshes.size() == 1) {
    Image image = renderer.Render(c, meshes[0], texture, clean).image;
    AddSensorNoise(image, sensor.noise_sigma, sensor.noise_seed);
    return image;
  }
  static const std::array<float, 256> to_linear = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(SrgbToLinear(i / 255.0));
    return t;
  }();
  std::vector<float> sum;
  Image out;
  for (const TexturedMesh& mesh : meshes) {
    const Image image = renderer.Render(c, mesh, texture, clean).image;
    if (sum.empty()) {
      sum.assign(image.rgb.size(), 0.0f);
      out = image;
    }
    for (size_t i = 0; i < image.rgb.size(); ++i) sum[i] += to_linear[image.rgb[i]];
  }
  const double inv = 1.0 / static_cast<double>(meshes.size());
  for (size_t i = 0; i < sum.size(); ++i) {
    out.rgb[i] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(sum[i] * inv)));
  }
  AddSensorNoise(out, sensor.noise_sigma, sensor.noise_seed);
  return out;
}

// Renders one take: `video_frames` frames per camera, camera c starting at global frame
// offsets[c]; pose(g) prepares the scene of global frame g in `meshes` (one mesh, or the poses
// during the shutter's opening for motion blur) and returns an id: equal ids mean an identical
// scene, rendered once per camera and reused with fresh noise; `keep(c, g, image)` sees every
// image.
struct TakeRenderer {
  const RigRenderer& renderer;
  const SynthOptions& options;
  const std::vector<double>& gains;
  const std::vector<Eigen::Vector3d>& balances;
  Progress& progress;

  void Run(const std::vector<int>& offsets, int video_frames, const std::string& folder,
           const std::function<int(int g)>& pose, const std::vector<TexturedMesh>& meshes,
           const Texture& texture, const std::function<void(int c, int g, const Image&)>& keep,
           int take) {
    const int n = static_cast<int>(offsets.size());
    std::vector<std::unique_ptr<VideoWriter>> writers;
    for (int c = 0; c < n; ++c) {
      writers.push_back(std::make_unique<VideoWriter>(
          folder + "/" + renderer.rig().cameras[c].name + ".avi", options.rig.width,
          options.rig.height, options.frames_per_second, options.codec));
    }
    const int last = *std::max_element(offsets.begin(), offsets.end()) + video_frames;
    std::vector<int> cached_id(n, -2);
    std::vector<Image> cached(n);
    // Encoding (single-threaded in FFmpeg, ~40 % of a render) overlaps the next frame's renders.
    std::future<void> encoding;
    for (int g = 0; g < last; ++g) {
      const int id = pose(g);
      const bool flash = options.flash && g == options.flash_frame;
      std::vector<std::pair<int, Image>> batch;
      for (int c = 0; c < n; ++c) {
        if (g < offsets[c] || g >= offsets[c] + video_frames) continue;
        // Noise differs per camera, frame and take.
        const uint64_t noise_seed = NoiseSeed(options.seed + 1000003u * take, c, g);
        Image image;
        if (flash) {
          SensorOptions sensor{gains[c] * options.flash_gain, options.noise_sigma, noise_seed,
                               balances[c]};
          image = RenderExposure(renderer, c, meshes, texture, sensor);
        } else {
          if (cached_id[c] != id) {
            cached[c] = RenderExposure(renderer, c, meshes, texture,
                                       SensorOptions{gains[c], 0.0, 0, balances[c]});
            cached_id[c] = id;
          }
          image = cached[c];
          if (options.noise_sigma > 0) AddSensorNoise(image, options.noise_sigma, noise_seed);
        }
        keep(c, g, image);
        batch.emplace_back(c, std::move(image));
      }
      const auto count = static_cast<int64_t>(batch.size());
      if (encoding.valid()) encoding.get();  // rethrows a writer's error
      encoding = std::async(std::launch::async, [&writers, batch = std::move(batch)] {
        for (const auto& [c, image] : batch) writers[c]->Write(image);
      });
      progress.Advance(count);
    }
    if (encoding.valid()) encoding.get();
    for (auto& w : writers) w->Close();
  }
};

}  // namespace

SynthSummary RunSynthSession(const SynthOptions& options, const std::string& out_dir,
                             bool overwrite) {
  const Stopwatch total;
  const double cpu_start = ProcessCpuSeconds();
  options.Check();
  if (out_dir.empty()) throw InvalidInput("synth: the output folder is empty");
  const fs::path out = fs::absolute(fs::path(out_dir)).lexically_normal();
  std::error_code ec;
  if (fs::exists(fs::symlink_status(out, ec)) && !overwrite) {
    throw InvalidInput("synth: " + out_dir + " already exists (remove it or pass --overwrite)");
  }
  const fs::path parent = out.parent_path();
  if (!fs::is_directory(parent, ec)) {
    throw IoError("synth: cannot write " + out_dir + ": folder " + parent.string() +
                  " does not exist");
  }
  // --overwrite replaces only a session that synth made, holding nothing but facecap's files
  // (core/output_folder.h); anything else is refused here, before the rendering.
  const OutputFolderOptions out_options{"synth", false, {}, true, "--out"};
  CheckOutputFolder(out.string(), out_options);
  std::optional<SessionLock> lock;  // no facecap command may work on the session it replaces
  if (fs::is_directory(fs::symlink_status(out, ec))) {
    lock.emplace(out.string(), SessionAccess::kWrite, "synth");
  }
  StagingFolder staging(out.string(), out_options);
  const fs::path tmp = staging.dir();
  const std::string name = out.filename().string();
  fs::create_directories(tmp / RelativePath(SessionFolder::kCalibrationVideos));
  fs::create_directories(tmp / RelativePath(SessionFolder::kGroundTruth));
  if (options.heldout_frames > 0) {
    fs::create_directories(
        fs::path(SessionPath(tmp.string(), SessionFile::kTruthHeldoutCache)).parent_path());
  }

  SynthSummary summary;
  summary.out_dir = out_dir;
  summary.cameras = options.rig.camera_count;
  summary.width = options.rig.width;
  summary.height = options.rig.height;
  summary.frames = options.frames;

  // Face, texture, performance.
  Stopwatch watch;
  const CanonicalFace canonical = LoadCanonicalFace();
  const RefinedFace face = RefineFace(canonical, options.vertices, options.seed,
                                      options.relief_mm_min, options.relief_mm_max);
  const ExpressionModel model(face);
  summary.vertices = model.num_vertices();
  summary.seconds_face = watch.Seconds();
  LogInfo("synth: face of " + std::to_string(summary.vertices) + " vertices (" +
          FormatNumber(std::round(summary.seconds_face * 10) / 10) + " s)");

  watch = Stopwatch();
  FaceTextureOptions texture_options = options.skin;
  texture_options.size = options.texture_size;
  texture_options.seed = options.seed;
  const Image albedo = MakeFaceTexture(canonical, texture_options);
  const Texture texture(albedo);
  summary.seconds_texture = watch.Seconds();

  watch = Stopwatch();
  const Timeline timeline = BuildTimeline(options);
  const MeshSequence sequence = Perform(model, timeline);
  summary.performance = timeline.performance;
  summary.seconds_perform = watch.Seconds();
  for (int f = 1; f < sequence.num_frames(); ++f) {
    const double step = (sequence.Frame(f) - sequence.Frame(f - 1)).rowwise().norm().maxCoeff();
    if (step * options.frames_per_second > summary.peak_speed_mm_per_s) {
      summary.peak_speed_mm_per_s = step * options.frames_per_second;
      summary.peak_speed_frame = f;
    }
  }
  if (summary.peak_speed_mm_per_s > SynthSummary::kPlausibleSpeedMmPerS) {
    LogWarning("synth: the performance moves a vertex at " +
               FormatNumber(std::round(summary.peak_speed_mm_per_s)) + " mm/s (frame " +
               std::to_string(summary.peak_speed_frame) +
               "), faster than a face moves: give it more frames (frame-to-frame tracking "
               "follows a face, not jumps)");
  }

  ArcRigOptions rig_options = options.rig;
  rig_options.seed = options.seed;
  const CameraRig rig = MakeArcRig(rig_options);
  RigRenderOptions render_options;
  render_options.supersample = options.supersample;
  render_options.specular = options.specular;
  render_options.specular_exponent = options.specular_exponent;
  render_options.shadows = options.shadows;
  if (options.lighting == "key") render_options.lighting = KeyLighting();
  const RigRenderer renderer(rig, render_options);
  const std::vector<double> gains =
      MakeExposureGains(rig_options.camera_count, options.exposure_stops, options.seed);
  const std::vector<Eigen::Vector3d> balances =
      MakeWhiteBalanceGains(rig_options.camera_count, options.white_balance_stops, options.seed);

  const int n = rig_options.camera_count;
  summary.video_frames = options.lead_in_frames + options.frames;
  summary.calibration_frames =
      options.calibration_frames > 0 ? options.lead_in_frames + options.calibration_frames : 0;
  summary.face_offsets = SynthStartOffsets(options, 0);
  summary.calibration_offsets = SynthStartOffsets(options, 1);

  Progress progress("synth: rendering",
                    static_cast<int64_t>(n) * (summary.video_frames + summary.calibration_frames));
  TakeRenderer take{renderer, options, gains, balances, progress};

  // The face take.
  watch = Stopwatch();
  const Triangles triangles = MeshTriangles(model.rest_mesh());
  // Motion blur: the poses at the shutter's sample times t = id + shutter ((k + 0.5) / K - 0.5),
  // interpolated between the neighbouring frames (held at the ends, and at rest in the lead-in).
  const int samples = options.shutter > 0.0 ? options.shutter_samples : 1;
  std::vector<TexturedMesh> meshes(samples);
  for (TexturedMesh& mesh : meshes) {
    mesh.triangles = triangles;
    mesh.uv = face.uv;
  }
  auto pose_at = [&](double t) -> PositionsD {
    if (t <= 0.0) return PositionsD(sequence.Frame(0).cast<double>());
    if (t >= options.frames - 1)
      return PositionsD(sequence.Frame(options.frames - 1).cast<double>());
    const int f = static_cast<int>(std::floor(t));
    const double a = t - f;
    return PositionsD(
        ((1.0 - a) * sequence.Frame(f).cast<double>() + a * sequence.Frame(f + 1).cast<double>()));
  };
  int current = -2;
  auto face_pose = [&](int g) {
    const int id =
        g < options.lead_in_frames ? -1 : std::min(g - options.lead_in_frames, options.frames - 1);
    if (id != current) {
      for (int k = 0; k < samples; ++k) {
        TexturedMesh& mesh = meshes[k];
        if (id < 0) {
          mesh.positions_mm = model.rest_positions_mm();
        } else if (samples == 1) {
          mesh.positions_mm = PositionsD(sequence.Frame(id).cast<double>());
        } else {
          mesh.positions_mm = pose_at(id + options.shutter * ((k + 0.5) / samples - 0.5));
        }
        mesh.normals = VertexNormals(triangles, mesh.positions_mm);
        mesh.light_visibility = renderer.LightVisibility(mesh);  // once, not per camera
      }
      current = id;
    }
    return id;
  };
  std::vector<Image> first_frames(n);
  take.Run(
      summary.face_offsets, summary.video_frames, SessionPath(tmp.string(), SessionFolder::kVideos),
      face_pose, meshes, texture,
      [&](int c, int g, const Image& image) {
        if (g == options.lead_in_frames) first_frames[c] = image;
      },
      0);
  summary.seconds_face_video = watch.Seconds();

  // The calibration take: the board alone (the person holding it stands out of view).
  watch = Stopwatch();
  if (options.calibration_frames > 0) {
    const CharucoBoard board(options.board);
    CalibrationTrajectoryOptions trajectory_options;
    trajectory_options.pose_count = options.calibration_frames;
    const std::vector<RigidTransform> trajectory =
        MakeCalibrationTrajectory(board, trajectory_options);
    std::vector<TexturedMesh> sheet(1);
    int board_current = -2;
    auto board_pose = [&](int g) {
      const int id = std::clamp(g - options.lead_in_frames, 0, options.calibration_frames - 1);
      if (id != board_current) {
        sheet[0] = board.Mesh(trajectory[id]);
        board_current = id;
      }
      return id;
    };
    take.Run(
        summary.calibration_offsets, summary.calibration_frames,
        SessionPath(tmp.string(), SessionFolder::kCalibrationVideos), board_pose, sheet,
        board.texture(), [](int, int, const Image&) {}, 1);
  }
  summary.seconds_calibration_video = watch.Seconds();
  progress.Finish();

  // Ground truth.
  watch = Stopwatch();
  const fs::path truth = SessionPath(tmp.string(), SessionFolder::kGroundTruth);
  WriteRigYaml((truth / FileName(SessionFile::kTruthRig)).string(), rig);
  {
    nlohmann::json sync;
    sync["description"] =
        "camera c starts recording at global frame start_offset; video frame k shows global "
        "frame start_offset + k; the flash is global frame flash_frame, the performance starts "
        "at global frame lead_in_frames";
    sync["frames_per_second"] = options.frames_per_second;
    sync["flash"] = options.flash;
    sync["flash_frame"] = options.flash ? options.flash_frame : -1;
    sync["lead_in_frames"] = options.lead_in_frames;
    const std::pair<const char*, const std::vector<int>*> takes[] = {
        {"face", &summary.face_offsets}, {"calibration", &summary.calibration_offsets}};
    for (const auto& [take_name, offsets] : takes) {
      if (std::string(take_name) == "calibration" && options.calibration_frames == 0) continue;
      nlohmann::json cameras = nlohmann::json::array();
      for (int c = 0; c < n; ++c) {
        const int s = (*offsets)[c];
        cameras.push_back({{"name", rig.cameras[c].name},
                           {"start_offset", s},
                           {"flash_video_frame", options.flash ? options.flash_frame - s : -1},
                           {"first_performance_video_frame", options.lead_in_frames - s}});
      }
      sync[take_name]["video_frames"] =
          std::string(take_name) == "face" ? summary.video_frames : summary.calibration_frames;
      sync[take_name]["cameras"] = cameras;
    }
    WriteJson((truth / FileName(SessionFile::kTruthSync)).string(), sync);
  }
  WriteMesh((truth / FileName(SessionFile::kTruthSequence)).string(), sequence.FrameMesh(0));
  WriteSequencePc2((truth / FileName(SessionFile::kTruthSequenceCache)).string(), sequence);
  {
    LandmarkSet landmarks;
    landmarks.mm_per_unit = 1.0;
    for (const auto& [landmark_name, canonical_id] : SynthCanonicalLandmarks()) {
      Landmark l;
      l.name = landmark_name;
      l.vertex = model.CanonicalVertex(canonical_id);
      l.position = sequence.Frame(0).row(l.vertex).cast<double>().transpose();
      landmarks.landmarks.push_back(l);
    }
    WriteLandmarks((truth / FileName(SessionFile::kTruthLandmarks)).string(), landmarks);
  }
  WriteJson((truth / "expressions.json").string(), TimelineJson(timeline));
  if (options.heldout_frames > 0) {
    Timeline heldout = SpeechLikeTimeline(options.heldout_frames, options.seed + 1);
    heldout.frames_per_second = options.frames_per_second;
    const MeshSequence heldout_sequence = Perform(model, heldout);
    WriteSequencePc2(SessionPath(tmp.string(), SessionFile::kTruthHeldoutCache), heldout_sequence);
    WriteJson((truth / "heldout" / "expressions.json").string(), TimelineJson(heldout));
  }
  {
    // A face to retarget onto (synth/target_face.h), not part of the capture itself.
    fs::create_directories(SessionPath(tmp.string(), SessionFolder::kTargets));
    const TargetFace target = MakeTargetFace(canonical, SessionTargetFaceOptions());
    WriteTargetFace(target, SessionPath(tmp.string(), SessionFile::kTargetFace),
                    SessionPath(tmp.string(), SessionFile::kTargetFaceLandmarks));
  }
  WritePng((truth / "texture.png").string(), albedo);
  WritePng((truth / FileName(SessionFile::kTruthCameras)).string(),
           CameraMosaic(first_frames, rig));
  WriteSessionYaml((tmp / RelativePath(SessionFile::kSessionYaml)).string(), options, rig, name);
  summary.seconds_ground_truth = watch.Seconds();

  summary.seconds_total = total.Seconds();
  summary.cpu_seconds = ProcessCpuSeconds() - cpu_start;
  {
    nlohmann::json j;
    j["seed"] = options.seed;
    j["vertices"] = summary.vertices;
    j["frames"] = options.frames;
    j["performance"] = summary.performance;
    j["heldout_frames"] = options.heldout_frames;
    j["peak_speed_mm_per_s"] = summary.peak_speed_mm_per_s;
    j["peak_speed_frame"] = summary.peak_speed_frame;
    j["cameras"] = n;
    j["size"] = {options.rig.width, options.rig.height};
    j["supersample"] = options.supersample;
    j["texture_size"] = options.texture_size;
    j["noise_sigma"] = options.noise_sigma;
    j["skin"] = {{"speckle_coverage", options.skin.speckle_coverage},
                 {"pore_diameter_mm", options.skin.pore_diameter_mm},
                 {"pores_per_mm2", options.skin.pores_per_mm2},
                 {"pore_darkness", options.skin.pore_darkness},
                 {"mottle", options.skin.mottle},
                 {"freckles_per_cm2", options.skin.freckles_per_cm2},
                 {"stubble_per_mm2", options.skin.stubble_per_mm2},
                 {"subsurface_mm", options.skin.subsurface_mm},
                 {"subsurface_mix", options.skin.subsurface_mix}};
    j["lighting"] = options.lighting;
    j["specular"] = options.specular;
    j["shadows"] = options.shadows;
    j["white_balance_stops"] = options.white_balance_stops;
    j["shutter"] = options.shutter;
    j["codec"] = ToString(options.codec);
    j["calibration_frames"] = options.calibration_frames;
    j["seconds"] = {{"face", summary.seconds_face},
                    {"texture", summary.seconds_texture},
                    {"performance", summary.seconds_perform},
                    {"face_videos", summary.seconds_face_video},
                    {"calibration_videos", summary.seconds_calibration_video},
                    {"ground_truth", summary.seconds_ground_truth},
                    {"total_wall", summary.seconds_total},
                    {"cpu", summary.cpu_seconds}};
    WriteJsonWithTimings((tmp / "synth.json").string(), j, 2);
  }

  // Publish: the new session replaces an old one only now that it is complete.
  staging.Commit();
  return summary;
}

}  // namespace facecap
