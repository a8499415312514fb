#include "core/landmarks_file.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/files.h"
#include "core/json_file.h"

#ifndef FACECAP_SOURCE_DIR
#define FACECAP_SOURCE_DIR "."
#endif

namespace facecap {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
// A landmark's position may lie this fraction of the mesh's bounding-box diagonal off the mesh.
constexpr double kMaxSnapFraction = 0.05;
// ... or this many mean edge lengths, whichever is more (small or coarse meshes).
constexpr double kMaxSnapEdges = 3.0;
}  // namespace

const Landmark* LandmarkSet::Find(const std::string& name) const {
  for (const auto& l : landmarks) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

LandmarkSet ReadLandmarks(const std::string& path) {
  RequireRegularFile(path, "landmarks file");
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the landmarks file (missing or unreadable)");
  json doc;
  try {
    doc = ParseJsonChecked(in, path);
  } catch (const json::exception& e) {
    throw InvalidInput(path + ": not valid JSON (" + std::string(e.what()) + ")");
  }
  if (!doc.is_object()) throw InvalidInput(path + ": expected a JSON object");
  LandmarkSet set;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() != "mm_per_unit" && it.key() != "landmarks" && it.key() != "source" &&
        it.key() != "intercanthal_width_mm" && it.key() != "comment" && it.key() != "written_by") {
      throw InvalidInput(path + ": unknown key '" + it.key() + "'");
    }
  }
  if (doc.contains("mm_per_unit") && !doc["mm_per_unit"].is_null()) {
    const auto& s = doc["mm_per_unit"];
    if (!s.is_number() || !(s.get<double>() > 0) || !std::isfinite(s.get<double>())) {
      throw InvalidInput(path + ": mm_per_unit must be a positive number");
    }
    set.mm_per_unit = s.get<double>();
  }
  if (!doc.contains("landmarks") || !doc["landmarks"].is_array()) {
    throw InvalidInput(path + ": 'landmarks' must be a list");
  }
  int index = 0;
  for (const auto& entry : doc["landmarks"]) {
    const std::string where = path + ": landmark " + std::to_string(index++);
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string()) {
      throw InvalidInput(where + " needs a \"name\" string");
    }
    Landmark l;
    l.name = entry["name"].get<std::string>();
    if (entry.contains("vertex")) {
      const json& v = entry["vertex"];
      const bool whole = v.is_number_unsigned()
                             ? v.get<uint64_t>() <= uint64_t(std::numeric_limits<int32_t>::max())
                             : v.is_number_integer() && v.get<int64_t>() >= 0 &&
                                   v.get<int64_t>() <= std::numeric_limits<int32_t>::max();
      if (!whole) {
        throw InvalidInput(where + " (" + l.name + "): vertex must be a whole number from 0 to " +
                           std::to_string(std::numeric_limits<int32_t>::max()) + ", got " +
                           v.dump());
      }
      l.vertex = static_cast<int>(v.get<int64_t>());
    }
    if (entry.contains("position")) {
      const auto& p = entry["position"];
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() ||
          !p[2].is_number()) {
        throw InvalidInput(where + " (" + l.name + "): position must be [x, y, z]");
      }
      Eigen::Vector3d position(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      if (!position.allFinite()) {
        throw InvalidInput(where + " (" + l.name + "): position is not finite");
      }
      l.position = position;
    }
    if (l.vertex < 0 && !l.position) {
      throw InvalidInput(where + " (" + l.name + ") has neither a vertex nor a position");
    }
    if (set.Find(l.name) != nullptr) {
      throw InvalidInput(where + ": landmark '" + l.name + "' appears twice");
    }
    set.landmarks.push_back(l);
  }
  return set;
}

void WriteLandmarks(const std::string& path, const LandmarkSet& set) {
  json doc;
  doc["written_by"] = "facecap";
  if (set.mm_per_unit) doc["mm_per_unit"] = *set.mm_per_unit;
  doc["landmarks"] = json::array();
  for (const auto& l : set.landmarks) {
    json entry;
    entry["name"] = l.name;
    if (l.vertex >= 0) entry["vertex"] = l.vertex;
    if (l.position) entry["position"] = {l.position->x(), l.position->y(), l.position->z()};
    doc["landmarks"].push_back(entry);
  }
  WriteTextAtomically(path, doc.dump(2) + "\n");
}

void ResolveLandmarks(LandmarkSet* set, const Mesh& mesh, const std::string& name) {
  for (auto& l : set->landmarks) {
    if (l.vertex >= 0) {
      if (l.vertex >= static_cast<int>(mesh.n_vertices())) {
        throw InvalidInput(name + ": landmark " + l.name + " is vertex " + std::to_string(l.vertex) +
                           ", outside the mesh of " + std::to_string(mesh.n_vertices()) +
                           " vertices");
      }
    } else {
      double best = std::numeric_limits<double>::infinity();
      for (const auto vh : mesh.vertices()) {
        const double d = (mesh.point(vh) - *l.position).squaredNorm();
        if (d < best) {
          best = d;
          l.vertex = vh.idx();
        }
      }
      // A position far off the mesh is a file for another mesh, unit or frame: say so rather
      // than snap it to whatever vertex happens to be nearest.
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
      Eigen::Vector3d hi = -lo;
      for (const auto vh : mesh.vertices()) {
        lo = lo.cwiseMin(mesh.point(vh));
        hi = hi.cwiseMax(mesh.point(vh));
      }
      const double size = (hi - lo).norm();
      double edges = 0;
      for (const auto eh : mesh.edges()) edges += mesh.calc_edge_length(eh);
      const double mean_edge = mesh.n_edges() > 0 ? edges / mesh.n_edges() : 0.0;
      const double distance = std::sqrt(best);
      if (distance > std::max(kMaxSnapFraction * size, kMaxSnapEdges * mean_edge)) {
        throw InvalidInput(name + ": landmark " + l.name + " lies " + FormatNumber(distance) +
                           " units from the nearest vertex (" + std::to_string(l.vertex) +
                           "), more than " + FormatNumber(100 * kMaxSnapFraction) +
                           " % of the mesh's size (" + FormatNumber(size) +
                           "): is it in the mesh's units and frame?");
      }
    }
    l.position = mesh.point(Mesh::VertexHandle(l.vertex));
  }
}

const Anthropometry::Population& Anthropometry::Get(const std::string& population) const {
  const std::string& wanted = population.empty() ? default_population : population;
  std::string names;
  for (const auto& p : populations) {
    if (p.name == wanted) return p;
    names += (names.empty() ? "" : ", ") + p.name;
  }
  throw InvalidInput("unknown population '" + wanted + "' (choose one of " + names + ")");
}

Anthropometry ReadAnthropometry(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw IoError(path + ": cannot open the anthropometric table");
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path + ": " + e.what());
  }
  Anthropometry table;
  try {
    table.default_population = root["default_population"].as<std::string>();
    const YAML::Node populations = root["intercanthal_width_mm"];
    if (!populations || !populations.IsMap()) {
      throw InvalidInput(path + ": 'intercanthal_width_mm' must map populations to mean and sd");
    }
    for (const auto& item : populations) {
      Anthropometry::Population p;
      p.name = item.first.as<std::string>();
      p.intercanthal_mean_mm = item.second["mean"].as<double>();
      p.intercanthal_sd_mm = item.second["sd"].as<double>();
      if (!(p.intercanthal_mean_mm > 0)) {
        throw InvalidInput(path + ": population " + p.name + " has a non-positive mean");
      }
      table.populations.push_back(p);
    }
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path + ": " + e.what());
  }
  table.Get(table.default_population);  // the default must exist
  return table;
}

std::string FindConfigFile(const std::string& relative) {
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv("FACECAP_CONFIG_DIR")) candidates.emplace_back(fs::path(dir));
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "configs");
    candidates.push_back(exe.parent_path() / ".." / ".." / "configs");
    candidates.push_back(exe.parent_path() / ".." / "share" / "facecap" / "configs");
  }
  candidates.emplace_back(fs::path(FACECAP_SOURCE_DIR) / "configs");
  std::string tried;
  for (const auto& dir : candidates) {
    const fs::path file = dir / relative;
    if (fs::is_regular_file(file, ec)) return fs::weakly_canonical(file).string();
    tried += (tried.empty() ? "" : ", ") + file.string();
  }
  throw IoError("cannot find configs/" + relative + " (looked in " + tried +
                "; set FACECAP_CONFIG_DIR)");
}

double MmPerUnitFromEndocanthions(const LandmarkSet& resolved, double intercanthal_mm) {
  const Landmark* left = resolved.Find("endocanthion_left");
  const Landmark* right = resolved.Find("endocanthion_right");
  if (left == nullptr || right == nullptr || !left->position || !right->position) {
    throw InvalidInput(
        "no scale: the landmarks need endocanthion_left and endocanthion_right (or give "
        "--mm-per-unit)");
  }
  const double width = (*left->position - *right->position).norm();
  if (!(width > 0)) {
    throw InvalidInput("endocanthion_left and endocanthion_right coincide: no scale");
  }
  return intercanthal_mm / width;
}

}  // namespace facecap
