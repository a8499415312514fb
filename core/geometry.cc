#include "core/geometry.h"

#include <algorithm>
#include <cmath>
#include <queue>

#include "core/error.h"

namespace facecap {

VertexAdjacency BuildAdjacency(const Mesh& mesh) {
  VertexAdjacency adjacency;
  const int n = static_cast<int>(mesh.n_vertices());
  adjacency.offsets.resize(n + 1, 0);
  adjacency.is_boundary.resize(n, 0);
  for (const auto vh : mesh.vertices()) {
    adjacency.offsets[vh.idx() + 1] = static_cast<int>(mesh.valence(vh));
    adjacency.is_boundary[vh.idx()] = mesh.is_boundary(vh) ? 1 : 0;
  }
  for (int v = 0; v < n; ++v) adjacency.offsets[v + 1] += adjacency.offsets[v];
  adjacency.neighbors.resize(adjacency.offsets[n]);
  for (const auto vh : mesh.vertices()) {
    int k = adjacency.offsets[vh.idx()];
    for (const auto nh : mesh.vv_range(vh)) adjacency.neighbors[k++] = nh.idx();
  }
  return adjacency;
}

RingCollector::RingCollector(const VertexAdjacency& adjacency)
    : adjacency_(adjacency), stamp_(adjacency.num_vertices(), 0) {}

void RingCollector::Collect(int center, int rings, std::vector<int>* vertices,
                            std::vector<int>* ring_starts) {
  if (++current_ == 0) {  // stamp wrapped around: reset
    std::fill(stamp_.begin(), stamp_.end(), 0);
    current_ = 1;
  }
  vertices->clear();
  ring_starts->clear();
  vertices->push_back(center);
  stamp_[center] = current_;
  ring_starts->push_back(0);
  ring_starts->push_back(1);
  for (int ring = 1; ring <= rings; ++ring) {
    const int from = (*ring_starts)[ring - 1];
    const int to = (*ring_starts)[ring];
    for (int i = from; i < to; ++i) {
      const int v = (*vertices)[i];
      for (const int* it = adjacency_.begin(v); it != adjacency_.end(v); ++it) {
        if (stamp_[*it] != current_) {
          stamp_[*it] = current_;
          vertices->push_back(*it);
        }
      }
    }
    if (static_cast<int>(vertices->size()) == to) break;  // component exhausted
    ring_starts->push_back(static_cast<int>(vertices->size()));
  }
}

Eigen::VectorXd EdgeLengths(const Mesh& mesh, const PositionsD& positions) {
  Eigen::VectorXd lengths(mesh.n_edges());
  for (const auto eh : mesh.edges()) {
    const auto heh = mesh.halfedge_handle(eh, 0);
    const int a = mesh.from_vertex_handle(heh).idx();
    const int b = mesh.to_vertex_handle(heh).idx();
    lengths[eh.idx()] = (positions.row(a) - positions.row(b)).norm();
  }
  return lengths;
}

double MeanEdgeLength(const Mesh& mesh, const PositionsD& positions) {
  if (mesh.n_edges() == 0) return 0.0;
  return EdgeLengths(mesh, positions).mean();
}

Eigen::VectorXd VertexAreas(const Triangles& triangles, const PositionsD& positions) {
  Eigen::VectorXd areas = Eigen::VectorXd::Zero(positions.rows());
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = positions.row(triangles(f, 0));
    const Eigen::Vector3d b = positions.row(triangles(f, 1));
    const Eigen::Vector3d c = positions.row(triangles(f, 2));
    const double third = (b - a).cross(c - a).norm() / 6.0;
    for (int k = 0; k < 3; ++k) areas[triangles(f, k)] += third;
  }
  return areas;
}

double SurfaceArea(const Triangles& triangles, const PositionsD& positions) {
  return VertexAreas(triangles, positions).sum();
}

PositionsD VertexNormals(const Triangles& triangles, const PositionsD& positions) {
  PositionsD normals = PositionsD::Zero(positions.rows(), 3);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = positions.row(triangles(f, 0));
    const Eigen::Vector3d b = positions.row(triangles(f, 1));
    const Eigen::Vector3d c = positions.row(triangles(f, 2));
    const Eigen::Vector3d area_normal = (b - a).cross(c - a);  // length = twice the area
    for (int k = 0; k < 3; ++k) normals.row(triangles(f, k)) += area_normal.transpose();
  }
  for (Eigen::Index v = 0; v < normals.rows(); ++v) {
    const double length = normals.row(v).norm();
    if (length > 0) normals.row(v) /= length;
  }
  return normals;
}

std::vector<double> GeodesicDistances(const VertexAdjacency& adjacency, const PositionsD& positions,
                                      const std::vector<int>& sources,
                                      const GeodesicOptions& options,
                                      std::vector<int>* nearest_source) {
  const int n = adjacency.num_vertices();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> distance(n, inf);
  if (nearest_source != nullptr) nearest_source->assign(n, -1);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  for (const int s : sources) {
    if (s < 0 || s >= n) {
      throw InvalidInput("geodesic source vertex " + std::to_string(s) + " is outside the mesh of " +
                         std::to_string(n) + " vertices");
    }
    distance[s] = 0.0;
    if (nearest_source != nullptr) (*nearest_source)[s] = s;
    queue.emplace(0.0, s);
  }
  std::vector<uint8_t> is_target;
  int targets_left = 0;
  if (options.targets != nullptr) {
    is_target.assign(n, 0);
    for (const int t : *options.targets) {
      if (t >= 0 && t < n && !is_target[t]) {
        is_target[t] = 1;
        ++targets_left;
      }
    }
  }
  std::vector<uint8_t> settled(n, 0);
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (settled[v] || d > distance[v]) continue;
    settled[v] = 1;
    if (!is_target.empty() && is_target[v] && --targets_left == 0) break;
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      const int w = *it;
      if (settled[w]) continue;
      const double candidate = d + (positions.row(v) - positions.row(w)).norm();
      if (candidate < distance[w] && candidate <= options.max_distance) {
        distance[w] = candidate;
        if (nearest_source != nullptr) (*nearest_source)[w] = (*nearest_source)[v];
        queue.emplace(candidate, w);
      }
    }
  }
  // Tentative distances that were never settled (early exit) are not final.
  if (!is_target.empty()) {
    for (int v = 0; v < n; ++v) {
      if (!settled[v]) {
        distance[v] = inf;
        if (nearest_source != nullptr) (*nearest_source)[v] = -1;
      }
    }
  }
  return distance;
}

}  // namespace facecap
