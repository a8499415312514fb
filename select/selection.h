// Feature-point selection (the paper's section "Vertices selection") and the baselines it is
// compared with. N includes the characteristic points. Quotas by segment weight (area, or area
// times range of motion) with the largest-remainder method, capped at the segment's free
// vertices. Segments are visited from the smallest area to the largest; in each: the deepest
// vertex (most edge hops from the segment edge; ties to the one nearest the centroid), then the
// segment-edge vertex farthest from it, then repeatedly the vertex whose smallest geodesic
// distance to the points already on the segment (including points on its edge chosen for
// earlier segments) is greatest. Deterministic for a given input.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "select/segmentation.h"

namespace facecap {

enum class SelectionStrategy {
  kPaper,     // segments, quotas, deepest / edge / farthest (the paper)
  kFarthest,  // geodesic farthest-point sampling over the whole surface (baseline)
  kRandom,    // seeded uniform random vertices (baseline)
  // facecap's layout for the training-free interpolant (interpolate/greedy_placement.h): greedy on
  // the interpolant's residual over the range of motion. It needs the frames: the select stage
  // does it (select/select_stage.h), not SelectFeaturePoints.
  kRomGreedy,
};
enum class QuotaMode {
  kArea,    // the paper: quotas proportional to segment area
  kMotion,  // beyond the paper: area times the segment's RMS displacement over the frames
};

std::string ToString(SelectionStrategy s);
std::string ToString(QuotaMode q);
SelectionStrategy ParseSelectionStrategy(const std::string& text);  // throws InvalidInput
QuotaMode ParseQuotaMode(const std::string& text);                  // throws InvalidInput

// kGreedy: added by a rom-greedy round (its base, farthest points, are kFarthest).
enum class PointRole { kLandmark, kDeepest, kEdge, kFarthest, kSample, kGreedy };
std::string ToString(PointRole r);

struct FeaturePoint {
  int vertex = -1;
  PointRole role = PointRole::kSample;
  int segment = -1;  // -1 for the baselines
  std::string name;  // landmarks only
};

struct CharacteristicPoint {
  int vertex = -1;
  std::string name;
};

struct SegmentQuota {
  int segment = -1;
  double area = 0;     // squared mesh units
  double weight = 0;   // what the quota is proportional to
  int vertices = 0;
  int landmarks = 0;   // characteristic points inside the segment
  int quota = 0;       // points selected in the segment besides its landmarks
};

struct SelectionOptions {
  int num_points = 500;  // N, including the characteristic points
  SelectionStrategy strategy = SelectionStrategy::kPaper;
  QuotaMode quota = QuotaMode::kArea;
  uint32_t seed = 1;     // the random baseline only
  void Check(int num_vertices, int num_characteristic) const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SelectionOptions>& Describe();
};

struct Selection {
  std::vector<FeaturePoint> points;   // characteristic points first, then in selection order
  std::vector<SegmentQuota> quotas;   // per segment (paper strategy)
};

// Largest-remainder apportionment of `total` over `weights`, each share capped at `capacity`
// (what a cap frees goes to the others). Throws InvalidInput when total > sum of capacities.
std::vector<int> LargestRemainderQuotas(const std::vector<double>& weights,
                                        const std::vector<int>& capacity, int total);

// Appends the characteristic points to `selection` as landmark points (their segment from
// `segments`, -1 without), a vertex two of them share once, and marks them in `taken` (one entry
// per vertex). Throws InvalidInput for a point outside the mesh (`taken`'s size).
void AddCharacteristicPoints(const std::vector<CharacteristicPoint>& characteristic,
                             const Segmentation& segments, Selection* selection,
                             std::vector<uint8_t>* taken);

// Selects options.num_points vertices. `segment_weights` (one per segment) are used with
// QuotaMode::kMotion; with kArea the segment areas are. Throws InvalidInput (N below the number
// of characteristic points or above the vertex count, a characteristic point outside the mesh,
// the rom-greedy strategy).
Selection SelectFeaturePoints(const VertexAdjacency& adjacency, const PositionsD& positions,
                              const Eigen::VectorXd& vertex_areas, const Segmentation& segments,
                              const std::vector<CharacteristicPoint>& characteristic,
                              const std::vector<double>& segment_weights,
                              const SelectionOptions& options);

// Largest geodesic distance (along edges) from any vertex to its nearest point: the coverage
// radius of a selection, in mesh units.
double CoverageRadius(const VertexAdjacency& adjacency, const PositionsD& positions,
                      const std::vector<int>& points);

}  // namespace facecap
