// The canonical face (MediaPipe's canonical face mesh read from the npm package) and its
// refinement: the mesh's known facts (468 vertices, one boundary, mouth closed by 18 triangles
// and each eye by 14 on the lid contour, inner eye corners 133 and 362), facecap's frame and
// winding, millimetres, and the refinement's count, landmark map, relief and determinism.
#include "synth/canonical_face.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

// Sets an environment variable for the lifetime of the object, then restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_, old_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

int CountBoundaryLoops(const Mesh& mesh) {
  std::vector<char> seen(mesh.n_halfedges(), 0);
  int loops = 0;
  for (const auto heh : mesh.halfedges()) {
    if (!mesh.is_boundary(heh) || seen[heh.idx()]) continue;
    ++loops;
    for (auto h = heh; !seen[h.idx()]; h = mesh.next_halfedge_handle(h)) seen[h.idx()] = 1;
  }
  return loops;
}

// Triangles whose three vertices all lie in `contour`.
int CountTrianglesOn(const Mesh& mesh, const std::set<int>& contour) {
  int count = 0;
  const Triangles triangles = MeshTriangles(mesh);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    count += contour.count(triangles(f, 0)) && contour.count(triangles(f, 1)) &&
             contour.count(triangles(f, 2));
  }
  return count;
}

double ShareOfNormalsFacingViewer(const Mesh& mesh) {
  const PositionsD normals = VertexNormals(MeshTriangles(mesh), MeshPositions(mesh));
  return (normals.col(2).array() > 0).cast<double>().mean();
}

Eigen::Vector3d Point(const Mesh& mesh, int v) { return mesh.point(Mesh::VertexHandle(v)); }

// Loads the canonical face once for the whole suite, and refines it to ~50k vertices on first
// use (ctest runs every test in its own process).
class CanonicalFaceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      canonical_ = std::make_unique<CanonicalFace>(LoadCanonicalFace());
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    canonical_.reset();
    refined_.reset();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static const RefinedFace& Refined() {
    if (!refined_) refined_ = std::make_unique<RefinedFace>(RefineFace(*canonical_, 50000, kSeed));
    return *refined_;
  }

  static constexpr uint32_t kSeed = 7;
  static std::unique_ptr<CanonicalFace> canonical_;
  static std::unique_ptr<RefinedFace> refined_;
  static std::string error_;
};

std::unique_ptr<CanonicalFace> CanonicalFaceTest::canonical_;
std::unique_ptr<RefinedFace> CanonicalFaceTest::refined_;
std::string CanonicalFaceTest::error_;

TEST_F(CanonicalFaceTest, HasTheCanonicalCounts) {
  const Mesh& mesh = canonical_->mesh;
  EXPECT_EQ(mesh.n_vertices(), 468u);
  EXPECT_EQ(mesh.n_faces(), 898u);
  ASSERT_EQ(canonical_->uv.rows(), 468);
  EXPECT_GE(canonical_->uv.minCoeff(), 0.0f);
  EXPECT_LE(canonical_->uv.maxCoeff(), 1.0f);
  // u grows towards the face's left, v downwards (the chin is below the forehead).
  EXPECT_GT(canonical_->uv(kCanonicalEndocanthionLeft, 0),
            canonical_->uv(kCanonicalEndocanthionRight, 0));
  EXPECT_GT(canonical_->uv(152, 1), canonical_->uv(10, 1));
}

TEST_F(CanonicalFaceTest, HasOneBoundaryAndNoIsolatedVertex) {
  const Mesh& mesh = canonical_->mesh;
  EXPECT_EQ(CountBoundaryLoops(mesh), 1);
  int boundary_edges = 0;
  for (const auto eh : mesh.edges()) boundary_edges += mesh.is_boundary(eh);
  EXPECT_EQ(boundary_edges, 36);
  for (const auto vh : mesh.vertices()) EXPECT_FALSE(mesh.is_isolated(vh)) << vh.idx();
}

TEST_F(CanonicalFaceTest, MouthAndEyesAreSpannedOnTheirContours) {
  const Mesh& mesh = canonical_->mesh;
  const std::set<int> inner_lips = {78,  191, 80, 81,  82, 13, 312, 311, 310, 415,
                                    308, 95,  88, 178, 87, 14, 317, 402, 318, 324};
  EXPECT_EQ(CountTrianglesOn(mesh, inner_lips), 18);
  // The lid contours around 133 (the face's right eye, at -x) and its mirror image around 362.
  const std::set<int> right_eye = {246, 161, 160, 159, 158, 157, 173, 33,
                                   7,   163, 144, 145, 153, 154, 155, 133};
  const std::set<int> left_eye = {466, 388, 387, 386, 385, 384, 398, 263,
                                  249, 390, 373, 374, 380, 381, 382, 362};
  EXPECT_EQ(CountTrianglesOn(mesh, right_eye), 14);
  EXPECT_EQ(CountTrianglesOn(mesh, left_eye), 14);
  const double lip_gap_mm =
      (Point(mesh, kCanonicalUpperLipInner) - Point(mesh, kCanonicalLowerLipInner)).norm();
  EXPECT_NEAR(lip_gap_mm, 5.8, 0.1);
}

TEST_F(CanonicalFaceTest, IsInTheFaceFrameInMillimetres) {
  const Mesh& mesh = canonical_->mesh;
  const Eigen::Vector3d left = Point(mesh, kCanonicalEndocanthionLeft);
  const Eigen::Vector3d right = Point(mesh, kCanonicalEndocanthionRight);
  const double intercanthal_mm = (left - right).norm();
  EXPECT_GT(intercanthal_mm, 28.0);
  EXPECT_LT(intercanthal_mm, 40.0);
  // Origin between the inner eye corners, +x to the face's left, +y up, +z out of the face.
  EXPECT_LT((0.5 * (left + right)).norm(), 1e-9);
  EXPECT_GT(left.x(), 10.0);
  EXPECT_NEAR(left.y(), right.y(), 1e-9);
  const PositionsD positions = MeshPositions(mesh);
  Eigen::Index nose_tip;
  positions.col(2).maxCoeff(&nose_tip);
  EXPECT_EQ(nose_tip, kCanonicalPronasale);
  EXPECT_GT(Point(mesh, 10).y(), 40.0);     // forehead, above the eyes
  EXPECT_LT(Point(mesh, 152).y(), -100.0);  // chin
  // A face is 14 to 16 cm wide.
  const double width_mm = positions.col(0).maxCoeff() - positions.col(0).minCoeff();
  EXPECT_GT(width_mm, 130.0);
  EXPECT_LT(width_mm, 170.0);
}

TEST_F(CanonicalFaceTest, NormalsPointOutOfTheFace) {
  EXPECT_GT(ShareOfNormalsFacingViewer(canonical_->mesh), 0.95);
  // The nose tip's normal points at the viewer.
  const PositionsD normals =
      VertexNormals(MeshTriangles(canonical_->mesh), MeshPositions(canonical_->mesh));
  EXPECT_GT(normals(kCanonicalPronasale, 2), 0.8);
}

TEST_F(CanonicalFaceTest, StepCountsAreExactAndLandNearTheTarget) {
  const Mesh& mesh = canonical_->mesh;
  EXPECT_EQ(RefinedVertexCount(mesh, 0, 0), 468);
  const RefinementSteps steps = ChooseRefinementSteps(mesh, 50000);
  EXPECT_EQ(steps.vertices, Refined().steps.vertices);
  EXPECT_EQ(static_cast<int64_t>(Refined().mesh.n_vertices()), steps.vertices);
  EXPECT_NEAR(static_cast<double>(steps.vertices) / 50000, 1.0, 0.05);
  // 1.5 M: the nearest reachable count (not refined here: 7 s).
  const RefinementSteps fine = ChooseRefinementSteps(mesh, 1500000);
  EXPECT_NEAR(static_cast<double>(fine.vertices) / 1500000, 1.0, 0.15);
  EXPECT_EQ(RefinedVertexCount(mesh, fine.loop, fine.sqrt3), fine.vertices);
  // Every combination's prediction is exact (small ones, refined for real).
  const std::vector<std::pair<int, int>> combinations = {{1, 0}, {0, 1}, {0, 2}, {1, 1}, {2, 1}};
  for (const auto& [loop, sqrt3] : combinations) {
    const int target = static_cast<int>(RefinedVertexCount(mesh, loop, sqrt3));
    const RefinementSteps chosen = ChooseRefinementSteps(mesh, target);
    ASSERT_EQ(chosen.vertices, target);
    const RefinedFace small = RefineFace(*canonical_, target, 1, 0.0, 0.0);
    EXPECT_EQ(static_cast<int>(small.mesh.n_vertices()), target)
        << loop << " Loop + " << sqrt3 << " sqrt(3) steps";
  }
}

TEST_F(CanonicalFaceTest, RefinedMeshKeepsOneBoundaryAndFacesTheViewer) {
  const Mesh& mesh = Refined().mesh;
  EXPECT_EQ(CountBoundaryLoops(mesh), 1);
  for (const auto vh : mesh.vertices()) ASSERT_FALSE(mesh.is_isolated(vh)) << vh.idx();
  EXPECT_GT(ShareOfNormalsFacingViewer(mesh), 0.95);
  ASSERT_EQ(Refined().uv.rows(), static_cast<Eigen::Index>(mesh.n_vertices()));
  EXPECT_GE(Refined().uv.minCoeff(), 0.0f);
  EXPECT_LE(Refined().uv.maxCoeff(), 1.0f);
}

TEST_F(CanonicalFaceTest, RefinementKeepsTheLandmarksInPlace) {
  ASSERT_EQ(Refined().canonical_to_refined.size(), 468u);
  std::set<int> distinct(Refined().canonical_to_refined.begin(),
                         Refined().canonical_to_refined.end());
  EXPECT_EQ(distinct.size(), 468u);
  EXPECT_GE(*distinct.begin(), 0);
  EXPECT_LT(*distinct.rbegin(), static_cast<int>(Refined().mesh.n_vertices()));
  for (const int v : {kCanonicalEndocanthionLeft, kCanonicalEndocanthionRight}) {
    const Eigen::Vector3d canonical = Point(canonical_->mesh, v);
    const Eigen::Vector3d refined = Point(Refined().mesh, Refined().canonical_to_refined[v]);
    EXPECT_LT((refined - canonical).norm(), 0.5) << "canonical vertex " << v;
  }
  // Smoothing moves the canonical vertices a little, never by centimetres.
  double sum = 0.0;
  for (int v = 0; v < kCanonicalVertexCount; ++v) {
    const double moved =
        (Point(Refined().mesh, Refined().canonical_to_refined[v]) - Point(canonical_->mesh, v))
            .norm();
    EXPECT_LT(moved, 5.0) << "canonical vertex " << v;
    sum += moved;
  }
  EXPECT_LT(sum / kCanonicalVertexCount, 1.5);
}

TEST_F(CanonicalFaceTest, ReliefIsInRangeAlongTheNormalAndSmooth) {
  const RefinedFace smooth = RefineFace(*canonical_, 50000, kSeed, 0.0, 0.0);
  EXPECT_EQ(smooth.relief_mm.cwiseAbs().maxCoeff(), 0.0);
  ASSERT_EQ(smooth.mesh.n_vertices(), Refined().mesh.n_vertices());
  const PositionsD base = MeshPositions(smooth.mesh);
  const PositionsD relieved = MeshPositions(Refined().mesh);
  const PositionsD normals = VertexNormals(MeshTriangles(smooth.mesh), base);
  const Eigen::VectorXd& relief = Refined().relief_mm;
  ASSERT_EQ(relief.size(), base.rows());
  for (Eigen::Index v = 0; v < base.rows(); ++v) {
    const Eigen::RowVector3d expected = base.row(v) + relief[v] * normals.row(v);
    ASSERT_LT((relieved.row(v) - expected).norm(), 1e-9) << "vertex " << v;
  }
  const double peak = relief.cwiseAbs().maxCoeff();
  EXPECT_GE(peak, 0.05);
  EXPECT_LE(peak, 0.2 + 1e-12);
  const double rms = std::sqrt(relief.squaredNorm() / relief.size());
  EXPECT_GT(rms, 0.01);
  EXPECT_LT(rms, peak);
  // Band-limited: neighbours differ much less than independent noise would (sqrt(2) x RMS).
  double edge_sum = 0.0;
  for (const auto eh : smooth.mesh.edges()) {
    const auto heh = smooth.mesh.halfedge_handle(eh, 0);
    const double d = relief[smooth.mesh.to_vertex_handle(heh).idx()] -
                     relief[smooth.mesh.from_vertex_handle(heh).idx()];
    edge_sum += d * d;
  }
  const double edge_rms = std::sqrt(edge_sum / smooth.mesh.n_edges());
  EXPECT_LT(edge_rms, 0.6 * std::sqrt(2.0) * rms);
  // Other bounds are honoured too.
  const RefinedFace strong = RefineFace(*canonical_, 3000, kSeed, 0.3, 0.5);
  EXPECT_GE(strong.relief_mm.cwiseAbs().maxCoeff(), 0.3);
  EXPECT_LE(strong.relief_mm.cwiseAbs().maxCoeff(), 0.5 + 1e-12);
}

TEST_F(CanonicalFaceTest, SameSeedGivesTheIdenticalMesh) {
  const RefinedFace again = RefineFace(*canonical_, 50000, kSeed);
  ASSERT_EQ(again.mesh.n_vertices(), Refined().mesh.n_vertices());
  EXPECT_TRUE(MeshPositions(again.mesh) == MeshPositions(Refined().mesh));
  EXPECT_TRUE(MeshTriangles(again.mesh) == MeshTriangles(Refined().mesh));
  EXPECT_EQ(again.canonical_to_refined, Refined().canonical_to_refined);
  const RefinedFace other = RefineFace(*canonical_, 50000, kSeed + 1);
  EXPECT_GT((MeshPositions(other.mesh) - MeshPositions(Refined().mesh)).cwiseAbs().maxCoeff(),
            0.01);
}

TEST_F(CanonicalFaceTest, RejectsBadArguments) {
  EXPECT_THROW(RefineFace(*canonical_, 100, 1), InvalidInput);
  EXPECT_THROW(RefineFace(*canonical_, 50000000, 1), InvalidInput);
  EXPECT_THROW(RefineFace(*canonical_, 50000, 1, 0.3, 0.2), InvalidInput);
  EXPECT_THROW(RefineFace(*canonical_, 50000, 1, -0.1, 0.2), InvalidInput);
  EXPECT_THROW(RefineFace(*canonical_, 50000, 1, 0.0, std::nan("")), InvalidInput);
  EXPECT_THROW(RefineFace(CanonicalFace{}, 50000, 1), InvalidInput);
}

TEST(CanonicalFacePackage, MissingPackageNamesTheSetUpScript) {
  testing::TempDir empty;
  ScopedEnv env("FACECAP_NPM_DIR", empty.path());
  try {
    LoadCanonicalFace();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("scripts/setup.sh"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(empty.path()), std::string::npos) << e.what();
  }
}

TEST(CanonicalFacePackage, HonoursFacecapNpmDir) {
  const fs::path node_modules = fs::path(FACECAP_SOURCE_DIR) / "node_modules";
  ScopedEnv env("FACECAP_NPM_DIR", node_modules.string());
  EXPECT_EQ(fs::path(FindFaceMeshPackage()), node_modules / "@mediapipe" / "face_mesh");
  EXPECT_EQ(LoadCanonicalFace().mesh.n_vertices(), 468u);
}

TEST(CanonicalFacePackage, TruncatedPackIsAnIoError) {
  const fs::path package = fs::path(FACECAP_SOURCE_DIR) / "node_modules/@mediapipe/face_mesh";
  testing::TempDir copy;
  const fs::path dir = fs::path(copy.path()) / "@mediapipe" / "face_mesh";
  fs::create_directories(dir);
  fs::copy_file(package / "face_mesh_solution_packed_assets_loader.js",
                dir / "face_mesh_solution_packed_assets_loader.js");
  std::ofstream(dir / "face_mesh_solution_packed_assets.data") << "only a few bytes";
  ScopedEnv env("FACECAP_NPM_DIR", copy.path());
  try {
    LoadCanonicalFace();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(CanonicalFacePackage, GarbledMeshIsInvalidInput) {
  testing::TempDir copy;
  const fs::path dir = fs::path(copy.path()) / "@mediapipe" / "face_mesh";
  fs::create_directories(dir);
  // A loader whose only entry points at 64 bytes of 0xff: varints that never end.
  std::ofstream(dir / "face_mesh_solution_packed_assets_loader.js")
      << "loadPackage({\"files\": [{\"filename\": \"/third_party/mediapipe/modules/face_geometry/"
         "data/geometry_pipeline_metadata_landmarks.binarypb\", \"start\": 0, \"end\": 64}]})";
  std::ofstream(dir / "face_mesh_solution_packed_assets.data") << std::string(64, '\xff');
  ScopedEnv env("FACECAP_NPM_DIR", copy.path());
  EXPECT_THROW(LoadCanonicalFace(), InvalidInput);
}

}  // namespace
}  // namespace facecap
