// Mesh files: PLY (binary, ASCII) and OBJ round trips, vertex properties, the one repair made on
// reading (triangulation, reported), and failures that must be typed errors, never crashes or
// half-written files.
#include "core/mesh_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/files.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Every entry of a folder (file names only), to prove that nothing was left behind.
std::set<std::string> FolderEntries(const std::string& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

// A mesh with coordinates that are not round numbers, off the origin, so that a lossy writer
// (too few digits in ASCII, a float/double mix-up) shows.
Mesh TestMesh() {
  Mesh mesh = MakeIcosphere(3.7, 2).mesh;  // 162 vertices, 320 faces
  PositionsD positions = MeshPositions(mesh);
  positions.rowwise() += Eigen::RowVector3d(101.25, -7.125, 0.333);
  SetMeshPositions(mesh, positions);
  return mesh;
}

void ExpectSameMesh(const Mesh& expected, const Mesh& actual) {
  ASSERT_EQ(expected.n_vertices(), actual.n_vertices());
  ASSERT_EQ(expected.n_faces(), actual.n_faces());
  const PositionsD a = MeshPositions(expected), b = MeshPositions(actual);
  for (Eigen::Index v = 0; v < a.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_NEAR(b(v, k), a(v, k), 1e-6 * std::max(1.0, std::abs(a(v, k))))
          << "vertex " << v << " coordinate " << k;
    }
  }
  const Triangles ta = MeshTriangles(expected), tb = MeshTriangles(actual);
  for (Eigen::Index f = 0; f < ta.rows(); ++f) {
    ASSERT_EQ(ta.row(f), tb.row(f)) << "face " << f;
  }
}

VertexProperties TestProperties(int n) {
  std::mt19937 rng(5);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::vector<float> h(n), k(n);
  std::vector<uint8_t> hk(n), segment(n);
  std::vector<std::array<uint8_t, 3>> colors(n);
  for (int v = 0; v < n; ++v) {
    h[v] = gauss(rng) * 1e-3f;  // small values: an ASCII writer with fixed notation loses them
    k[v] = gauss(rng) * 1e4f;
    hk[v] = static_cast<uint8_t>(v % 9);
    segment[v] = static_cast<uint8_t>((v * 37) % 256);  // the whole uchar range
    colors[v] = {static_cast<uint8_t>(v % 256), static_cast<uint8_t>(255 - v % 256),
                 static_cast<uint8_t>((v * 7) % 256)};
  }
  VertexProperties properties;
  properties.AddFloat("H", h);
  properties.AddFloat("K", k);
  properties.AddUchar("hk_class", hk);
  properties.AddUchar("segment", segment);
  properties.colors = colors;
  return properties;
}

void ExpectSameProperties(const VertexProperties& expected, const VertexProperties& actual,
                          double float_tolerance) {
  ASSERT_EQ(actual.floats.size(), expected.floats.size());
  ASSERT_EQ(actual.uchars.size(), expected.uchars.size());
  for (const auto& [name, values] : expected.floats) {
    const std::vector<float>* read = actual.Float(name);
    ASSERT_NE(read, nullptr) << "float property " << name << " was not read back";
    ASSERT_EQ(read->size(), values.size());
    for (size_t v = 0; v < values.size(); ++v) {
      ASSERT_NEAR((*read)[v], values[v], float_tolerance * std::abs(values[v]))
          << name << " of vertex " << v;
    }
  }
  for (const auto& [name, values] : expected.uchars) {
    const std::vector<uint8_t>* read = actual.Uchar(name);
    ASSERT_NE(read, nullptr) << "uchar property " << name << " was not read back";
    EXPECT_EQ(*read, values) << name;
  }
  ASSERT_EQ(actual.colors.size(), expected.colors.size());
  for (size_t v = 0; v < expected.colors.size(); ++v) {
    ASSERT_EQ(actual.colors[v], expected.colors[v]) << "colour of vertex " << v;
  }
}

TEST(MeshIo, BinaryPlyRoundTrip) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  WriteMesh(dir.File("m.ply"), mesh);
  // Binary, as asked: the header says so (and a binary file is much smaller than ASCII).
  EXPECT_NE(ReadBytes(dir.File("m.ply")).find("format binary_little_endian"), std::string::npos);
  MeshReadReport report;
  const Mesh read = ReadMesh(dir.File("m.ply"), {}, &report);
  ExpectSameMesh(mesh, read);
  EXPECT_EQ(report.triangulated_polygons, 0);
  EXPECT_EQ(report.file_faces, 320);
  EXPECT_EQ(report.file_vertices, 162);
  EXPECT_EQ(report.RepairSummary(), "");
}

TEST(MeshIo, AsciiPlyRoundTrip) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  WriteMesh(dir.File("m.ply"), mesh, {}, PlyEncoding::kAscii);
  EXPECT_NE(ReadBytes(dir.File("m.ply")).find("format ascii"), std::string::npos);
  ExpectSameMesh(mesh, ReadMesh(dir.File("m.ply")));
}

TEST(MeshIo, ObjRoundTrip) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  WriteMesh(dir.File("m.obj"), mesh);
  ExpectSameMesh(mesh, ReadMesh(dir.File("m.obj")));
}

TEST(MeshIo, UppercaseExtensionIsAccepted) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  WriteMesh(dir.File("m.PLY"), mesh);
  ExpectSameMesh(mesh, ReadMesh(dir.File("m.PLY")));
}

TEST(MeshIo, PropertiesAndColorsRoundTripThroughBinaryPly) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  const VertexProperties properties = TestProperties(static_cast<int>(mesh.n_vertices()));
  WriteMesh(dir.File("p.ply"), mesh, properties, PlyEncoding::kBinary);
  VertexProperties read;
  ExpectSameMesh(mesh, ReadMesh(dir.File("p.ply"), {}, nullptr, &read));
  ExpectSameProperties(properties, read, 0.0);  // float32 in binary: exact
}

TEST(MeshIo, PropertiesAndColorsRoundTripThroughAsciiPly) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  const VertexProperties properties = TestProperties(static_cast<int>(mesh.n_vertices()));
  WriteMesh(dir.File("p.ply"), mesh, properties, PlyEncoding::kAscii);
  VertexProperties read;
  ExpectSameMesh(mesh, ReadMesh(dir.File("p.ply"), {}, nullptr, &read));
  ExpectSameProperties(properties, read, 1e-6);
}

// Regression: OpenMesh 9.0 alone writes a uchar of 9 as a tab in ASCII PLY and reads "200" as
// the character '2'; the file must say uchar and hold decimal numbers that other tools read.
TEST(MeshIo, AsciiPlyUcharPropertiesAreDecimalNumbers) {
  TempDir dir;
  const Mesh mesh = MakeIcosphere(1.0, 0).mesh;  // 12 vertices
  VertexProperties properties;
  std::vector<uint8_t> segment(12);
  for (int v = 0; v < 12; ++v) segment[v] = static_cast<uint8_t>(v == 3 ? 9 : 200 + v);
  properties.AddUchar("segment", segment);
  WriteMesh(dir.File("u.ply"), mesh, properties, PlyEncoding::kAscii);
  const std::string text = ReadBytes(dir.File("u.ply"));
  EXPECT_NE(text.find("property uchar segment\n"), std::string::npos) << text;
  const std::string body = text.substr(text.find("end_header\n") + 11);
  EXPECT_EQ(body.find('\t'), std::string::npos);
  std::istringstream lines(body);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.substr(line.rfind(' ') + 1), "200") << line;  // x y z segment
}

TEST(MeshIo, AsciiPlyUcharPropertiesFromOtherToolsAreRead) {
  TempDir dir;
  const std::string ply =
      "ply\nformat ascii 1.0\ncomment written by hand\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar segment\nproperty float H\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0 200 0.5\n1 0 0 7 1.5\n0 1 0 13 2.5\n3 0 1 2\n";
  WriteText(dir.File("hand.ply"), ply);
  VertexProperties read;
  const Mesh mesh = ReadMesh(dir.File("hand.ply"), {}, nullptr, &read);
  ASSERT_EQ(mesh.n_vertices(), 3u);
  ASSERT_EQ(mesh.n_faces(), 1u);
  ASSERT_NE(read.Uchar("segment"), nullptr);
  EXPECT_EQ(*read.Uchar("segment"), (std::vector<uint8_t>{200, 7, 13}));
  ASSERT_NE(read.Float("H"), nullptr);
  EXPECT_EQ(*read.Float("H"), (std::vector<float>{0.5f, 1.5f, 2.5f}));
  EXPECT_EQ(mesh.point(Mesh::VertexHandle(1)), Eigen::Vector3d(1, 0, 0));

  // A uchar outside 0..255 is an error naming the vertex, not a silent wrap-around.
  std::string bad = ply;
  bad.replace(bad.find(" 7 "), 3, " 300 ");
  WriteText(dir.File("bad.ply"), bad);
  try {
    ReadMesh(dir.File("bad.ply"), {}, nullptr, &read);
    FAIL() << "a uchar of 300 was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 1"), std::string::npos) << e.what();
  }
}

TEST(MeshIo, PropertiesWithoutColorsReadNoColors) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  VertexProperties properties;
  properties.AddFloat("H", std::vector<float>(mesh.n_vertices(), 0.25f));
  WriteMesh(dir.File("p.ply"), mesh, properties);
  VertexProperties read;
  ReadMesh(dir.File("p.ply"), {}, nullptr, &read);
  ExpectSameProperties(properties, read, 0.0);
  EXPECT_TRUE(read.colors.empty());
}

TEST(MeshIo, QuadsAreTriangulatedAndReported) {
  TempDir dir;
  // A 3 x 2 grid of vertices: two quads.
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
      "f 1 2 5 4\nf 2 3 6 5\n";
  WriteText(dir.File("quads.obj"), obj);
  MeshReadReport report;
  const Mesh mesh = ReadMesh(dir.File("quads.obj"), {}, &report);
  EXPECT_EQ(mesh.n_vertices(), 6u);
  EXPECT_EQ(mesh.n_faces(), 4u);
  EXPECT_EQ(report.triangulated_polygons, 2);
  EXPECT_EQ(report.file_faces, 2);
  EXPECT_EQ(report.file_vertices, 6);
  EXPECT_NE(report.RepairSummary().find("triangulated 2 of 2 faces"), std::string::npos)
      << report.RepairSummary();
  // The fans cover each quad: total area 2.
  double area = 0;
  for (const auto fh : mesh.faces()) area += mesh.calc_face_area(fh);
  EXPECT_NEAR(area, 2.0, 1e-12);
}

TEST(MeshIo, QuadsAreAnErrorWithoutTriangulation) {
  TempDir dir;
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  WriteText(dir.File("quad.ply"), ply);
  MeshReadOptions options;
  options.triangulate_polygons = false;
  try {
    ReadMesh(dir.File("quad.ply"), options);
    FAIL() << "a quad was accepted with triangulate_polygons = false";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("face 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4 corners"), std::string::npos) << e.what();
  }
  // The same file is fine with the default options.
  EXPECT_EQ(ReadMesh(dir.File("quad.ply")).n_faces(), 2u);
}

TEST(MeshIo, MissingFileIsAnIoErrorNamingIt) {
  TempDir dir;
  const std::string path = dir.File("nothing-here.ply");
  try {
    ReadMesh(path);
    FAIL() << "no error for a missing file";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadMesh(dir.File("nothing-here.obj")), IoError);
}

TEST(MeshIo, UnsupportedExtensionIsInvalidInput) {
  TempDir dir;
  WriteText(dir.File("m.stl"), "solid x\nendsolid x\n");
  EXPECT_THROW(ReadMesh(dir.File("m.stl")), InvalidInput);
  EXPECT_THROW(WriteMesh(dir.File("m.stl"), TestMesh()), InvalidInput);
  EXPECT_EQ(ReadBytes(dir.File("m.stl")), "solid x\nendsolid x\n");  // not overwritten
}

// Reads `path` and expects a facecap error (not a crash, not another exception type, not a mesh).
void ExpectReadError(const std::string& path) {
  try {
    const Mesh mesh = ReadMesh(path);
    ADD_FAILURE() << path << " was read as a mesh of " << mesh.n_vertices() << " vertices";
  } catch (const IoError&) {
  } catch (const InvalidInput&) {
  } catch (const TopologyError&) {
  }
}

TEST(MeshIo, EmptyFilesAreErrors) {
  TempDir dir;
  WriteText(dir.File("empty.ply"), "");
  WriteText(dir.File("empty.obj"), "");
  ExpectReadError(dir.File("empty.ply"));
  ExpectReadError(dir.File("empty.obj"));
}

TEST(MeshIo, TruncatedBinaryPlyIsAnError) {
  TempDir dir;
  WriteMesh(dir.File("full.ply"), TestMesh());
  const std::string bytes = ReadBytes(dir.File("full.ply"));
  const size_t header_end = bytes.find("end_header\n") + 11;
  ASSERT_GT(bytes.size(), header_end + 100);
  // Cut in the vertex block, in the face block, and one byte short of the end.
  const size_t vertex_block = 162 * 3 * 4;
  for (const size_t keep : {header_end, header_end + vertex_block / 2, header_end + vertex_block,
                            header_end + vertex_block + 500, bytes.size() - 1}) {
    const std::string path = dir.File("cut" + std::to_string(keep) + ".ply");
    WriteText(path, bytes.substr(0, keep));
    SCOPED_TRACE("kept " + std::to_string(keep) + " of " + std::to_string(bytes.size()) + " bytes");
    ExpectReadError(path);
  }
}

TEST(MeshIo, TruncatedPlyHeaderIsAnError) {
  TempDir dir;
  WriteText(dir.File("header.ply"), "ply\nformat binary_little_endian 1.0\nelement vertex 10\n");
  ExpectReadError(dir.File("header.ply"));
}

TEST(MeshIo, GarbageContentIsAnError) {
  TempDir dir;
  std::mt19937 rng(11);
  std::string noise(4096, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  WriteText(dir.File("noise.ply"), noise);
  WriteText(dir.File("noise.obj"), noise);
  WriteText(dir.File("text.ply"), "this is not a mesh\n");
  WriteText(dir.File("text.obj"), "this is not a mesh\n");
  // A PLY header followed by noise: the reader must not index out of range.
  WriteText(dir.File("noisy-body.ply"),
            "ply\nformat binary_little_endian 1.0\nelement vertex 20\nproperty float x\n"
            "property float y\nproperty float z\nelement face 30\n"
            "property list uchar int vertex_indices\nend_header\n" +
                noise);
  // An OBJ face that refers to vertices that do not exist.
  WriteText(dir.File("bad-index.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  for (const char* name :
       {"noise.ply", "noise.obj", "text.ply", "text.obj", "noisy-body.ply", "bad-index.obj"}) {
    SCOPED_TRACE(name);
    ExpectReadError(dir.File(name));
  }
}

TEST(MeshIo, ObjWithPropertiesIsInvalidInputAndWritesNothing) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  VertexProperties properties;
  properties.AddFloat("H", std::vector<float>(mesh.n_vertices(), 1.0f));
  EXPECT_THROW(WriteMesh(dir.File("m.obj"), mesh, properties), InvalidInput);
  VertexProperties colors_only;
  colors_only.colors.assign(mesh.n_vertices(), {1, 2, 3});
  EXPECT_THROW(WriteMesh(dir.File("m.obj"), mesh, colors_only), InvalidInput);
  EXPECT_TRUE(FolderEntries(dir.path()).empty());
}

TEST(MeshIo, PropertyOfWrongSizeIsInvalidInputAndKeepsTheOldFile) {
  TempDir dir;
  const Mesh mesh = TestMesh();
  WriteMesh(dir.File("m.ply"), mesh);
  const std::string before = ReadBytes(dir.File("m.ply"));
  VertexProperties properties;
  properties.AddFloat("H", std::vector<float>(mesh.n_vertices() - 1, 1.0f));
  try {
    WriteMesh(dir.File("m.ply"), mesh, properties);
    FAIL() << "a property with #V - 1 values was written";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'H'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadBytes(dir.File("m.ply")), before);
  EXPECT_EQ(FolderEntries(dir.path()), std::set<std::string>{"m.ply"});
}

TEST(MeshIo, WriteIntoMissingFolderIsIoError) {
  TempDir dir;
  EXPECT_THROW(WriteMesh(dir.File("no/such/folder/m.ply"), TestMesh()), IoError);
  EXPECT_TRUE(FolderEntries(dir.path()).empty());
}

TEST(MeshIo, FailedRenameLeavesNoTemporaryFile) {
  TempDir dir;
  // The target is a non-empty folder: writing the temporary file succeeds, the rename fails.
  fs::create_directories(dir.File("m.ply/inside"));
  EXPECT_THROW(WriteMesh(dir.File("m.ply"), TestMesh()), IoError);
  EXPECT_EQ(FolderEntries(dir.path()), std::set<std::string>{"m.ply"});
  EXPECT_TRUE(fs::is_directory(dir.File("m.ply/inside")));
}

TEST(MeshIo, FailedWriterLeavesNoFileAndNoTemporaryFile) {
  TempDir dir;
  const std::string path = dir.File("m.ply");
  // Block the temporary name the writer will use with a folder so that OpenMesh cannot open it.
  // Temporary names count up within the process, so the next one is predictable from this one.
  const std::string probe = TemporaryPathFor(path);
  const std::string prefix = probe.substr(0, probe.rfind('-') + 1);
  const int counter = std::stoi(probe.substr(prefix.size()));
  const std::string next = prefix + std::to_string(counter + 1) + ".ply";
  fs::create_directory(next);
  EXPECT_THROW(WriteMesh(path, TestMesh()), IoError);
  EXPECT_FALSE(fs::exists(path));
  // Nothing of the writer's is left, and the folder in its way (not facecap's) is still there.
  EXPECT_EQ(FolderEntries(dir.path()), std::set<std::string>{fs::path(next).filename().string()});
}

// ---------------------------------------------------------------------------------------------
// headers that crashed every mesh reader (exit 139), looped forever
// or grew to gigabytes inside OpenMesh, and OBJ/PLY content that was dropped without a word.

// A small valid tetrahedron's header lines and body, to corrupt one piece at a time.
const std::string kTetraHeader =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
const std::string kTetraBody =
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The message of the facecap error reading `text` as a file named `name` gives (fails the test
// on a mesh, another exception type or a crash).
std::string ReadError(const TempDir& dir, const std::string& name, const std::string& text) {
  WriteText(dir.File(name), text);
  try {
    const Mesh mesh = ReadMesh(dir.File(name));
    ADD_FAILURE() << name << " was read as a mesh of " << mesh.n_vertices() << " vertices";
  } catch (const IoError& e) {
    return e.what();
  } catch (const InvalidInput& e) {
    return e.what();
  } catch (const TopologyError& e) {
    return e.what();
  }
  return "";
}

TEST(MeshIoHostile, TheValidTetrahedronReads) {
  TempDir dir;
  WriteText(dir.File("t.ply"), kTetraHeader + kTetraBody);
  EXPECT_EQ(ReadMesh(dir.File("t.ply")).n_faces(), 4u);
}

TEST(MeshIoHostile, CorruptPlyHeadersAreOneErrorNamingTheLine) {
  TempDir dir;
  const struct {
    const char* what;
    std::string text;
    const char* expected;
  } cases[] = {
      {"misspelt element", Replace(kTetraHeader, "element vertex", "elemenX vertex") + kTetraBody,
       "line 3: unknown keyword 'elemenX'"},
      {"property before element",
       Replace(kTetraHeader, "element vertex 4\n", "property float w\nelement vertex 4\n") +
           kTetraBody,
       "line 3: a property before any element"},
      {"NaN version", Replace(kTetraHeader, "ascii 1.0", "binary_little_endian NaN") + kTetraBody,
       "line 2: PLY version 'NaN'"},
      {"count abc", Replace(kTetraHeader, "vertex 4", "vertex abc") + kTetraBody,
       "line 3: element vertex has the count 'abc'"},
      {"empty count", Replace(kTetraHeader, "vertex 4", "vertex") + kTetraBody,
       "line 3: expected 'element NAME COUNT'"},
      {"count 2^32", Replace(kTetraHeader, "vertex 4", "vertex 4294967296") + kTetraBody,
       "element vertex has the count '4294967296'"},
      {"huge count", Replace(kTetraHeader, "vertex 4", "vertex 2000000000") + kTetraBody,
       "truncated PLY: the header announces 2000000000 vertex"},
      {"unknown type", Replace(kTetraHeader, "float x", "flaot x") + kTetraBody,
       "unknown type 'flaot'"},
      {"float list count", Replace(kTetraHeader, "list uchar int", "list float int") + kTetraBody,
       "list count type 'float'"},
      {"no end_header", Replace(kTetraHeader, "end_header\n", ""), "no end_header line"},
      {"no z", Replace(kTetraHeader, "property float z\n", "") + kTetraBody,
       "the vertices have no z coordinate"},
      {"format missing", Replace(kTetraHeader, "format ascii 1.0\n", "") + kTetraBody,
       "before the format line"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string message = ReadError(dir, "bad.ply", c.text);
    EXPECT_NE(message.find(c.expected), std::string::npos) << message;
    EXPECT_NE(message.find(dir.File("bad.ply")), std::string::npos) << message;
  }
}

TEST(MeshIoHostile, BinaryHeadersThatAnnounceMoreThanTheFileHolds) {
  TempDir dir;
  WriteMesh(dir.File("full.ply"), TestMesh());
  const std::string bytes = ReadBytes(dir.File("full.ply"));
  for (const char* count : {"1073741824", "2147483647"}) {
    SCOPED_TRACE(count);
    const std::string message =
        ReadError(dir, "big.ply", Replace(bytes, "element vertex 162", std::string("element vertex ") + count));
    EXPECT_NE(message.find("truncated PLY"), std::string::npos) << message;
  }
  // A face list of 255 corners in a file that ends there.
  const size_t body = bytes.find("end_header\n") + 11;
  std::string face_list = bytes.substr(0, body + 162 * 12);
  face_list.push_back(static_cast<char>(255));
  const std::string message = ReadError(dir, "list.ply", face_list);
  EXPECT_FALSE(message.empty());
}

TEST(MeshIoHostile, BadFacesAreRefusedNotDropped) {
  TempDir dir;
  const struct {
    const char* what;
    const char* face;
    const char* expected;
  } cases[] = {
      {"two corners", "2 0 1", "face 0 has 2 corners"},
      {"negative index", "3 0 -1 2", "face 0 uses vertex -1"},
      {"out of range", "3 0 1 4", "face 0 uses vertex 4, outside the 4 vertices"},
      {"INT_MAX", "3 0 1 2147483647", "face 0 uses vertex 2147483647"},
      {"repeated corner", "3 0 1 1", "face 0 uses vertex 1 twice"},
      {"a fraction", "3 0 1.5 2", "is not a int"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string message =
        ReadError(dir, "bad.ply", kTetraHeader + Replace(kTetraBody, "3 0 2 1", c.face));
    EXPECT_NE(message.find(c.expected), std::string::npos) << message;
  }
  // A vertex coordinate that is not a number, in ASCII and in binary.
  const std::string nan_message =
      ReadError(dir, "nan.ply", kTetraHeader + Replace(kTetraBody, "1 0 0", "1 nan 0"));
  EXPECT_NE(nan_message.find("vertex 1, property y: 'nan' is not a finite number"),
            std::string::npos)
      << nan_message;
  Mesh mesh = TestMesh();
  mesh.set_point(Mesh::VertexHandle(5), Eigen::Vector3d(1, std::nan(""), 2));
  WriteMesh(dir.File("nan-binary.ply"), mesh);
  const std::string binary_message =
      ReadError(dir, "nan-binary2.ply", ReadBytes(dir.File("nan-binary.ply")));
  EXPECT_NE(binary_message.find("vertex 5 has a non-finite coordinate"), std::string::npos)
      << binary_message;
}

TEST(MeshIoHostile, BadObjLinesAreRefusedWithTheirLineNumber) {
  TempDir dir;
  const std::string good = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  WriteText(dir.File("good.obj"), good);
  EXPECT_EQ(ReadMesh(dir.File("good.obj")).n_faces(), 4u);
  const struct {
    const char* what;
    std::string text;
    const char* expected;
  } cases[] = {
      {"nan vertex", Replace(good, "v 1 0 0", "v nan 0.0 0.0"), ":2: vertex 2 has the coordinate 'nan'"},
      {"inf vertex", Replace(good, "v 1 0 0", "v 1 inf 0"), ":2: vertex 2 has the coordinate 'inf'"},
      {"short vertex", Replace(good, "v 1 0 0", "v 1 0"), ":2: 'v' with 2 numbers"},
      // Found by fuzzing: OpenMesh reads six numbers as x y z r g b and converted 8 to a byte.
      {"colour above 1", Replace(good, "v 1 0 0", "v 1 0 0 0 8 1"), ":2: vertex 2 has the colour '8'"},
      {"homogeneous w", Replace(good, "v 1 0 0", "v 1 0 0 1"), ":2: 'v' with 4 numbers"},
      {"negative index", Replace(good, "f 1 3 2", "f -1 3 2"), ":5: the face corner '-1' uses a relative"},
      {"out of range", Replace(good, "f 1 3 2", "f 1 3 9"), ":5: face 0 uses vertex 9; the file has 4"},
      {"INT_MAX", Replace(good, "f 1 3 2", "f 1 3 2147483647"), "uses vertex 2147483647"},
      {"too large", Replace(good, "f 1 3 2", "f 1 3 99999999999"), "has the index 99999999999"},
      {"two corners", Replace(good, "f 1 3 2", "f 1 3"), ":5: a face with 2 corners"},
      {"zero index", Replace(good, "f 1 3 2", "f 0 3 2"), "indices start at 1"},
      {"repeated", Replace(good, "f 1 3 2", "f 1 3 3"), "uses a vertex twice"},
      {"garbage", Replace(good, "f 1 3 2", "f 1 x 2"), "is not made of whole numbers"},
      // Found by fuzzing: a lone sign threw std::invalid_argument out of the reader.
      {"lone sign", Replace(good, "f 1 3 2", "f + 3 2"), "is not made of whole numbers"},
      {"lone minus", Replace(good, "f 1 3 2", "f 1/- 3 2"), "is not made of whole numbers"},
      {"unknown statement", good + "bogus 1 2 3\n", ":9: unknown statement 'bogus'"},
      {"texture index", Replace(good, "f 1 3 2", "f 1/5 3 2"), "uses texture coordinate 5"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string message = ReadError(dir, "bad.obj", c.text);
    EXPECT_NE(message.find(c.expected), std::string::npos) << message;
  }
}

// Little-endian bytes of `value` as PLY type `type` (one of the names of core/ply.h).
std::string PlyBytes(const std::string& type, double value) {
  std::string out;
  auto put = [&out](const auto v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof(v));
  };
  if (type == "char" || type == "int8") put(static_cast<int8_t>(value));
  else if (type == "uchar" || type == "uint8") put(static_cast<uint8_t>(value));
  else if (type == "short" || type == "int16") put(static_cast<int16_t>(value));
  else if (type == "ushort" || type == "uint16") put(static_cast<uint16_t>(value));
  else if (type == "int" || type == "int32") put(static_cast<int32_t>(value));
  else if (type == "uint" || type == "uint32") put(static_cast<uint32_t>(value));
  else if (type == "float" || type == "float32") put(static_cast<float>(value));
  else put(value);
  return out;
}

// Found by fuzzing: OpenMesh 9.0 reads a binary PLY's coordinates, normals and texture
// coordinates only as float or double, its colours as anything but double. For another type it
// prints "unsupported conversion" and does not step over the value, so every later value came
// from the wrong bytes (z as int32: a face's list length of millions, gigabytes allocated). Every
// type of core/ply.h in every vertex property OpenMesh interprets, and in one it does not know, is
// either read exactly or refused with one InvalidInput naming the property.
TEST(MeshIoHostile, EveryPropertyTypeIsReadExactlyOrRefused) {
  TempDir dir;
  const std::vector<std::string> types = {"char",  "uchar",  "short",  "ushort",  "int",    "uint",
                                          "float", "double", "int8",   "uint8",   "int16",  "uint16",
                                          "int32", "uint32", "float32", "float64"};
  const std::set<std::string> geometric = {"z", "nx", "ny", "nz", "u", "v", "s", "t"};
  const std::set<std::string> colours = {"red", "green", "blue", "alpha", "diffuse_red"};
  std::vector<std::string> roles(geometric.begin(), geometric.end());
  roles.insert(roles.end(), colours.begin(), colours.end());
  roles.push_back("quality");  // not one of OpenMesh's: a custom property
  int read = 0, refused = 0;
  for (const std::string& role : roles) {
    for (const std::string& type : types) {
      SCOPED_TRACE(role + " as " + type);
      const bool is_float = type == "float" || type == "double" || type.rfind("float", 0) == 0;
      const bool is_double = type == "double" || type == "float64";
      const bool readable =
          geometric.count(role) ? is_float : colours.count(role) ? !is_double : true;
      // Three vertices (x, y float; `role` of `type`, value 1), one triangle (uchar, int).
      std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                           "property float x\nproperty float y\n";
      if (role != "z") header += "property float z\n";
      header += "property " + type + " " + role + "\n";
      header += "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
      std::string body;
      const double xy[3][2] = {{0, 0}, {2, 0}, {0, 3}};
      for (const auto& v : xy) {
        body += PlyBytes("float", v[0]) + PlyBytes("float", v[1]);
        if (role != "z") body += PlyBytes("float", 1.0);
        body += PlyBytes(type, 1.0);
      }
      body += PlyBytes("uchar", 3) + PlyBytes("int", 0) + PlyBytes("int", 1) + PlyBytes("int", 2);
      const std::string path = dir.File(role + "_" + type + ".ply");
      WriteText(path, header + body);
      if (readable) {
        const Mesh mesh = ReadMesh(path);
        ASSERT_EQ(mesh.n_vertices(), 3u);
        ASSERT_EQ(mesh.n_faces(), 1u);
        for (int i = 0; i < 3; ++i) {
          const auto p = mesh.point(Mesh::VertexHandle(i));
          EXPECT_EQ(p[0], xy[i][0]);
          EXPECT_EQ(p[1], xy[i][1]);
          EXPECT_EQ(p[2], 1.0);
        }
        ++read;
      } else {
        try {
          (void)ReadMesh(path);
          ADD_FAILURE() << "read";
        } catch (const InvalidInput& e) {
          EXPECT_NE(std::string(e.what()).find("vertex property " + role + " is"),
                    std::string::npos) << e.what();
        }
        ++refused;
      }
    }
  }
  EXPECT_EQ(read, 4 * 8 + 14 * 5 + 16);
  EXPECT_EQ(refused, 12 * 8 + 2 * 5);
}
}  // namespace
}  // namespace facecap
