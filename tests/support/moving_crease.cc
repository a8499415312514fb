#include "tests/support/moving_crease.h"

#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/synthetic_surfaces.h"

namespace facecap::testing {

double MovingCrease::CentreX(double y, int frame) const {
  const double h = options.half_size_mm;
  const double s = options.frames > 1 ? static_cast<double>(frame) / (options.frames - 1) : 0.5;
  const double c = options.sweep_mm * (s - 0.5);
  return c + options.bow_mm * (1.0 - (y / h) * (y / h));
}

double MovingCrease::MeanCentreX(double y) const {
  double sum = 0.0;
  for (int f = 0; f < options.frames; ++f) sum += CentreX(y, f);
  return sum / options.frames;
}

MovingCrease MakeMovingCrease(const MovingCreaseOptions& options) {
  if (options.grid < 3 || options.frames < 1 || !(options.half_size_mm > 0) ||
      !(options.width_mm > 0) || !(options.noise_mm >= 0)) {
    throw InvalidInput("moving crease: grid >= 3, frames >= 1, positive sizes and noise >= 0");
  }
  MovingCrease crease;
  crease.options = options;
  // A paraboloid of radius 1e12 mm is a flat grid: its topology and (x, y) are what we reuse.
  const SyntheticSurface sheet = MakeParaboloid(1e12, options.half_size_mm, options.grid);
  const PositionsD& xy = sheet.clean_positions;
  const int n = static_cast<int>(xy.rows());

  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  Mesh topology = sheet.mesh;
  PositionsF frame(n, 3);
  for (int f = 0; f < options.frames; ++f) {
    for (int v = 0; v < n; ++v) {
      const double x = xy(v, 0), y = xy(v, 1);
      const double u = (x - crease.CentreX(y, f)) / options.width_mm;
      double z = -options.depth_mm * std::exp(-u * u);
      if (options.noise_mm > 0) z += options.noise_mm * noise(rng);
      frame.row(v) = Eigen::RowVector3f(float(x), float(y), float(z));
    }
    if (f == 0) {
      SetMeshPositions(topology, frame);
      crease.sequence = MeshSequence(topology);
    } else {
      crease.sequence.AddFrame(frame);
    }
  }

  // The ends of the mean centre line lie on the bottom and top boundary rows.
  const double h = options.half_size_mm;
  double best_bottom = std::numeric_limits<double>::infinity(), best_top = best_bottom;
  for (int v = 0; v < n; ++v) {
    const double x = xy(v, 0), y = xy(v, 1);
    const double d_bottom = std::hypot(x - crease.MeanCentreX(-h), y + h);
    const double d_top = std::hypot(x - crease.MeanCentreX(h), y - h);
    if (d_bottom < best_bottom) best_bottom = d_bottom, crease.end_bottom = v;
    if (d_top < best_top) best_top = d_top, crease.end_top = v;
  }
  return crease;
}

}  // namespace facecap::testing
