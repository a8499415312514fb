#include "select/segmentation.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <unordered_map>

#include "core/error.h"

namespace facecap {
namespace {

// Connected components of vertices with equal `key`; returns the component id per vertex and
// the key of each component.
template <typename Key>
int ConnectedComponents(const VertexAdjacency& adjacency, const std::vector<Key>& key,
                        std::vector<int>* component, std::vector<Key>* component_key) {
  const int n = adjacency.num_vertices();
  component->assign(n, -1);
  component_key->clear();
  std::vector<int> stack;
  int count = 0;
  for (int seed = 0; seed < n; ++seed) {
    if ((*component)[seed] >= 0) continue;
    (*component)[seed] = count;
    component_key->push_back(key[seed]);
    stack.assign(1, seed);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
        if ((*component)[*it] < 0 && key[*it] == key[seed]) {
          (*component)[*it] = count;
          stack.push_back(*it);
        }
      }
    }
    ++count;
  }
  return count;
}

void FillEdgesAndAreas(const VertexAdjacency& adjacency, const Eigen::VectorXd& vertex_areas,
                       Segmentation* s) {
  const int n = adjacency.num_vertices();
  s->is_edge.assign(n, 0);
  for (int v = 0; v < n; ++v) {
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      if (s->segment_of[*it] != s->segment_of[v]) {
        s->is_edge[v] = 1;
        break;
      }
    }
  }
  s->area.assign(s->segment_class.size(), 0.0);
  for (int v = 0; v < n; ++v) s->area[s->segment_of[v]] += vertex_areas[v];
}

}  // namespace

std::vector<std::vector<int>> Segmentation::Members() const {
  std::vector<std::vector<int>> members(num_segments());
  for (size_t v = 0; v < segment_of.size(); ++v) members[segment_of[v]].push_back(int(v));
  return members;
}

const OptionTable<SegmentationOptions>& SegmentationOptions::Describe() {
  using O = SegmentationOptions;
  static const OptionTable<O> table =
      OptionTable<O>().Add("min_area_mm2", &O::min_area_mm2, Between(0, 1e6),
                           "segments smaller than this merge into a neighbour, mm^2");
  return table;
}

void SegmentationOptions::Check() const { Describe().CheckRanges(*this, "segmentation"); }

Segmentation SegmentByLabels(const VertexAdjacency& adjacency, const PositionsD& positions,
                             const std::vector<uint8_t>& labels,
                             const Eigen::VectorXd& vertex_areas, double min_area_units2) {
  const int n = adjacency.num_vertices();
  if (static_cast<int>(labels.size()) != n || vertex_areas.size() != n || positions.rows() != n) {
    throw InvalidInput("segmentation: labels, areas and positions must have one entry per vertex");
  }
  std::vector<int> region;
  std::vector<uint8_t> region_label;
  const int regions = ConnectedComponents(adjacency, labels, &region, &region_label);

  std::vector<double> area(regions, 0.0);
  for (int v = 0; v < n; ++v) area[region[v]] += vertex_areas[v];
  // Shared border lengths between regions (each mesh edge once: v < w).
  std::vector<std::unordered_map<int, double>> border(regions);
  for (int v = 0; v < n; ++v) {
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      const int w = *it;
      if (w <= v || region[w] == region[v]) continue;
      const double length = (positions.row(v) - positions.row(w)).norm();
      border[region[v]][region[w]] += length;
      border[region[w]][region[v]] += length;
    }
  }

  // Merge the smallest region below the limit into its longest-border neighbour, repeatedly.
  std::vector<int> parent(regions);
  for (int r = 0; r < regions; ++r) parent[r] = r;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  for (int r = 0; r < regions; ++r) {
    if (area[r] < min_area_units2) queue.emplace(area[r], r);
  }
  while (!queue.empty()) {
    const auto [a, r] = queue.top();
    queue.pop();
    if (parent[r] != r || a != area[r] || area[r] >= min_area_units2) continue;
    if (border[r].empty()) continue;  // an isolated component: nothing to merge into
    int target = -1;
    double longest = -1.0;
    for (const auto& [other, length] : border[r]) {
      if (length > longest || (length == longest && other < target)) {
        longest = length;
        target = other;
      }
    }
    parent[r] = target;
    area[target] += area[r];
    for (const auto& [other, length] : border[r]) {
      if (other == target) continue;
      border[target][other] += length;
      auto& other_map = border[other];
      other_map.erase(r);
      other_map[target] += length;
    }
    border[target].erase(r);
    border[r].clear();
    if (area[target] < min_area_units2) queue.emplace(area[target], target);
  }
  std::function<int(int)> find = [&](int r) { return parent[r] == r ? r : parent[r] = find(parent[r]); };

  // Number the final segments by their smallest vertex id.
  Segmentation s;
  s.raw_regions = regions;
  std::vector<int> final_id(regions, -1);
  s.segment_of.resize(n);
  for (int v = 0; v < n; ++v) {
    const int root = find(region[v]);
    if (final_id[root] < 0) {
      final_id[root] = static_cast<int>(s.segment_class.size());
      s.segment_class.push_back(region_label[root]);
    }
    s.segment_of[v] = final_id[root];
  }
  FillEdgesAndAreas(adjacency, vertex_areas, &s);
  return s;
}

Segmentation SegmentationFromIds(const VertexAdjacency& adjacency, const std::vector<int>& ids,
                                 const std::vector<uint8_t>& id_class,
                                 const Eigen::VectorXd& vertex_areas) {
  const int n = adjacency.num_vertices();
  if (static_cast<int>(ids.size()) != n || vertex_areas.size() != n) {
    throw InvalidInput("segmentation: ids and areas must have one entry per vertex");
  }
  std::vector<int> component;
  std::vector<int> component_id;
  ConnectedComponents(adjacency, ids, &component, &component_id);
  Segmentation s;
  s.raw_regions = static_cast<int>(component_id.size());
  s.segment_of = component;
  s.segment_class.resize(component_id.size());
  for (size_t c = 0; c < component_id.size(); ++c) {
    const int id = component_id[c];
    s.segment_class[c] = id >= 0 && id < static_cast<int>(id_class.size()) ? id_class[id] : 0;
  }
  FillEdgesAndAreas(adjacency, vertex_areas, &s);
  return s;
}

}  // namespace facecap
