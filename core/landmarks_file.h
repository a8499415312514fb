// landmarks.json (characteristic points and scale) and the anthropometric table
// (configs/anthropometry.yaml) from which facecap derives mm per mesh unit.
//
// landmarks.json: {"mm_per_unit": 1.0, "landmarks": [{"name": "endocanthion_left",
//   "vertex": 133, "position": [x, y, z]}, ...]}; "vertex" or "position" may be omitted
// (a position snaps to the nearest vertex); "mm_per_unit" may be omitted (unknown scale).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace facecap {

struct Landmark {
  std::string name;            // anthropometric name: endocanthion_left, pronasale, ...
  int vertex = -1;             // -1 when only a position was given
  std::optional<Eigen::Vector3d> position;
};

struct LandmarkSet {
  std::optional<double> mm_per_unit;
  std::vector<Landmark> landmarks;
  const Landmark* Find(const std::string& name) const;
};

// Throws IoError (missing, unreadable) or InvalidInput (bad JSON, wrong types, a landmark with
// neither vertex nor position, non-finite values), naming the file and the entry.
LandmarkSet ReadLandmarks(const std::string& path);
void WriteLandmarks(const std::string& path, const LandmarkSet& set);

// Gives every landmark a vertex of `mesh` (snapping positions to the nearest vertex) and a
// position (the vertex's). Throws InvalidInput for a vertex id outside the mesh.
void ResolveLandmarks(LandmarkSet* set, const Mesh& mesh, const std::string& name);

struct Anthropometry {
  struct Population {
    std::string name;
    double intercanthal_mean_mm = 0;
    double intercanthal_sd_mm = 0;
  };
  std::vector<Population> populations;
  std::string default_population;
  const Population& Get(const std::string& population) const;  // throws InvalidInput
};

// Reads configs/anthropometry.yaml (or another path). Throws IoError / InvalidInput.
Anthropometry ReadAnthropometry(const std::string& path);

// Finds a file shipped in configs/: $FACECAP_CONFIG_DIR, then <executable>/../configs and
// <executable>/../../configs, then the source tree's configs/. Throws IoError naming the places.
std::string FindConfigFile(const std::string& relative);

// Scale from the inner eye corners: mm_per_unit = intercanthal_mm / |en_l - en_r|.
// Throws InvalidInput when a corner is missing or both coincide.
double MmPerUnitFromEndocanthions(const LandmarkSet& resolved, double intercanthal_mm);

}  // namespace facecap
