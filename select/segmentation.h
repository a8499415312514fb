// Segments: connected regions of one HK class, with small regions merged into the neighbour
// they share the longest border with (the paper's section "Curvature-based segmentation": "each
// group of vertices is treated as a separated segment").
#pragma once

#include <cstdint>
#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"

namespace facecap {

struct Segmentation {
  std::vector<int> segment_of;          // #V: segment id of each vertex, 0 .. num_segments-1
  std::vector<uint8_t> segment_class;   // per segment: its HkClass (0 when labels had none)
  std::vector<double> area;             // per segment, squared mesh units
  std::vector<uint8_t> is_edge;         // #V: 1 when a neighbour lies in another segment
  int raw_regions = 0;                  // connected regions before merging

  int num_segments() const { return static_cast<int>(area.size()); }
  // Vertex ids of each segment, ascending.
  std::vector<std::vector<int>> Members() const;
};

struct SegmentationOptions {
  // Regions smaller than this (mm^2) merge into a neighbour. Default: the area of a disc whose
  // diameter is the curvature patch (3 mm): regions smaller than one patch are below what the
  // curvature estimate can resolve.
  double min_area_mm2 = 7.07;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SegmentationOptions>& Describe();
};

// Connected regions of equal `labels` (per vertex), small ones merged (area from
// `vertex_areas`, squared mesh units; `min_area_units2` = min_area_mm2 / mm_per_unit^2). The
// border between two regions is the summed length of the mesh edges joining them. Segments are
// numbered by their smallest vertex id, so the result is deterministic.
Segmentation SegmentByLabels(const VertexAdjacency& adjacency, const PositionsD& positions,
                             const std::vector<uint8_t>& labels,
                             const Eigen::VectorXd& vertex_areas, double min_area_units2);

// Segments from given per-vertex segment ids (e.g. after cutting along paths): recomputes areas,
// edges and numbering; ids are made contiguous and connected (a disconnected id splits).
Segmentation SegmentationFromIds(const VertexAdjacency& adjacency, const std::vector<int>& ids,
                                 const std::vector<uint8_t>& id_class,
                                 const Eigen::VectorXd& vertex_areas);

}  // namespace facecap
