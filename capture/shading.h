// The light and the sensor that capture/rig_renderer.h renders with: fixed directional studio
// lights with Lambert shading, and the camera sensor (exposure gain, white balance, Gaussian
// noise), with the sRGB tone curve.
//
// Colours: textures and output images are 8-bit sRGB; shading is done in linear light (albedo
// decoded from sRGB, multiplied by the irradiance and the exposure, encoded back to sRGB), as a
// camera with an sRGB tone curve would record it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/image.h"

namespace facecap {

// A light infinitely far away (a studio light, fixed in the world frame).
struct DirectionalLight {
  // Direction from the surface towards the light, world frame (normalised where used).
  Eigen::Vector3d direction_to_light = Eigen::Vector3d(0.0, 0.0, 1.0);
  // Irradiance on a surface facing the light, linear RGB (1 = a white surface of albedo 1
  // renders at full scale).
  Eigen::Vector3d irradiance = Eigen::Vector3d(1.0, 1.0, 1.0);
};

struct Lighting {
  // The default: a warm key light from the viewer's upper right, a cooler fill from the left and
  // a weak bounce from below; with the ambient term a surface facing the cameras receives about
  // 0.95.
  std::vector<DirectionalLight> lights = {
      {Eigen::Vector3d(0.5, 0.6, 1.0), Eigen::Vector3d(0.66, 0.64, 0.60)},
      {Eigen::Vector3d(-0.8, 0.1, 0.8), Eigen::Vector3d(0.27, 0.29, 0.31)},
      {Eigen::Vector3d(0.0, -0.7, 0.7), Eigen::Vector3d(0.12, 0.11, 0.10)},
  };
  // Irradiance reaching every surface regardless of its orientation, linear RGB.
  Eigen::Vector3d ambient = Eigen::Vector3d(0.17, 0.17, 0.18);

  // Throws InvalidInput for a non-finite or negative irradiance or a zero direction.
  void Check() const;
  // Lambert shading: ambient + sum over lights of irradiance * max(0, n . l), for a unit
  // normal in the world frame.
  Eigen::Vector3d Irradiance(const Eigen::Vector3d& normal) const;
};

// The camera sensor: exposure and noise applied to each rendered image.
struct SensorOptions {
  // Gain on linear light before the tone curve (1 = as lit; 2 = one stop brighter).
  double exposure = 1.0;
  // Standard deviation of additive Gaussian noise in grey levels (of 255) after the tone curve,
  // independent per pixel and channel; 0 = none.
  double noise_sigma = 0.0;
  // Seed of the noise; give every camera and frame its own (e.g. NoiseSeed).
  uint64_t noise_seed = 0;
  // White balance: per-channel gains on linear light (R, G, B) after the exposure, as cameras
  // whose white balance differs record the same scene (1, 1, 1 = neutral).
  Eigen::Vector3d white_balance = Eigen::Vector3d::Ones();

  // Throws InvalidInput for a gain that is not positive and finite or a negative sigma.
  void Check() const;
};

// Adds the sensor noise of `sigma` grey levels to every channel of `image` (rounded, clamped to
// 0..255), deterministic in the seed and independent of threading. The normal deviates come from
// a table of 4096 equal-probability bins (variance 0.9997, tails cut at 3.7 sigma). Throws
// InvalidInput for a negative sigma.
void AddSensorNoise(Image& image, double sigma, uint64_t seed);

// sRGB <-> linear light, per channel in [0, 1].
double SrgbToLinear(double srgb);
double LinearToSrgb(double linear);

}  // namespace facecap
