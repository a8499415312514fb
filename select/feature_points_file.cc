#include "select/feature_points_file.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"

namespace facecap {

FeaturePointsFile ReadFeaturePoints(const std::string& path) {
  const nlohmann::json doc = ReadJsonFile(path, "feature points");
  if (!doc.is_object() || !doc.contains("points") || !doc["points"].is_array()) {
    throw InvalidInput(path + " has no \"points\" list: not a feature_points.json");
  }
  FeaturePointsFile file;
  if (doc.contains("mm_per_unit")) {
    if (!doc["mm_per_unit"].is_number() || !(doc["mm_per_unit"].get<double>() > 0)) {
      throw InvalidInput(path + ": \"mm_per_unit\" must be a positive number");
    }
    file.mm_per_unit = doc["mm_per_unit"].get<double>();
  }
  if (doc.contains("strategy") && doc["strategy"].is_string()) {
    file.strategy = doc["strategy"].get<std::string>();
  }
  std::set<int> seen;
  int index = 0;
  for (const auto& e : doc["points"]) {
    const std::string where = path + ", point " + std::to_string(index);
    if (!e.is_object() || !e.contains("vertex") || !e["vertex"].is_number_integer() ||
        (e["vertex"].is_number_unsigned() && e["vertex"].get<uint64_t>() > 2147483647ULL) ||
        e["vertex"].get<long long>() < 0 || e["vertex"].get<long long>() > 2147483647LL) {
      throw InvalidInput(where + ": \"vertex\" must be an integer >= 0");
    }
    FeaturePointEntry p;
    p.vertex = e["vertex"].get<int>();
    if (e.contains("role") && e["role"].is_string()) p.role = e["role"].get<std::string>();
    if (e.contains("segment") && e["segment"].is_number_integer()) {
      const auto& seg = e["segment"];
      if ((seg.is_number_unsigned() && seg.get<uint64_t>() > 2147483647ULL) ||
          seg.get<long long>() < -1 || seg.get<long long>() > 2147483647LL) {
        throw InvalidInput(where + ": \"segment\" must be a whole number from -1 to 2^31 - 1");
      }
      p.segment = seg.get<int>();
    }
    if (e.contains("name")) {
      if (!e["name"].is_string()) throw InvalidInput(where + ": \"name\" must be a string");
      p.name = e["name"].get<std::string>();
    }
    if (e.contains("position")) {
      const auto& q = e["position"];
      if (!q.is_array() || q.size() != 3 || !q[0].is_number() || !q[1].is_number() ||
          !q[2].is_number()) {
        throw InvalidInput(where + ": \"position\" must be [x, y, z]");
      }
      p.position = Eigen::Vector3d(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
    }
    if (!seen.insert(p.vertex).second) {
      throw InvalidInput(where + ": vertex " + std::to_string(p.vertex) + " is listed twice");
    }
    file.points.push_back(p);
    ++index;
  }
  return file;
}

nlohmann::json FeaturePointsJson(const FeaturePointsFile& file) {
  nlohmann::json doc;
  if (file.requested) doc["requested"] = *file.requested;
  doc["strategy"] = file.strategy;
  if (file.quota) doc["quota"] = *file.quota;
  if (file.source_strategy) doc["source_strategy"] = *file.source_strategy;
  doc["mm_per_unit"] = file.mm_per_unit;
  doc["points"] = nlohmann::json::array();
  for (const FeaturePointEntry& p : file.points) {
    nlohmann::json e;
    e["vertex"] = p.vertex;
    e["role"] = p.role;
    e["segment"] = p.segment;
    if (p.source_vertex) e["source_vertex"] = *p.source_vertex;
    if (p.scale) e["scale"] = *p.scale;
    if (!p.name.empty()) e["name"] = p.name;
    if (p.position) e["position"] = {p.position->x(), p.position->y(), p.position->z()};
    doc["points"].push_back(e);
  }
  if (file.segments) {
    doc["segments"] = nlohmann::json::array();
    for (const FeaturePointSegment& s : *file.segments) {
      doc["segments"].push_back({{"segment", s.segment},
                                 {"class", s.hk_class},
                                 {"area_mm2", s.area_mm2},
                                 {"weight", s.weight},
                                 {"vertices", s.vertices},
                                 {"landmarks", s.landmarks},
                                 {"quota", s.quota}});
    }
  }
  return doc;
}

void WriteFeaturePoints(const std::string& path, const FeaturePointsFile& file) {
  WriteTextAtomically(path, FeaturePointsJson(file).dump(1) + "\n");
}

std::vector<std::string> FeaturePointLabels(const FeaturePointsFile& points) {
  std::vector<std::string> labels;
  std::set<std::string> used;
  for (size_t i = 0; i < points.points.size(); ++i) {
    const FeaturePointEntry& p = points.points[i];
    if (p.role == "landmark" && !p.name.empty() && p.name.size() <= 32 && !used.count(p.name)) {
      used.insert(p.name);
      labels.push_back(p.name);
      continue;
    }
    char label[32];
    std::snprintf(label, sizeof(label), "FP%04zu", i + 1);
    used.insert(label);
    labels.push_back(label);
  }
  return labels;
}

void CheckFeaturePointsFit(const FeaturePointsFile& points, const MeshSequence& sequence,
                           double max_offset, const std::string& path,
                           const std::string& sequence_name) {
  const int num_vertices = sequence.num_vertices();
  for (size_t i = 0; i < points.points.size(); ++i) {
    const FeaturePointEntry& p = points.points[i];
    const std::string where =
        path + ", point " + std::to_string(i) + ": vertex " + std::to_string(p.vertex);
    if (p.vertex >= num_vertices) {
      throw TopologyError(where + " is not in " + sequence_name + " (" +
                          std::to_string(num_vertices) +
                          " vertices): the feature points belong to another mesh");
    }
    if (!p.position) continue;
    double nearest = std::numeric_limits<double>::infinity();
    for (int f = 0; f < sequence.num_frames(); ++f) {
      const Eigen::Vector3d x = sequence.Frame(f).row(p.vertex).transpose().cast<double>();
      nearest = std::min(nearest, (x - *p.position).norm());
    }
    if (nearest > max_offset) {
      throw TopologyError(where + " is " + FormatNumber(nearest) + " units from its recorded " +
                          "position in every frame of " + sequence_name + " (at most " +
                          FormatNumber(max_offset) +
                          " allowed): the feature points belong to another mesh");
    }
  }
}

}  // namespace facecap
