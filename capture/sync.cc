#include "capture/sync.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "capture/video.h"
#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"

namespace facecap {

const OptionTable<SyncOptions>& SyncOptions::Describe() {
  using O = SyncOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_flash_ratio", &O::min_flash_ratio, OptionRange{1, 10, true, true},
               "a flash is a frame this many times as bright as its brighter neighbour")
          .Add("min_flash_dominance", &O::min_flash_dominance, OptionRange{1, 100, false, true},
               "... standing out this many times as much as any other frame")
          .Add("max_offset_frames", &O::max_offset_frames, Between(0, 10000),
               "brightness sync: lags searched, +-frames")
          .Add("min_correlation", &O::min_correlation, Above(0, 1),
               "brightness sync: the lowest normalised correlation accepted")
          .Add("sample_step", &O::sample_step, Between(1, 64),
               "brightness is sampled on every step-th pixel of every step-th row");
  return table;
}

void SyncOptions::Check() const { Describe().CheckRanges(*this, "sync"); }

void SyncResult::CheckRange(int first_frame, int count) const {
  const int end = first_frame + count - 1;
  for (const CameraSync& c : cameras) {
    const int video_first = first_frame + c.zero_frame, video_last = end + c.zero_frame;
    if (video_first < 0 || video_last >= c.frames) {
      throw InvalidInput("frames " + std::to_string(first_frame) + " to " + std::to_string(end) +
                         " (synchronized) are video frames " + std::to_string(video_first) +
                         " to " + std::to_string(video_last) + " of camera " + c.name +
                         ", which has frames 0 to " + std::to_string(c.frames - 1) +
                         "; the cameras share frames " + std::to_string(first) + " to " +
                         std::to_string(last));
    }
  }
}

BrightnessProfile ReadBrightnessProfile(const std::string& video, int sample_step) {
  VideoReader reader(video);
  BrightnessProfile profile;
  Image frame;
  std::vector<int> histogram(256);
  while (reader.Read(&frame)) {
    std::fill(histogram.begin(), histogram.end(), 0);
    double sum = 0;
    int64_t n = 0;
    for (int y = sample_step / 2; y < frame.height; y += sample_step) {
      const uint8_t* row = &frame.rgb[static_cast<size_t>(y) * frame.width * 3];
      for (int x = sample_step / 2; x < frame.width; x += sample_step) {
        const double grey = 0.2126 * row[3 * x] + 0.7152 * row[3 * x + 1] + 0.0722 * row[3 * x + 2];
        sum += grey;
        ++histogram[std::min(255, static_cast<int>(grey + 0.5))];
        ++n;
      }
    }
    profile.mean.push_back(n ? sum / n : 0.0);
    int64_t seen = 0;
    int median = 0;
    while (median < 255 && (seen += histogram[median]) * 2 < n) ++median;
    profile.median.push_back(median);
  }
  return profile;
}

namespace {

// Video frame of the flash: the frame that stands out most from both its neighbours (a flash is
// one frame long; a bright scene, like a white board turning to the light, brightens gradually).
// Its score is its brightness over the brighter neighbour's.
CameraSync FindFlash(const std::string& name, const std::vector<double>& b,
                     const SyncOptions& options) {
  CameraSync c;
  c.name = name;
  c.frames = static_cast<int>(b.size());
  if (b.size() < 3) {
    throw InvalidInput("camera " + name + ": " + std::to_string(b.size()) +
                       " frames are too few to find a flash");
  }
  std::vector<double> spike(b.size());
  for (int k = 0; k < c.frames; ++k) {
    const double before = k > 0 ? b[k - 1] : 0.0, after = k + 1 < c.frames ? b[k + 1] : 0.0;
    spike[k] = b[k] / std::max({before, after, 1e-6});
  }
  const int k = static_cast<int>(std::max_element(spike.begin(), spike.end()) - spike.begin());
  double runner_up = 1.0;
  for (int i = 0; i < c.frames; ++i) {
    if (std::abs(i - k) > 1) runner_up = std::max(runner_up, spike[i]);
  }
  auto rounded = [](double x) { return FormatNumber(std::round(x * 1000) / 1000); };
  c.score = spike[k];
  if (spike[k] < options.min_flash_ratio) {
    throw InvalidInput("camera " + name + ": no flash found: the frame that stands out most (" +
                       std::to_string(k) + ") is " + rounded(spike[k]) +
                       " times as bright as its neighbours, a flash needs " +
                       FormatNumber(options.min_flash_ratio) +
                       " (use sync method brightness or none without a flash)");
  }
  if (spike[k] - 1 < options.min_flash_dominance * (runner_up - 1)) {
    throw InvalidInput("camera " + name + ": no single flash: frame " + std::to_string(k) +
                       " stands out " + rounded(spike[k]) + " times, another frame " +
                       rounded(runner_up) + " times (two flashes, or flickering lights)");
  }
  if (k == 0) {
    throw InvalidInput("camera " + name +
                       ": the flash is the video's first frame: the camera may have started "
                       "after it (start every camera before the flash)");
  }
  c.zero_frame = k;
  return c;
}

// The lag L maximising the normalised correlation of d_c[k + L] with d_ref[k].
CameraSync Correlate(const std::string& name, const std::vector<double>& reference,
                     const std::vector<double>& b, const SyncOptions& options) {
  auto diff = [](const std::vector<double>& x) {
    std::vector<double> d;
    for (size_t i = 1; i < x.size(); ++i) d.push_back(x[i] - x[i - 1]);
    return d;
  };
  const std::vector<double> dr = diff(reference), dc = diff(b);
  CameraSync c;
  c.name = name;
  c.frames = static_cast<int>(b.size());
  double best = -2;
  int best_lag = 0;
  for (int lag = -options.max_offset_frames; lag <= options.max_offset_frames; ++lag) {
    double sxy = 0, sxx = 0, syy = 0, sx = 0, sy = 0;
    int n = 0;
    for (int k = 0; k < static_cast<int>(dr.size()); ++k) {
      const int j = k + lag;
      if (j < 0 || j >= static_cast<int>(dc.size())) continue;
      sx += dr[k];
      sy += dc[j];
      sxy += dr[k] * dc[j];
      sxx += dr[k] * dr[k];
      syy += dc[j] * dc[j];
      ++n;
    }
    if (n < 8) continue;  // too little overlap to mean anything
    const double cov = sxy - sx * sy / n, vx = sxx - sx * sx / n, vy = syy - sy * sy / n;
    if (vx <= 0 || vy <= 0) continue;
    const double r = cov / std::sqrt(vx * vy);
    if (r > best) {
      best = r;
      best_lag = lag;
    }
  }
  if (best < options.min_correlation) {
    throw InvalidInput("camera " + name + ": its brightness does not follow the first camera's "
                       "(best correlation " + FormatNumber(std::round(best * 1000) / 1000) +
                       " within +-" + std::to_string(options.max_offset_frames) +
                       " frames, needed " + FormatNumber(options.min_correlation) +
                       "): record a flash, or give sync method none for genlocked cameras");
  }
  c.zero_frame = best_lag;
  c.score = best;
  return c;
}

}  // namespace

SyncResult Synchronize(SyncMethod method, const std::vector<std::string>& names,
                       const std::vector<BrightnessProfile>& brightness,
                       const SyncOptions& options) {
  options.Check();
  if (names.size() != brightness.size() || names.empty()) {
    throw InvalidInput("synchronize: " + std::to_string(names.size()) + " cameras and " +
                       std::to_string(brightness.size()) + " brightness profiles");
  }
  SyncResult r;
  r.method = method;
  for (size_t c = 0; c < names.size(); ++c) {
    CameraSync s;
    if (method == SyncMethod::kFlash) {
      s = FindFlash(names[c], brightness[c].median, options);
    } else if (method == SyncMethod::kBrightness && c > 0) {
      s = Correlate(names[c], brightness[0].mean, brightness[c].mean, options);
    } else {
      s.name = names[c];
      s.frames = static_cast<int>(brightness[c].mean.size());
      s.score = method == SyncMethod::kBrightness ? 1.0 : 0.0;
    }
    r.cameras.push_back(s);
  }
  // The synchronized frames every camera holds (brightness: zero frames may be negative, for
  // cameras that started after the reference).
  r.first = -1000000000;
  r.last = 1000000000;
  for (const CameraSync& s : r.cameras) {
    r.first = std::max(r.first, -s.zero_frame);
    r.last = std::min(r.last, s.frames - 1 - s.zero_frame);
  }
  if (r.last < r.first) {
    throw InvalidInput("the cameras' recordings do not overlap once synchronized");
  }
  return r;
}

namespace {

nlohmann::json ToJson(const SyncResult& r) {
  nlohmann::json j;
  j["method"] = ToString(r.method);
  j["first"] = r.first;
  j["last"] = r.last;
  j["cameras"] = nlohmann::json::array();
  for (const CameraSync& c : r.cameras) {
    j["cameras"].push_back(
        {{"name", c.name}, {"zero_frame", c.zero_frame}, {"frames", c.frames}, {"score", c.score}});
  }
  return j;
}

SyncResult FromJson(const nlohmann::json& j, const std::string& where) {
  SyncResult r;
  const std::string method = j.at("method").get<std::string>();
  if (method == "flash") r.method = SyncMethod::kFlash;
  else if (method == "brightness") r.method = SyncMethod::kBrightness;
  else if (method == "none") r.method = SyncMethod::kNone;
  else throw InvalidInput(where + ": unknown method '" + method + "'");
  r.first = j.at("first").get<int>();
  r.last = j.at("last").get<int>();
  for (const auto& c : j.at("cameras")) {
    CameraSync s;
    s.name = c.at("name").get<std::string>();
    s.zero_frame = c.at("zero_frame").get<int>();
    s.frames = c.at("frames").get<int>();
    s.score = c.at("score").get<double>();
    r.cameras.push_back(s);
  }
  if (r.cameras.empty()) throw InvalidInput(where + ": no cameras");
  return r;
}

}  // namespace

void WriteSyncJson(const std::string& path, const SessionSync& sync) {
  nlohmann::json j;
  j["face"] = ToJson(sync.face);
  if (sync.calibration) j["calibration"] = ToJson(*sync.calibration);
  WriteTextAtomically(path, j.dump(2) + "\n");
}

SessionSync ReadSyncJson(const std::string& path) {
  const nlohmann::json j = ReadJsonFile(path, "");  // strict: core/json_file.h
  try {
    SessionSync s;
    s.face = FromJson(j.at("face"), path + ": face");
    if (j.contains("calibration")) s.calibration = FromJson(j["calibration"], path + ": calibration");
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(path + ": not a facecap sync.json: " + e.what());
  }
}

}  // namespace facecap
