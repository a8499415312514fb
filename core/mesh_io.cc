#include "core/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/mesh_check.h"
#include "core/ply.h"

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

// OpenMesh 9.0 reads a binary PLY's coordinates, normals and texture coordinates (x y z nx ny nz
// u v s t of the vertex element) only as float or double, and its colours (red green blue alpha,
// diffuse_*) as anything but double. For another type it prints "unsupported conversion" and
// does not step over the value, so every later value comes from the wrong bytes (a face list
// length of millions: gigabytes allocated; found by fuzzing). Such files are refused, naming the
// property, before OpenMesh reads them.
void CheckOpenMeshReadsTheTypes(const PlyHeader& header, const std::string& path) {
  if (header.format == PlyHeader::Format::kAscii) return;
  const PlyElement* vertex = header.Find("vertex");
  if (vertex == nullptr) return;
  for (const PlyProperty& p : vertex->properties) {
    if (p.is_list) continue;
    const std::string& n = p.name;
    const bool geometric = n == "x" || n == "y" || n == "z" || n == "nx" || n == "ny" ||
                           n == "nz" || n == "u" || n == "v" || n == "s" || n == "t";
    const bool is_float = p.type == PlyType::kFloat32 || p.type == PlyType::kFloat64;
    if (geometric && !is_float) {
      throw InvalidInput(path + ": PLY header line " + std::to_string(vertex->header_line) +
                         ": vertex property " + n + " is not float or double (OpenMesh reads "
                         "coordinates, normals and texture coordinates of binary files only as "
                         "float or double)");
    }
    if (IsColorProperty(n) && p.type == PlyType::kFloat64) {
      throw InvalidInput(path + ": PLY header line " + std::to_string(vertex->header_line) +
                         ": vertex property " + n + " is double (OpenMesh reads colours of "
                         "binary files as integers or float only)");
    }
  }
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

// Reads a whole file into memory (the checks below need all of it; OpenMesh then reads it from
// memory). Throws IoError naming the file.
std::string ReadWholeFile(const std::string& path) {
  RequireRegularFile(path, "mesh");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open the file (missing or unreadable)");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError(path + ": cannot read the file");
  in.seekg(0);
  std::string bytes(static_cast<size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) throw IoError(path + ": cannot read the file");
  return bytes;
}

// What an OBJ file declares, once every line has been checked.
struct ObjCounts {
  int64_t vertices = 0;
  int64_t faces = 0;
};

// Checks every line of an OBJ file: "v" with 3, 4, 6 or 7 finite numbers, "vt"/"vn" with finite
// numbers, "f" with at least 3 distinct corners, each a vertex (texture, normal) index in range;
// the statements OpenMesh ignores (o, g, s, usemtl, mtllib, l, p) are allowed, anything else is
// refused with its line number, as is a negative (relative) index, which OpenMesh 9.0 drops.
ObjCounts CheckObj(const std::string& text, const std::string& path) {
  ObjCounts counts;
  int64_t texcoords = 0, normals = 0;
  struct Corner {
    int64_t v, t, n;
    int64_t line;
  };
  std::vector<Corner> corners;
  std::vector<int64_t> face_start;
  size_t at = 0;
  int64_t line_number = 0;
  auto fail = [&](const std::string& what) {
    throw InvalidInput(path + ":" + std::to_string(line_number) + ": " + what);
  };
  auto number = [&](const std::string& word, double* value) {
    const char* b = word.c_str();
    char* e = nullptr;
    errno = 0;
    *value = std::strtod(b, &e);
    return e != b && *e == '\0' && std::isfinite(*value) &&
           word.find_first_of("xXnN") == std::string::npos;  // no hex, nan or inf
  };
  while (at < text.size()) {
    size_t nl = text.find('\n', at);
    if (nl == std::string::npos) nl = text.size();
    std::string line = text.substr(at, nl - at);
    at = nl + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::string key;
    if (!(words >> key)) continue;
    std::vector<std::string> args;
    for (std::string w; words >> w;) args.push_back(w);
    if (key == "v" || key == "vt" || key == "vn") {
      const size_t n = args.size();
      // x y z, or x y z r g b with colours in 0..1 (OpenMesh reads the six as a colour and
      // converts it to bytes; homogeneous x y z w is not supported by its reader).
      const bool ok = key == "v" ? (n == 3 || n == 6) : key == "vt" ? (n >= 1 && n <= 3) : n == 3;
      if (!ok) {
        fail("'" + key + "' with " + std::to_string(n) + " numbers" +
             (key == "v" ? " (x y z, or x y z r g b)" : ""));
      }
      for (const std::string& w : args) {
        double value;
        if (!number(w, &value)) {
          fail(key == "v" ? "vertex " + std::to_string(counts.vertices + 1) +
                                " has the coordinate '" + w + "' (a finite number is needed)"
                          : "'" + key + "' has '" + w + "' (a finite number is needed)");
        }
      }
      if (key == "v" && n == 6) {
        for (size_t c = 3; c < 6; ++c) {
          double value = 0;
          number(args[c], &value);
          if (value < 0 || value > 1) {
            fail("vertex " + std::to_string(counts.vertices + 1) + " has the colour '" + args[c] +
                 "' (colours are 0 to 1)");
          }
        }
      }
      (key == "v" ? counts.vertices : key == "vt" ? texcoords : normals) += 1;
    } else if (key == "f") {
      if (args.size() < 3)
        fail("a face with " + std::to_string(args.size()) + " corners (at least 3)");
      if (args.size() > 1024) fail("a face with " + std::to_string(args.size()) + " corners");
      face_start.push_back(static_cast<int64_t>(corners.size()));
      for (const std::string& w : args) {
        Corner c{0, 0, 0, line_number};
        int64_t* slots[3] = {&c.v, &c.t, &c.n};
        size_t part = 0, begin = 0;
        for (size_t i = 0; i <= w.size(); ++i) {
          if (i < w.size() && w[i] != '/') continue;
          if (part > 2) fail("the face corner '" + w + "' has more than three parts");
          const std::string field = w.substr(begin, i - begin);
          if (!field.empty()) {
            const size_t digits = field[0] == '-' ? 1 : 0;
            if (field.size() > 12 || field.size() == digits ||
                field.find_first_not_of("0123456789", digits) != std::string::npos) {
              fail("the face corner '" + w + "' is not made of whole numbers");
            }
            const long long v = std::stoll(field);
            if (v < 0) {
              fail("the face corner '" + w +
                   "' uses a relative (negative) index; write absolute indices");
            }
            if (v == 0 || v > std::numeric_limits<int32_t>::max()) {
              fail("the face corner '" + w + "' has the index " + field + " (indices start at 1)");
            }
            *slots[part] = v;
          } else if (part == 0) {
            fail("the face corner '" + w + "' has no vertex index");
          }
          ++part;
          begin = i + 1;
        }
        corners.push_back(c);
      }
      ++counts.faces;
    } else if (key == "o" || key == "g" || key == "s" || key == "usemtl" || key == "mtllib" ||
               key == "l" || key == "p" || key == "vp") {
      continue;
    } else {
      fail("unknown statement '" + key.substr(0, 20) + "'");
    }
  }
  // Indices may refer to vertices declared later in the file; check them against the totals.
  face_start.push_back(static_cast<int64_t>(corners.size()));
  for (size_t f = 0; f + 1 < face_start.size(); ++f) {
    std::vector<int64_t> used;
    for (int64_t i = face_start[f]; i < face_start[f + 1]; ++i) {
      const Corner& c = corners[static_cast<size_t>(i)];
      line_number = c.line;
      if (c.v > counts.vertices) {
        fail("face " + std::to_string(f) + " uses vertex " + std::to_string(c.v) +
             "; the file has " + std::to_string(counts.vertices));
      }
      if (c.t > texcoords)
        fail("face " + std::to_string(f) + " uses texture coordinate " + std::to_string(c.t) +
             "; the file has " + std::to_string(texcoords));
      if (c.n > normals)
        fail("face " + std::to_string(f) + " uses normal " + std::to_string(c.n) +
             "; the file has " + std::to_string(normals));
      used.push_back(c.v);
    }
    std::sort(used.begin(), used.end());
    if (std::adjacent_find(used.begin(), used.end()) != used.end()) {
      fail("face " + std::to_string(f) + " uses a vertex twice");
    }
  }
  if (counts.vertices == 0) throw InvalidInput(path + ": the OBJ file has no vertices");
  return counts;
}

// A read-only stream over a buffer (OpenMesh reads the checked bytes from memory).
class MemoryBuffer : public std::streambuf {
 public:
  MemoryBuffer(const char* data, size_t size) {
    char* p = const_cast<char*>(data);
    setg(p, p, p + size);
  }

 protected:
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override {
    char* target = dir == std::ios_base::beg   ? eback() + off
                   : dir == std::ios_base::cur ? gptr() + off
                                               : egptr() + off;
    if (target < eback() || target > egptr()) return pos_type(off_type(-1));
    setg(eback(), target, egptr());
    return pos_type(target - eback());
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode mode) override {
    return seekoff(off_type(pos), std::ios_base::beg, mode);
  }
};

// The line facecap puts into every PLY header it writes (core/output_folder.h recognises its
// files).
constexpr const char* kPlySignature = "comment written by facecap";

// Inserts the signature after the format line of a PLY held in `text`.
void SignPly(std::string* text) {
  const size_t format = text->find("\nformat ");
  if (format == std::string::npos) return;
  const size_t eol = text->find('\n', format + 1);
  if (eol == std::string::npos) return;
  text->insert(eol + 1, std::string(kPlySignature) + "\n");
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
  std::string bytes = ReadWholeFile(path);
  if (bytes.empty()) throw InvalidInput(path + ": the file is empty");

  // Everything is checked before OpenMesh sees the file (core/ply.h): OpenMesh 9.0 crashes,
  // loops or runs out of memory on malformed headers, and drops bad faces and vertices silently.
  const bool ply = FileExtension(path) == "ply";
  int64_t expected_vertices = 0, expected_faces = 0;
  std::vector<std::string> char_properties;
  if (ply) {
    const PlyHeader header = ParsePlyHeader(bytes.data(), bytes.size(), path);
    CheckPlyBody(bytes.data(), bytes.size(), header, path, PlyMeshRequirements{});
    CheckOpenMeshReadsTheTypes(header, path);
    expected_vertices = header.Find("vertex")->count;
    expected_faces = header.Find("face")->count;
    // An ASCII file with char properties is read with those properties declared as int (see
    // RetypeCharPropertiesAsInt).
    if (header.format == PlyHeader::Format::kAscii) {
      std::string text = bytes.substr(0, header.body_offset);
      char_properties = RetypeCharPropertiesAsInt(&text);
      if (!char_properties.empty()) bytes = text + bytes.substr(header.body_offset);
    }
  } else {
    const ObjCounts counts = CheckObj(bytes, path);
    expected_vertices = counts.vertices;
    expected_faces = counts.faces;
  }

  PolyMesh poly;
  poly.request_vertex_colors();
  OpenMesh::IO::Options read_options = OpenMesh::IO::Options::Custom;
  read_options += OpenMesh::IO::Options::VertexColor;
  bool read_ok = false;
  {
    MemoryBuffer buffer(bytes.data(), bytes.size());
    std::istream in(&buffer);
    read_ok = OpenMesh::IO::read_mesh(poly, in, ply ? ".ply" : ".obj", read_options);
  }
  if (!read_ok) {
    throw IoError(path + ": not a readable " + FileExtension(path) +
                  " mesh (corrupt or truncated file)");
  }
  if (static_cast<int64_t>(poly.n_vertices()) < expected_vertices) {
    throw InvalidInput(path + ": OpenMesh read " + std::to_string(poly.n_vertices()) + " of the " +
                       std::to_string(expected_vertices) + " vertices");
  }
  if (static_cast<int64_t>(poly.n_faces()) != expected_faces) {
    throw TopologyError(path + ": " + std::to_string(expected_faces - int64_t(poly.n_faces())) +
                        " of the " + std::to_string(expected_faces) +
                        " faces could not be added (they make non-manifold edges or repeat "
                        "another face)");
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
  std::ostringstream text;
  if (!OpenMesh::IO::write_mesh(out, text, ply ? ".ply" : ".obj", write_options, 10)) {
    throw IoError("cannot write " + path + ": OpenMesh could not encode the mesh");
  }
  std::string content = text.str();
  if (ply) {
    if (uchar_as_int) RetypeIntPropertiesAsUchar(&content, uchar_names);
    SignPly(&content);
  } else {
    content = "# written by facecap\n" + content;
  }
  WriteTextAtomically(path, content);
}

}  // namespace facecap
