// The PLY format checked in full before any reader (OpenMesh's, COLMAP's point clouds) sees a
// byte of it: the header's grammar (every keyword, type and count), then the body against the
// header (every count against the bytes that are left, before anything is allocated; every list
// length; every vertex index in range; every coordinate finite; ASCII numbers that parse). A
// file that passes can be handed to OpenMesh; one that does not gets one InvalidInput line that
// names the file and the header line, element and item at fault.
//
// Header grammar (Turk's PLY, as written by OpenMesh, COLMAP, Blender, MeshLab):
//   ply
//   format ascii|binary_little_endian|binary_big_endian 1.0
//   comment ... | obj_info ...                            (anywhere)
//   element NAME COUNT                                     (COUNT: decimal digits, < 2^31)
//   property TYPE NAME | property list COUNT_TYPE TYPE NAME
//   end_header
// TYPE: char uchar short ushort int uint float double, or int8 uint8 int16 uint16 int32 uint32
// float32 float64.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace facecap {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

// Size in bytes of a binary value of `type`.
int PlyTypeSize(PlyType type);

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the value type (the items' type for a list)
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // for a list
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
  int header_line = 0;  // 1-based line of the element's declaration
  // The index of property `name`, or -1.
  int Find(const std::string& name) const;
};

struct PlyHeader {
  enum class Format { kAscii, kBinaryLittleEndian, kBinaryBigEndian };
  Format format = Format::kAscii;
  std::vector<PlyElement> elements;
  std::vector<std::string> comments;
  size_t body_offset = 0;  // bytes of the header, up to and including end_header's newline
  // The element `name`, or nullptr.
  const PlyElement* Find(const std::string& name) const;
};

// Parses the header at the start of `data` (the whole file or at least its header). Throws
// InvalidInput "PATH: PLY header line N: ..." for anything outside the grammar above, IoError
// when there is no end_header within the first 1 MiB (a truncated or non-PLY file).
PlyHeader ParsePlyHeader(const char* data, size_t size, const std::string& path);

// What a mesh reader needs beyond the format.
struct PlyMeshRequirements {
  // A "vertex" element with scalar x, y and z.
  bool vertices = true;
  // A "face" element with a list "vertex_indices" (or "vertex_index") of integers, each face
  // with 3 to max_corners distinct corners, every index a vertex of the file.
  bool faces = true;
  int max_corners = 1024;
};

// Walks the body of `data` (the whole file) against `header`: every element and item present,
// every count within the bytes left, ASCII numbers that parse (and are whole where the type is
// an integer, within its range), vertex coordinates finite, faces as `requirements` says.
// Throws InvalidInput (malformed) or IoError (truncated), naming the file, element and item.
void CheckPlyBody(const char* data, size_t size, const PlyHeader& header, const std::string& path,
                  const PlyMeshRequirements& requirements);

// Reads the scalar properties of every item of element `element` (which must have no list
// properties) into `values` (count x properties, row-major, as double). Call after
// CheckPlyBody. Throws InvalidInput when the element has a list property.
std::vector<double> ReadPlyScalars(const char* data, size_t size, const PlyHeader& header,
                                   const std::string& element, const std::string& path);

}  // namespace facecap
