#include "interpolate/greedy_placement.h"

#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include "core/error.h"
#include "core/log.h"
#include "core/rigid.h"
#include "interpolate/sensor_placement.h"

namespace facecap {

const OptionTable<GreedyPlacementOptions>& GreedyPlacementOptions::Describe() {
  using O = GreedyPlacementOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("base_fraction", &O::base_fraction, Between(0, 1),
               "rom-greedy: share of N placed as farthest points before the residual rounds")
          .Add("growth", &O::growth, Above(1, 100),
               "rom-greedy: each round grows the layout by at most this factor")
          .Add("spacing", &O::spacing, Between(0, 100),
               "rom-greedy: points added in one round at least this many mean spacings apart")
          .Add("max_frames", &O::max_frames, Between(1, 1e6),
               "rom-greedy: frames (denoised, evenly subsampled) its residual is measured on");
  return table;
}

void GreedyPlacementOptions::Check() const { Describe().CheckRanges(*this, "rom-greedy"); }

GreedyFrames PrepareGreedyFrames(const PositionsD& neutral, const std::vector<PositionsD>& frames,
                                 const GreedyPlacementOptions& options) {
  options.Check();
  if (frames.size() < 2) throw InvalidInput("rom-greedy: at least 2 training frames are needed");
  const int num_vertices = static_cast<int>(neutral.rows());
  for (const auto& f : frames) {
    if (f.rows() != num_vertices) {
      throw InvalidInput("rom-greedy: a training frame has " + std::to_string(f.rows()) +
                         " vertices, the neutral " + std::to_string(num_vertices));
    }
  }
  GreedyFrames out;
  out.neutral = neutral;
  const int f_count = static_cast<int>(frames.size());
  // Positions after a rigid fit onto the neutral, one column per frame.
  Eigen::MatrixXd data = AlignedFrameColumns(frames, neutral);
  const int kept = std::min(f_count, options.max_frames);
  std::vector<int> picked(kept);
  for (int i = 0; i < kept; ++i) {
    picked[i] = static_cast<int>((static_cast<int64_t>(i) * f_count + f_count / 2) / kept);
    picked[i] = std::min(picked[i], f_count - 1);
  }
  Eigen::MatrixXd selected(3 * num_vertices, kept);
  if (options.denoise) {
    const Eigen::VectorXd mean = data.rowwise().mean();
    data.colwise() -= mean;
    const Eigen::MatrixXd gram = data.transpose() * data;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
    // Ascending eigenvalues; the centring leaves one (numerically) zero.
    const Eigen::VectorXd values = eigen.eigenvalues().cwiseMax(0.0);
    const double top = values.maxCoeff();
    std::vector<double> nonzero;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      if (values[i] > 1e-12 * top) nonzero.push_back(values[i]);
    }
    out.modes_total = static_cast<int>(nonzero.size());
    double noise = 0;
    if (!nonzero.empty()) {
      std::sort(nonzero.begin(), nonzero.end());
      noise = nonzero[nonzero.size() / 4];
    }
    out.noise_sigma = std::sqrt(noise / (3.0 * num_vertices));
    // Projector onto the kept modes in frame space: V_k V_k^T (f_count by f_count), applied to
    // the picked frames' columns.
    Eigen::MatrixXd keep(f_count, 0);
    std::vector<int> modes;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      if (values[i] > 2.0 * noise && values[i] > 1e-12 * top) modes.push_back(static_cast<int>(i));
    }
    out.modes_kept = static_cast<int>(modes.size());
    keep.resize(f_count, modes.size());
    for (size_t k = 0; k < modes.size(); ++k) keep.col(k) = eigen.eigenvectors().col(modes[k]);
    Eigen::MatrixXd projection(f_count, kept);
    for (int i = 0; i < kept; ++i) projection.col(i) = keep * keep.row(picked[i]).transpose();
    selected = data * projection;
    selected.colwise() += mean;
  } else {
    for (int i = 0; i < kept; ++i) selected.col(i) = data.col(picked[i]);
  }
  out.frames.resize(kept);
  for (int i = 0; i < kept; ++i) {
    out.frames[i].resize(num_vertices, 3);
    for (int v = 0; v < num_vertices; ++v) {
      out.frames[i].row(v) = selected.block<3, 1>(3 * v, i).transpose();
    }
  }
  return out;
}

namespace {

// Points taken in one round, on a uniform grid of cell `radius`: is a position within `radius`
// of one of them?
class SpacingGrid {
 public:
  explicit SpacingGrid(double radius) : radius_(radius) {}
  bool Near(const Eigen::RowVector3d& p) const {
    if (!(radius_ > 0)) return false;
    const Eigen::Vector3i c = Cell(p);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == grid_.end()) continue;
          for (const auto& q : it->second) {
            if ((p - q).norm() < radius_) return true;
          }
        }
      }
    }
    return false;
  }
  void Add(const Eigen::RowVector3d& p) {
    if (radius_ > 0) grid_[Key(Cell(p))].push_back(p);
  }

 private:
  Eigen::Vector3i Cell(const Eigen::RowVector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p[0] / radius_)),
                           static_cast<int>(std::floor(p[1] / radius_)),
                           static_cast<int>(std::floor(p[2] / radius_)));
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c[0]) * 73856093) ^ (static_cast<int64_t>(c[1]) * 19349663) ^
           (static_cast<int64_t>(c[2]) * 83492791);
  }
  double radius_;
  std::unordered_map<int64_t, std::vector<Eigen::RowVector3d>> grid_;
};

}  // namespace

std::vector<GreedyPlacement> SelectGreedyLayouts(const Mesh& topology, const VertexAdjacency& graph,
                                                 const GreedyFrames& frames,
                                                 const std::vector<int>& fixed,
                                                 const std::vector<int>& counts,
                                                 const RbfOptions& rbf,
                                                 const GreedyPlacementOptions& options) {
  options.Check();
  if (counts.empty()) throw InvalidInput("rom-greedy: no point counts");
  for (size_t i = 1; i < counts.size(); ++i) {
    if (counts[i] <= counts[i - 1]) {
      throw InvalidInput("rom-greedy: point counts must increase (" +
                         std::to_string(counts[i - 1]) + " then " + std::to_string(counts[i]) +
                         ")");
    }
  }
  const int num_points = counts.front();
  const int num_vertices = static_cast<int>(topology.n_vertices());
  if (graph.num_vertices() != num_vertices || frames.neutral.rows() != num_vertices) {
    throw InvalidInput("rom-greedy: the graph has " + std::to_string(graph.num_vertices()) +
                       " vertices and the neutral " + std::to_string(frames.neutral.rows()) +
                       ", the topology " + std::to_string(num_vertices));
  }
  if (frames.frames.empty()) throw InvalidInput("rom-greedy: no selection frames");
  for (const auto& f : frames.frames) {
    if (f.rows() != num_vertices) {
      throw InvalidInput("rom-greedy: a selection frame has " + std::to_string(f.rows()) +
                         " vertices, the topology " + std::to_string(num_vertices));
    }
  }
  const int lowest = std::max<int>(4, static_cast<int>(fixed.size()));
  if (num_points < lowest || counts.back() > num_vertices) {
    throw InvalidInput(
        "rom-greedy: " + std::to_string(num_points < lowest ? num_points : counts.back()) +
        " points requested, between " + std::to_string(lowest) +
        " (the fixed points, at least 4) and " + std::to_string(num_vertices) + " possible");
  }
  std::vector<uint8_t> taken(num_vertices, 0);
  GreedyPlacement result;
  for (const int v : fixed) {
    if (v < 0 || v >= num_vertices) {
      throw InvalidInput("rom-greedy: fixed vertex " + std::to_string(v) +
                         " is outside the topology (" + std::to_string(num_vertices) +
                         " vertices)");
    }
    if (taken[v]) continue;  // kept once, as deim keeps it
    taken[v] = 1;
    result.vertices.push_back(v);
  }
  const PositionsD& neutral = frames.neutral;
  // At least 4 (the interpolant's minimum; num_points >= 4).
  const int base = std::max(
      static_cast<int>(result.vertices.size()),
      std::min(num_points,
               std::max(4, static_cast<int>(std::lround(options.base_fraction * num_points)))));
  PadWithFarthestPoints(graph, neutral, base, &result.vertices);
  for (const int v : result.vertices) taken[v] = 1;
  result.base_points = static_cast<int>(result.vertices.size());
  const double area = SurfaceArea(MeshTriangles(topology), neutral);
  const int f_count = static_cast<int>(frames.frames.size());
  std::vector<double> energy(num_vertices);
  std::vector<GreedyPlacement> layouts;
  Stopwatch watch;
  size_t next = 0;  // the next count to reach
  while (next < counts.size()) {
    const int current = static_cast<int>(result.vertices.size());
    if (current >= counts[next]) {
      result.seconds = watch.Seconds();
      layouts.push_back(result);
      result.round_points.clear();
      result.round_rms.clear();
      watch = Stopwatch();
      ++next;
      continue;
    }
    const int target = std::min(
        counts[next], std::max(current + 1, static_cast<int>(std::ceil(options.growth * current))));
    // The interpolant of the current layout on the selection frames.
    const Stopwatch round_watch;
    const RbfInterpolator interpolator(topology, neutral, result.vertices, rbf, graph);
    const std::vector<PositionsD> reconstructed =
        interpolator.ReconstructFrames(FeatureRows(frames.frames, result.vertices));
    tbb::parallel_for(0, num_vertices, [&](int v) {
      double e = 0;
      for (int f = 0; f < f_count; ++f) {
        e += (reconstructed[f].row(v) - frames.frames[f].row(v)).squaredNorm();
      }
      energy[v] = taken[v] ? 0.0 : e;
    });
    const double total = std::accumulate(energy.begin(), energy.end(), 0.0);
    result.round_points.push_back(current);
    result.round_rms.push_back(std::sqrt(total / (double(num_vertices) * f_count)));
    LogVerbose("rom-greedy: " + std::to_string(current) + " points, residual RMS " +
               FormatFixed(result.round_rms.back(), 4) + " on " + std::to_string(f_count) +
               " frames (" + FormatFixed(round_watch.Seconds(), 1) + " s); adding " +
               std::to_string(target - current));
    std::vector<int> order(num_vertices);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return energy[a] > energy[b] || (energy[a] == energy[b] && a < b);
    });
    SpacingGrid grid(options.spacing * std::sqrt(area / target));
    int added = 0;
    for (const int v : order) {
      if (current + added >= target) break;
      if (taken[v] || !(energy[v] > 0)) continue;
      if (grid.Near(neutral.row(v))) continue;
      grid.Add(neutral.row(v));
      taken[v] = 1;
      result.vertices.push_back(v);
      ++added;
    }
    if (added == 0) {
      // No residual left anywhere (motion the layout already carries exactly): coverage.
      PadWithFarthestPoints(graph, neutral, counts[next], &result.vertices);
      for (const int v : result.vertices) taken[v] = 1;
    }
  }
  return layouts;
}

GreedyPlacement SelectGreedyPoints(const Mesh& topology, const VertexAdjacency& graph,
                                   const GreedyFrames& frames, const std::vector<int>& fixed,
                                   int num_points, const RbfOptions& rbf,
                                   const GreedyPlacementOptions& options) {
  return SelectGreedyLayouts(topology, graph, frames, fixed, {num_points}, rbf, options)[0];
}

}  // namespace facecap
