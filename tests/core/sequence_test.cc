// Mesh sequences and PC2 point caches: exact round trips, typed errors for broken caches and
// mismatched frames (naming the file and the face), frame ranges.
#include "core/sequence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/mesh_io.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// A flat n x m grid, quads split along one diagonal: quad q = (i, j) gives faces 2q and 2q + 1.
Mesh Grid(int n, int m) {
  PositionsD p(n * m, 3);
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) p.row(j * n + i) << i, j, 0.1 * i * j;
  }
  Triangles t(2 * (n - 1) * (m - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < m; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
      t.row(f++) << a, b, c;
      t.row(f++) << a, c, d;
    }
  }
  return MakeMesh(p, t);
}

// Frame k of a test animation: every vertex moves by a different, frame-dependent offset.
PositionsF AnimatedFrame(const Mesh& mesh, int k) {
  PositionsF p = MeshPositions(mesh).cast<float>();
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    p.row(v) += Eigen::RowVector3f(0.01f * k * v, -0.5f * k, std::sin(0.3f * k + v));
  }
  return p;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

PointCache TestCache() {
  PointCache cache;
  cache.num_points = 5;
  cache.num_samples = 3;
  cache.start_frame = 2.5f;
  cache.sample_rate = 24.0f;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uniform(-100.0f, 100.0f);
  for (int i = 0; i < 5 * 3 * 3; ++i) cache.xyz.push_back(uniform(rng));
  return cache;
}

TEST(Pc2, RoundTripIsExact) {
  TempDir dir;
  const PointCache cache = TestCache();
  WritePc2(dir.File("c.pc2"), cache);
  const PointCache read = ReadPc2(dir.File("c.pc2"));
  EXPECT_EQ(read.num_points, 5);
  EXPECT_EQ(read.num_samples, 3);
  EXPECT_EQ(read.start_frame, 2.5f);
  EXPECT_EQ(read.sample_rate, 24.0f);
  EXPECT_EQ(read.xyz, cache.xyz);  // bit-exact float32
}

TEST(Pc2, FileLayoutIsTheStandardOne) {
  // What Blender's Mesh Cache modifier and 3ds Max expect, byte for byte.
  TempDir dir;
  const PointCache cache = TestCache();
  WritePc2(dir.File("c.pc2"), cache);
  const std::string bytes = ReadBytes(dir.File("c.pc2"));
  ASSERT_EQ(bytes.size(), 32u + 5 * 3 * 3 * 4);
  EXPECT_EQ(std::memcmp(bytes.data(), "POINTCACHE2\0", 12), 0);
  int32_t version, points, samples;
  float start, rate, first;
  std::memcpy(&version, bytes.data() + 12, 4);
  std::memcpy(&points, bytes.data() + 16, 4);
  std::memcpy(&start, bytes.data() + 20, 4);
  std::memcpy(&rate, bytes.data() + 24, 4);
  std::memcpy(&samples, bytes.data() + 28, 4);
  std::memcpy(&first, bytes.data() + 32, 4);
  EXPECT_EQ(version, 1);
  EXPECT_EQ(points, 5);
  EXPECT_EQ(start, 2.5f);
  EXPECT_EQ(rate, 24.0f);
  EXPECT_EQ(samples, 3);
  EXPECT_EQ(first, cache.xyz[0]);
}

TEST(Pc2, MissingFileIsIoError) {
  TempDir dir;
  EXPECT_THROW(ReadPc2(dir.File("none.pc2")), IoError);
}

TEST(Pc2, TruncatedFilesAreIoErrors) {
  TempDir dir;
  WritePc2(dir.File("c.pc2"), TestCache());
  const std::string bytes = ReadBytes(dir.File("c.pc2"));
  for (const size_t keep : {size_t{0}, size_t{10}, size_t{31}, size_t{32}, bytes.size() - 1}) {
    WriteBytes(dir.File("cut.pc2"), bytes.substr(0, keep));
    EXPECT_THROW(ReadPc2(dir.File("cut.pc2")), IoError) << "kept " << keep << " bytes";
  }
}

TEST(Pc2, WrongMagicIsInvalidInput) {
  TempDir dir;
  WritePc2(dir.File("c.pc2"), TestCache());
  std::string bytes = ReadBytes(dir.File("c.pc2"));
  bytes[0] = 'Q';
  WriteBytes(dir.File("magic.pc2"), bytes);
  EXPECT_THROW(ReadPc2(dir.File("magic.pc2")), InvalidInput);
}

TEST(Pc2, WrongVersionAndEmptyHeaderAreInvalidInput) {
  TempDir dir;
  WritePc2(dir.File("c.pc2"), TestCache());
  const std::string bytes = ReadBytes(dir.File("c.pc2"));
  std::string version2 = bytes;
  const int32_t two = 2;
  std::memcpy(version2.data() + 12, &two, 4);
  WriteBytes(dir.File("v2.pc2"), version2);
  EXPECT_THROW(ReadPc2(dir.File("v2.pc2")), InvalidInput);
  std::string no_points = bytes;
  const int32_t minus = -5;
  std::memcpy(no_points.data() + 16, &minus, 4);
  WriteBytes(dir.File("neg.pc2"), no_points);
  EXPECT_THROW(ReadPc2(dir.File("neg.pc2")), InvalidInput);
}

TEST(Pc2, NanNamesSampleAndPoint) {
  TempDir dir;
  PointCache cache = TestCache();
  cache.xyz[(1 * 5 + 3) * 3 + 2] = std::numeric_limits<float>::quiet_NaN();  // sample 1, point 3
  WritePc2(dir.File("nan.pc2"), cache);
  try {
    ReadPc2(dir.File("nan.pc2"));
    FAIL() << "a NaN was read";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("sample 1, point 3"), std::string::npos) << e.what();
  }
}

TEST(Pc2, WriteWithMismatchedDataIsInvalidInput) {
  TempDir dir;
  PointCache cache = TestCache();
  cache.xyz.pop_back();
  EXPECT_THROW(WritePc2(dir.File("bad.pc2"), cache), InvalidInput);
  EXPECT_FALSE(fs::exists(dir.File("bad.pc2")));
}

// Writes frames 0..n-1 of the test animation of `mesh` as dir/prefix_NNN.ply.
void WriteFrames(const TempDir& dir, const Mesh& mesh, int n, const std::string& prefix) {
  for (int k = n - 1; k >= 0; --k) {  // written out of order: loading must sort by name
    Mesh frame = mesh;
    SetMeshPositions(frame, AnimatedFrame(mesh, k));
    char name[64];
    std::snprintf(name, sizeof(name), "%s_%03d.ply", prefix.c_str(), k);
    WriteMesh(dir.File(name), frame);
  }
}

void ExpectFrame(const MeshSequence& sequence, int f, const PositionsF& expected) {
  const PositionsF actual = sequence.Frame(f);
  ASSERT_EQ(actual.rows(), expected.rows());
  EXPECT_TRUE(actual == expected) << "frame " << f;  // float32 through binary PLY: exact
}

TEST(LoadSequence, FromAFolder) {
  TempDir dir;
  const Mesh mesh = Grid(5, 4);
  WriteFrames(dir, mesh, 4, "f");
  std::ofstream(dir.File("notes.txt")) << "not a mesh\n";  // ignored: not .ply/.obj
  const MeshSequence sequence = LoadSequence(dir.path());
  ASSERT_EQ(sequence.num_frames(), 4);
  ASSERT_EQ(sequence.num_vertices(), 20);
  for (int f = 0; f < 4; ++f) ExpectFrame(sequence, f, AnimatedFrame(mesh, f));
  EXPECT_TRUE(MeshTriangles(sequence.topology()) == MeshTriangles(mesh));
  // FrameMesh gives the topology with that frame's positions.
  EXPECT_TRUE(MeshPositions(sequence.FrameMesh(2)).cast<float>() == AnimatedFrame(mesh, 2));
}

TEST(LoadSequence, FromAGlob) {
  TempDir dir;
  const Mesh mesh = Grid(5, 4);
  WriteFrames(dir, mesh, 3, "f");
  WriteMesh(dir.File("other_000.ply"), Grid(3, 3));  // not matched by the pattern
  const MeshSequence sequence = LoadSequence(dir.File("f_*.ply"));
  ASSERT_EQ(sequence.num_frames(), 3);
  for (int f = 0; f < 3; ++f) ExpectFrame(sequence, f, AnimatedFrame(mesh, f));
  EXPECT_EQ(ExpandMeshFiles(dir.File("f_*.ply")),
            (std::vector<std::string>{dir.File("f_000.ply"), dir.File("f_001.ply"),
                                      dir.File("f_002.ply")}));
  EXPECT_THROW(LoadSequence(dir.File("g_*.ply")), IoError);  // nothing matches
}

TEST(LoadSequence, FromASingleFile) {
  TempDir dir;
  const Mesh mesh = Grid(4, 4);
  WriteMesh(dir.File("m.ply"), mesh);
  const MeshSequence sequence = LoadSequence(dir.File("m.ply"));
  EXPECT_EQ(sequence.num_frames(), 1);
  ExpectFrame(sequence, 0, MeshPositions(mesh).cast<float>());
  EXPECT_THROW(LoadSequence(dir.File("none.ply")), IoError);
}

TEST(LoadSequence, FromTopologyAndPc2) {
  TempDir dir;
  const Mesh mesh = Grid(5, 4);
  WriteMesh(dir.File("topology.ply"), mesh);
  MeshSequence written(mesh);
  written.Clear();
  for (int k = 0; k < 6; ++k) written.AddFrame(AnimatedFrame(mesh, k));
  written.set_sample_rate(60.0f);
  WriteSequencePc2(dir.File("frames.pc2"), written);

  const MeshSequence sequence = LoadSequence(dir.File("topology.ply"), dir.File("frames.pc2"));
  ASSERT_EQ(sequence.num_frames(), 6);
  EXPECT_EQ(sequence.sample_rate(), 60.0f);
  for (int f = 0; f < 6; ++f) ExpectFrame(sequence, f, AnimatedFrame(mesh, f));

  // With a frame range: frames 2, 3, 4.
  const MeshSequence part =
      LoadSequence(dir.File("topology.ply"), dir.File("frames.pc2"), FrameRange::Parse("2:5"));
  ASSERT_EQ(part.num_frames(), 3);
  for (int f = 0; f < 3; ++f) ExpectFrame(part, f, AnimatedFrame(mesh, f + 2));
}

TEST(LoadSequence, Pc2WithOtherPointCountIsInvalidInput) {
  TempDir dir;
  WriteMesh(dir.File("topology.ply"), Grid(5, 4));
  WriteSequencePc2(dir.File("frames.pc2"), MeshSequence(Grid(4, 4)));
  EXPECT_THROW(LoadSequence(dir.File("topology.ply"), dir.File("frames.pc2")), InvalidInput);
}

TEST(LoadSequence, DifferentConnectivityNamesFileAndFirstFace) {
  TempDir dir;
  const Mesh mesh = Grid(5, 4);
  WriteFrames(dir, mesh, 3, "f");
  // Frame 2: quad 3 (faces 6 and 7) split along the other diagonal.
  Triangles t = MeshTriangles(mesh);
  const int a = t(6, 0), b = t(6, 1), c = t(6, 2), d = t(7, 2);
  t.row(6) << a, b, d;
  t.row(7) << b, c, d;
  WriteMesh(dir.File("f_002.ply"), MakeMesh(MeshPositions(mesh), t));
  try {
    LoadSequence(dir.path());
    FAIL() << "frames with different connectivity were accepted";
  } catch (const TopologyError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(dir.File("f_002.ply")), std::string::npos) << message;
    EXPECT_NE(message.find("face 6 "), std::string::npos) << message;
  }
}

TEST(LoadSequence, DifferentVertexCountIsTopologyError) {
  TempDir dir;
  WriteFrames(dir, Grid(5, 4), 2, "f");
  WriteMesh(dir.File("f_002.ply"), Grid(5, 5));
  try {
    LoadSequence(dir.path());
    FAIL() << "a frame with more vertices was accepted";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.File("f_002.ply")), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("25 vertices"), std::string::npos) << e.what();
  }
}

TEST(LoadSequence, FewerFacesIsTopologyError) {
  TempDir dir;
  const Mesh mesh = Grid(5, 4);
  WriteFrames(dir, mesh, 2, "f");
  // Same vertices, the last quad left open (its last vertex still used by the quad before).
  Triangles t = MeshTriangles(mesh);
  const Triangles fewer = t.topRows(t.rows() - 1);
  WriteMesh(dir.File("f_002.ply"), MakeMesh(MeshPositions(mesh), fewer));
  EXPECT_THROW(LoadSequence(dir.path()), TopologyError);
}

TEST(FrameRange, ParsesTheThreeForms) {
  FrameRange r = FrameRange::Parse("2:5");
  EXPECT_EQ(r.begin, 2);
  EXPECT_EQ(r.end, 5);
  r = FrameRange::Parse("3:");
  EXPECT_EQ(r.begin, 3);
  EXPECT_EQ(r.end, -1);
  r = FrameRange::Parse(":4");
  EXPECT_EQ(r.begin, 0);
  EXPECT_EQ(r.end, 4);
  r = FrameRange::Parse(":");
  EXPECT_EQ(r.begin, 0);
  EXPECT_EQ(r.end, -1);
}

TEST(FrameRange, RejectsBadText) {
  for (const char* text :
       {"", "5", "a:b", "2:x", "1.5:3", "-1:4", "2:-3", "5:2", "3:3", "1:2:3", "2 :5x"}) {
    try {
      FrameRange::Parse(text);
      ADD_FAILURE() << "'" << text << "' was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + text + "'"), std::string::npos)
          << e.what();
    }
  }
}

MeshSequence SixFrames(const Mesh& mesh) {
  MeshSequence sequence(mesh);
  sequence.Clear();
  for (int k = 0; k < 6; ++k) sequence.AddFrame(AnimatedFrame(mesh, k));
  return sequence;
}

TEST(MeshSequence, RestrictKeepsTheRange) {
  const Mesh mesh = Grid(4, 3);
  MeshSequence sequence = SixFrames(mesh);
  sequence.Restrict(FrameRange::Parse("2:5"));
  ASSERT_EQ(sequence.num_frames(), 3);
  for (int f = 0; f < 3; ++f) ExpectFrame(sequence, f, AnimatedFrame(mesh, f + 2));

  MeshSequence tail = SixFrames(mesh);
  tail.Restrict(FrameRange::Parse("4:"));
  ASSERT_EQ(tail.num_frames(), 2);
  ExpectFrame(tail, 1, AnimatedFrame(mesh, 5));

  MeshSequence head = SixFrames(mesh);
  head.Restrict(FrameRange::Parse(":1"));
  ASSERT_EQ(head.num_frames(), 1);
  ExpectFrame(head, 0, AnimatedFrame(mesh, 0));
}

TEST(MeshSequence, RestrictOutsideIsInvalidInputAndKeepsTheSequence) {
  const Mesh mesh = Grid(4, 3);
  MeshSequence sequence = SixFrames(mesh);
  EXPECT_THROW(sequence.Restrict(FrameRange::Parse("6:")), InvalidInput);
  EXPECT_THROW(sequence.Restrict(FrameRange::Parse("2:7")), InvalidInput);
  EXPECT_EQ(sequence.num_frames(), 6);
  ExpectFrame(sequence, 5, AnimatedFrame(mesh, 5));
}

TEST(MeshSequence, AddFrameChecksRowsAndFiniteness) {
  const Mesh mesh = Grid(4, 3);
  MeshSequence sequence(mesh);
  EXPECT_EQ(sequence.num_frames(), 1);
  EXPECT_THROW(sequence.AddFrame(PositionsF::Zero(11, 3)), InvalidInput);
  PositionsF bad = AnimatedFrame(mesh, 1);
  bad(7, 1) = std::numeric_limits<float>::infinity();
  try {
    sequence.AddFrame(bad);
    FAIL() << "an infinite coordinate was added";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1: point 7"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sequence.num_frames(), 1);
  EXPECT_THROW(sequence.Frame(1), InvalidInput);
  EXPECT_THROW(sequence.Frame(-1), InvalidInput);
}

}  // namespace
}  // namespace facecap
