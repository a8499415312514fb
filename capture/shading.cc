#include "capture/shading.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/seeded_random.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

void Lighting::Check() const {
  auto bad = [](const Eigen::Vector3d& v) { return !v.allFinite() || (v.array() < 0.0).any(); };
  for (size_t i = 0; i < lights.size(); ++i) {
    if (!lights[i].direction_to_light.allFinite() || lights[i].direction_to_light.norm() == 0.0) {
      throw InvalidInput("light " + std::to_string(i) + ": direction_to_light must be non-zero");
    }
    if (bad(lights[i].irradiance)) {
      throw InvalidInput("light " + std::to_string(i) +
                         ": irradiance must be finite and non-negative");
    }
  }
  if (bad(ambient)) throw InvalidInput("lighting: ambient must be finite and non-negative");
}

Eigen::Vector3d Lighting::Irradiance(const Eigen::Vector3d& normal) const {
  Eigen::Vector3d sum = ambient;
  for (const DirectionalLight& light : lights) {
    const double cosine = normal.dot(light.direction_to_light.normalized());
    if (cosine > 0.0) sum += cosine * light.irradiance;
  }
  return sum;
}

void SensorOptions::Check() const {
  if (!(exposure > 0.0) || !std::isfinite(exposure)) {
    throw InvalidInput("sensor option exposure must be positive and finite, got " +
                       FormatNumber(exposure));
  }
  if (!(noise_sigma >= 0.0) || !std::isfinite(noise_sigma)) {
    throw InvalidInput("sensor option noise_sigma must be non-negative and finite, got " +
                       FormatNumber(noise_sigma));
  }
  if (!white_balance.allFinite() || !(white_balance.minCoeff() > 0.0)) {
    throw InvalidInput("sensor option white_balance must be three positive, finite gains");
  }
}

namespace {

// Standard normal deviates from 12 uniform bits: the conditional means of the 4096 equal-
// probability bins of the normal distribution (mean exactly 0, variance 0.9997: Gaussian to well
// within what 8-bit pixels resolve), an order of magnitude cheaper than Box-Muller.
constexpr int kNormalBins = 4096;
const std::array<float, kNormalBins>& NormalTable() {
  static const std::array<float, kNormalBins> table = [] {
    auto cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    auto pdf = [](double x) { return std::exp(-0.5 * x * x) / std::sqrt(2.0 * kPi); };
    std::vector<double> edges(kNormalBins + 1);
    edges[0] = -std::numeric_limits<double>::infinity();
    edges[kNormalBins] = std::numeric_limits<double>::infinity();
    for (int k = 1; k < kNormalBins; ++k) {
      const double p = static_cast<double>(k) / kNormalBins;
      double lo = -10.0, hi = 10.0;
      for (int iteration = 0; iteration < 64; ++iteration) {
        const double mid = 0.5 * (lo + hi);
        (cdf(mid) < p ? lo : hi) = mid;
      }
      edges[k] = 0.5 * (lo + hi);
    }
    std::array<float, kNormalBins> t{};
    for (int k = 0; k < kNormalBins; ++k) {
      const double a = k == 0 ? 0.0 : pdf(edges[k]);
      const double b = k == kNormalBins - 1 ? 0.0 : pdf(edges[k + 1]);
      t[k] = static_cast<float>((a - b) * kNormalBins);
    }
    return t;
  }();
  return table;
}

}  // namespace

void AddSensorNoise(Image& image, double sigma, uint64_t seed) {
  if (!(sigma >= 0.0) || !std::isfinite(sigma)) {
    throw InvalidInput("sensor noise sigma must be non-negative and finite, got " +
                       FormatNumber(sigma));
  }
  if (sigma == 0.0) return;
  const auto& normal = NormalTable();
  const uint64_t base = SplitMix64(seed);
  const float s = static_cast<float>(sigma);
  const size_t pixels = image.rgb.size() / 3;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, pixels, 4096),
                    [&](const tbb::blocked_range<size_t>& range) {
                      for (size_t i = range.begin(); i < range.end(); ++i) {
                        // A counter-based hash per pixel: 12 bits per channel.
                        const uint64_t h = SplitMix64(base ^ (i * 0x9e3779b97f4a7c15ULL));
                        for (int c = 0; c < 3; ++c) {
                          const float n = normal[(h >> (12 * c)) & (kNormalBins - 1)];
                          uint8_t& value = image.rgb[3 * i + c];
                          const float v = std::clamp(value + s * n, 0.0f, 255.0f);
                          value = static_cast<uint8_t>(v + 0.5f);
                        }
                      }
                    });
}

double SrgbToLinear(double srgb) {
  return srgb <= 0.04045 ? srgb / 12.92 : std::pow((srgb + 0.055) / 1.055, 2.4);
}

double LinearToSrgb(double linear) {
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

}  // namespace facecap
