#include "interpolate/sensor_placement.h"

#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/rigid.h"

namespace facecap {

const OptionTable<DeimOptions>& DeimOptions::Describe() {
  using O = DeimOptions;
  static const OptionTable<O> table = OptionTable<O>().Add(
      "energy", &O::energy, Above(0, 1), "deim baseline: PCA modes up to this share of the energy");
  return table;
}

void DeimOptions::Check() const { Describe().CheckRanges(*this, "deim"); }

void PadWithFarthestPoints(const VertexAdjacency& adjacency, const PositionsD& positions,
                           int num_points, std::vector<int>* points) {
  const int n = adjacency.num_vertices();
  std::vector<double> distance(n, std::numeric_limits<double>::infinity());
  if (points->empty()) points->push_back(0);
  distance = GeodesicDistances(adjacency, positions, *points);
  while (static_cast<int>(points->size()) < num_points) {
    const int far =
        static_cast<int>(std::max_element(distance.begin(), distance.end()) - distance.begin());
    if (!(distance[far] > 0)) break;  // every vertex is a point already
    points->push_back(far);
    GeodesicOptions bounded;
    bounded.max_distance = distance[far];
    const std::vector<double> d = GeodesicDistances(adjacency, positions, {far}, bounded);
    for (int v = 0; v < n; ++v) distance[v] = std::min(distance[v], d[v]);
    // A vertex of another component never reached stays infinite: it is taken next.
  }
}

Eigen::MatrixXd AlignedFrameColumns(const std::vector<PositionsD>& frames,
                                    const PositionsD& reference) {
  const int num_vertices = static_cast<int>(reference.rows());
  const int f_count = static_cast<int>(frames.size());
  Eigen::MatrixXd data(3 * num_vertices, f_count);
  tbb::parallel_for(0, f_count, [&](int f) {
    const RigidTransform t = FitRigid(frames[f], reference);
    for (int v = 0; v < num_vertices; ++v) {
      data.block<3, 1>(3 * v, f) = t.Apply(frames[f].row(v).transpose());
    }
  });
  return data;
}

DeimPivots ComputeDeimPivots(const std::vector<PositionsD>& frames, const DeimOptions& options) {
  options.Check();
  if (frames.size() < 2) throw InvalidInput("deim: at least 2 training frames are needed");
  const int num_vertices = static_cast<int>(frames[0].rows());
  DeimPivots result;
  result.num_vertices = num_vertices;
  // Frames rigidly aligned onto the first, centred.
  Eigen::MatrixXd data = AlignedFrameColumns(frames, frames[0]);
  const Eigen::VectorXd mean = data.rowwise().mean();
  data.colwise() -= mean;
  // Thin PCA through the small Gram matrix.
  const Eigen::MatrixXd gram = data.transpose() * data;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  const Eigen::VectorXd values = eigen.eigenvalues().reverse().cwiseMax(0.0);
  const double total = values.sum();
  int modes = 0;
  double sum = 0;
  while (modes < values.size() && total > 0 && sum < options.energy * total) sum += values[modes++];
  result.modes = modes;
  result.basis_t.resize(modes, 3 * num_vertices);
  for (int m = 0; m < modes; ++m) {
    const Eigen::VectorXd u =
        data * eigen.eigenvectors().col(values.size() - 1 - m) / std::sqrt(values[m]);
    result.basis_t.row(m) = u.transpose();
  }
  if (modes > 0) {
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(result.basis_t);
    const auto& pivots = qr.colsPermutation().indices();
    result.pivot_rows.assign(pivots.data(), pivots.data() + modes);
  }
  return result;
}

DeimSelection SelectDeimPoints(const DeimPivots& pivots, const VertexAdjacency& adjacency,
                               const PositionsD& positions, const std::vector<int>& fixed,
                               int num_points) {
  const int num_vertices = pivots.num_vertices;
  if (num_points < static_cast<int>(fixed.size()) || num_points > num_vertices) {
    throw InvalidInput("deim: " + std::to_string(num_points) + " points requested, between " +
                       std::to_string(fixed.size()) + " and " + std::to_string(num_vertices) +
                       " possible");
  }
  std::vector<uint8_t> taken(num_vertices, 0);
  DeimSelection result;
  for (const int v : fixed) {
    if (v < 0 || v >= num_vertices) {
      throw InvalidInput("deim: fixed vertex " + std::to_string(v) + " is outside the topology");
    }
    if (!taken[v]) result.vertices.push_back(v);
    taken[v] = 1;
  }
  const int free_points = num_points - static_cast<int>(result.vertices.size());
  const int modes = std::min(pivots.modes, free_points);
  result.modes = modes;
  std::vector<int> rows = pivots.pivot_rows;
  if (modes < pivots.modes && modes > 0) {
    // Fewer free points than modes: the pivots of the leading modes alone.
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(pivots.basis_t.topRows(modes));
    const auto& p = qr.colsPermutation().indices();
    rows.assign(p.data(), p.data() + modes);
  }
  for (int i = 0; i < modes; ++i) {
    const int v = rows[i] / 3;
    if (taken[v]) continue;
    taken[v] = 1;
    result.vertices.push_back(v);
    ++result.pivots;
  }
  PadWithFarthestPoints(adjacency, positions, num_points, &result.vertices);
  return result;
}

DeimSelection SelectDeimPoints(const Mesh& topology, const std::vector<PositionsD>& frames,
                               const std::vector<int>& fixed, int num_points,
                               const DeimOptions& options) {
  options.Check();
  const int num_vertices = static_cast<int>(topology.n_vertices());
  if (frames.size() < 2) throw InvalidInput("deim: at least 2 training frames are needed");
  if (num_points < static_cast<int>(fixed.size()) || num_points > num_vertices) {
    throw InvalidInput("deim: " + std::to_string(num_points) + " points requested, between " +
                       std::to_string(fixed.size()) + " and " + std::to_string(num_vertices) +
                       " possible");
  }
  const DeimPivots pivots = ComputeDeimPivots(frames, options);
  return SelectDeimPoints(pivots, BuildAdjacency(topology), frames[0], fixed, num_points);
}

}  // namespace facecap
