// feature_points.json: its reader and its writer. `facecap select` writes it
// (select/select_stage.cc) and `facecap retarget` writes one for the target face; the stages
// after selection (export, animate, retarget) read it back. docs/formats.md has every field:
//   {"requested": N, "strategy": "paper", "quota": "area", "mm_per_unit": 1.0,
//    "points": [{"vertex": 133, "role": "landmark", "segment": 4, "name": "endocanthion_left",
//                "position": [x, y, z]}, ...], "segments": [...]}
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/sequence.h"

namespace facecap {

struct FeaturePointEntry {
  int vertex = -1;
  std::string role;  // landmark | deepest | edge | farthest (as written; not checked)
  int segment = -1;  // -1 when absent
  std::string name;  // the landmark's name, empty for other roles
  // The vertex's position where the selection found it (its sequence's first frame, in the
  // sequence's units), when the file has one.
  std::optional<Eigen::Vector3d> position;
  // Written by `facecap retarget` (not read back): the source session's vertex of the point and
  // the scale of its motion on the target.
  std::optional<int> source_vertex;
  std::optional<double> scale;
};

// One segment of the selection and its quota (SegmentQuota of select/selection.h, in mm^2).
struct FeaturePointSegment {
  int segment = -1;
  std::string hk_class;  // "peak", "pit", ... (HkClass)
  double area_mm2 = 0;
  double weight = 0;
  int vertices = 0;
  int landmarks = 0;
  int quota = 0;
};

struct FeaturePointsFile {
  double mm_per_unit = 1.0;  // 1 when the file has none
  std::string strategy;
  std::vector<FeaturePointEntry> points;
  // Written where set, not read back: the number of points asked for, the quota mode, the
  // source's strategy (retarget) and the segments with their quotas (select).
  std::optional<int> requested;
  std::optional<std::string> quota;
  std::optional<std::string> source_strategy;
  std::optional<std::vector<FeaturePointSegment>> segments;
};

// Throws IoError (missing, unreadable) or InvalidInput (bad JSON, no "points", an entry without
// an integer "vertex" >= 0, a vertex listed twice), naming the file and the entry.
FeaturePointsFile ReadFeaturePoints(const std::string& path);

// The JSON of `file`: every point's vertex, role, segment, and its name, position, source_vertex
// and scale where set; the file's strategy and mm_per_unit, and its optional members where set.
nlohmann::json FeaturePointsJson(const FeaturePointsFile& file);
// Writes FeaturePointsJson(file) to `path` atomically (one space of indent). Throws IoError when
// the write fails.
void WriteFeaturePoints(const std::string& path, const FeaturePointsFile& file);

// Checks that the points belong to `sequence`: every vertex exists, and where the file records a
// position, the vertex comes within `max_offset` (sequence units) of it in some frame (the
// selection may have run on a frame range, or the sequence may be a reconstruction of the same
// topology). Throws TopologyError naming the file, the entry, the sequence and the figures.
// The marker name of every point, in order, as C3D files carry them (`facecap export` writes
// them, `facecap animate --trajectories` matches them): a landmark's name when it has one of at
// most 32 characters that no earlier point took, else FP and the 1-based index (FP0001, ...).
std::vector<std::string> FeaturePointLabels(const FeaturePointsFile& points);

void CheckFeaturePointsFit(const FeaturePointsFile& points, const MeshSequence& sequence,
                           double max_offset, const std::string& path,
                           const std::string& sequence_name);

}  // namespace facecap
