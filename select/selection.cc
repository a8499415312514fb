#include "select/selection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <random>

#include "core/error.h"

namespace facecap {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Farthest-point sampling over the vertices where `allowed` is set. dist[v] is the geodesic
// distance (along edges, through allowed vertices) to the nearest source so far; sources may lie
// outside the allowed set (points on a segment's outer edge) and only start paths.
class FarthestPointSampler {
 public:
  FarthestPointSampler(const VertexAdjacency& adjacency, const PositionsD& positions,
                       const std::vector<int>& members, const std::vector<uint8_t>& allowed)
      : adjacency_(adjacency), positions_(positions), allowed_(allowed) {
    dist_.assign(adjacency.num_vertices(), kInf);
    for (const int v : members) candidates_.emplace(kInf, -v);  // ties: smallest id first
  }

  // Adds a source; distances only ever decrease.
  void AddSource(int source) {
    using Entry = std::pair<double, int>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
    dist_[source] = 0.0;
    queue.emplace(0.0, source);
    while (!queue.empty()) {
      const auto [d, v] = queue.top();
      queue.pop();
      if (d > dist_[v]) continue;
      if (allowed_[v]) candidates_.emplace(d, -v);
      for (const int* it = adjacency_.begin(v); it != adjacency_.end(v); ++it) {
        const int w = *it;
        if (!allowed_[w]) continue;
        const double candidate = d + (positions_.row(v) - positions_.row(w)).norm();
        if (candidate < dist_[w]) {
          dist_[w] = candidate;
          queue.emplace(candidate, w);
        }
      }
    }
  }

  // The allowed vertex farthest from every source that `taken` does not mark; -1 when none.
  // Vertices never reached (another component) count as infinitely far.
  int Farthest(const std::vector<uint8_t>& taken) {
    while (!candidates_.empty()) {
      const auto [d, negative_v] = candidates_.top();
      const int v = -negative_v;
      if (taken[v] || d != dist_[v]) {
        candidates_.pop();
        continue;
      }
      return v;
    }
    return -1;
  }

  double Distance(int v) const { return dist_[v]; }

 private:
  const VertexAdjacency& adjacency_;
  const PositionsD& positions_;
  const std::vector<uint8_t>& allowed_;
  std::vector<double> dist_;
  // Max-heap of (distance, -vertex) with stale entries skipped lazily.
  std::priority_queue<std::pair<double, int>> candidates_;
};

}  // namespace

std::string ToString(SelectionStrategy s) {
  switch (s) {
    case SelectionStrategy::kPaper: return "paper";
    case SelectionStrategy::kFarthest: return "fps";
    case SelectionStrategy::kRandom: return "random";
    case SelectionStrategy::kRomGreedy: return "rom-greedy";
  }
  return "?";
}
std::string ToString(QuotaMode q) { return q == QuotaMode::kMotion ? "motion" : "area"; }
SelectionStrategy ParseSelectionStrategy(const std::string& text) {
  if (text == "paper") return SelectionStrategy::kPaper;
  if (text == "fps") return SelectionStrategy::kFarthest;
  if (text == "random") return SelectionStrategy::kRandom;
  if (text == "rom-greedy") return SelectionStrategy::kRomGreedy;
  throw InvalidInput("unknown strategy '" + text + "' (choose paper, fps, random or rom-greedy)");
}
QuotaMode ParseQuotaMode(const std::string& text) {
  if (text == "area") return QuotaMode::kArea;
  if (text == "motion") return QuotaMode::kMotion;
  throw InvalidInput("unknown quota '" + text + "' (choose area or motion)");
}
std::string ToString(PointRole r) {
  switch (r) {
    case PointRole::kLandmark: return "landmark";
    case PointRole::kDeepest: return "deepest";
    case PointRole::kEdge: return "edge";
    case PointRole::kFarthest: return "farthest";
    case PointRole::kSample: return "sample";
    case PointRole::kGreedy: return "greedy";
  }
  return "?";
}

void SelectionOptions::Check(int num_vertices, int num_characteristic) const {
  Describe().CheckRanges(*this, "selection");
  if (num_points < num_characteristic) {
    throw InvalidInput("--points " + std::to_string(num_points) + " is below the " +
                       std::to_string(num_characteristic) +
                       " characteristic points, which the count includes");
  }
  if (num_points > num_vertices) {
    throw InvalidInput("--points " + std::to_string(num_points) + " is above the mesh's " +
                       std::to_string(num_vertices) + " vertices");
  }
}

std::vector<int> LargestRemainderQuotas(const std::vector<double>& weights,
                                        const std::vector<int>& capacity, int total) {
  const size_t n = weights.size();
  std::vector<int> quota(n, 0);
  const long capacity_sum = std::accumulate(capacity.begin(), capacity.end(), 0L);
  if (total > capacity_sum) {
    throw InvalidInput("cannot place " + std::to_string(total) + " points in segments with " +
                       std::to_string(capacity_sum) + " free vertices");
  }
  std::vector<uint8_t> open(n, 0);
  for (size_t i = 0; i < n; ++i) open[i] = capacity[i] > 0;
  int left = total;
  // Repeat: apportion what is left over the open segments; segments that hit their capacity
  // close and their excess is apportioned again.
  while (left > 0) {
    double weight_sum = 0;
    for (size_t i = 0; i < n; ++i) {
      if (open[i]) weight_sum += std::max(0.0, weights[i]);
    }
    std::vector<double> exact(n, 0.0);
    std::vector<int> add(n, 0);
    int given = 0;
    for (size_t i = 0; i < n; ++i) {
      if (!open[i]) continue;
      // Segments of zero total weight share equally by capacity.
      exact[i] = weight_sum > 0 ? left * std::max(0.0, weights[i]) / weight_sum
                                : left * double(capacity[i] - quota[i]) / double(capacity_sum);
      add[i] = static_cast<int>(std::floor(exact[i]));
      given += add[i];
    }
    std::vector<size_t> order;
    for (size_t i = 0; i < n; ++i) {
      if (open[i]) order.push_back(i);
    }
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return exact[a] - add[a] > exact[b] - add[b];
    });
    for (size_t k = 0; given < left && k < order.size(); ++k, ++given) ++add[order[k]];
    int placed = 0;
    bool closed_any = false;
    for (size_t i = 0; i < n; ++i) {
      if (!open[i]) continue;
      const int room = capacity[i] - quota[i];
      const int take = std::min(room, add[i]);
      quota[i] += take;
      placed += take;
      if (quota[i] >= capacity[i]) {
        open[i] = 0;
        closed_any = true;
      }
    }
    left -= placed;
    if (placed == 0 && !closed_any) break;  // cannot happen while capacity remains
  }
  return quota;
}

void AddCharacteristicPoints(const std::vector<CharacteristicPoint>& characteristic,
                             const Segmentation& segments, Selection* selection,
                             std::vector<uint8_t>* taken) {
  const int n = static_cast<int>(taken->size());
  for (const auto& c : characteristic) {
    if (c.vertex < 0 || c.vertex >= n) {
      throw InvalidInput("characteristic point " + c.name + " is vertex " +
                         std::to_string(c.vertex) + ", outside the mesh of " + std::to_string(n) +
                         " vertices");
    }
    if ((*taken)[c.vertex]) continue;  // two landmarks on one vertex count once
    (*taken)[c.vertex] = 1;
    FeaturePoint p;
    p.vertex = c.vertex;
    p.role = PointRole::kLandmark;
    p.segment = segments.segment_of.empty() ? -1 : segments.segment_of[c.vertex];
    p.name = c.name;
    selection->points.push_back(p);
  }
}

Selection SelectFeaturePoints(const VertexAdjacency& adjacency, const PositionsD& positions,
                              const Eigen::VectorXd& vertex_areas, const Segmentation& segments,
                              const std::vector<CharacteristicPoint>& characteristic,
                              const std::vector<double>& segment_weights,
                              const SelectionOptions& options) {
  if (options.strategy == SelectionStrategy::kRomGreedy) {
    throw InvalidInput("selection: rom-greedy needs the range of motion's frames (the select "
                       "stage, select/select_stage.h, does it)");
  }
  const int n = adjacency.num_vertices();
  std::vector<uint8_t> taken(n, 0);
  Selection selection;
  AddCharacteristicPoints(characteristic, segments, &selection, &taken);
  options.Check(n, static_cast<int>(selection.points.size()));
  const int remaining = options.num_points - static_cast<int>(selection.points.size());
  auto add = [&](int v, PointRole role, int segment) {
    taken[v] = 1;
    FeaturePoint p;
    p.vertex = v;
    p.role = role;
    p.segment = segment;
    selection.points.push_back(p);
  };

  if (options.strategy == SelectionStrategy::kRandom) {
    std::vector<int> free;
    for (int v = 0; v < n; ++v) {
      if (!taken[v]) free.push_back(v);
    }
    std::mt19937 rng(options.seed);
    std::shuffle(free.begin(), free.end(), rng);
    for (int k = 0; k < remaining; ++k) add(free[k], PointRole::kSample, -1);
    return selection;
  }

  if (options.strategy == SelectionStrategy::kFarthest) {
    std::vector<int> all(n);
    std::iota(all.begin(), all.end(), 0);
    const std::vector<uint8_t> allowed(n, 1);
    FarthestPointSampler sampler(adjacency, positions, all, allowed);
    if (selection.points.empty() && remaining > 0) {
      // No seed: start from the vertex farthest from vertex 0 (a standard FPS start).
      FarthestPointSampler probe(adjacency, positions, all, allowed);
      probe.AddSource(0);
      add(probe.Farthest(taken), PointRole::kSample, -1);
    }
    for (const auto& p : selection.points) sampler.AddSource(p.vertex);
    while (static_cast<int>(selection.points.size()) < options.num_points) {
      const int v = sampler.Farthest(taken);
      if (v < 0) break;
      add(v, PointRole::kSample, -1);
      sampler.AddSource(v);
    }
    return selection;
  }

  // The paper's procedure.
  const int num_segments = segments.num_segments();
  if (static_cast<int>(segments.segment_of.size()) != n) {
    throw InvalidInput("selection: the segmentation does not match the mesh");
  }
  const std::vector<std::vector<int>> members = segments.Members();
  std::vector<double> weights(num_segments);
  std::vector<int> capacity(num_segments);
  selection.quotas.resize(num_segments);
  for (int s = 0; s < num_segments; ++s) {
    SegmentQuota& q = selection.quotas[s];
    q.segment = s;
    q.area = segments.area[s];
    q.vertices = static_cast<int>(members[s].size());
    for (const int v : members[s]) q.landmarks += taken[v];
    capacity[s] = q.vertices - q.landmarks;
    if (options.quota == QuotaMode::kMotion) {
      if (static_cast<int>(segment_weights.size()) != num_segments) {
        throw InvalidInput("motion quotas need one weight per segment");
      }
      weights[s] = segment_weights[s];
    } else {
      weights[s] = segments.area[s];
    }
    q.weight = weights[s];
  }
  const std::vector<int> quota = LargestRemainderQuotas(weights, capacity, remaining);
  for (int s = 0; s < num_segments; ++s) selection.quotas[s].quota = quota[s];

  std::vector<int> order(num_segments);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return segments.area[a] < segments.area[b]; });

  std::vector<uint8_t> in_segment(n, 0);
  std::vector<int> depth(n, -1);
  for (const int s : order) {
    if (quota[s] == 0) continue;
    const std::vector<int>& m = members[s];
    for (const int v : m) in_segment[v] = 1;
    int chosen = 0;

    // Deepest: most edge hops from the segment's edge (multi-source BFS inside the segment).
    std::vector<int> frontier;
    for (const int v : m) {
      depth[v] = -1;
      if (segments.is_edge[v] || adjacency.is_boundary[v]) {
        depth[v] = 0;
        frontier.push_back(v);
      }
    }
    if (frontier.empty()) {  // a closed surface in one segment: depth from its first vertex
      depth[m.front()] = 0;
      frontier.push_back(m.front());
    }
    for (size_t head = 0; head < frontier.size(); ++head) {
      const int v = frontier[head];
      for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
        if (in_segment[*it] && depth[*it] < 0) {
          depth[*it] = depth[v] + 1;
          frontier.push_back(*it);
        }
      }
    }
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double area_sum = 0;
    for (const int v : m) {
      centroid += vertex_areas[v] * positions.row(v).transpose();
      area_sum += vertex_areas[v];
    }
    if (area_sum > 0) centroid /= area_sum;
    int deepest = -1;
    double deepest_to_centroid = kInf;
    for (const int v : m) {
      if (taken[v]) continue;
      const double to_centroid = (positions.row(v).transpose() - centroid).squaredNorm();
      if (deepest < 0 || depth[v] > depth[deepest] ||
          (depth[v] == depth[deepest] && to_centroid < deepest_to_centroid)) {
        deepest = v;
        deepest_to_centroid = to_centroid;
      }
    }
    // Distances inside the segment from every point already on it: its landmarks and points on
    // its edge chosen for earlier (smaller) segments, including those just outside it.
    FarthestPointSampler sampler(adjacency, positions, m, in_segment);
    for (const int v : m) {
      if (taken[v]) sampler.AddSource(v);
      if (!segments.is_edge[v]) continue;
      for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
        if (!in_segment[*it] && taken[*it]) sampler.AddSource(*it);
      }
    }
    if (deepest >= 0 && chosen < quota[s]) {
      add(deepest, PointRole::kDeepest, s);
      ++chosen;
      // Edge point: the segment-edge vertex farthest (geodesically, inside the segment) from it.
      FarthestPointSampler from_deepest(adjacency, positions, m, in_segment);
      from_deepest.AddSource(deepest);
      int edge = -1;
      for (const int v : m) {
        // The segment's edge: vertices next to another segment or on the mesh boundary.
        if (taken[v] || !(segments.is_edge[v] || adjacency.is_boundary[v])) continue;
        if (edge < 0 || from_deepest.Distance(v) > from_deepest.Distance(edge)) edge = v;
      }
      sampler.AddSource(deepest);
      if (edge >= 0 && chosen < quota[s]) {
        add(edge, PointRole::kEdge, s);
        ++chosen;
        sampler.AddSource(edge);
      }
    }
    while (chosen < quota[s]) {
      const int v = sampler.Farthest(taken);
      if (v < 0) break;
      add(v, PointRole::kFarthest, s);
      ++chosen;
      sampler.AddSource(v);
    }
    for (const int v : m) in_segment[v] = 0;
  }
  return selection;
}

double CoverageRadius(const VertexAdjacency& adjacency, const PositionsD& positions,
                      const std::vector<int>& points) {
  const std::vector<double> d = GeodesicDistances(adjacency, positions, points);
  double radius = 0;
  for (const double x : d) radius = std::max(radius, x);
  return radius;
}

const OptionTable<SelectionOptions>& SelectionOptions::Describe() {
  using O = SelectionOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("num_points", &O::num_points, Between(1, 1e8),
               "N feature points, including the characteristic points")
          .Choice("strategy", &O::strategy,
                  {{"paper", SelectionStrategy::kPaper},
                   {"fps", SelectionStrategy::kFarthest},
                   {"random", SelectionStrategy::kRandom},
                   {"rom-greedy", SelectionStrategy::kRomGreedy}},
                  "paper (segments), fps (farthest-point), random or rom-greedy (the layout for "
                  "the training-free interpolant, on the range of motion)")
          .Choice("quota", &O::quota, {{"area", QuotaMode::kArea}, {"motion", QuotaMode::kMotion}},
                  "segment quotas by area (the paper) or by area times motion")
          .Add("seed", &O::seed, Between(0, 4294967295.0), "seed of the random strategy");
  return table;
}

}  // namespace facecap
