// The timelines of synth/expressions.h: checking one, the range of motion (its poses, the compact
// selection and the ramps), the speech-like performance (visemes, phrases, blinks, brow motion
// and smiles), keyframes, the YAML format (ParseTimeline, LoadTimeline) and Perform, which poses
// every frame of a timeline.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/smooth.h"
#include "core/yaml_config.h"
#include "synth/expressions.h"
#include "synth/expressions_internal.h"

namespace facecap {

using expressions_internal::kPi;

void CheckTimeline(const Timeline& timeline) {
  const size_t num_fields = ExpressionNames().size();
  if (!std::isfinite(timeline.frames_per_second) || timeline.frames_per_second <= 0) {
    throw InvalidInput("timeline '" + timeline.performance + "': frames_per_second is " +
                       std::to_string(timeline.frames_per_second) + ", must be positive");
  }
  for (size_t f = 0; f < timeline.weights.size(); ++f) {
    const auto& row = timeline.weights[f];
    if (row.size() != num_fields) {
      throw InvalidInput("timeline '" + timeline.performance + "': frame " + std::to_string(f) +
                         " has " + std::to_string(row.size()) +
                         " weights, expected one per field (" + std::to_string(num_fields) + ")");
    }
    for (size_t i = 0; i < row.size(); ++i) {
      if (!std::isfinite(row[i]) || row[i] < 0.0 || row[i] > 1.0) {
        throw InvalidInput("timeline '" + timeline.performance + "': frame " + std::to_string(f) +
                           ", field " + ExpressionNames()[i] + " has weight " +
                           std::to_string(row[i]) + ", must be in [0, 1]");
      }
    }
  }
}

namespace {

using SparsePose = std::vector<std::pair<std::string, double>>;

// Both sides of a sided unit at one weight.
void AddBoth(SparsePose* pose, const std::string& unit, double weight) {
  pose->push_back({unit + "_left", weight});
  pose->push_back({unit + "_right", weight});
}

std::vector<double> Dense(const SparsePose& pose) {
  std::vector<double> weights(ExpressionNames().size(), 0.0);
  for (const auto& [name, weight] : pose) {
    double& w = weights[ExpressionIndex(name)];
    w = std::clamp(w + weight, 0.0, 1.0);
  }
  return weights;
}

}  // namespace

const std::vector<TimelinePose>& RangeOfMotionPoses() {
  static const std::vector<TimelinePose> poses = [] {
    std::vector<TimelinePose> list;
    for (const std::string& name : ExpressionNames()) list.push_back({name, {{name, 1.0}}});
    auto add = [&list](const std::string& name,
                       const std::vector<std::pair<std::string, double>>& both,
                       const SparsePose& single) {
      TimelinePose pose{name, single};
      for (const auto& [unit, weight] : both) AddBoth(&pose.weights, unit, weight);
      list.push_back(pose);
    };
    add("smile + jaw", {{"lip_corner_puller", 1.0}, {"cheek_raiser", 0.6}},
        {{"jaw_drop", 0.5}, {"lips_part", 0.6}});
    add("brows up + eyes closed",
        {{"inner_brow_raiser", 1.0}, {"outer_brow_raiser", 1.0}, {"eye_closure", 1.0}}, {});
    add("pucker + cheek puff", {{"cheek_puff", 1.0}}, {{"lip_pucker", 1.0}});
    add("surprise",
        {{"inner_brow_raiser", 1.0}, {"outer_brow_raiser", 1.0}, {"upper_lid_raiser", 1.0}},
        {{"jaw_drop", 0.7}, {"lips_part", 0.8}});
    add("anger", {{"brow_lowerer", 1.0}, {"upper_lid_raiser", 0.6}, {"lid_tightener", 0.8}},
        {{"lip_tightener", 0.7}, {"lip_pressor", 0.6}});
    add("disgust",
        {{"nose_wrinkler", 1.0}, {"upper_lip_raiser", 0.8}, {"lip_corner_depressor", 0.4}},
        {{"chin_raiser", 0.5}});
    add("sadness",
        {{"inner_brow_raiser", 1.0}, {"brow_lowerer", 0.5}, {"lip_corner_depressor", 0.8}},
        {{"chin_raiser", 0.6}});
    add("fear",
        {{"inner_brow_raiser", 0.8},
         {"outer_brow_raiser", 0.8},
         {"brow_lowerer", 0.5},
         {"upper_lid_raiser", 1.0},
         {"lip_stretcher", 0.8}},
        {{"jaw_drop", 0.4}, {"lips_part", 0.7}});
    add("smirk (left)", {},
        {{"lip_corner_puller_left", 0.8}, {"dimpler_left", 0.7}, {"cheek_raiser_left", 0.4}});
    add("shout",
        {{"brow_lowerer", 0.8},
         {"lid_tightener", 0.7},
         {"upper_lip_raiser", 0.6},
         {"lip_stretcher", 0.6}},
        {{"jaw_drop", 1.0}, {"mouth_stretch", 0.8}, {"lips_part", 1.0}});
    add("jaw sideways + pucker", {}, {{"jaw_sideways_left", 1.0}, {"lip_pucker", 0.6}});
    add("wink (right) + smile", {{"lip_corner_puller", 0.7}},
        {{"eye_closure_right", 1.0}, {"cheek_raiser_right", 0.8}});
    return list;
  }();
  return poses;
}

const std::vector<std::string>& CompactRangeOfMotionPoses() {
  static const std::vector<std::string> poses = [] {
    std::vector<std::string> list;
    const size_t fields = ExpressionNames().size();
    const auto& all = RangeOfMotionPoses();
    for (size_t i = fields; i < all.size(); ++i) list.push_back(all[i].name);
    for (const char* field : {"lip_funneler", "lip_suck", "jaw_thrust", "jaw_sideways_right"}) {
      list.push_back(field);
    }
    return list;
  }();
  return poses;
}

Timeline RangeOfMotionTimeline(int frames, const std::vector<std::string>& names) {
  std::vector<TimelinePose> poses;
  if (names.empty()) {
    poses = RangeOfMotionPoses();
  } else {
    for (const std::string& name : names) {
      const auto& all = RangeOfMotionPoses();
      const auto it = std::find_if(all.begin(), all.end(),
                                   [&](const TimelinePose& p) { return p.name == name; });
      if (it == all.end()) {
        std::string known;
        for (const TimelinePose& p : all) known += (known.empty() ? "" : ", ") + p.name;
        throw InvalidInput("range of motion: there is no pose '" + name + "' (poses: " + known +
                           ")");
      }
      poses.push_back(*it);
    }
  }
  const int num_poses = static_cast<int>(poses.size());
  if (frames < num_poses) {
    throw InvalidInput("a range-of-motion timeline of " + std::to_string(num_poses) +
                       " poses needs at least " + std::to_string(num_poses) +
                       " frames (one per pose), got " + std::to_string(frames));
  }
  Timeline timeline;
  timeline.performance = "range_of_motion";
  timeline.weights.reserve(frames);
  for (int i = 0; i < num_poses; ++i) {
    const int begin = static_cast<int>(int64_t(i) * frames / num_poses);
    const int end = static_cast<int>(int64_t(i + 1) * frames / num_poses);
    const std::vector<double> peak = Dense(poses[i].weights);
    const int length = end - begin;
    for (int k = 0; k < length; ++k) {
      const double ramp = std::sin(kPi * (k + 1) / (length + 1));
      std::vector<double> row(peak.size());
      for (size_t f = 0; f < peak.size(); ++f) row[f] = peak[f] * ramp;
      timeline.weights.push_back(std::move(row));
    }
  }
  return timeline;
}

namespace {

// Visemes of the speech-like performance: a consonant or vowel as a sparse pose; entries whose
// name has no side suffix but names a sided unit are applied to both sides.
struct Viseme {
  const char* name;
  std::vector<std::pair<std::string, double>> weights;
};
// Consonants keep the jaw nearly closed and vowels open it, so the jaw moves at the syllable
// rate (as in speech, where the jaw cycle carries the syllable).
const std::vector<Viseme>& Consonants() {
  static const std::vector<Viseme> visemes = {
      {"m/b/p", {{"lip_pressor", 0.6}, {"chin_raiser", 0.2}, {"jaw_drop", 0.02}}},
      {"f/v",
       {{"jaw_drop", 0.06}, {"lips_part", 0.3}, {"lip_suck", 0.35}, {"upper_lip_raiser", 0.3}}},
      {"t/d/n/l", {{"jaw_drop", 0.1}, {"lips_part", 0.5}}},
      {"s/z", {{"jaw_drop", 0.05}, {"lips_part", 0.4}, {"lip_stretcher", 0.3}}},
      {"ch/sh",
       {{"jaw_drop", 0.08}, {"lips_part", 0.5}, {"lip_funneler", 0.6}, {"lip_pucker", 0.4}}},
      {"w/r", {{"jaw_drop", 0.06}, {"lips_part", 0.3}, {"lip_pucker", 0.7}}},
      {"k/g", {{"jaw_drop", 0.12}, {"lips_part", 0.5}}},
  };
  return visemes;
}
const std::vector<Viseme>& Vowels() {
  static const std::vector<Viseme> visemes = {
      {"aa", {{"jaw_drop", 0.6}, {"lips_part", 0.8}, {"mouth_stretch", 0.1}}},
      {"eh", {{"jaw_drop", 0.4}, {"lips_part", 0.7}, {"lip_stretcher", 0.3}}},
      {"ee",
       {{"jaw_drop", 0.22},
        {"lips_part", 0.6},
        {"lip_stretcher", 0.5},
        {"lip_corner_puller", 0.25}}},
      {"oh", {{"jaw_drop", 0.45}, {"lips_part", 0.7}, {"lip_funneler", 0.6}, {"lip_pucker", 0.3}}},
      {"oo", {{"jaw_drop", 0.2}, {"lips_part", 0.4}, {"lip_pucker", 0.85}, {"lip_funneler", 0.4}}},
      {"er", {{"jaw_drop", 0.28}, {"lips_part", 0.5}, {"lip_funneler", 0.3}, {"lip_pucker", 0.2}}},
  };
  return visemes;
}

// A viseme as dense weights at `stress`, its sided units `asymmetry` stronger on the left.
std::vector<double> VisemeWeights(const Viseme& viseme, double stress, double asymmetry) {
  SparsePose pose;
  for (const auto& [name, weight] : viseme.weights) {
    const double w = std::clamp(weight * stress, 0.0, 1.0);
    bool plain = true;
    for (const std::string& field : ExpressionNames()) plain = plain && field != name + "_left";
    if (plain) {
      pose.push_back({name, w});
    } else {
      pose.push_back({name + "_left", std::clamp(w * (1.0 + asymmetry), 0.0, 1.0)});
      pose.push_back({name + "_right", std::clamp(w * (1.0 - asymmetry), 0.0, 1.0)});
    }
  }
  return Dense(pose);
}

// Adds `amplitude` * sin^2 bump of `duration` frames starting at `start` to the named fields.
void AddBump(std::vector<std::vector<double>>* weights, double start, double duration,
             const std::vector<std::pair<int, double>>& fields) {
  const int frames = static_cast<int>(weights->size());
  const int first = std::max(0, static_cast<int>(std::ceil(start)));
  const int last = std::min(frames - 1, static_cast<int>(std::floor(start + duration)));
  for (int f = first; f <= last; ++f) {
    const double s = std::sin(kPi * (f - start) / duration);
    for (const auto& [index, amplitude] : fields) (*weights)[f][index] += amplitude * s * s;
  }
}

}  // namespace

Timeline SpeechLikeTimeline(int frames, uint32_t seed) {
  if (frames < 1) {
    throw InvalidInput("a speech-like timeline needs at least 1 frame, got " +
                       std::to_string(frames));
  }
  const size_t num_fields = ExpressionNames().size();
  constexpr double kFps = 30.0;
  std::mt19937 rng(seed);
  auto uniform = [&rng](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng);
  };
  auto pick = [&rng](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  const std::vector<double> neutral(num_fields, 0.0);

  // Mouth: keyframes (frame time, weights), interpolated with smoothstep between neighbours.
  std::vector<std::pair<double, std::vector<double>>> keys = {{0.0, neutral}};
  double t = uniform(0.2, 0.5) * kFps;
  keys.push_back({t, neutral});
  while (t < frames) {
    const int syllables = 4 + pick(7);
    for (int i = 0; i < syllables; ++i) {
      const double duration = kFps / uniform(3.0, 6.0);  // 3-6 syllables per second
      const double asymmetry = uniform(-0.12, 0.12);
      const Viseme& consonant = Consonants()[pick(static_cast<int>(Consonants().size()))];
      const Viseme& vowel = Vowels()[pick(static_cast<int>(Vowels().size()))];
      keys.push_back({t + 0.25 * duration, VisemeWeights(consonant, uniform(0.7, 1.0), asymmetry)});
      keys.push_back({t + 0.7 * duration, VisemeWeights(vowel, uniform(0.6, 1.1), asymmetry)});
      t += duration;
    }
    std::vector<double> relaxed = neutral;
    relaxed[ExpressionIndex("lips_part")] = uniform(0.0, 0.2);
    keys.push_back({t + 0.15 * kFps, relaxed});
    t += uniform(0.2, 0.6) * kFps;
    keys.push_back({t, relaxed});
  }
  Timeline timeline;
  timeline.performance = "speech";
  timeline.frames_per_second = kFps;
  timeline.weights.assign(frames, neutral);
  size_t k = 0;
  for (int f = 0; f < frames; ++f) {
    while (k + 2 < keys.size() && keys[k + 1].first <= f) ++k;
    const auto& [t0, a] = keys[k];
    const auto& [t1, b] = keys[k + 1];
    const double u = Smoothstep((f - t0) / std::max(t1 - t0, 1e-9));
    for (size_t i = 0; i < num_fields; ++i) timeline.weights[f][i] = a[i] + u * (b[i] - a[i]);
  }

  // Brows: raises (both sides, or one) and frowns every 1.5-4 s.
  const int inner_l = ExpressionIndex("inner_brow_raiser_left");
  const int inner_r = ExpressionIndex("inner_brow_raiser_right");
  const int outer_l = ExpressionIndex("outer_brow_raiser_left");
  const int outer_r = ExpressionIndex("outer_brow_raiser_right");
  for (t = uniform(0.5, 2.0) * kFps; t < frames;) {
    const double duration = uniform(0.4, 1.0) * kFps;
    const double kind = uniform(0.0, 1.0), a = uniform(0.4, 0.9);
    if (kind < 0.6) {
      AddBump(&timeline.weights, t, duration,
              {{inner_l, a}, {inner_r, a}, {outer_l, a}, {outer_r, a}});
    } else if (kind < 0.8) {
      const bool left = uniform(0.0, 1.0) < 0.5;
      AddBump(&timeline.weights, t, duration,
              {{left ? inner_l : inner_r, a}, {left ? outer_l : outer_r, a}});
    } else {
      AddBump(&timeline.weights, t, duration,
              {{ExpressionIndex("brow_lowerer_left"), 0.6 * a},
               {ExpressionIndex("brow_lowerer_right"), 0.6 * a}});
    }
    t += duration + uniform(1.5, 4.0) * kFps;
  }
  // Blinks every 2-5 s: closing in two frames, opening in four; sometimes a double blink.
  const int blink_l = ExpressionIndex("eye_closure_left");
  const int blink_r = ExpressionIndex("eye_closure_right");
  const double blink[] = {0.45, 1.0, 0.85, 0.55, 0.3, 0.12};
  for (t = uniform(0.5, 3.0) * kFps; t < frames;) {
    const int repeats = uniform(0.0, 1.0) < 0.15 ? 2 : 1;
    int start = static_cast<int>(t);
    for (int r = 0; r < repeats; ++r, start += 6) {
      for (int i = 0; i < 6 && start + i < frames; ++i) {
        timeline.weights[start + i][blink_l] += blink[i];
        timeline.weights[start + i][blink_r] += blink[i];
      }
    }
    t += uniform(2.0, 5.0) * kFps;
  }
  // An occasional smile of 1-2 s.
  for (t = uniform(2.0, 6.0) * kFps; t < frames;) {
    const double duration = uniform(1.0, 2.0) * kFps, a = uniform(0.2, 0.5);
    AddBump(&timeline.weights, t, duration,
            {{ExpressionIndex("lip_corner_puller_left"), a},
             {ExpressionIndex("lip_corner_puller_right"), a},
             {ExpressionIndex("cheek_raiser_left"), 0.5 * a},
             {ExpressionIndex("cheek_raiser_right"), 0.5 * a}});
    t += duration + uniform(4.0, 8.0) * kFps;
  }
  for (auto& row : timeline.weights) {
    for (double& w : row) w = std::clamp(w, 0.0, 1.0);
  }
  return timeline;
}

Timeline KeyframeTimeline(const std::vector<ExpressionKeyframe>& keyframes, int frames,
                          const std::string& performance) {
  if (frames < 1) {
    throw InvalidInput("a keyframe timeline needs at least 1 frame, got " + std::to_string(frames));
  }
  std::map<int, std::map<int, double>> by_field;  // field -> frame -> weight
  for (const ExpressionKeyframe& key : keyframes) {
    const int field = ExpressionIndex(key.field);
    if (key.frame < 0 || key.frame >= frames) {
      throw InvalidInput("keyframe of " + key.field + " at frame " + std::to_string(key.frame) +
                         " is outside the timeline's frames [0, " + std::to_string(frames) + ")");
    }
    if (!std::isfinite(key.weight) || key.weight < 0.0 || key.weight > 1.0) {
      throw InvalidInput("keyframe of " + key.field + " at frame " + std::to_string(key.frame) +
                         " has weight " + std::to_string(key.weight) + ", must be in [0, 1]");
    }
    if (!by_field[field].emplace(key.frame, key.weight).second) {
      throw InvalidInput("two keyframes of " + key.field + " at frame " +
                         std::to_string(key.frame));
    }
  }
  Timeline timeline;
  timeline.performance = performance;
  timeline.weights.assign(frames, std::vector<double>(ExpressionNames().size(), 0.0));
  for (const auto& [field, keys] : by_field) {
    for (int f = 0; f < frames; ++f) {
      const auto next = keys.lower_bound(f);
      double w;
      if (next == keys.end()) {
        w = std::prev(next)->second;
      } else if (next->first == f || next == keys.begin()) {
        w = next->second;
      } else {
        const auto previous = std::prev(next);
        const double u = double(f - previous->first) / (next->first - previous->first);
        w = previous->second + u * (next->second - previous->second);
      }
      timeline.weights[f][field] = w;
    }
  }
  return timeline;
}

namespace {

template <typename T>
T Scalar(const YAML::Node& node, const std::string& key) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InvalidInput("timeline: '" + key + "' has an invalid value '" +
                       (node.IsScalar() ? node.Scalar() : std::string("(not a scalar)")) + "'");
  }
}

}  // namespace

Timeline ParseTimeline(const std::string& yaml_text) {
  const YAML::Node root = LoadYamlStrict("timeline", yaml_text);
  if (!root.IsMap()) throw InvalidInput("timeline: expected a map of keys at the top level");
  const std::set<std::string> known = {
      "performance", "frames", "frames_per_second", "builtin", "seed", "keyframes", "poses"};
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>();
    if (!known.count(key)) {
      throw InvalidInput("timeline: unknown key '" + key +
                         "' (expected performance, frames, frames_per_second, builtin, seed, "
                         "keyframes, poses)");
    }
  }
  if (!root["frames"]) throw InvalidInput("timeline: 'frames' is required");
  const int frames = Scalar<int>(root["frames"], "frames");
  if (frames < 1)
    throw InvalidInput("timeline: frames = " + std::to_string(frames) + ", must be >= 1");
  const std::string builtin =
      root["builtin"] ? Scalar<std::string>(root["builtin"], "builtin") : std::string("none");
  const uint32_t seed = root["seed"] ? Scalar<uint32_t>(root["seed"], "seed") : 1u;
  if (root["seed"] && builtin != "speech") {
    throw InvalidInput("timeline: 'seed' applies only to builtin: speech");
  }
  Timeline timeline;
  if (root["poses"] && builtin != "range_of_motion") {
    throw InvalidInput("timeline: 'poses' applies only to builtin: range_of_motion");
  }
  if (builtin == "range_of_motion") {
    std::vector<std::string> poses;
    if (const YAML::Node list = root["poses"]) {
      const bool named = list.IsScalar();
      if (named && list.as<std::string>() == "compact") {
        poses = CompactRangeOfMotionPoses();
      } else if (named && list.as<std::string>() == "all") {
        poses.clear();
      } else if (!list.IsSequence() || list.size() == 0) {
        throw InvalidInput(
            "timeline: 'poses' must be all, compact or a non-empty list of pose names");
      }
      if (list.IsSequence()) {
        for (size_t i = 0; i < list.size(); ++i) {
          poses.push_back(Scalar<std::string>(list[i], "poses[" + std::to_string(i) + "]"));
        }
      }
    }
    timeline = RangeOfMotionTimeline(frames, poses);
  } else if (builtin == "speech") {
    timeline = SpeechLikeTimeline(frames, seed);
  } else if (builtin == "none") {
    timeline = KeyframeTimeline({}, frames);
  } else {
    throw InvalidInput("timeline: builtin '" + builtin +
                       "' is unknown (expected range_of_motion, speech or none)");
  }
  if (const YAML::Node list = root["keyframes"]) {
    if (!list.IsSequence()) throw InvalidInput("timeline: 'keyframes' must be a list");
    std::vector<ExpressionKeyframe> keys;
    for (size_t i = 0; i < list.size(); ++i) {
      const YAML::Node item = list[i];
      const std::string where = "keyframes[" + std::to_string(i) + "]";
      if (!item.IsMap())
        throw InvalidInput("timeline: " + where + " must be {frame, field, weight}");
      for (const auto& entry : item) {
        const std::string key = entry.first.as<std::string>();
        if (key != "frame" && key != "field" && key != "weight") {
          throw InvalidInput("timeline: " + where + " has unknown key '" + key +
                             "' (expected frame, field, weight)");
        }
      }
      for (const char* key : {"frame", "field", "weight"}) {
        if (!item[key]) throw InvalidInput("timeline: " + where + " lacks '" + key + "'");
      }
      ExpressionKeyframe keyframe;
      keyframe.frame = Scalar<int>(item["frame"], where + ".frame");
      keyframe.field = Scalar<std::string>(item["field"], where + ".field");
      keyframe.weight = Scalar<double>(item["weight"], where + ".weight");
      keys.push_back(keyframe);
    }
    const Timeline keyed = KeyframeTimeline(keys, frames);
    std::set<int> named;
    for (const auto& key : keys) named.insert(ExpressionIndex(key.field));
    for (int f = 0; f < frames; ++f) {
      for (int field : named) timeline.weights[f][field] = keyed.weights[f][field];
    }
    if (builtin == "none") timeline.performance = "keyframes";
  }
  if (root["performance"]) {
    timeline.performance = Scalar<std::string>(root["performance"], "performance");
  }
  if (root["frames_per_second"]) {
    timeline.frames_per_second = Scalar<double>(root["frames_per_second"], "frames_per_second");
  }
  CheckTimeline(timeline);
  return timeline;
}

Timeline LoadTimeline(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read the timeline " + path);
  std::stringstream text;
  text << in.rdbuf();
  try {
    return ParseTimeline(text.str());
  } catch (const InvalidInput& e) {
    throw InvalidInput(path + ": " + e.what());
  }
}

MeshSequence Perform(const ExpressionModel& model, const Timeline& timeline) {
  CheckTimeline(timeline);
  if (timeline.weights.empty()) {
    throw InvalidInput("timeline '" + timeline.performance + "' has no frames");
  }
  const int frames = timeline.num_frames();
  std::vector<PositionsF> posed(frames);
  tbb::parallel_for(tbb::blocked_range<int>(0, frames), [&](const tbb::blocked_range<int>& range) {
    PositionsD displacement;
    for (int f = range.begin(); f < range.end(); ++f) {
      model.Pose(timeline.weights[f], &posed[f], &displacement);
    }
  });
  Mesh topology = model.rest_mesh();
  SetMeshPositions(topology, posed[0]);
  MeshSequence sequence(std::move(topology));
  for (int f = 1; f < frames; ++f) {
    sequence.AddFrame(posed[f]);
    PositionsF().swap(posed[f]);
  }
  sequence.set_sample_rate(static_cast<float>(timeline.frames_per_second));
  return sequence;
}

}  // namespace facecap
