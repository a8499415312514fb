// Mesh files through OpenMesh: PLY (ASCII and binary) and OBJ, with extra per-vertex float and
// uchar and int properties in PLY (`H`, `K`, `hk_class`, `segment`, ...) and optional vertex colours.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"

namespace facecap {

// Per-vertex data carried beside a mesh in a PLY file, each vector of #V entries, in order.
struct VertexProperties {
  std::vector<std::pair<std::string, std::vector<float>>> floats;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> uchars;
  std::vector<std::pair<std::string, std::vector<int32_t>>> ints;
  // Optional #V RGB colours (written as red/green/blue uchar properties).
  std::vector<std::array<uint8_t, 3>> colors;

  void AddFloat(const std::string& name, std::vector<float> values);
  void AddUchar(const std::string& name, std::vector<uint8_t> values);
  void AddInt(const std::string& name, std::vector<int32_t> values);
  // The named property, or nullptr.
  const std::vector<float>* Float(const std::string& name) const;
  const std::vector<uint8_t>* Uchar(const std::string& name) const;
  const std::vector<int32_t>* Int(const std::string& name) const;
};

// What reading had to do to the file's content (reported by the commands that read meshes).
struct MeshReadReport {
  // Polygons with more than three corners, each split into a fan of triangles.
  int triangulated_polygons = 0;
  // Number of faces (and vertices) in the file before triangulation.
  int file_faces = 0;
  int file_vertices = 0;
  // One line for a summary, empty when nothing was repaired.
  std::string RepairSummary() const;
};

struct MeshReadOptions {
  // Triangulate polygons (reported); when false a polygon is an InvalidInput error.
  bool triangulate_polygons = true;
  // Run CheckMesh (empty, NaN, isolated, degenerate, non-manifold) after reading.
  bool check = true;
};

// Reads a PLY or OBJ file. Throws IoError when the file is missing or unreadable (naming it),
// InvalidInput / TopologyError from the checks. Float and uchar vertex properties of a PLY are
// returned in `attributes` when it is not null.
Mesh ReadMesh(const std::string& path, const MeshReadOptions& options = {},
              MeshReadReport* report = nullptr, VertexProperties* attributes = nullptr);

enum class PlyEncoding { kBinary, kAscii };

// Writes a PLY or OBJ file (chosen by extension) atomically. Attributes are written to PLY only
// (an OBJ with attributes is an InvalidInput error); each must have #V entries.
void WriteMesh(const std::string& path, const Mesh& mesh, const VertexProperties& attributes = {},
               PlyEncoding encoding = PlyEncoding::kBinary);

}  // namespace facecap
