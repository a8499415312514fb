#include "core/ply.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <set>

#include "core/error.h"

namespace facecap {
namespace {

constexpr size_t kMaxHeaderBytes = 1 << 20;
constexpr int kMaxProperties = 1000;
constexpr int64_t kMaxCount = std::numeric_limits<int32_t>::max();

bool ParseType(const std::string& word, PlyType* type) {
  static const struct {
    const char* name;
    PlyType type;
  } kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& t : kTypes) {
    if (word == t.name) {
      *type = t.type;
      return true;
    }
  }
  return false;
}

bool IsInteger(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

std::vector<std::string> Words(const std::string& line) {
  std::vector<std::string> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

// A decimal count: digits only, below 2^31.
bool ParseCount(const std::string& word, int64_t* count) {
  if (word.empty() || word.size() > 10) return false;
  int64_t value = 0;
  for (char c : word) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + (c - '0');
  }
  if (value > kMaxCount) return false;
  *count = value;
  return true;
}

// A decimal number as C++ streams read it: [+-](digits[.digits]|.digits)([eE][+-]digits).
bool ParseDecimal(const char* begin, const char* end, double* value) {
  const char* p = begin;
  if (p < end && (*p == '+' || *p == '-')) ++p;
  const char* digits = p;
  while (p < end && *p >= '0' && *p <= '9') ++p;
  bool any = p > digits;
  if (p < end && *p == '.') {
    ++p;
    const char* fraction = p;
    while (p < end && *p >= '0' && *p <= '9') ++p;
    any = any || p > fraction;
  }
  if (!any) return false;
  if (p < end && (*p == 'e' || *p == 'E')) {
    ++p;
    if (p < end && (*p == '+' || *p == '-')) ++p;
    const char* exponent = p;
    while (p < end && *p >= '0' && *p <= '9') ++p;
    if (p == exponent) return false;
  }
  if (p != end) return false;
  const std::string text(begin, end);
  *value = std::strtod(text.c_str(), nullptr);
  return std::isfinite(*value);
}

bool ParseWhole(const char* begin, const char* end, int64_t* value) {
  const char* p = begin;
  bool negative = false;
  if (p < end && (*p == '+' || *p == '-')) negative = *p++ == '-';
  if (p == end || end - p > 18) return false;
  int64_t v = 0;
  for (; p < end; ++p) {
    if (*p < '0' || *p > '9') return false;
    v = v * 10 + (*p - '0');
  }
  *value = negative ? -v : v;
  return true;
}

bool InRange(PlyType t, int64_t v) {
  switch (t) {
    case PlyType::kInt8:
      return v >= -128 && v <= 127;
    case PlyType::kUint8:
      return v >= 0 && v <= 255;
    case PlyType::kInt16:
      return v >= -32768 && v <= 32767;
    case PlyType::kUint16:
      return v >= 0 && v <= 65535;
    case PlyType::kInt32:
      return v >= std::numeric_limits<int32_t>::min() && v <= kMaxCount;
    case PlyType::kUint32:
      return v >= 0 && v <= std::numeric_limits<uint32_t>::max();
    default:
      return true;
  }
}

const char* TypeName(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
      return "char";
    case PlyType::kUint8:
      return "uchar";
    case PlyType::kInt16:
      return "short";
    case PlyType::kUint16:
      return "ushort";
    case PlyType::kInt32:
      return "int";
    case PlyType::kUint32:
      return "uint";
    case PlyType::kFloat32:
      return "float";
    case PlyType::kFloat64:
      return "double";
  }
  return "?";
}

// Decodes a binary value (checked to be inside the buffer by the caller).
double Decode(const unsigned char* p, PlyType t, bool big_endian) {
  const int size = PlyTypeSize(t);
  uint64_t bits = 0;
  for (int i = 0; i < size; ++i) {
    const int byte = big_endian ? size - 1 - i : i;
    bits |= uint64_t(p[byte]) << (8 * i);
  }
  switch (t) {
    case PlyType::kInt8:
      return static_cast<int8_t>(bits);
    case PlyType::kUint8:
      return static_cast<uint8_t>(bits);
    case PlyType::kInt16:
      return static_cast<int16_t>(bits);
    case PlyType::kUint16:
      return static_cast<uint16_t>(bits);
    case PlyType::kInt32:
      return static_cast<int32_t>(bits);
    case PlyType::kUint32:
      return static_cast<uint32_t>(bits);
    case PlyType::kFloat32: {
      const uint32_t b = static_cast<uint32_t>(bits);
      float f;
      std::memcpy(&f, &b, 4);
      return f;
    }
    case PlyType::kFloat64: {
      double d;
      std::memcpy(&d, &bits, 8);
      return d;
    }
  }
  return 0;
}

// The roles the mesh checks give to properties.
struct Roles {
  const PlyElement* vertex = nullptr;
  int xyz[3] = {-1, -1, -1};
  const PlyElement* face = nullptr;
  int indices = -1;
};

Roles FindRoles(const PlyHeader& header, const std::string& path, const PlyMeshRequirements& req) {
  Roles r;
  r.vertex = header.Find("vertex");
  r.face = header.Find("face");
  if (req.vertices) {
    if (r.vertex == nullptr) throw InvalidInput(path + ": the PLY file has no vertex element");
    const char* names[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      r.xyz[k] = r.vertex->Find(names[k]);
      if (r.xyz[k] < 0) {
        throw InvalidInput(path + ": PLY header line " + std::to_string(r.vertex->header_line) +
                           ": the vertices have no " + names[k] + " coordinate");
      }
      if (r.vertex->properties[r.xyz[k]].is_list) {
        throw InvalidInput(path + ": vertex property " + names[k] + " is a list");
      }
    }
  }
  if (req.faces) {
    if (r.face == nullptr) throw InvalidInput(path + ": the PLY file has no face element");
    r.indices = r.face->Find("vertex_indices");
    if (r.indices < 0) r.indices = r.face->Find("vertex_index");
    if (r.indices < 0 || !r.face->properties[r.indices].is_list) {
      throw InvalidInput(path + ": PLY header line " + std::to_string(r.face->header_line) +
                         ": the faces have no vertex_indices list");
    }
    if (!IsInteger(r.face->properties[r.indices].type)) {
      throw InvalidInput(path + ": the faces' vertex_indices are not integers");
    }
    if (r.vertex != nullptr && &*r.vertex > &*r.face) {
      throw InvalidInput(path + ": the face element comes before the vertex element");
    }
  }
  return r;
}

// Corners of one face: 3..max, distinct, each a vertex.
void CheckCorners(std::vector<int64_t>& corners, int64_t face, int64_t vertices,
                  const PlyMeshRequirements& req, const std::string& path) {
  const std::string where = path + ": face " + std::to_string(face);
  if (corners.size() < 3) {
    throw InvalidInput(where + " has " + std::to_string(corners.size()) +
                       " corners (a face needs at least 3)");
  }
  if (static_cast<int>(corners.size()) > req.max_corners) {
    throw InvalidInput(where + " has " + std::to_string(corners.size()) + " corners (at most " +
                       std::to_string(req.max_corners) + ")");
  }
  for (int64_t v : corners) {
    if (v < 0 || v >= vertices) {
      throw InvalidInput(where + " uses vertex " + std::to_string(v) + ", outside the " +
                         std::to_string(vertices) + " vertices of the file");
    }
  }
  std::sort(corners.begin(), corners.end());
  for (size_t i = 1; i < corners.size(); ++i) {
    if (corners[i] == corners[i - 1]) {
      throw InvalidInput(where + " uses vertex " + std::to_string(corners[i]) + " twice");
    }
  }
}

}  // namespace

int PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

int PlyElement::Find(const std::string& property) const {
  for (size_t i = 0; i < properties.size(); ++i) {
    if (properties[i].name == property) return static_cast<int>(i);
  }
  return -1;
}

const PlyElement* PlyHeader::Find(const std::string& name) const {
  for (const PlyElement& e : elements) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

PlyHeader ParsePlyHeader(const char* data, size_t size, const std::string& path) {
  PlyHeader header;
  size_t at = 0;
  int line_number = 0;
  bool have_format = false;
  std::set<std::string> element_names;
  std::set<std::string> property_names;
  int total_properties = 0;
  while (true) {
    if (at >= size || at >= kMaxHeaderBytes) {
      if (line_number == 0) throw InvalidInput(path + ": the file is empty");
      throw IoError(path + ": truncated or corrupt PLY header (no end_header line" +
                    std::string(at >= kMaxHeaderBytes ? " in the first 1 MiB)" : ")"));
    }
    const char* nl = static_cast<const char*>(std::memchr(data + at, '\n', size - at));
    const size_t end = nl ? static_cast<size_t>(nl - data) : size;
    std::string line(data + at, end - at);
    at = nl ? end + 1 : size;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path + ": PLY header line " + std::to_string(line_number);
    for (unsigned char c : line) {
      if (c < 0x20 && c != '\t') throw InvalidInput(where + ": a control character in the header");
    }
    if (line_number == 1) {
      if (line != "ply") throw InvalidInput(path + ": not a PLY file (no 'ply' signature)");
      continue;
    }
    const std::vector<std::string> w = Words(line);
    if (w.empty()) throw InvalidInput(where + ": an empty line");
    const std::string& key = w[0];
    if (key == "comment" || key == "obj_info") {
      if (key == "comment") header.comments.push_back(line.size() > 8 ? line.substr(8) : "");
      continue;
    }
    if (key == "format") {
      if (have_format) throw InvalidInput(where + ": a second format line");
      if (line_number != 2) throw InvalidInput(where + ": the format line must come second");
      if (w.size() != 3) throw InvalidInput(where + ": expected 'format TYPE 1.0'");
      if (w[1] == "ascii") {
        header.format = PlyHeader::Format::kAscii;
      } else if (w[1] == "binary_little_endian") {
        header.format = PlyHeader::Format::kBinaryLittleEndian;
      } else if (w[1] == "binary_big_endian") {
        header.format = PlyHeader::Format::kBinaryBigEndian;
      } else {
        throw InvalidInput(where + ": unknown format '" + w[1] +
                           "' (ascii, binary_little_endian or binary_big_endian)");
      }
      double version = 0;
      if (!ParseDecimal(w[2].data(), w[2].data() + w[2].size(), &version) || version != 1.0) {
        throw InvalidInput(where + ": PLY version '" + w[2] + "' (facecap reads 1.0)");
      }
      have_format = true;
      continue;
    }
    if (!have_format) throw InvalidInput(where + ": '" + key + "' before the format line");
    if (key == "element") {
      if (w.size() != 3) throw InvalidInput(where + ": expected 'element NAME COUNT'");
      PlyElement e;
      e.name = w[1];
      e.header_line = line_number;
      if (!ParseCount(w[2], &e.count)) {
        throw InvalidInput(where + ": element " + w[1] + " has the count '" + w[2] +
                           "' (a whole number below 2^31)");
      }
      if (!element_names.insert(e.name).second) {
        throw InvalidInput(where + ": a second element named " + e.name);
      }
      property_names.clear();
      header.elements.push_back(e);
      continue;
    }
    if (key == "property") {
      if (header.elements.empty()) throw InvalidInput(where + ": a property before any element");
      PlyProperty p;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5) {
          throw InvalidInput(where + ": expected 'property list COUNT_TYPE TYPE NAME'");
        }
        p.is_list = true;
        if (!ParseType(w[2], &p.count_type) || !IsInteger(p.count_type)) {
          throw InvalidInput(where + ": list count type '" + w[2] + "' (an integer type)");
        }
        if (!ParseType(w[3], &p.type)) throw InvalidInput(where + ": unknown type '" + w[3] + "'");
        p.name = w[4];
      } else {
        if (w.size() != 3) throw InvalidInput(where + ": expected 'property TYPE NAME'");
        if (!ParseType(w[1], &p.type)) throw InvalidInput(where + ": unknown type '" + w[1] + "'");
        p.name = w[2];
      }
      if (!property_names.insert(p.name).second) {
        throw InvalidInput(where + ": a second property named " + p.name + " in element " +
                           header.elements.back().name);
      }
      if (++total_properties > kMaxProperties) {
        throw InvalidInput(where + ": more than " + std::to_string(kMaxProperties) + " properties");
      }
      header.elements.back().properties.push_back(p);
      continue;
    }
    if (key == "end_header") {
      if (w.size() != 1) throw InvalidInput(where + ": text after end_header");
      if (!have_format) throw InvalidInput(where + ": no format line");
      for (const PlyElement& e : header.elements) {
        if (e.properties.empty() && e.count > 0) {
          throw InvalidInput(path + ": PLY header line " + std::to_string(e.header_line) +
                             ": element " + e.name + " has no properties");
        }
      }
      header.body_offset = at;
      return header;
    }
    throw InvalidInput(where + ": unknown keyword '" + key + "'");
  }
}

void CheckPlyBody(const char* data, size_t size, const PlyHeader& header, const std::string& path,
                  const PlyMeshRequirements& req) {
  const Roles roles = FindRoles(header, path, req);
  const int64_t vertices = roles.vertex ? roles.vertex->count : 0;
  const size_t body = size >= header.body_offset ? size - header.body_offset : 0;
  const bool ascii = header.format == PlyHeader::Format::kAscii;
  const bool big = header.format == PlyHeader::Format::kBinaryBigEndian;

  // Every count against the bytes left, before anything else: at least one byte per binary
  // value (list counts included), two per ASCII token.
  {
    long double least = 0;
    for (const PlyElement& e : header.elements) {
      long double item = 0;
      for (const PlyProperty& p : e.properties) {
        item += ascii ? 2 : PlyTypeSize(p.is_list ? p.count_type : p.type);
      }
      least += item * static_cast<long double>(e.count);
    }
    if (least > static_cast<long double>(body) + (ascii ? 1 : 0)) {
      std::string counts;
      for (const PlyElement& e : header.elements) {
        counts += (counts.empty() ? "" : ", ") + std::to_string(e.count) + " " + e.name;
      }
      throw IoError(path + ": truncated PLY: the header announces " + counts +
                    ", which need at least " + std::to_string(static_cast<long long>(least)) +
                    " bytes; the file has " + std::to_string(body) + " after the header");
    }
  }

  const unsigned char* p = reinterpret_cast<const unsigned char*>(data) + header.body_offset;
  const unsigned char* const end = reinterpret_cast<const unsigned char*>(data) + size;
  std::vector<int64_t> corners;

  // ASCII tokens.
  auto next_token = [&](const char** begin, const char** stop) -> bool {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
    if (p >= end) return false;
    *begin = reinterpret_cast<const char*>(p);
    while (p < end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
    *stop = reinterpret_cast<const char*>(p);
    return true;
  };

  for (const PlyElement& e : header.elements) {
    const bool is_vertex = &e == roles.vertex;
    const bool is_face = &e == roles.face;
    for (int64_t item = 0; item < e.count; ++item) {
      auto where = [&](const PlyProperty& prop) {
        return path + ": " + e.name + " " + std::to_string(item) + ", property " + prop.name;
      };
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& prop = e.properties[k];
        const bool coordinate = is_vertex && (static_cast<int>(k) == roles.xyz[0] ||
                                              static_cast<int>(k) == roles.xyz[1] ||
                                              static_cast<int>(k) == roles.xyz[2]);
        const bool indices = is_face && static_cast<int>(k) == roles.indices;
        // One value (a scalar or a list count, then the items).
        auto value = [&](PlyType type, const char* role) -> double {
          if (ascii) {
            const char *b, *s;
            if (!next_token(&b, &s)) {
              throw IoError(path + ": truncated PLY: " + e.name + " " + std::to_string(item) +
                            " of " + std::to_string(e.count) + " is incomplete");
            }
            if (IsInteger(type)) {
              int64_t v = 0;
              if (!ParseWhole(b, s, &v) || !InRange(type, v)) {
                throw InvalidInput(where(prop) + ": " + role + " '" + std::string(b, s) +
                                   "' is not a " + TypeName(type));
              }
              return static_cast<double>(v);
            }
            double v = 0;
            if (!ParseDecimal(b, s, &v)) {
              throw InvalidInput(where(prop) + ": '" + std::string(b, s) +
                                 "' is not a finite number");
            }
            return v;
          }
          const int bytes = PlyTypeSize(type);
          if (end - p < bytes) {
            throw IoError(path + ": truncated PLY: " + e.name + " " + std::to_string(item) +
                          " of " + std::to_string(e.count) + " is incomplete");
          }
          const double v = Decode(p, type, big);
          p += bytes;
          return v;
        };
        if (!prop.is_list) {
          const double v = value(prop.type, "value");
          if (coordinate && !std::isfinite(v)) {
            throw InvalidInput(path + ": vertex " + std::to_string(item) +
                               " has a non-finite coordinate (" + prop.name + ")");
          }
          continue;
        }
        const double count_value = value(prop.count_type, "list length");
        if (count_value < 0) {
          throw InvalidInput(where(prop) + ": a negative list length");
        }
        const int64_t count = static_cast<int64_t>(count_value);
        if (indices && count > req.max_corners) {
          throw InvalidInput(path + ": face " + std::to_string(item) + " has " +
                             std::to_string(count) + " corners (at most " +
                             std::to_string(req.max_corners) + ")");
        }
        if (!ascii && static_cast<long double>(count) * PlyTypeSize(prop.type) > end - p) {
          throw IoError(path + ": truncated PLY: " + e.name + " " + std::to_string(item) +
                        " announces a list of " + std::to_string(count) + " values");
        }
        if (ascii && static_cast<long double>(count) * 2 > end - p + 1) {
          throw IoError(path + ": truncated PLY: " + e.name + " " + std::to_string(item) +
                        " announces a list of " + std::to_string(count) + " values");
        }
        if (indices) corners.clear();
        for (int64_t i = 0; i < count; ++i) {
          const double v = value(prop.type, "list value");
          if (indices) corners.push_back(static_cast<int64_t>(v));
        }
        if (indices) CheckCorners(corners, item, vertices, req, path);
      }
    }
  }
  if (ascii) {
    const char *b, *s;
    if (next_token(&b, &s)) {
      throw InvalidInput(path + ": text after the last element ('" +
                         std::string(b, std::min<size_t>(20, static_cast<size_t>(s - b))) +
                         "'): the header's counts do not match the data");
    }
  }
}

std::vector<double> ReadPlyScalars(const char* data, size_t size, const PlyHeader& header,
                                   const std::string& element, const std::string& path) {
  const unsigned char* p = reinterpret_cast<const unsigned char*>(data) + header.body_offset;
  const unsigned char* const end = reinterpret_cast<const unsigned char*>(data) + size;
  const bool ascii = header.format == PlyHeader::Format::kAscii;
  const bool big = header.format == PlyHeader::Format::kBinaryBigEndian;
  std::vector<double> values;
  for (const PlyElement& e : header.elements) {
    const bool wanted = e.name == element;
    for (const PlyProperty& prop : e.properties) {
      if (wanted && prop.is_list) {
        throw InvalidInput(path + ": element " + element + " has a list property (" + prop.name +
                           ")");
      }
    }
    if (wanted) values.reserve(static_cast<size_t>(e.count) * e.properties.size());
    for (int64_t item = 0; item < e.count; ++item) {
      for (const PlyProperty& prop : e.properties) {
        auto one = [&](PlyType type) -> double {
          if (ascii) {
            while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
            const unsigned char* b = p;
            while (p < end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
            if (b == p) throw IoError(path + ": truncated PLY");
            return std::strtod(std::string(b, p).c_str(), nullptr);
          }
          const int bytes = PlyTypeSize(type);
          if (end - p < bytes) throw IoError(path + ": truncated PLY");
          const double v = Decode(p, type, big);
          p += bytes;
          return v;
        };
        if (!prop.is_list) {
          const double v = one(prop.type);
          if (wanted) values.push_back(v);
          continue;
        }
        const int64_t count = static_cast<int64_t>(one(prop.count_type));
        for (int64_t i = 0; i < count; ++i) one(prop.type);
      }
    }
    if (wanted) return values;
  }
  throw InvalidInput(path + ": the PLY file has no " + element + " element");
}

}  // namespace facecap
