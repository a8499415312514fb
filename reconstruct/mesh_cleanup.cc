#include "reconstruct/mesh_cleanup.h"

#include <Eigen/Eigenvalues>
#include <OpenMesh/Core/Geometry/QuadricT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nanoflann.hpp>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/log.h"
#include "core/mesh_check.h"

namespace facecap {
namespace {

// Faces whose area is below this times the squared mean edge length are degenerate. 100 times
// CheckMesh's default, so that whatever survives passes it.
constexpr double kDegenerateAreaRatio = 1e-8;

// A degenerate face whose shortest edge is below this times the mean edge length is welded
// (its edge collapsed) rather than removed.
constexpr double kWeldLengthRatio = 1e-3;

std::string Field(const char* name) { return std::string("MeshCleanupOptions.") + name; }

// A triangle soup with flags: the representation every repair works on (OpenMesh's halfedges
// cannot hold the non-manifold configurations being repaired).
struct Soup {
  PositionsD positions;
  std::vector<std::array<int, 3>> triangles;
  std::vector<uint8_t> alive;

  int AliveCount() const { return static_cast<int>(std::count(alive.begin(), alive.end(), 1)); }
  Eigen::Vector3d P(int v) const { return positions.row(v).transpose(); }
  double Area(int f) const {
    const auto& t = triangles[f];
    return 0.5 * (P(t[1]) - P(t[0])).cross(P(t[2]) - P(t[0])).norm();
  }
};

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  void Unite(int a, int b) { parent_[Find(a)] = Find(b); }

 private:
  std::vector<int> parent_;
};

uint64_t EdgeKey(int a, int b) {
  return (static_cast<uint64_t>(std::min(a, b)) << 32) | static_cast<uint32_t>(std::max(a, b));
}

Soup SoupFromMesh(const Mesh& mesh, int* reader_nonmanifold) {
  Soup soup;
  soup.positions = MeshPositions(mesh);
  for (const auto fh : mesh.faces()) {
    if (mesh.status(fh).fixed_nonmanifold()) {
      ++*reader_nonmanifold;
      continue;
    }
    std::array<int, 3> t{};
    int k = 0;
    for (const auto vh : mesh.fv_range(fh)) {
      if (k < 3) t[k] = vh.idx();
      ++k;
    }
    if (k != 3) {
      throw InvalidInput("face " + std::to_string(fh.idx()) + " of the mesh has " +
                         std::to_string(k) + " corners: triangulate the mesh first");
    }
    soup.triangles.push_back(t);
  }
  soup.alive.assign(soup.triangles.size(), 1);
  return soup;
}

int RemoveDegenerate(Soup& soup) {
  double edge_sum = 0.0;
  int edges = 0;
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) edge_sum += (soup.P(t[k]) - soup.P(t[(k + 1) % 3])).norm();
    edges += 3;
  }
  const double mean_edge = edge_sum / std::max(1, edges);
  const double min_area = kDegenerateAreaRatio * mean_edge * mean_edge;
  // A degenerate face with a vanishing edge (Poisson's marching cubes leaves near-coincident
  // vertices: 1e-5 mm on the default session) is welded shut: the edge's two vertices become
  // one, so that it and its neighbour across that edge go without leaving a hole. Measured there:
  // 2 of the 3 degenerate faces, each otherwise a 3-edge hole.
  std::vector<int> weld(soup.positions.rows());
  std::iota(weld.begin(), weld.end(), 0);
  bool welded = false;
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f] || soup.Area(static_cast<int>(f)) > min_area) continue;
    const auto& t = soup.triangles[f];
    int shortest = 0;
    double length = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const double l = (soup.P(t[k]) - soup.P(t[(k + 1) % 3])).norm();
      if (l < length) length = l, shortest = k;
    }
    if (!(length < kWeldLengthRatio * mean_edge)) continue;
    int a = t[shortest], b = t[(shortest + 1) % 3];
    while (weld[a] != a) a = weld[a];
    while (weld[b] != b) b = weld[b];
    if (a != b) weld[std::max(a, b)] = std::min(a, b), welded = true;
  }
  if (welded) {
    for (size_t f = 0; f < soup.triangles.size(); ++f) {
      for (int& v : soup.triangles[f]) {
        while (weld[v] != v) v = weld[v];
      }
    }
  }
  int removed = 0;
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    const bool repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    if (repeated || !(soup.Area(static_cast<int>(f)) > min_area)) {
      soup.alive[f] = 0;
      ++removed;
    }
  }
  return removed;
}

// Edges of more than two faces, and edges whose two faces traverse them in the same direction
// (inconsistent orientation, which a halfedge mesh cannot hold either): all their faces go.
int RemoveNonManifoldEdges(Soup& soup) {
  struct Entry {
    uint64_t key;
    int face;
    bool forward;  // traversed from the smaller to the larger vertex index
  };
  std::vector<Entry> entries;
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      entries.push_back({EdgeKey(a, b), static_cast<int>(f), a < b});
    }
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& x, const Entry& y) { return x.key < y.key; });
  std::vector<int> doomed;
  for (size_t i = 0; i < entries.size();) {
    size_t j = i;
    while (j < entries.size() && entries[j].key == entries[i].key) ++j;
    const bool too_many = j - i > 2;
    const bool flipped = j - i == 2 && entries[i].forward == entries[i + 1].forward;
    if (too_many || flipped) {
      for (size_t k = i; k < j; ++k) doomed.push_back(entries[k].face);
    }
    i = j;
  }
  int removed = 0;
  for (int f : doomed) {
    if (soup.alive[f]) {
      soup.alive[f] = 0;
      ++removed;
    }
  }
  return removed;
}

// Vertices where several fans of faces meet (connected around the vertex only through it): the
// largest fan stays, the faces of the others go.
int RemoveNonManifoldVertices(Soup& soup) {
  const int n = static_cast<int>(soup.positions.rows());
  std::vector<int> offsets(n + 1, 0);
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    for (int v : soup.triangles[f]) ++offsets[v + 1];
  }
  for (int v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
  std::vector<int> incident(offsets[n]);
  std::vector<int> fill(offsets.begin(), offsets.end() - 1);
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    for (int v : soup.triangles[f]) incident[fill[v]++] = static_cast<int>(f);
  }
  int removed = 0;
  std::vector<std::pair<int, int>> spokes;  // (other vertex, local face index)
  for (int v = 0; v < n; ++v) {
    const int count = offsets[v + 1] - offsets[v];
    if (count < 2) continue;
    const int* faces = incident.data() + offsets[v];
    // Faces around v sharing an edge (v, u) belong to one fan.
    spokes.clear();
    for (int i = 0; i < count; ++i) {
      for (int u : soup.triangles[faces[i]]) {
        if (u != v) spokes.push_back({u, i});
      }
    }
    std::sort(spokes.begin(), spokes.end());
    UnionFind fans(count);
    for (size_t i = 1; i < spokes.size(); ++i) {
      if (spokes[i].first == spokes[i - 1].first)
        fans.Unite(spokes[i].second, spokes[i - 1].second);
    }
    std::vector<int> size(count, 0);
    int fan_count = 0;
    for (int i = 0; i < count; ++i) {
      if (size[fans.Find(i)]++ == 0) ++fan_count;
    }
    if (fan_count < 2) continue;
    const int largest = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
    for (int i = 0; i < count; ++i) {
      if (fans.Find(i) != largest && soup.alive[faces[i]]) {
        soup.alive[faces[i]] = 0;
        ++removed;
      }
    }
  }
  return removed;
}

// Steps 1 and 3 until nothing changes (removing faces can make new non-manifold vertices).
void RepairTopology(Soup& soup, MeshCleanupReport& report) {
  for (;;) {
    const int edges = RemoveNonManifoldEdges(soup);
    const int vertices = RemoveNonManifoldVertices(soup);
    report.nonmanifold_edge_faces += edges;
    report.nonmanifold_vertex_faces += vertices;
    if (edges == 0 && vertices == 0) break;
  }
}

// Every live face's edges as (EdgeKey, face), sorted: the faces sharing an edge are neighbours.
std::vector<std::pair<uint64_t, int>> SortedFaceEdges(const Soup& soup) {
  std::vector<std::pair<uint64_t, int>> edges;
  for (int f = 0; f < static_cast<int>(soup.triangles.size()); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) edges.push_back({EdgeKey(t[k], t[(k + 1) % 3]), f});
  }
  std::sort(edges.begin(), edges.end());
  return edges;
}

// Connected components through shared edges; keeps the one of largest area.
void KeepLargestComponent(Soup& soup, bool keep_largest, MeshCleanupReport& report) {
  const int faces = static_cast<int>(soup.triangles.size());
  const std::vector<std::pair<uint64_t, int>> edges = SortedFaceEdges(soup);
  UnionFind components(faces);
  for (size_t i = 1; i < edges.size(); ++i) {
    if (edges[i].first == edges[i - 1].first)
      components.Unite(edges[i].second, edges[i - 1].second);
  }
  std::vector<double> area(faces, 0.0);
  int count = 0;
  for (int f = 0; f < faces; ++f) {
    if (!soup.alive[f]) continue;
    const int root = components.Find(f);
    if (area[root] == 0.0) ++count;
    area[root] += soup.Area(f) + 1e-300;  // a component of zero area still counts once
  }
  report.components = std::max(report.components, count);
  if (!keep_largest || count < 2) return;
  const int largest = static_cast<int>(std::max_element(area.begin(), area.end()) - area.begin());
  for (int f = 0; f < faces; ++f) {
    if (soup.alive[f] && components.Find(f) != largest) {
      soup.alive[f] = 0;
      ++report.small_component_faces;
    }
  }
}

// Builds the halfedge mesh of the alive faces over the vertices they use. Faces OpenMesh cannot
// attach (should the repairs have missed a configuration) are marked dead in the soup and
// counted in `failed`; the caller repairs again and rebuilds.
Mesh BuildMesh(Soup& soup, int* failed) {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> handles(soup.positions.rows());
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    for (int v : soup.triangles[f]) {
      if (!handles[v].is_valid()) handles[v] = mesh.add_vertex(soup.P(v));
    }
  }
  *failed = 0;
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    if (!mesh.add_face(handles[t[0]], handles[t[1]], handles[t[2]]).is_valid()) {
      soup.alive[f] = 0;
      ++*failed;
    }
  }
  return mesh;
}

Mesh RepairAndBuild(Soup& soup, const MeshCleanupOptions& options, MeshCleanupReport& report) {
  for (int attempt = 0;; ++attempt) {
    RepairTopology(soup, report);
    KeepLargestComponent(soup, options.keep_largest_component, report);
    int failed = 0;
    Mesh mesh = BuildMesh(soup, &failed);
    report.nonmanifold_edge_faces += failed;
    // A face OpenMesh could not attach may leave its vertices unused: repair and rebuild.
    if (failed == 0) return mesh;
    if (attempt == 10) {
      throw TopologyError("mesh cleanup could not make the mesh manifold after 10 passes (" +
                          std::to_string(failed) + " faces still fail): please report this mesh");
    }
  }
}

// Step 2's exception: regions of far faces (connected through edges between far faces) that
// kept faces enclose with a short outline are unflagged. A region touching the mesh's boundary
// or a non-manifold edge is not enclosed (Poisson's hull beyond the face, or a part the repairs
// would cut); a region shared with no kept face (a hull of its own) has no outline and goes.
void KeepEnclosedGaps(const Soup& soup, std::vector<uint8_t>& far,
                      const MeshCleanupOptions& options, MeshCleanupReport& report) {
  if (!(options.max_hole_perimeter_mm > 0.0)) return;
  const int faces = static_cast<int>(soup.triangles.size());
  const std::vector<std::pair<uint64_t, int>> edges = SortedFaceEdges(soup);
  UnionFind regions(faces);
  struct Rim {
    int far_face;
    double length_mm;
  };
  std::vector<Rim> rims;         // edges between a far and a kept face
  std::vector<int> open_faces;   // far faces on the boundary or at a non-manifold edge
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    const size_t count = j - i;
    if (count == 2) {
      const int f = edges[i].second, g = edges[i + 1].second;
      if (far[f] && far[g]) {
        regions.Unite(f, g);
      } else if (far[f] != far[g]) {
        const int a = static_cast<int>(edges[i].first >> 32);
        const int b = static_cast<int>(edges[i].first & 0xffffffffu);
        rims.push_back({far[f] ? f : g, (soup.P(a) - soup.P(b)).norm()});
      }
    } else {
      for (size_t k = i; k < j; ++k) {
        if (far[edges[k].second]) open_faces.push_back(edges[k].second);
      }
    }
    i = j;
  }
  std::vector<double> perimeter(faces, 0.0), area(faces, 0.0);
  std::vector<uint8_t> open(faces, 0);
  for (const Rim& rim : rims) perimeter[regions.Find(rim.far_face)] += rim.length_mm;
  for (int f : open_faces) open[regions.Find(f)] = 1;
  for (int f = 0; f < faces; ++f) {
    if (soup.alive[f] && far[f]) area[regions.Find(f)] += soup.Area(f);
  }
  std::vector<uint8_t> keep(faces, 0);
  for (int f = 0; f < faces; ++f) {
    if (!soup.alive[f] || !far[f] || regions.Find(f) != f) continue;
    // The area bound refuses a bubble of spurious surface behind a small neck.
    const double p = perimeter[f];
    if (!open[f] && p > 0.0 && p < options.max_hole_perimeter_mm &&
        area[f] <= 2.0 * p * p / (4.0 * M_PI)) {
      keep[f] = 1;
      ++report.bridged_gaps;
      report.bridged_area_mm2 += area[f];
    }
  }
  for (int f = 0; f < faces; ++f) {
    if (soup.alive[f] && far[f] && keep[regions.Find(f)]) {
      far[f] = 0;
      ++report.bridged_faces;
    }
  }
}

// nanoflann's view of the supporting points.
struct PointCloud {
  const PositionsF& points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points.rows()); }
  float kdtree_get_pt(size_t i, size_t dim) const {
    return points(static_cast<Eigen::Index>(i), dim);
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using PointTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointCloud>, PointCloud,
                                        3, size_t>;

// Quadric error decimation module (Garland and Heckbert 1997) with boundary constraints: every
// boundary edge adds the quadric of the plane through it perpendicular to its face, weighted by
// boundary_weight times its squared length, so that collapses keep the outline where it is.
// (OpenMesh's ModQuadricT has no boundary term: the trimmed outline of the face would shrink.)
template <class MeshT>
class ModBoundaryQuadricT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ModBoundaryQuadricT, MeshT, BoundaryQuadric);

  explicit ModBoundaryQuadricT(MeshT& mesh) : Base(mesh, false) {
    Base::mesh().add_property(quadrics_);
  }
  ~ModBoundaryQuadricT() override { Base::mesh().remove_property(quadrics_); }

  void set_boundary_weight(double weight) { boundary_weight_ = weight; }

  void initialize() override {
    MeshT& mesh = Base::mesh();
    for (const auto vh : mesh.vertices()) mesh.property(quadrics_, vh).clear();
    for (const auto fh : mesh.faces()) {
      auto it = mesh.cfv_iter(fh);
      const auto v0 = *it++, v1 = *it++, v2 = *it;
      const Eigen::Vector3d a = mesh.point(v0), b = mesh.point(v1), c = mesh.point(v2);
      Eigen::Vector3d n = (b - a).cross(c - a);
      const double twice_area = n.norm();
      if (!(twice_area > 0.0)) continue;
      n /= twice_area;
      Quadric q(n.x(), n.y(), n.z(), -n.dot(a));
      q *= 0.5 * twice_area;
      mesh.property(quadrics_, v0) += q;
      mesh.property(quadrics_, v1) += q;
      mesh.property(quadrics_, v2) += q;
    }
    for (const auto heh : mesh.halfedges()) {
      if (!mesh.is_boundary(heh)) continue;
      const auto inner = mesh.opposite_halfedge_handle(heh);
      const auto fh = mesh.face_handle(inner);
      const auto va = mesh.from_vertex_handle(heh), vb = mesh.to_vertex_handle(heh);
      const Eigen::Vector3d a = mesh.point(va), b = mesh.point(vb);
      const Eigen::Vector3d n = mesh.calc_face_normal(fh);
      Eigen::Vector3d m = (b - a).cross(n);
      const double length = (b - a).norm();
      if (!(m.norm() > 0.0)) continue;
      m.normalize();
      Quadric q(m.x(), m.y(), m.z(), -m.dot(a));
      q *= boundary_weight_ * length * length;
      mesh.property(quadrics_, va) += q;
      mesh.property(quadrics_, vb) += q;
    }
  }

  float collapse_priority(const CollapseInfo& ci) override {
    Quadric q = Base::mesh().property(quadrics_, ci.v0);
    q += Base::mesh().property(quadrics_, ci.v1);
    // Rounding can make the error of an exact fit slightly negative, which would read as
    // "illegal collapse".
    return static_cast<float>(std::max(0.0, q(ci.p1)));
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    Base::mesh().property(quadrics_, ci.v1) += Base::mesh().property(quadrics_, ci.v0);
  }

 private:
  using Quadric = OpenMesh::Geometry::QuadricT<double>;
  double boundary_weight_ = 100.0;
  OpenMesh::VPropHandleT<Quadric> quadrics_;
};

void Decimate(Mesh& mesh, const MeshCleanupOptions& options) {
  mesh.request_face_normals();
  mesh.update_face_normals();
  OpenMesh::Decimater::DecimaterT<Mesh> decimater(mesh);
  ModBoundaryQuadricT<Mesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle flipping;
  decimater.add(quadric);
  decimater.add(flipping);
  decimater.module(quadric).set_boundary_weight(options.boundary_weight);
  decimater.module(flipping).set_max_normal_deviation(options.max_normal_deviation_degrees);
  if (!decimater.initialize()) {
    throw TopologyError("mesh cleanup: OpenMesh's decimater refused the mesh");
  }
  decimater.decimate_to(static_cast<size_t>(options.target_vertices));
  mesh.garbage_collection();
  mesh.release_face_normals();
}

}  // namespace

std::vector<uint8_t> MeasuredVertices(const Mesh& mesh, const PositionsF& support_points_mm,
                                      double max_distance_mm) {
  std::vector<uint8_t> measured(mesh.n_vertices(), 0);
  if (support_points_mm.rows() == 0) return measured;
  const PointCloud cloud{support_points_mm};
  const PointTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  const float limit = static_cast<float>(max_distance_mm);
  for (const auto vh : mesh.vertices()) {
    const auto p = mesh.point(vh);
    const float query[3] = {static_cast<float>(p[0]), static_cast<float>(p[1]),
                            static_cast<float>(p[2])};
    size_t index = 0;
    float squared = 0.0f;
    tree.knnSearch(query, 1, &index, &squared);
    measured[vh.idx()] = std::sqrt(squared) <= limit ? 1 : 0;
  }
  return measured;
}

const OptionTable<MeshCleanupOptions>& MeshCleanupOptions::Describe() {
  using O = MeshCleanupOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("max_distance_mm", &O::max_distance_mm, Above(0, 1e4),
               "keep faces whose vertices lie within this of a fused point, mm")
          .Add("fill_distance_mm", &O::fill_distance_mm, Between(0, 1e4),
               "keep Poisson's surface as filled within this distance of the points where they "
               "surround it, mm (0 = off)")
          .Add("fill_max_angle_degrees", &O::fill_max_angle_degrees,
               OptionRange{0, 180, true, true},
               "points surround a vertex when they leave no empty angle wider than this around it, "
               "degrees")
          .Add("max_hole_perimeter_mm", &O::max_hole_perimeter_mm, Between(0, 1e4),
               "but keep enclosed gaps of such faces shorter than this around, mm (0 = none)")
          .Add("keep_largest_component", &O::keep_largest_component,
               "keep only the connected component of largest area")
          .Add("target_vertices", &O::target_vertices, Between(0, 1e8),
               "vertex count of the reference mesh (0 = no decimation)")
          .Add("boundary_weight", &O::boundary_weight, Between(0, 1e9),
               "decimation: weight of the boundary quadrics")
          .Add("max_normal_deviation_degrees", &O::max_normal_deviation_degrees, Between(1, 180),
               "decimation: refuse collapses that turn a normal by more, degrees");
  return table;
}

void MeshCleanupOptions::Check() const {
  Describe().CheckRanges(*this, "MeshCleanupOptions");
  if (target_vertices > 0 && target_vertices < 4) {
    throw InvalidInput(Field("target_vertices") + " must be 0 (no decimation) or at least 4 (got " +
                       std::to_string(target_vertices) + ")");
  }
}

std::string MeshCleanupReport::Summary() const {
  std::ostringstream out;
  out << "mesh cleanup: " << input_vertices << " vertices, " << input_faces << " faces in; removed "
      << far_faces << " faces far from the points (" << filled_faces << " filled, "
      << bridged_faces << " more in " << bridged_gaps << " small enclosed gaps kept), " << small_component_faces << " in "
      << std::max(0, components - 1) << " smaller components, "
      << nonmanifold_edge_faces + nonmanifold_vertex_faces + reader_nonmanifold_faces
      << " at non-manifold edges or vertices, " << degenerate_faces << " degenerate; "
      << vertices_before_decimation << " -> " << output_vertices << " vertices, " << output_faces
      << " faces out, " << holes << " holes left ("
      << (holes > 0 ? FormatFixed(smallest_hole_perimeter_mm, 1) + "-" +
                          FormatFixed(largest_hole_perimeter_mm, 1) + " mm around"
                    : std::string("none"))
      << ")";
  return out.str();
}

std::vector<BoundaryLoop> FindBoundaryLoops(const Mesh& mesh) {
  std::vector<uint8_t> seen(mesh.n_halfedges(), 0);
  std::vector<BoundaryLoop> loops;
  for (const auto start : mesh.halfedges()) {
    if (!mesh.is_boundary(start) || seen[start.idx()]) continue;
    BoundaryLoop loop;
    auto h = start;
    do {
      seen[h.idx()] = 1;
      loop.vertices.push_back(mesh.from_vertex_handle(h).idx());
      h = mesh.next_halfedge_handle(h);
    } while (h != start && !seen[h.idx()]);
    const size_t n = loop.vertices.size();
    for (int v : loop.vertices) loop.centroid_mm += mesh.point(Mesh::VertexHandle(v));
    loop.centroid_mm /= static_cast<double>(n);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d a = mesh.point(Mesh::VertexHandle(loop.vertices[i]));
      const Eigen::Vector3d b = mesh.point(Mesh::VertexHandle(loop.vertices[(i + 1) % n]));
      loop.perimeter_mm += (b - a).norm();
      loop.area_mm2 += 0.5 * (a - loop.centroid_mm).cross(b - loop.centroid_mm).norm();
    }
    loops.push_back(std::move(loop));
  }
  std::stable_sort(loops.begin(), loops.end(), [](const BoundaryLoop& x, const BoundaryLoop& y) {
    return x.perimeter_mm > y.perimeter_mm;
  });
  return loops;
}

Mesh CleanupMesh(const Mesh& mesh, const PositionsF& support_points_mm,
                 const MeshCleanupOptions& options, MeshCleanupReport* report_out) {
  options.Check();
  if (support_points_mm.rows() == 0) {
    throw InvalidInput("mesh cleanup got no supporting points: give the fused stereo points");
  }
  CheckFinitePositions(support_points_mm.data(), static_cast<size_t>(support_points_mm.rows()),
                       "the supporting points");
  if (mesh.n_faces() == 0) throw InvalidInput("mesh cleanup got a mesh without faces");
  MeshCleanupReport report;
  report.input_vertices = static_cast<int>(mesh.n_vertices());
  report.input_faces = static_cast<int>(mesh.n_faces());

  Soup soup = SoupFromMesh(mesh, &report.reader_nonmanifold_faces);
  report.degenerate_faces += RemoveDegenerate(soup);

  // Distance of every vertex to the nearest supporting point.
  const PointCloud cloud{support_points_mm};
  const PointTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));  // builds it
  const int n = static_cast<int>(soup.positions.rows());
  std::vector<float> distance(n, std::numeric_limits<float>::infinity());
  std::vector<uint8_t> used(n, 0);
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (soup.alive[f]) {
      for (int v : soup.triangles[f]) used[v] = 1;
    }
  }
  float nearest = std::numeric_limits<float>::infinity();
  for (int v = 0; v < n; ++v) {
    if (!used[v]) continue;
    const float query[3] = {static_cast<float>(soup.positions(v, 0)),
                            static_cast<float>(soup.positions(v, 1)),
                            static_cast<float>(soup.positions(v, 2))};
    size_t index = 0;
    float squared = 0.0f;
    tree.knnSearch(query, 1, &index, &squared);
    distance[v] = std::sqrt(squared);
    nearest = std::min(nearest, distance[v]);
  }
  const float limit = static_cast<float>(options.max_distance_mm);
  // Step 2a: vertices beyond max_distance_mm but within fill_distance_mm of the points, with
  // points all around them (not at the outline, where Poisson's hull wraps away), stay as filled
  // surface.
  std::vector<uint8_t> fillable(n, 0);
  if (options.fill_distance_mm > options.max_distance_mm) {
    const float reach = static_cast<float>(options.fill_distance_mm);
    const float search = 2.5f * reach;
    const double max_gap = options.fill_max_angle_degrees * M_PI / 180.0;
    std::vector<std::pair<size_t, float>> found;
    std::vector<double> angles;
    nanoflann::SearchParams params;
    params.sorted = false;
    for (int v = 0; v < n; ++v) {
      if (!used[v] || !(distance[v] > limit) || distance[v] > reach) continue;
      const Eigen::Vector3d p = soup.P(v);
      const float query[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                              static_cast<float>(p.z())};
      found.clear();
      tree.radiusSearch(query, search * search, found, params);
      if (found.size() < 8) continue;
      // At most 512 of them (every k-th), for the tangent plane and the directions.
      const size_t step = std::max<size_t>(1, found.size() / 512);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      int count = 0;
      for (size_t i = 0; i < found.size(); i += step, ++count) {
        mean += support_points_mm.row(found[i].first).transpose().cast<double>();
      }
      mean /= count;
      Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
      for (size_t i = 0; i < found.size(); i += step) {
        const Eigen::Vector3d q =
            support_points_mm.row(found[i].first).transpose().cast<double>() - mean;
        covariance += q * q.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
      const Eigen::Vector3d u = eigen.eigenvectors().col(2), w = eigen.eigenvectors().col(1);
      angles.clear();
      for (size_t i = 0; i < found.size(); i += step) {
        const Eigen::Vector3d q =
            support_points_mm.row(found[i].first).transpose().cast<double>() - p;
        angles.push_back(std::atan2(q.dot(w), q.dot(u)));
      }
      std::sort(angles.begin(), angles.end());
      double gap = angles.front() + 2.0 * M_PI - angles.back();
      for (size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
      fillable[v] = gap <= max_gap;
    }
  }
  std::vector<uint8_t> far(soup.triangles.size(), 0);
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (!soup.alive[f]) continue;
    const auto& t = soup.triangles[f];
    for (int v : t) {
      if (distance[v] > limit && !fillable[v]) far[f] = 1;
    }
    if (!far[f] && (distance[t[0]] > limit || distance[t[1]] > limit || distance[t[2]] > limit)) {
      ++report.filled_faces;
      report.filled_area_mm2 += soup.Area(static_cast<int>(f));
    }
  }
  KeepEnclosedGaps(soup, far, options, report);
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    if (soup.alive[f] && far[f]) {
      soup.alive[f] = 0;
      ++report.far_faces;
    }
  }
  if (soup.AliveCount() == 0) {
    throw InvalidInput("no face of the mesh lies within " + FormatNumber(options.max_distance_mm) +
                       " mm of the " + std::to_string(support_points_mm.rows()) +
                       " supporting points (the nearest vertex is " + FormatNumber(nearest) +
                       " mm away): are the mesh and the points in the same frame and unit?");
  }

  Mesh result = RepairAndBuild(soup, options, report);
  report.vertices_before_decimation = static_cast<int>(result.n_vertices());
  if (options.target_vertices > 0 &&
      static_cast<int>(result.n_vertices()) > options.target_vertices) {
    Decimate(result, options);
    // Decimation keeps the mesh manifold; degenerate slivers are possible: one more pass.
    int ignored = 0;
    Soup again = SoupFromMesh(result, &ignored);
    report.degenerate_faces += RemoveDegenerate(again);
    result = RepairAndBuild(again, options, report);
  }
  report.output_vertices = static_cast<int>(result.n_vertices());
  report.output_faces = static_cast<int>(result.n_faces());
  const std::vector<BoundaryLoop> loops = FindBoundaryLoops(result);
  for (size_t i = 1; i < loops.size(); ++i) {
    ++report.holes;
    report.holes_area_mm2 += loops[i].area_mm2;
  }
  if (loops.size() > 1) {
    report.largest_hole_perimeter_mm = loops[1].perimeter_mm;
    report.smallest_hole_perimeter_mm = loops.back().perimeter_mm;
  }
  CheckMesh(result, "the cleaned mesh");
  if (report_out) *report_out = report;
  return result;
}

}  // namespace facecap
