#include "synth/canonical_face.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/Sqrt3T.hh>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/seeded_random.h"

#ifndef FACECAP_SOURCE_DIR
#define FACECAP_SOURCE_DIR "."
#endif

namespace facecap {
namespace {

namespace fs = std::filesystem;

constexpr char kPackage[] = "@mediapipe/face_mesh";
constexpr char kPackageVersion[] = "0.4.1657299874";
constexpr char kPackFile[] = "face_mesh_solution_packed_assets.data";
constexpr char kLoaderFile[] = "face_mesh_solution_packed_assets_loader.js";
constexpr char kMeshEntry[] = "geometry_pipeline_metadata_landmarks.binarypb";
constexpr double kMmPerCm = 10.0;  // MediaPipe's canonical mesh is in centimetres

std::string SetupHint() {
  return std::string("run scripts/setup.sh (it runs: npm install --no-save --no-audit --no-fund ") +
         kPackage + "@" + kPackageVersion +
         " in the source folder), or set FACECAP_NPM_DIR to a "
         "node_modules folder that holds " +
         kPackage;
}

bool IsPackage(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / kPackFile, ec) && fs::is_regular_file(dir / kLoaderFile, ec);
}

std::string ReadWholeFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open " + path.string() + ": " + SetupHint());
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) throw IoError("cannot read " + path.string());
  return content.str();
}

// The [start, end) byte range of `entry` in the emscripten file pack, from the loader's
// `loadPackage({"files": [{"filename": ..., "start": ..., "end": ...}, ...]})`. Accepts the keys
// in any order, quoted or not (the loader is JavaScript, not necessarily JSON).
void FindPackEntry(const std::string& loader, const std::string& loader_name,
                   const std::string& entry, size_t* start, size_t* end) {
  const size_t at = loader.find("/" + entry + "\"");
  if (at == std::string::npos) {
    throw InvalidInput(loader_name + " lists no file " + entry + ": not the loader of " + kPackage +
                       "@" + kPackageVersion + "; " + SetupHint());
  }
  const size_t open = loader.rfind('{', at);
  const size_t close = loader.find('}', at);
  if (open == std::string::npos || close == std::string::npos) {
    throw InvalidInput(loader_name + ": the entry of " + entry + " is not an object");
  }
  const std::string object = loader.substr(open, close - open);
  auto number = [&](const char* key) {
    const std::regex pattern(std::string("[\"']?\\b") + key + "\\b[\"']?\\s*:\\s*([0-9]+)");
    std::smatch match;
    if (!std::regex_search(object, match, pattern)) {
      throw InvalidInput(loader_name + ": the entry of " + entry + " has no \"" + key + "\"");
    }
    return static_cast<size_t>(std::stoull(match[1].str()));
  };
  *start = number("start");
  *end = number("end");
  if (*end <= *start) {
    throw InvalidInput(loader_name + ": the entry of " + entry + " is empty (start " +
                       std::to_string(*start) + ", end " + std::to_string(*end) + ")");
  }
}

// A reader of the protobuf wire format: varints, fixed32/64 and length-delimited fields.
class WireReader {
 public:
  enum WireType { kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5 };

  WireReader(const uint8_t* begin, const uint8_t* end, std::string context)
      : p_(begin), end_(end), context_(std::move(context)) {}

  bool Done() const { return p_ >= end_; }

  uint64_t Varint() {
    uint64_t value = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ >= end_) Fail("a varint runs past the end");
      const uint8_t byte = *p_++;
      value |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if ((byte & 0x80) == 0) return value;
    }
    Fail("a varint is longer than 10 bytes");
    return 0;
  }

  // Reads a field key; returns false at the end.
  bool Next(int* field, int* wire_type) {
    if (Done()) return false;
    const uint64_t key = Varint();
    *field = static_cast<int>(key >> 3);
    *wire_type = static_cast<int>(key & 7);
    if (*field == 0) Fail("field number 0");
    return true;
  }

  float Fixed32Float() {
    Need(4);
    float value;
    std::memcpy(&value, p_, 4);  // little endian on the wire and on every supported platform
    p_ += 4;
    return value;
  }

  WireReader LengthDelimited(const std::string& what) {
    const uint64_t length = Varint();
    if (length > static_cast<uint64_t>(end_ - p_)) Fail(what + " runs past the end");
    WireReader sub(p_, p_ + length, context_ + ", " + what);
    p_ += length;
    return sub;
  }

  void Skip(int wire_type) {
    switch (wire_type) {
      case kVarint:
        Varint();
        break;
      case kFixed64:
        Need(8);
        p_ += 8;
        break;
      case kLengthDelimited:
        LengthDelimited("a skipped field");
        break;
      case kFixed32:
        Need(4);
        p_ += 4;
        break;
      default:
        Fail("unsupported wire type " + std::to_string(wire_type));
    }
  }

  [[noreturn]] void Fail(const std::string& what) const {
    throw InvalidInput(context_ + ": " + what + " (not a protobuf of the expected kind; " +
                       SetupHint() + ")");
  }

 private:
  void Need(size_t bytes) {
    if (static_cast<size_t>(end_ - p_) < bytes) Fail("a fixed-size value runs past the end");
  }

  const uint8_t* p_;
  const uint8_t* end_;
  std::string context_;
};

// mediapipe/modules/face_geometry/protos: GeometryPipelineMetadata { Mesh3d canonical_mesh = 1;
// repeated WeightedLandmarkRef procrustes_landmark_basis = 2; InputSource input_source = 3; }
// Mesh3d { VertexType vertex_type = 1 (VERTEX_PT = 0: x y z u v); PrimitiveType
// primitive_type = 2 (TRIANGLE = 0); repeated float vertex_buffer = 3; repeated uint32
// index_buffer = 4; }. Repeated fields may come packed or one element per key (this package
// writes them unpacked).
struct RawMesh {
  std::vector<float> vertex_buffer;
  std::vector<uint32_t> index_buffer;
};

RawMesh ParseMesh3d(WireReader reader) {
  RawMesh mesh;
  int field, wire_type;
  while (reader.Next(&field, &wire_type)) {
    if ((field == 1 || field == 2) && wire_type == WireReader::kVarint) {
      const uint64_t value = reader.Varint();
      if (value != 0) {
        reader.Fail(std::string(field == 1 ? "vertex_type" : "primitive_type") + " is " +
                    std::to_string(value) + ", expected 0 (" +
                    (field == 1 ? "VERTEX_PT: x y z u v" : "TRIANGLE") + ")");
      }
    } else if (field == 3 && wire_type == WireReader::kFixed32) {
      mesh.vertex_buffer.push_back(reader.Fixed32Float());
    } else if (field == 3 && wire_type == WireReader::kLengthDelimited) {
      WireReader packed = reader.LengthDelimited("packed vertex_buffer");
      while (!packed.Done()) mesh.vertex_buffer.push_back(packed.Fixed32Float());
    } else if (field == 4 && wire_type == WireReader::kVarint) {
      mesh.index_buffer.push_back(static_cast<uint32_t>(reader.Varint()));
    } else if (field == 4 && wire_type == WireReader::kLengthDelimited) {
      WireReader packed = reader.LengthDelimited("packed index_buffer");
      while (!packed.Done()) mesh.index_buffer.push_back(static_cast<uint32_t>(packed.Varint()));
    } else {
      reader.Skip(wire_type);
    }
  }
  return mesh;
}

RawMesh ParseGeometryPipelineMetadata(const uint8_t* begin, const uint8_t* end,
                                      const std::string& context) {
  WireReader reader(begin, end, context);
  int field, wire_type;
  bool found = false;
  RawMesh mesh;
  while (reader.Next(&field, &wire_type)) {
    if (field == 1 && wire_type == WireReader::kLengthDelimited) {
      mesh = ParseMesh3d(reader.LengthDelimited("canonical_mesh"));
      found = true;
    } else {
      reader.Skip(wire_type);
    }
  }
  if (!found) reader.Fail("no canonical_mesh (field 1)");
  return mesh;
}

// A sum of plane waves with random directions, log-uniform wavelengths in [shortest, longest]
// and random phases: smooth, band-limited, and cheap to evaluate anywhere in space. Restricted to
// a surface, no wave is shorter along the surface than in space.
class PlaneWaves {
 public:
  PlaneWaves(int count, double shortest, double longest, std::mt19937& random) {
    for (int k = 0; k < count; ++k) {
      const double z = 2.0 * Uniform01(random) - 1.0;
      const double phi = 2.0 * M_PI * Uniform01(random);
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const double wavelength = shortest * std::pow(longest / shortest, Uniform01(random));
      waves_.emplace_back(Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z) *
                          (2.0 * M_PI / wavelength));
      phases_.push_back(2.0 * M_PI * Uniform01(random));
    }
  }
  double operator()(const Eigen::Vector3d& p) const {
    double sum = 0.0;
    for (size_t k = 0; k < waves_.size(); ++k) sum += std::cos(waves_[k].dot(p) + phases_[k]);
    return sum;
  }

 private:
  std::vector<Eigen::Vector3d> waves_;
  std::vector<double> phases_;
};

// Runs f(begin, end) over [0, n) in parallel; every index is independent, so results do not
// depend on the scheduling.
template <typename F>
void ParallelRange(Eigen::Index n, const F& f) {
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 4096),
                    [&](const tbb::blocked_range<Eigen::Index>& r) { f(r.begin(), r.end()); });
}

// sqrt(3) steps first: they flip every old edge, which is cheap on the coarse mesh and dear on
// the fine one (at 1.4 M vertices, sqrt(3) last takes 7.7 s, first 4.3 s); the count is the same.
void Subdivide(Mesh& mesh, const RefinementSteps& steps) {
  // Both subdividers append new vertices and keep the handles of the old ones (moving them).
  if (steps.sqrt3 > 0) {
    // One call: the scheme alternates between steps that keep the boundary edges and steps that
    // split each into three, by a generation counter that restarts with every call.
    OpenMesh::Subdivider::Uniform::Sqrt3T<Mesh> sqrt3;
    if (!sqrt3(mesh, steps.sqrt3)) throw TopologyError("sqrt(3) subdivision failed");
  }
  if (steps.loop > 0) {
    OpenMesh::Subdivider::Uniform::LoopT<Mesh> loop;
    if (!loop(mesh, steps.loop)) throw TopologyError("Loop subdivision failed");
  }
}

int CountBoundaryEdges(const Mesh& mesh) {
  int count = 0;
  for (const auto eh : mesh.edges()) count += mesh.is_boundary(eh) ? 1 : 0;
  return count;
}

}  // namespace

std::string FindFaceMeshPackage() {
  std::vector<fs::path> candidates;
  if (const char* npm_dir = std::getenv("FACECAP_NPM_DIR")) {
    const fs::path dir = fs::path(npm_dir) / kPackage;
    if (IsPackage(dir)) return dir.string();
    throw IoError(std::string("FACECAP_NPM_DIR is set to ") + npm_dir + " but " + dir.string() +
                  " holds no " + kPackFile + ": " + SetupHint());
  }
  candidates.push_back(fs::path(FACECAP_SOURCE_DIR) / "node_modules" / kPackage);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / ".." / "node_modules" / kPackage);
  std::string tried;
  for (const auto& dir : candidates) {
    if (IsPackage(dir)) return fs::weakly_canonical(dir, ec).string();
    tried += (tried.empty() ? "" : ", ") + dir.string();
  }
  throw IoError(std::string("the MediaPipe face mesh package ") + kPackage + " is not installed " +
                "(looked in " + tried + "): " + SetupHint());
}

CanonicalFace LoadCanonicalFace() {
  const fs::path package = FindFaceMeshPackage();
  const fs::path loader_path = package / kLoaderFile;
  const fs::path pack_path = package / kPackFile;
  size_t start = 0, end = 0;
  FindPackEntry(ReadWholeFile(loader_path), loader_path.string(), kMeshEntry, &start, &end);
  const std::string pack = ReadWholeFile(pack_path);
  if (end > pack.size()) {
    throw IoError(pack_path.string() + " has " + std::to_string(pack.size()) + " bytes, but " +
                  kMeshEntry + " ends at byte " + std::to_string(end) + ": the package is " +
                  "truncated; " + SetupHint());
  }
  const auto* bytes = reinterpret_cast<const uint8_t*>(pack.data());
  const RawMesh raw = ParseGeometryPipelineMetadata(bytes + start, bytes + end,
                                                    pack_path.string() + " (" + kMeshEntry + ")");

  const std::string context = pack_path.string() + " (" + kMeshEntry + "): ";
  constexpr int kFloatsPerVertex = 5;  // x y z u v
  if (raw.vertex_buffer.empty() || raw.vertex_buffer.size() % kFloatsPerVertex != 0) {
    throw InvalidInput(context + "the vertex buffer has " +
                       std::to_string(raw.vertex_buffer.size()) +
                       " floats, not a positive multiple of 5 (x y z u v)");
  }
  if (raw.index_buffer.empty() || raw.index_buffer.size() % 3 != 0) {
    throw InvalidInput(context + "the index buffer has " + std::to_string(raw.index_buffer.size()) +
                       " entries, not a positive multiple of 3 (triangles)");
  }
  const Eigen::Index num_vertices = raw.vertex_buffer.size() / kFloatsPerVertex;
  if (num_vertices != kCanonicalVertexCount) {
    throw InvalidInput(context + "the mesh has " + std::to_string(num_vertices) +
                       " vertices, expected " + std::to_string(kCanonicalVertexCount) + "; " +
                       SetupHint());
  }
  PositionsD positions_cm(num_vertices, 3);
  CanonicalFace face;
  face.uv.resize(num_vertices, 2);
  for (Eigen::Index v = 0; v < num_vertices; ++v) {
    const float* row = raw.vertex_buffer.data() + kFloatsPerVertex * v;
    positions_cm.row(v) << row[0], row[1], row[2];
    face.uv.row(v) << row[3], row[4];
  }
  if (!positions_cm.allFinite() || !face.uv.allFinite()) {
    throw InvalidInput(context + "the vertex buffer holds NaN or infinite values");
  }
  Triangles triangles(raw.index_buffer.size() / 3, 3);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t index = raw.index_buffer[3 * f + k];
      if (index >= static_cast<uint32_t>(num_vertices)) {
        throw InvalidInput(context + "triangle " + std::to_string(f) + " refers to vertex " +
                           std::to_string(index) + " of " + std::to_string(num_vertices));
      }
      triangles(f, k) = static_cast<int>(index);
    }
  }

  // MediaPipe's frame is already the face frame up to origin and unit: +z out of the face (the
  // nose tip has the largest z), +y up, +x towards the face's left (vertex 362).
  const Eigen::RowVector3d origin_cm = 0.5 * (positions_cm.row(kCanonicalEndocanthionLeft) +
                                              positions_cm.row(kCanonicalEndocanthionRight));
  const PositionsD positions_mm = (positions_cm.rowwise() - origin_cm) * kMmPerCm;

  // facecap's convention: counter-clockwise seen from the front, normals out of the face. The
  // package's triangles already are (about 99 % of them face +z); reverse them if they were not.
  Eigen::Vector3d area_normal = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d a = positions_mm.row(triangles(f, 0)).transpose();
    const Eigen::Vector3d b = positions_mm.row(triangles(f, 1)).transpose();
    const Eigen::Vector3d c = positions_mm.row(triangles(f, 2)).transpose();
    area_normal += (b - a).cross(c - a);
  }
  if (area_normal.z() < 0) triangles.col(1).swap(triangles.col(2));

  face.mesh = MakeMesh(positions_mm, triangles);
  return face;
}

int64_t RefinedVertexCount(const Mesh& base, int loop, int sqrt3) {
  // Subdivision keeps the Euler characteristic chi = V - E + F; with E = (3F + B) / 2 (B boundary
  // edges) V = chi + (F + B) / 2. A 1:4 step gives 4F and 2B; a sqrt(3) step gives 3F and keeps
  // B on even generations, 3B on odd ones (starting at 0).
  const int64_t faces = static_cast<int64_t>(base.n_faces());
  const int64_t boundary = CountBoundaryEdges(base);
  const int64_t chi =
      static_cast<int64_t>(base.n_vertices()) - static_cast<int64_t>(base.n_edges()) + faces;
  int64_t f = faces, b = boundary;
  for (int i = 0; i < loop; ++i) f *= 4, b *= 2;
  for (int i = 0; i < sqrt3; ++i) f *= 3, b *= (i % 2 == 1) ? 3 : 1;
  return chi + (f + b) / 2;
}

RefinementSteps ChooseRefinementSteps(const Mesh& base, int target_vertices) {
  RefinementSteps best;
  best.vertices = static_cast<int64_t>(base.n_vertices());
  double best_error = std::abs(std::log(static_cast<double>(best.vertices) / target_vertices));
  // 4^12 and 3^16 are far beyond any target we accept.
  for (int total = 1; total <= 16; ++total) {
    for (int loop = total; loop >= 0; --loop) {
      const int sqrt3 = total - loop;
      const int64_t vertices = RefinedVertexCount(base, loop, sqrt3);
      const double error = std::abs(std::log(static_cast<double>(vertices) / target_vertices));
      if (error < best_error - 1e-12) {
        best = {loop, sqrt3, vertices};
        best_error = error;
      }
    }
  }
  return best;
}

RefinedFace RefineFace(const CanonicalFace& canonical, int target_vertices, uint32_t seed,
                       double relief_mm_min, double relief_mm_max) {
  constexpr int kMaxTargetVertices = 5000000;
  if (target_vertices < kCanonicalVertexCount || target_vertices > kMaxTargetVertices) {
    throw InvalidInput("target_vertices is " + std::to_string(target_vertices) +
                       ", expected between " + std::to_string(kCanonicalVertexCount) + " and " +
                       std::to_string(kMaxTargetVertices));
  }
  if (!std::isfinite(relief_mm_min) || !std::isfinite(relief_mm_max) || relief_mm_min < 0 ||
      relief_mm_min > relief_mm_max) {
    throw InvalidInput("relief bounds must satisfy 0 <= relief_mm_min <= relief_mm_max, got " +
                       std::to_string(relief_mm_min) + " and " + std::to_string(relief_mm_max));
  }
  if (static_cast<int>(canonical.mesh.n_vertices()) != kCanonicalVertexCount ||
      canonical.uv.rows() != kCanonicalVertexCount) {
    throw InvalidInput("RefineFace needs the canonical face (" +
                       std::to_string(kCanonicalVertexCount) + " vertices and uv), got " +
                       std::to_string(canonical.mesh.n_vertices()) + " vertices and " +
                       std::to_string(canonical.uv.rows()) + " uv rows");
  }

  RefinedFace refined;
  refined.steps = ChooseRefinementSteps(canonical.mesh, target_vertices);

  // Positions, with the canonical id (+1, so that new vertices read 0) as a vertex property:
  // the map then holds whatever the subdividers do to vertex order. Texture coordinates: the
  // same subdivision of a mesh whose points are (u, v, 0), in parallel; the subdividers are
  // deterministic, so its connectivity is that of the positions' mesh.
  refined.mesh = canonical.mesh;
  OpenMesh::VPropHandleT<int> canonical_id;
  refined.mesh.add_property(canonical_id);
  for (const auto vh : refined.mesh.vertices()) {
    refined.mesh.property(canonical_id, vh) = vh.idx() + 1;
  }
  Mesh uv_mesh = canonical.mesh;
  for (const auto vh : uv_mesh.vertices()) {
    uv_mesh.set_point(vh,
                      Eigen::Vector3d(canonical.uv(vh.idx(), 0), canonical.uv(vh.idx(), 1), 0.0));
  }
  tbb::parallel_invoke([&] { Subdivide(refined.mesh, refined.steps); },
                       [&] { Subdivide(uv_mesh, refined.steps); });

  refined.canonical_to_refined.assign(kCanonicalVertexCount, -1);
  for (const auto vh : refined.mesh.vertices()) {
    const int id = refined.mesh.property(canonical_id, vh) - 1;
    if (id >= 0) refined.canonical_to_refined[id] = vh.idx();
  }
  refined.mesh.remove_property(canonical_id);
  if (uv_mesh.n_vertices() != refined.mesh.n_vertices() ||
      uv_mesh.n_faces() != refined.mesh.n_faces()) {
    throw TopologyError("the texture coordinates' subdivision diverged from the positions'");
  }
  refined.uv.resize(uv_mesh.n_vertices(), 2);
  for (const auto vh : uv_mesh.vertices()) {
    refined.uv.row(vh.idx()) = uv_mesh.point(vh).head<2>().transpose().cast<float>();
  }
  uv_mesh = Mesh();  // release it before the relief

  for (int id = 0; id < kCanonicalVertexCount; ++id) {
    if (refined.canonical_to_refined[id] < 0) {
      throw TopologyError("canonical vertex " + std::to_string(id) + " was lost by subdivision");
    }
  }
  if (static_cast<int64_t>(refined.mesh.n_vertices()) != refined.steps.vertices) {
    throw TopologyError("subdivision gave " + std::to_string(refined.mesh.n_vertices()) +
                        " vertices, expected " + std::to_string(refined.steps.vertices));
  }

  // Relief: band-limited noise, normalized to a peak of 1 over the face, times an amplitude
  // that varies smoothly (wavelengths of 40 to 120 mm) between the two bounds.
  const PositionsD smooth = MeshPositions(refined.mesh);
  const Eigen::Index n = smooth.rows();
  refined.relief_mm = Eigen::VectorXd::Zero(n);
  if (relief_mm_max > 0) {
    const PositionsD normals = VertexNormals(MeshTriangles(refined.mesh), smooth);
    constexpr double kSkinWavelengthMm = 1.0;  // fine wrinkles and pores are finer: unresolved
    const double shortest = std::max(kSkinWavelengthMm, 4.0 * MeanEdgeLength(refined.mesh, smooth));
    std::mt19937 random(seed);
    const PlaneWaves noise(64, shortest, 4.0 * shortest, random);
    const PlaneWaves modulation(6, 40.0, 120.0, random);
    Eigen::VectorXd noise_values(n), modulation_values(n);
    ParallelRange(n, [&](Eigen::Index begin, Eigen::Index end) {
      for (Eigen::Index v = begin; v < end; ++v) {
        const Eigen::Vector3d p = smooth.row(v).transpose();
        noise_values[v] = noise(p);
        modulation_values[v] = modulation(p);
      }
    });
    const double peak = noise_values.cwiseAbs().maxCoeff();
    const double low = modulation_values.minCoeff();
    const double range = modulation_values.maxCoeff() - low;
    PositionsD relieved(n, 3);
    ParallelRange(n, [&](Eigen::Index begin, Eigen::Index end) {
      for (Eigen::Index v = begin; v < end; ++v) {
        const double amplitude =
            relief_mm_min + (relief_mm_max - relief_mm_min) *
                                (range > 0 ? (modulation_values[v] - low) / range : 1.0);
        refined.relief_mm[v] = peak > 0 ? amplitude * noise_values[v] / peak : 0.0;
        relieved.row(v) = smooth.row(v) + refined.relief_mm[v] * normals.row(v);
      }
    });
    SetMeshPositions(refined.mesh, relieved);
  }
  return refined;
}

}  // namespace facecap
