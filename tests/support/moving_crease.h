// A constructed moving crease: the test case of the paper's section "Significance of range of
// motion". A flat sheet in millimetres carries a valley z = -depth * exp(-((x - c(y, t)) /
// width)^2) whose centre line c(y, t) = c(t) + bow * (1 - (y / half)^2) is bowed (so that the
// straight chord between the crease's ends is not the answer) and slides across the sheet over the
// frames (so that each frame's segment edges sit somewhere else and blur into a band over the
// sequence).
#pragma once

#include <cstdint>

#include "core/sequence.h"

namespace facecap::testing {

struct MovingCreaseOptions {
  // The sheet is [-half_size_mm, half_size_mm]^2 with grid x grid vertices (0.5 mm spacing).
  double half_size_mm = 15.0;
  int grid = 61;
  // Depth and 1/e half-width of the valley's Gaussian profile.
  double depth_mm = 1.0;
  double width_mm = 3.0;
  // c(t) moves linearly from -sweep/2 to +sweep/2 over the frames (a ping-pong would only
  // reorder the frames: every analysis here is order-free).
  double sweep_mm = 6.0;
  // Sideways offset of the centre line at y = 0 relative to its ends (y = +-half_size_mm).
  double bow_mm = 3.0;
  int frames = 20;
  // Gaussian noise added to z of every vertex in every frame (measurement noise).
  double noise_mm = 0.0;
  uint32_t seed = 1;
};

struct MovingCrease {
  MovingCreaseOptions options;
  MeshSequence sequence;  // positions in mm (mm_per_unit = 1)
  // Vertices at the two ends of the crease's mean centre line, on the sheet's boundary
  // (y = -half and y = +half): where the characteristic points go.
  int end_bottom = -1;
  int end_top = -1;

  // x of the centre line in frame f at height y, and its mean over the frames.
  double CentreX(double y, int frame) const;
  double MeanCentreX(double y) const;
};

MovingCrease MakeMovingCrease(const MovingCreaseOptions& options = {});

}  // namespace facecap::testing
