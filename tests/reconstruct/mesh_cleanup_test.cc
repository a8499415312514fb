// Mesh cleanup on a synthetic Poisson-like mesh whose truth is known: the face (the canonical face
// refined to ~50 k vertices) sewn along its outline to a bag of spurious surface that first
// continues the face outwards (1 mm, then 4 mm beyond the outline) and then closes behind the head,
// plus a separate closed hull around the head, small floating components near the skin, and
// non-manifold bits (a fin on an interior edge, a triangle stuck on with the wrong orientation, a
// fan touching the outline at one vertex), read from a PLY file as a Poisson mesher would write it.
// The supporting points are the face's vertices with 0.1 mm of noise plus outliers. What remains
// must be the face: one manifold component with one boundary, within max_distance_mm of the truth,
// covering all of it, at the target vertex count.
#include "reconstruct/mesh_cleanup.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"
#include "core/mesh_check.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "reconstruct/register.h"
#include "synth/canonical_face.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

// A triangle soup written as an ASCII PLY, so that the reader meets the non-manifold bits the
// way it meets them in a mesher's output.
struct Soup {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<int, 3>> triangles;

  int AddPoint(const Eigen::Vector3d& p) {
    points.push_back(p);
    return static_cast<int>(points.size()) - 1;
  }
  // Appends a mesh, moved by `offset`; returns the index of its first vertex.
  int AddMesh(const Mesh& mesh, const Eigen::Vector3d& offset = Eigen::Vector3d::Zero()) {
    const int base = static_cast<int>(points.size());
    for (const auto vh : mesh.vertices()) points.push_back(mesh.point(vh) + offset);
    const Triangles t = MeshTriangles(mesh);
    for (Eigen::Index f = 0; f < t.rows(); ++f) {
      triangles.push_back({base + t(f, 0), base + t(f, 1), base + t(f, 2)});
    }
    return base;
  }
  void WritePly(const std::string& path) const {
    std::ofstream out(path);
    out << "ply\nformat ascii 1.0\nelement vertex " << points.size()
        << "\nproperty double x\nproperty double y\nproperty double z\nelement face "
        << triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    out.precision(17);
    for (const auto& p : points) out << p.x() << " " << p.y() << " " << p.z() << "\n";
    for (const auto& t : triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
};

// Distance from points to a triangle mesh: the exact closest point on its surface
// (reconstruct/register.h).
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const Mesh& mesh)
      : locator_(MeshTriangles(mesh), MeshPositions(mesh)) {}
  double operator()(const Eigen::Vector3d& p) const { return locator_.Closest(p).distance; }

 private:
  SurfaceLocator locator_;
};

double Quantile(std::vector<double> values, double q) {
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * values.size()));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

// Connected components through shared edges, and boundary loops.
int ComponentCount(const Mesh& mesh) {
  std::vector<int> seen(mesh.n_faces(), 0);
  int components = 0;
  for (const auto start : mesh.faces()) {
    if (seen[start.idx()]) continue;
    ++components;
    std::vector<Mesh::FaceHandle> stack = {start};
    seen[start.idx()] = 1;
    while (!stack.empty()) {
      const auto fh = stack.back();
      stack.pop_back();
      for (const auto g : mesh.ff_range(fh)) {
        if (!seen[g.idx()]) {
          seen[g.idx()] = 1;
          stack.push_back(g);
        }
      }
    }
  }
  return components;
}

int BoundaryLoopCount(const Mesh& mesh) {
  std::vector<int> seen(mesh.n_halfedges(), 0);
  int loops = 0;
  for (const auto heh : mesh.halfedges()) {
    if (!mesh.is_boundary(heh) || seen[heh.idx()]) continue;
    ++loops;
    auto h = heh;
    do {
      seen[h.idx()] = 1;
      h = mesh.next_halfedge_handle(h);
    } while (h != heh);
  }
  return loops;
}

// The vertices of the mesh's single boundary loop in order (the boundary halfedges' direction).
std::vector<int> FirstBoundaryLoop(const Mesh& mesh) {
  for (const auto heh : mesh.halfedges()) {
    if (!mesh.is_boundary(heh)) continue;
    std::vector<int> loop;
    auto h = heh;
    do {
      loop.push_back(mesh.from_vertex_handle(h).idx());
      h = mesh.next_halfedge_handle(h);
    } while (h != heh);
    return loop;
  }
  return {};
}

class MeshCleanupTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      const CanonicalFace face = LoadCanonicalFace();
      truth_ = std::make_unique<Mesh>(RefineFace(face, 50000, 1).mesh);
      BuildInput();
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    truth_.reset();
    input_.reset();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static void BuildInput() {
    const Mesh& truth = *truth_;
    const PositionsD positions = MeshPositions(truth);
    const PositionsD normals = VertexNormals(MeshTriangles(truth), positions);
    Soup soup;
    soup.AddMesh(truth);  // vertex i of the soup is vertex i of the truth
    truth_vertices_ = static_cast<int>(truth.n_vertices());

    // The bag: rings beyond the outline, each a copy of the boundary loop moved outwards along
    // the surface (1 mm and 4 mm: the first ring stays within max_distance_mm of the face's
    // points, as Poisson's surface does right beyond the data), then backwards and inwards to a
    // cap 160 mm behind the face. The boundary halfedges run b_i -> b_i+1 outside the face, so the
    // bag's triangles use them in that direction and the whole is one closed, oriented surface.
    const std::vector<int> loop = FirstBoundaryLoop(truth);
    boundary_vertices_ = static_cast<int>(loop.size());
    const int m = static_cast<int>(loop.size());
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int v : loop) centroid += positions.row(v).transpose();
    centroid /= m;
    std::vector<Eigen::Vector3d> outward(m);
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d p = positions.row(loop[i]).transpose();
      const Eigen::Vector3d tangent = positions.row(loop[(i + 1) % m]).transpose() -
                                      positions.row(loop[(i + m - 1) % m]).transpose();
      Eigen::Vector3d o = tangent.cross(normals.row(loop[i]).transpose()).normalized();
      if (o.dot(p - centroid) < 0) o = -o;
      outward[i] = o;
    }
    // A fan of two triangles touching the outline at one vertex only (from outside the face,
    // within max_distance_mm): a non-manifold vertex. Written before the bag, so that the reader
    // attaches it while the vertex is still on a boundary.
    {
      const int v = loop[m / 3];
      const Eigen::Vector3d p = positions.row(v).transpose();
      const Eigen::Vector3d o = outward[m / 3], n = normals.row(v).transpose();
      const Eigen::Vector3d side = o.cross(n).normalized();
      const int q1 = soup.AddPoint(p + 1.2 * o + 0.5 * side);
      const int q2 = soup.AddPoint(p + 1.2 * o - 0.5 * side);
      const int q3 = soup.AddPoint(p + 1.6 * o);
      soup.triangles.push_back({v, q1, q3});
      soup.triangles.push_back({v, q3, q2});
    }
    struct Ring {
      double out_mm, back_mm, shrink;
    };
    const std::vector<Ring> rings = {{1.0, 0.0, 1.0},   {4.0, 0.0, 1.0},    {8.0, -15.0, 1.0},
                                     {8.0, -50.0, 0.9}, {8.0, -100.0, 0.6}, {8.0, -140.0, 0.3}};
    std::vector<int> previous = loop;
    for (const Ring& ring : rings) {
      std::vector<int> current(m);
      for (int i = 0; i < m; ++i) {
        const Eigen::Vector3d b = positions.row(loop[i]).transpose();
        Eigen::Vector3d p = b + ring.out_mm * outward[i];
        p = centroid + ring.shrink * (p - centroid);
        p.z() += ring.back_mm;
        current[i] = soup.AddPoint(p);
      }
      for (int i = 0; i < m; ++i) {
        const int a = previous[i], b = previous[(i + 1) % m];
        const int a2 = current[i], b2 = current[(i + 1) % m];
        soup.triangles.push_back({a, b, b2});
        soup.triangles.push_back({a, b2, a2});
      }
      previous = current;
    }
    Eigen::Vector3d back = centroid;
    back.z() -= 160.0;
    const int cap = soup.AddPoint(back);
    for (int i = 0; i < m; ++i) soup.triangles.push_back({previous[i], previous[(i + 1) % m], cap});

    // A separate closed hull around the head, far from every face point.
    soup.AddMesh(MakeIcosphere(170.0, 4).mesh, Eigen::Vector3d(0.0, -30.0, -120.0));
    // Small floating blobs (0.5 mm radius) 1 mm off the skin, within max_distance_mm of the
    // points, so that only the component step removes them.
    for (int v : {1000, 9000, 17000, 25000, 33000, 41000}) {
      const Eigen::Vector3d p = positions.row(v).transpose();
      const Eigen::Vector3d n = normals.row(v).transpose();
      soup.AddMesh(MakeIcosphere(0.5, 1).mesh, p + 1.0 * n);
    }
    // A fin on an interior edge (a third face on it), and a triangle stuck onto an interior edge
    // with the wrong orientation: the reader cannot attach either and marks them.
    {
      auto it = truth.faces_begin();
      std::advance(it, 20000);
      const Triangles t = MeshTriangles(truth);
      const int f = it->idx();
      const int a = t(f, 0), b = t(f, 1);
      const Eigen::Vector3d n = normals.row(a).transpose();
      const int tip =
          soup.AddPoint(0.5 * (positions.row(a) + positions.row(b)).transpose() + 0.8 * n);
      soup.triangles.push_back({a, b, tip});
      const int g = (f + 7000) % static_cast<int>(t.rows());
      const int c = t(g, 0), d = t(g, 1);
      const int tip2 = soup.AddPoint(0.5 * (positions.row(c) + positions.row(d)).transpose() -
                                     0.8 * normals.row(c).transpose());
      soup.triangles.push_back({c, d, tip2});
    }
    testing::TempDir dir;
    const std::string path = dir.File("poisson.ply");
    soup.WritePly(path);
    MeshReadOptions read;
    read.check = false;  // the mesh is broken on purpose
    input_ = std::make_unique<Mesh>(ReadMesh(path, read));

    // The supporting points: every face vertex with 0.1 mm of noise, and 300 outliers scattered
    // over the volume of the head (fused stereo has a few).
    std::mt19937 random(3);
    std::normal_distribution<double> noise(0.0, 0.1);
    std::uniform_real_distribution<double> box(-200.0, 200.0);
    points_.resize(positions.rows() + 300, 3);
    for (Eigen::Index v = 0; v < positions.rows(); ++v) {
      for (int k = 0; k < 3; ++k)
        points_(v, k) = static_cast<float>(positions(v, k) + noise(random));
    }
    for (Eigen::Index i = positions.rows(); i < points_.rows(); ++i) {
      points_.row(i) << static_cast<float>(box(random)), static_cast<float>(box(random)),
          static_cast<float>(box(random) - 100.0);
    }
  }

  static std::unique_ptr<Mesh> truth_;
  static std::unique_ptr<Mesh> input_;
  static PositionsF points_;
  static int truth_vertices_;
  static int boundary_vertices_;
  static std::string error_;
};

std::unique_ptr<Mesh> MeshCleanupTest::truth_;
std::unique_ptr<Mesh> MeshCleanupTest::input_;
PositionsF MeshCleanupTest::points_;
int MeshCleanupTest::truth_vertices_ = 0;
int MeshCleanupTest::boundary_vertices_ = 0;
std::string MeshCleanupTest::error_;

TEST_F(MeshCleanupTest, TheInputIsBrokenAsIntended) {
  EXPECT_THROW(CheckMesh(*input_, "input"), Error);
  // The bag's six rings and cap, the hull (an icosphere of 2562 vertices).
  EXPECT_GT(input_->n_vertices(), truth_->n_vertices() + 6u * boundary_vertices_ + 2562u);
}

// The key test: decimated to 20 000 vertices, what remains is the face.
TEST_F(MeshCleanupTest, TrimsThePoissonHullToTheFaceAndDecimates) {
  MeshCleanupOptions options;
  options.target_vertices = 20000;
  MeshCleanupReport report;
  const Stopwatch watch;
  const Mesh cleaned = CleanupMesh(*input_, points_, options, &report);
  std::printf("%s (%.2f s)\n", report.Summary().c_str(), watch.Seconds());
  std::printf("reader-marked %d, non-manifold edges %d, vertices %d, components %d\n",
              report.reader_nonmanifold_faces, report.nonmanifold_edge_faces,
              report.nonmanifold_vertex_faces, report.components);
  EXPECT_NO_THROW(CheckMesh(cleaned, "cleaned"));
  EXPECT_EQ(ComponentCount(cleaned), 1);
  EXPECT_EQ(BoundaryLoopCount(cleaned), 1);  // the outline: no holes were made
  EXPECT_NEAR(static_cast<double>(cleaned.n_vertices()), 20000.0, 0.01 * 20000);
  // The reader marks the fin, the flipped triangle and a face of the bag that meets the fan's
  // vertex; the fan (2 triangles, smaller than the face's fan there) goes at the fan step.
  EXPECT_EQ(report.reader_nonmanifold_faces, 3);
  EXPECT_EQ(report.nonmanifold_vertex_faces, 2);
  // The bag beyond its first ring (5 rings of 2 m triangles and the cap's m) and the hull
  // (5120 triangles), less what lies within reach of the outlier points.
  const int m = boundary_vertices_;
  EXPECT_LE(report.far_faces, 11 * m + 5120);
  EXPECT_GT(report.far_faces, 11 * m + 5120 - 500);
  EXPECT_GE(report.components, 7);  // the face and the six blobs at least
  EXPECT_GE(report.small_component_faces, 6 * 80);

  // Every point of the result lies on the face or within the 1 mm band the trimming keeps
  // beyond its outline; and every point of the face is covered.
  const SurfaceDistance to_truth(*truth_), to_result(cleaned);
  std::vector<double> out, in;
  for (const auto vh : cleaned.vertices()) out.push_back(to_truth(cleaned.point(vh)));
  for (const auto fh : cleaned.faces()) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto vh : cleaned.fv_range(fh)) c += cleaned.point(vh) / 3.0;
    out.push_back(to_truth(c));
  }
  for (const auto vh : truth_->vertices()) in.push_back(to_result(truth_->point(vh)));
  const double out_max = *std::max_element(out.begin(), out.end());
  const double in_max = *std::max_element(in.begin(), in.end());
  std::printf(
      "cleaned -> truth: median %.4f, p95 %.4f, p99 %.4f, max %.4f mm; truth -> "
      "cleaned: median %.4f, p99 %.4f, max %.4f mm\n",
      Quantile(out, 0.5), Quantile(out, 0.95), Quantile(out, 0.99), out_max, Quantile(in, 0.5),
      Quantile(in, 0.99), in_max);
  EXPECT_LT(out_max, options.max_distance_mm);
  EXPECT_LT(Quantile(out, 0.5), 0.01);
  EXPECT_LT(Quantile(out, 0.95), 0.1);
  EXPECT_LT(in_max, 0.5);
  EXPECT_LT(Quantile(in, 0.99), 0.1);
  // Area: the face plus the band beyond the outline (~1 mm along ~700 mm of outline).
  const double area_truth = SurfaceArea(MeshTriangles(*truth_), MeshPositions(*truth_));
  const double area = SurfaceArea(MeshTriangles(cleaned), MeshPositions(cleaned));
  std::printf("area %.0f mm^2 (truth %.0f)\n", area, area_truth);
  EXPECT_GT(area / area_truth, 0.995);
  EXPECT_LT(area / area_truth, 1.04);
}

// Without decimation the result is the face, vertex for vertex, plus the first ring of the bag
// (1 mm beyond the outline, within max_distance_mm of the face's points).
TEST_F(MeshCleanupTest, WithoutDecimationKeepsTheFaceAndTheBandWithinReach) {
  MeshCleanupReport report;
  const Mesh cleaned = CleanupMesh(*input_, points_, {}, &report);
  EXPECT_NO_THROW(CheckMesh(cleaned, "cleaned"));
  EXPECT_EQ(static_cast<int>(cleaned.n_vertices()), truth_vertices_ + boundary_vertices_);
  // (Less the bag's face at the fan's vertex that the reader could not attach.)
  EXPECT_EQ(static_cast<int>(cleaned.n_faces()),
            static_cast<int>(truth_->n_faces()) + 2 * boundary_vertices_ - 1);
  EXPECT_EQ(report.vertices_before_decimation, report.output_vertices);
  EXPECT_EQ(ComponentCount(cleaned), 1);
  EXPECT_EQ(BoundaryLoopCount(cleaned), 1);
  // With a tighter limit the band goes too, and exactly the face remains.
  MeshCleanupOptions tight;
  tight.max_distance_mm = 0.6;  // 6 sigma of the points' noise
  const Mesh face = CleanupMesh(*input_, points_, tight);
  EXPECT_EQ(face.n_vertices(), truth_->n_vertices());
  EXPECT_EQ(face.n_faces(), truth_->n_faces());
}

// Keeping every component: the blobs stay (they are within reach of the points).
TEST_F(MeshCleanupTest, KeepingAllComponentsKeepsTheBlobs) {
  MeshCleanupOptions options;
  options.keep_largest_component = false;
  const Mesh cleaned = CleanupMesh(*input_, points_, options);
  EXPECT_GE(ComponentCount(cleaned), 7);
  EXPECT_NO_THROW(CheckMesh(cleaned, "cleaned"));
}

TEST_F(MeshCleanupTest, RejectsPointsThatDoNotMeetTheMesh) {
  EXPECT_THROW(CleanupMesh(*input_, PositionsF(0, 3)), InvalidInput);
  PositionsF far = points_;
  far.col(2).array() += 1000.0f;  // e.g. metres against millimetres, or another frame
  try {
    CleanupMesh(*input_, far);
    ADD_FAILURE() << "far points were accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("same frame and unit"), std::string::npos) << e.what();
  }
  PositionsF broken = points_;
  broken(5, 1) = NAN;
  EXPECT_THROW(CleanupMesh(*input_, broken), InvalidInput);
  EXPECT_THROW(CleanupMesh(Mesh(), points_), InvalidInput);
}

TEST(MeshCleanupOptionsTest, CheckNamesTheBadField) {
  EXPECT_NO_THROW(MeshCleanupOptions().Check());
  auto expect_bad = [](MeshCleanupOptions options, const std::string& field) {
    try {
      options.Check();
      ADD_FAILURE() << field << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  MeshCleanupOptions o;
  o.max_distance_mm = 0.0;
  expect_bad(o, "max_distance_mm");
  o = MeshCleanupOptions();
  o.target_vertices = -5;
  expect_bad(o, "target_vertices");
  o = MeshCleanupOptions();
  o.boundary_weight = -1.0;
  expect_bad(o, "boundary_weight");
  o = MeshCleanupOptions();
  o.max_normal_deviation_degrees = 0.0;
  expect_bad(o, "max_normal_deviation_degrees");
  o = MeshCleanupOptions();
  o.max_hole_perimeter_mm = -1.0;
  expect_bad(o, "max_hole_perimeter_mm");
  o.max_hole_perimeter_mm = NAN;
  expect_bad(o, "max_hole_perimeter_mm");
  o.max_hole_perimeter_mm = 0.0;
  EXPECT_NO_THROW(o.Check());
  o = MeshCleanupOptions();
  o.fill_distance_mm = -1.0;
  expect_bad(o, "fill_distance_mm");
  o = MeshCleanupOptions();
  o.fill_max_angle_degrees = 180.0;
  expect_bad(o, "fill_max_angle_degrees");
}

// Gaps in the supporting points, as stereo leaves them: a paraboloid cap (a stand-in for Poisson's
// surface, 0.5 mm grid) whose points cover a disc of radius 30 mm with discs punched out. The
// faces with a vertex farther than max_distance_mm d from the points go, so a gap of radius r
// becomes a hole of radius about r - d + a quarter of the grid step: two small gaps (radius 2
// and 2.5 mm: holes about 9 and 13 mm around), a nostril-like one (radius 7.5: 54 mm) and a
// mouth-like ellipse (16 x 7 mm: 81 mm). Beyond the disc the surface runs on to the mesh's own boundary:
// that is no gap, it goes (the outline, about 2 pi 31.25 mm).
TEST(MeshCleanupGapsTest, SmallEnclosedGapsStayTheMouthAndTheOutlineStayOpen) {
  const SyntheticSurface cap = MakeParaboloid(100.0, 40.0, 161);
  const PositionsD positions = MeshPositions(cap.mesh);
  struct Gap {
    double x, y, rx, ry;
    bool bridged;
  };
  const std::vector<Gap> gaps = {{-15, 10, 2.0, 2.0, true},
                                 {10, -10, 2.5, 2.5, true},
                                 {15, 12, 7.5, 7.5, false},
                                 {-2, -20, 16.0, 7.0, false}};
  std::vector<Eigen::Vector3f> kept;
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    const double x = positions(v, 0), y = positions(v, 1);
    if (std::hypot(x, y) > 30.0) continue;
    bool inside = false;
    for (const Gap& g : gaps) {
      inside |= std::hypot((x - g.x) / g.rx, (y - g.y) / g.ry) < 1.0;
    }
    if (!inside) kept.push_back(positions.row(v).transpose().cast<float>());
  }
  PositionsF points(kept.size(), 3);
  for (size_t i = 0; i < kept.size(); ++i) points.row(i) = kept[i].transpose();
  MeshCleanupOptions base;
  base.max_distance_mm = 1.0;  // as the reconstruct stage
  const double d = base.max_distance_mm;
  const double shrink = d - 0.25;  // the hole's outline lies this much inside the gap's
  // Ramanujan's ellipse perimeter, times 1.15 for the zigzag of an outline along the grid's
  // edges and diagonals.
  auto expected_perimeter = [shrink](const Gap& g) {
    const double a = g.rx - shrink, b = g.ry - shrink;
    return 1.15 * M_PI * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
  };
  // The hole (or outline) whose centroid lies nearest to (x, y).
  auto nearest_loop = [](const std::vector<BoundaryLoop>& loops, double x, double y) {
    size_t best = 0;
    for (size_t i = 1; i < loops.size(); ++i) {
      if (std::hypot(loops[i].centroid_mm.x() - x, loops[i].centroid_mm.y() - y) <
          std::hypot(loops[best].centroid_mm.x() - x, loops[best].centroid_mm.y() - y))
        best = i;
    }
    return loops[best];
  };

  double hole_area = 0.0;  // the small gaps' holes (fan areas) without bridging
  {
    SCOPED_TRACE("without bridging every gap is a hole of the expected perimeter");
    MeshCleanupOptions options = base;
    options.max_hole_perimeter_mm = 0.0;
    MeshCleanupReport report;
    const Mesh mesh = CleanupMesh(cap.mesh, points, options, &report);
    const std::vector<BoundaryLoop> loops = FindBoundaryLoops(mesh);
    ASSERT_EQ(loops.size(), 5u);
    EXPECT_EQ(report.holes, 4);
    EXPECT_EQ(report.bridged_gaps, 0);
    EXPECT_NEAR(loops[0].perimeter_mm, 1.15 * 2 * M_PI * (30.0 + d), 0.1 * 2 * M_PI * 30.0);
    EXPECT_LT(std::hypot(loops[0].centroid_mm.x(), loops[0].centroid_mm.y()), 1.0);
    for (const Gap& g : gaps) {
      const BoundaryLoop loop = nearest_loop(loops, g.x, g.y);
      EXPECT_LT(std::hypot(loop.centroid_mm.x() - g.x, loop.centroid_mm.y() - g.y), 0.5);
      // Measured 1.04-1.27 times the expectation (the smaller, the coarser the outline).
      EXPECT_NEAR(loop.perimeter_mm, expected_perimeter(g), 0.3 * expected_perimeter(g))
          << "gap at " << g.x << ", " << g.y;
      if (g.bridged) hole_area += loop.area_mm2;

    }
    EXPECT_NEAR(report.largest_hole_perimeter_mm, expected_perimeter(gaps[3]),
                0.3 * expected_perimeter(gaps[3]));
    EXPECT_NO_THROW(CheckMesh(mesh, "cleaned"));
  }
  for (const int target : {0, 4000}) {
    SCOPED_TRACE("the default bridges the small gaps only; target_vertices " +
                 std::to_string(target));
    MeshCleanupOptions options = base;
    options.target_vertices = target;
    MeshCleanupReport report;
    const Mesh mesh = CleanupMesh(cap.mesh, points, options, &report);
    EXPECT_NO_THROW(CheckMesh(mesh, "cleaned"));
    for (const auto vh : mesh.vertices()) ASSERT_TRUE(mesh.is_manifold(vh));
    const std::vector<BoundaryLoop> loops = FindBoundaryLoops(mesh);
    ASSERT_EQ(loops.size(), 3u);  // the outline, the nostril and the mouth
    EXPECT_EQ(report.holes, 2);
    EXPECT_EQ(report.bridged_gaps, 2);
    for (const Gap& g : gaps) {
      const BoundaryLoop loop = nearest_loop(loops, g.x, g.y);
      const double distance = std::hypot(loop.centroid_mm.x() - g.x, loop.centroid_mm.y() - g.y);
      if (g.bridged) {
        EXPECT_GT(distance, 10.0) << "gap at " << g.x << ", " << g.y << " is still open";
      } else {
        EXPECT_LT(distance, 0.5) << "gap at " << g.x << ", " << g.y << " was closed";
      }
    }
    // What spans the small holes is what was cut out of them.
    EXPECT_NEAR(report.bridged_area_mm2, hole_area, 0.05 * hole_area);
    EXPECT_NEAR(report.smallest_hole_perimeter_mm, expected_perimeter(gaps[2]),
                0.3 * expected_perimeter(gaps[2]));
    // The surface across the bridged gaps is the input's: every vertex still on the cap.
    for (const auto vh : mesh.vertices()) {
      const Eigen::Vector3d p = mesh.point(vh);
      ASSERT_NEAR(p.z(), -(p.x() * p.x() + p.y() * p.y()) / 200.0, 0.05);
    }
    if (target > 0) {
      EXPECT_EQ(static_cast<int>(mesh.n_vertices()), target);
    }
  }
  {
    SCOPED_TRACE("a threshold above the nostril's perimeter closes it too, not the mouth");
    MeshCleanupOptions options = base;
    options.max_hole_perimeter_mm = 70.0;
    MeshCleanupReport report;
    const Mesh mesh = CleanupMesh(cap.mesh, points, options, &report);
    EXPECT_EQ(FindBoundaryLoops(mesh).size(), 2u);
    EXPECT_EQ(report.bridged_gaps, 3);
  }
  {
    SCOPED_TRACE("filling spans gaps the points surround, marks them, and leaves the outline");
    MeshCleanupOptions options = base;
    options.max_hole_perimeter_mm = 0.0;  // filling alone
    options.fill_distance_mm = 10.0;      // beyond the largest gap's half width (7.5 mm)
    MeshCleanupReport report;
    const Mesh mesh = CleanupMesh(cap.mesh, points, options, &report);
    EXPECT_NO_THROW(CheckMesh(mesh, "cleaned"));
    const std::vector<BoundaryLoop> loops = FindBoundaryLoops(mesh);
    ASSERT_EQ(loops.size(), 1u) << "every gap is filled";
    // The outline is where the points end: Poisson's hull beyond it has points on one side only.
    EXPECT_NEAR(loops[0].perimeter_mm, 1.15 * 2 * M_PI * (30.0 + d), 0.1 * 2 * M_PI * 30.0);
    for (const auto vh : mesh.vertices()) {
      const Eigen::Vector3d p = mesh.point(vh);
      ASSERT_LT(std::hypot(p.x(), p.y()), 30.0 + 2.0 * d);
    }
    EXPECT_GT(report.filled_faces, 0);
    // Filled vertices are those in the gaps, farther than max_distance_mm from the points.
    const std::vector<uint8_t> measured = MeasuredVertices(mesh, points, d);
    double filled_area = 0.0;
    int filled = 0;
    for (const auto vh : mesh.vertices()) {
      const Eigen::Vector3d p = mesh.point(vh);
      bool deep_in_gap = false, outside_gaps = true;
      for (const Gap& g : gaps) {
        const double r = std::hypot((p.x() - g.x) / g.rx, (p.y() - g.y) / g.ry);
        deep_in_gap |= r < 0.5;
        outside_gaps &= r > 1.0;
      }
      if (deep_in_gap) {
        EXPECT_EQ(measured[vh.idx()], 0) << p.transpose();
      }
      if (outside_gaps) {
        EXPECT_EQ(measured[vh.idx()], 1) << p.transpose();
      }
      filled += !measured[vh.idx()];
    }
    for (const Gap& g : gaps) filled_area += M_PI * (g.rx - shrink) * (g.ry - shrink);
    EXPECT_GT(filled, 0);
    // The filled faces cover about the gaps' area inside max_distance_mm of their rims.
    EXPECT_NEAR(report.filled_area_mm2, filled_area, 0.35 * filled_area);
    options.fill_distance_mm = 6.0;  // below the two large gaps' half widths
    const Mesh partly = CleanupMesh(cap.mesh, points, options, &report);
    EXPECT_EQ(FindBoundaryLoops(partly).size(), 3u) << "the two large gaps stay open";
  }
}

// Two fans meeting at one interior vertex (a bowtie made by trimming): the larger fan stays.
TEST(MeshCleanupSmallTest, ABowtieKeepsItsLargerFan) {
  // A vertex at the origin with a fan of three triangles on the right and one on the left.
  PositionsD p(8, 3);
  p << 0, 0, 0,                             //
      2, -1, 0, 2, 0, 0, 2, 1, 0, 1, 2, 0,  // right fan rim
      -2, -1, 0, -2, 1, 0,                  // left triangle
      9, 9, 9;                              // unused
  Mesh mesh;
  std::vector<Mesh::VertexHandle> v;
  for (int i = 0; i < 8; ++i) v.push_back(mesh.add_vertex(p.row(i).transpose()));
  mesh.add_face(v[0], v[1], v[2]);
  mesh.add_face(v[0], v[2], v[3]);
  mesh.add_face(v[0], v[3], v[4]);
  mesh.add_face(v[0], v[6], v[5]);  // OpenMesh accepts a second fan at a boundary vertex
  ASSERT_EQ(mesh.n_faces(), 4u);
  ASSERT_FALSE(mesh.is_manifold(v[0]));
  PositionsF points = p.topRows(7).cast<float>();
  MeshCleanupReport report;
  MeshCleanupOptions options;
  options.keep_largest_component = false;  // the fan step alone decides
  const Mesh cleaned = CleanupMesh(mesh, points, options, &report);
  EXPECT_EQ(cleaned.n_faces(), 3u);
  EXPECT_EQ(cleaned.n_vertices(), 5u);
  EXPECT_EQ(report.nonmanifold_vertex_faces, 1);
  for (const auto vh : cleaned.vertices()) EXPECT_GE(cleaned.point(vh).x(), 0.0);
  EXPECT_NO_THROW(CheckMesh(cleaned, "cleaned"));
}

}  // namespace
}  // namespace facecap
