#include "core/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/mesh_check.h"

namespace facecap {
namespace {

using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<EigenMeshTraits>;

// OpenMesh reports problems on its own streams; facecap reports them as one clear error.
void SilenceOpenMesh() {
  omerr().disable();
  omlog().disable();
  omout().disable();
}

void CheckSupportedExtension(const std::string& path) {
  const std::string ext = FileExtension(path);
  if (ext != "ply" && ext != "obj") {
    throw InvalidInput(path + ": unsupported mesh format '." + ext + "' (use .ply or .obj)");
  }
}

template <typename T>
void CheckSize(const std::string& path, const std::string& name, const std::vector<T>& values,
               size_t n) {
  if (values.size() != n) {
    throw InvalidInput("cannot write " + path + ": property '" + name + "' has " +
                       std::to_string(values.size()) + " values for " + std::to_string(n) +
                       " vertices");
  }
}

// OpenMesh 9.0 reads and writes scalar uchar/char properties of ASCII PLY files as single
// characters (`stream >> unsigned char`), not as numbers: "200" is read as '2' and the rest of
// the line shifts, a 9 is written as a tab. Colours (red/green/blue/alpha) are not affected.
// facecap hands such properties to OpenMesh as int and keeps uchar as the type in the file.
bool IsColorProperty(const std::string& name) {
  return name == "red" || name == "green" || name == "blue" || name == "alpha" ||
         name == "diffuse_red" || name == "diffuse_green" || name == "diffuse_blue";
}

// Reads the header of a PLY file, up to and including the end_header line. OpenMesh 9.0 loops
// until memory runs out on a header without end_header (a truncated file), so facecap checks.
std::string ReadPlyHeader(std::istream& in, const std::string& path) {
  constexpr size_t kMaxHeaderBytes = 1 << 20;
  std::string header, line;
  bool first = true;
  while (header.size() < kMaxHeaderBytes && std::getline(in, line)) {
    header += line + "\n";
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (first && line != "ply") throw IoError(path + ": not a PLY file (no 'ply' signature)");
    first = false;
    if (line == "end_header") return header;
  }
  throw IoError(path + ": truncated or corrupt PLY header (no end_header line)");
}

// Changes "property uchar NAME" (or char, uint8, int8) to "property int NAME" in an ASCII PLY
// header for every scalar property but colours; returns the names changed.
std::vector<std::string> RetypeCharPropertiesAsInt(std::string* header) {
  std::vector<std::string> names;
  std::istringstream in(*header);
  std::string out, line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string keyword, type, name;
    words >> keyword >> type >> name;
    if (keyword == "property" &&
        (type == "uchar" || type == "char" || type == "uint8" || type == "int8") &&
        !IsColorProperty(name)) {
      line = "property int " + name + (line.back() == '\r' ? "\r" : "");
      names.push_back(name);
    }
    out += line + "\n";
  }
  *header = out;
  return names;
}

// The reverse for writing: "property int NAME" -> "property uchar NAME" in the header part of
// an ASCII PLY held in `text`.
void RetypeIntPropertiesAsUchar(std::string* text, const std::vector<std::string>& names) {
  const size_t header_end = text->find("end_header");
  for (const auto& name : names) {
    const std::string from = "property int " + name + "\n";
    const size_t at = text->find(from);
    if (at == std::string::npos || at > header_end) continue;
    text->replace(at, from.size(), "property uchar " + name + "\n");
  }
}

}  // namespace

void VertexProperties::AddFloat(const std::string& name, std::vector<float> values) {
  floats.emplace_back(name, std::move(values));
}
void VertexProperties::AddUchar(const std::string& name, std::vector<uint8_t> values) {
  uchars.emplace_back(name, std::move(values));
}
void VertexProperties::AddInt(const std::string& name, std::vector<int32_t> values) {
  ints.emplace_back(name, std::move(values));
}
const std::vector<int32_t>* VertexProperties::Int(const std::string& name) const {
  for (const auto& [n, v] : ints) {
    if (n == name) return &v;
  }
  return nullptr;
}
const std::vector<float>* VertexProperties::Float(const std::string& name) const {
  for (const auto& [n, v] : floats) {
    if (n == name) return &v;
  }
  return nullptr;
}
const std::vector<uint8_t>* VertexProperties::Uchar(const std::string& name) const {
  for (const auto& [n, v] : uchars) {
    if (n == name) return &v;
  }
  return nullptr;
}

std::string MeshReadReport::RepairSummary() const {
  if (triangulated_polygons == 0) return "";
  return "triangulated " + std::to_string(triangulated_polygons) + " of " +
         std::to_string(file_faces) + " faces (polygons with more than three corners)";
}

Mesh ReadMesh(const std::string& path, const MeshReadOptions& options, MeshReadReport* report,
              VertexProperties* attributes) {
  SilenceOpenMesh();
  CheckSupportedExtension(path);
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError(path + ": cannot open the file (missing or unreadable)");
    if (probe.peek() == std::ifstream::traits_type::eof()) {
      throw InvalidInput(path + ": the file is empty");
    }
  }

  // PLY: check the header first; an ASCII file with char properties is read from memory with
  // those properties declared as int (see RetypeCharPropertiesAsInt).
  std::vector<std::string> char_properties;
  std::string retyped_file;
  if (FileExtension(path) == "ply") {
    std::ifstream in(path, std::ios::binary);
    std::string header = ReadPlyHeader(in, path);
    if (header.find("\nformat ascii") != std::string::npos) {
      char_properties = RetypeCharPropertiesAsInt(&header);
      if (!char_properties.empty()) {
        std::ostringstream body;
        body << in.rdbuf();
        retyped_file = header + body.str();
      }
    }
  }

  PolyMesh poly;
  poly.request_vertex_colors();
  OpenMesh::IO::Options read_options = OpenMesh::IO::Options::Custom;
  read_options += OpenMesh::IO::Options::VertexColor;
  bool read_ok = false;
  if (char_properties.empty()) {
    read_ok = OpenMesh::IO::read_mesh(poly, path, read_options);
  } else {
    std::istringstream in(retyped_file);
    read_ok = OpenMesh::IO::read_mesh(poly, in, ".ply", read_options);
  }
  if (!read_ok) {
    throw IoError(path + ": not a readable " + FileExtension(path) +
                  " mesh (corrupt or truncated file)");
  }

  MeshReadReport local_report;
  local_report.file_faces = static_cast<int>(poly.n_faces());
  local_report.file_vertices = static_cast<int>(poly.n_vertices());

  // Copy into the triangle mesh, keeping vertex indices; polygons become fans (a reported repair).
  Mesh mesh;
  for (const auto vh : poly.vertices()) {
    const auto new_vh = mesh.add_vertex(poly.point(vh));
    if (poly.status(vh).fixed_nonmanifold()) mesh.status(new_vh).set_fixed_nonmanifold(true);
  }
  std::vector<Mesh::VertexHandle> corners;
  for (const auto fh : poly.faces()) {
    corners.clear();
    for (const auto vh : poly.fv_range(fh)) corners.push_back(Mesh::VertexHandle(vh.idx()));
    if (corners.size() > 3) {
      if (!options.triangulate_polygons) {
        throw InvalidInput(path + ": face " + std::to_string(fh.idx()) + " has " +
                           std::to_string(corners.size()) + " corners (triangles only)");
      }
      ++local_report.triangulated_polygons;
    }
    for (size_t k = 1; k + 1 < corners.size(); ++k) {
      const auto new_fh = mesh.add_face(corners[0], corners[k], corners[k + 1]);
      if (!new_fh.is_valid()) {
        throw TopologyError(path + ": face " + std::to_string(fh.idx()) +
                            " makes a non-manifold edge or vertex");
      }
      if (poly.status(fh).fixed_nonmanifold()) mesh.status(new_fh).set_fixed_nonmanifold(true);
    }
  }

  if (attributes != nullptr) {
    *attributes = VertexProperties();
    for (auto it = poly.vprops_begin(); it != poly.vprops_end(); ++it) {
      if (*it == nullptr) continue;
      const std::string& name = (*it)->name();
      if (name.empty() || name[0] == '<' || name.rfind("v:", 0) == 0) continue;  // internal
      if (auto* f = dynamic_cast<OpenMesh::PropertyT<float>*>(*it)) {
        attributes->AddFloat(name, std::vector<float>(f->data_vector().begin(),
                                                      f->data_vector().begin() + poly.n_vertices()));
      } else if (auto* i = dynamic_cast<OpenMesh::PropertyT<int>*>(*it);
                 i != nullptr && std::find(char_properties.begin(), char_properties.end(),
                                           name) == char_properties.end()) {
        attributes->AddInt(name, std::vector<int32_t>(i->data_vector().begin(),
                                                      i->data_vector().begin() + poly.n_vertices()));
      } else if (auto* u = dynamic_cast<OpenMesh::PropertyT<unsigned char>*>(*it)) {
        attributes->AddUchar(name, std::vector<uint8_t>(u->data_vector().begin(),
                                                        u->data_vector().begin() + poly.n_vertices()));
      } else if (i != nullptr) {  // an ASCII PLY uchar (see RetypeCharPropertiesAsInt)
        std::vector<uint8_t> values(poly.n_vertices());
        for (size_t v = 0; v < values.size(); ++v) {
          const int value = i->data_vector()[v];
          if (value < 0 || value > 255) {
            throw InvalidInput(path + ": vertex " + std::to_string(v) + " has " + name + " = " +
                               std::to_string(value) + ", outside the uchar range 0..255");
          }
          values[v] = static_cast<uint8_t>(value);
        }
        attributes->AddUchar(name, std::move(values));
      }
    }
    if (read_options.vertex_has_color()) {
      attributes->colors.resize(poly.n_vertices());
      for (const auto vh : poly.vertices()) {
        const auto c = poly.color(vh);
        attributes->colors[vh.idx()] = {c[0], c[1], c[2]};
      }
    }
  }

  if (options.check) CheckMesh(mesh, path);
  if (report != nullptr) *report = local_report;
  return mesh;
}

void WriteMesh(const std::string& path, const Mesh& mesh, const VertexProperties& attributes,
               PlyEncoding encoding) {
  SilenceOpenMesh();
  CheckSupportedExtension(path);
  const bool ply = FileExtension(path) == "ply";
  const bool has_attributes =
      !attributes.floats.empty() || !attributes.uchars.empty() || !attributes.ints.empty() ||
      !attributes.colors.empty();
  if (!ply && has_attributes) {
    throw InvalidInput("cannot write " + path + ": vertex properties need a .ply file");
  }
  const size_t n = mesh.n_vertices();
  for (const auto& [name, values] : attributes.floats) CheckSize(path, name, values, n);
  for (const auto& [name, values] : attributes.uchars) CheckSize(path, name, values, n);
  for (const auto& [name, values] : attributes.ints) CheckSize(path, name, values, n);
  if (!attributes.colors.empty()) CheckSize(path, "color", attributes.colors, n);

  Mesh out = mesh;  // properties are added to a copy; the caller's mesh is left as it is
  OpenMesh::IO::Options write_options;
  if (ply && encoding == PlyEncoding::kBinary) write_options += OpenMesh::IO::Options::Binary;
  if (has_attributes) write_options += OpenMesh::IO::Options::Custom;
  for (const auto& [name, values] : attributes.floats) {
    OpenMesh::VPropHandleT<float> handle;
    out.add_property(handle, name);
    out.property(handle).set_persistent(true);
    for (const auto vh : out.vertices()) out.property(handle, vh) = values[vh.idx()];
  }
  // ASCII PLY: uchar properties go to OpenMesh as int (see RetypeCharPropertiesAsInt).
  const bool uchar_as_int = ply && encoding == PlyEncoding::kAscii && !attributes.uchars.empty();
  std::vector<std::string> uchar_names;
  for (const auto& [name, values] : attributes.uchars) {
    uchar_names.push_back(name);
    if (uchar_as_int) {
      OpenMesh::VPropHandleT<int> handle;
      out.add_property(handle, name);
      out.property(handle).set_persistent(true);
      for (const auto vh : out.vertices()) out.property(handle, vh) = values[vh.idx()];
    } else {
      OpenMesh::VPropHandleT<unsigned char> handle;
      out.add_property(handle, name);
      out.property(handle).set_persistent(true);
      for (const auto vh : out.vertices()) out.property(handle, vh) = values[vh.idx()];
    }
  }
  for (const auto& [name, values] : attributes.ints) {
    OpenMesh::VPropHandleT<int> handle;
    out.add_property(handle, name);
    out.property(handle).set_persistent(true);
    for (const auto vh : out.vertices()) out.property(handle, vh) = values[vh.idx()];
  }
  if (!attributes.colors.empty()) {
    out.request_vertex_colors();
    for (const auto vh : out.vertices()) {
      const auto& c = attributes.colors[vh.idx()];
      out.set_color(vh, Mesh::Color(c[0], c[1], c[2]));
    }
    write_options += OpenMesh::IO::Options::VertexColor;
  }
  WriteAtomically(path, [&](const std::string& tmp) {
    if (uchar_as_int) {
      std::ostringstream text;
      if (!OpenMesh::IO::write_mesh(out, text, ".ply", write_options, 10)) {
        throw IoError("cannot write " + path);
      }
      std::string content = text.str();
      RetypeIntPropertiesAsUchar(&content, uchar_names);
      std::ofstream file(tmp, std::ios::binary);
      file << content;
      file.close();
      if (!file) throw IoError("cannot write " + path);
    } else if (!OpenMesh::IO::write_mesh(out, tmp, write_options, 10)) {
      throw IoError("cannot write " + path);
    }
  });
}

}  // namespace facecap
