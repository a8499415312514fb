#include "core/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <fstream>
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

}  // namespace

void VertexProperties::AddFloat(const std::string& name, std::vector<float> values) {
  floats.emplace_back(name, std::move(values));
}
void VertexProperties::AddUchar(const std::string& name, std::vector<uint8_t> values) {
  uchars.emplace_back(name, std::move(values));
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

  PolyMesh poly;
  poly.request_vertex_colors();
  OpenMesh::IO::Options read_options = OpenMesh::IO::Options::Custom;
  read_options += OpenMesh::IO::Options::VertexColor;
  if (!OpenMesh::IO::read_mesh(poly, path, read_options)) {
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
      } else if (auto* u = dynamic_cast<OpenMesh::PropertyT<unsigned char>*>(*it)) {
        attributes->AddUchar(name, std::vector<uint8_t>(u->data_vector().begin(),
                                                        u->data_vector().begin() + poly.n_vertices()));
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
      !attributes.floats.empty() || !attributes.uchars.empty() || !attributes.colors.empty();
  if (!ply && has_attributes) {
    throw InvalidInput("cannot write " + path + ": vertex properties need a .ply file");
  }
  const size_t n = mesh.n_vertices();
  for (const auto& [name, values] : attributes.floats) CheckSize(path, name, values, n);
  for (const auto& [name, values] : attributes.uchars) CheckSize(path, name, values, n);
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
  for (const auto& [name, values] : attributes.uchars) {
    OpenMesh::VPropHandleT<unsigned char> handle;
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
    if (!OpenMesh::IO::write_mesh(out, tmp, write_options, 10)) {
      throw IoError("cannot write " + path);
    }
  });
}

}  // namespace facecap
