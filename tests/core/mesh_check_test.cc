// Input checks: every bad mesh is a typed error whose message names the offending element, so a
// user can find it in the file; a good open mesh (faces have boundaries) passes.
#include "core/mesh_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using testing::TempDir;

// A unit square of two triangles: vertices 0 (0,0), 1 (1,0), 2 (1,1), 3 (0,1).
PositionsD SquarePositions() {
  PositionsD p(4, 3);
  p << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  return p;
}
Triangles SquareTriangles() {
  Triangles t(2, 3);
  t << 0, 1, 2, 0, 2, 3;
  return t;
}

// Runs CheckMesh and expects an exception of type E whose message contains every `parts`.
template <typename E>
void ExpectCheckError(const Mesh& mesh, std::initializer_list<std::string> parts) {
  try {
    CheckMesh(mesh, "test.ply");
    ADD_FAILURE() << "CheckMesh accepted the mesh";
  } catch (const E& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("test.ply: ", 0), 0u) << message;  // the name starts the message
    for (const auto& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
    }
  } catch (const Error& e) {
    ADD_FAILURE() << "wrong error type: " << e.what();
  }
}

TEST(MeshCheck, GoodSquarePasses) {
  EXPECT_NO_THROW(CheckMesh(MakeMesh(SquarePositions(), SquareTriangles()), "square"));
}

TEST(MeshCheck, GoodOpenMeshWithBoundaryPasses) {
  const Mesh mesh = MakeParaboloid(2.0, 1.0, 12, {0.4, 0.0, 3}).mesh;
  int boundary = 0;
  for (const auto vh : mesh.vertices()) boundary += mesh.is_boundary(vh);
  ASSERT_EQ(boundary, 4 * 11);  // the whole rim of a 12 x 12 grid: really an open mesh
  EXPECT_NO_THROW(CheckMesh(mesh, "paraboloid"));
}

TEST(MeshCheck, EmptyMeshIsInvalidInput) {
  ExpectCheckError<InvalidInput>(Mesh(), {"no vertices"});
}

TEST(MeshCheck, MeshWithoutFacesIsInvalidInput) {
  Mesh mesh;
  mesh.add_vertex(Eigen::Vector3d(0, 0, 0));
  ExpectCheckError<InvalidInput>(mesh, {"no faces"});
}

TEST(MeshCheck, NanCoordinateNamesTheVertex) {
  PositionsD p = SquarePositions();
  p(2, 1) = std::numeric_limits<double>::quiet_NaN();
  ExpectCheckError<InvalidInput>(MakeMesh(p, SquareTriangles()), {"vertex 2", "non-finite"});
}

TEST(MeshCheck, InfiniteCoordinateNamesTheVertex) {
  PositionsD p = SquarePositions();
  p(3, 2) = -std::numeric_limits<double>::infinity();
  ExpectCheckError<InvalidInput>(MakeMesh(p, SquareTriangles()), {"vertex 3", "non-finite"});
}

TEST(MeshCheck, CollinearFaceIsDegenerateAndNamed) {
  // Square plus a sliver on the right whose three vertices lie on the line x = 1.
  PositionsD p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1, 2, 0;
  Triangles t(3, 3);
  t << 0, 1, 2, 0, 2, 3, 1, 4, 2;
  ExpectCheckError<InvalidInput>(MakeMesh(p, t), {"face 2", "degenerate"});
}

TEST(MeshCheck, CoincidentVerticesMakeADegenerateFace) {
  PositionsD p = SquarePositions();
  p.row(3) = p.row(2);  // face 1 = (0, 2, 3) collapses to a segment
  ExpectCheckError<InvalidInput>(MakeMesh(p, SquareTriangles()), {"face 1", "degenerate"});
}

TEST(MeshCheck, TinyButRegularFacesAreNotDegenerate) {
  // The threshold is relative to the mean edge: a mesh in kilometres or micrometres passes.
  PositionsD p = SquarePositions() * 1e-6;
  EXPECT_NO_THROW(CheckMesh(MakeMesh(p, SquareTriangles()), "micro"));
  p = SquarePositions() * 1e6;
  EXPECT_NO_THROW(CheckMesh(MakeMesh(p, SquareTriangles()), "mega"));
}

TEST(MeshCheck, IsolatedVertexIsNamed) {
  PositionsD p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5;
  ExpectCheckError<InvalidInput>(MakeMesh(p, SquareTriangles()), {"vertex 4", "isolated"});
}

// Three triangles on the edge 0-1 (a "book" of three pages).
const char kBookObj[] =
    "v 0 0 0\nv 1 0 0\nv 0.5 1 0\nv 0.5 -1 0\nv 0.5 0 1\n"
    "f 1 2 3\nf 2 1 4\nf 1 2 5\n";

TEST(MeshCheck, NonManifoldEdgeFromObjIsTopologyError) {
  TempDir dir;
  {
    std::ofstream out(dir.File("book.obj"));
    out << kBookObj;
  }
  MeshReadOptions no_check;
  no_check.check = false;
  const Mesh mesh = ReadMesh(dir.File("book.obj"), no_check);
  // The reader keeps the third page by re-creating it from copies of its vertices and marks it;
  // the check names that face of the file (not the original vertex the copy left unused).
  ASSERT_EQ(mesh.n_faces(), 3u);
  ASSERT_GT(mesh.n_vertices(), 5u);
  ExpectCheckError<TopologyError>(mesh, {"face 2", "non-manifold edge"});
  // Through ReadMesh with its checks, the same error names the file.
  try {
    ReadMesh(dir.File("book.obj"));
    FAIL() << "the book was accepted";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.File("book.obj")), std::string::npos) << e.what();
  }
}

TEST(MeshCheck, NonManifoldEdgeFromPlyIsTopologyError) {
  TempDir dir;
  {
    std::ofstream out(dir.File("book.ply"));
    out << "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
           "property float z\nelement face 3\nproperty list uchar int vertex_indices\n"
           "end_header\n0 0 0\n1 0 0\n0.5 1 0\n0.5 -1 0\n0.5 0 1\n"
           "3 0 1 2\n3 1 0 3\n3 0 1 4\n";
  }
  MeshReadOptions no_check;
  no_check.check = false;
  ExpectCheckError<TopologyError>(ReadMesh(dir.File("book.ply"), no_check),
                                  {"face 2", "non-manifold edge"});
  EXPECT_THROW(ReadMesh(dir.File("book.ply")), TopologyError);
}

TEST(MeshCheck, NonManifoldEdgeIsRefusedByMakeMesh) {
  PositionsD p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
  Triangles t(3, 3);
  t << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  try {
    MakeMesh(p, t);
    FAIL() << "MakeMesh built a non-manifold edge";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 2"), std::string::npos) << e.what();
  }
}

TEST(MeshCheck, BowtieVertexIsTopologyError) {
  // Two fans that meet only at vertex 2.
  PositionsD p(5, 3);
  p << -1, -1, 0, -1, 1, 0, 0, 0, 0, 1, -1, 0, 1, 1, 0;
  Triangles t(2, 3);
  t << 0, 2, 1, 2, 3, 4;
  ExpectCheckError<TopologyError>(MakeMesh(p, t), {"vertex 2", "non-manifold"});
}

TEST(MeshCheck, BowtieFromFileIsTopologyError) {
  TempDir dir;
  {
    std::ofstream out(dir.File("bowtie.obj"));
    out << "v -1 -1 0\nv -1 1 0\nv 0 0 0\nv 1 -1 0\nv 1 1 0\nf 1 3 2\nf 3 4 5\n";
  }
  try {
    ReadMesh(dir.File("bowtie.obj"));
    FAIL() << "the bowtie was accepted";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("vertex 2"), std::string::npos) << e.what();
  }
}

TEST(MeshCheck, CheckFinitePositionsNamesThePoint) {
  const float good[6] = {0, 1, 2, 3, 4, 5};
  EXPECT_NO_THROW(CheckFinitePositions(good, 2, "frame 0"));
  const float bad[9] = {0, 1, 2, 3, 4, 5, 6, std::numeric_limits<float>::infinity(), 8};
  try {
    CheckFinitePositions(bad, 3, "frame 4");
    FAIL() << "an infinite coordinate passed";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("frame 4: point 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace facecap
