#include "interpolate/geodesic_cut.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace facecap {

const OptionTable<GeodesicCutOptions>& GeodesicCutOptions::Describe() {
  using O = GeodesicCutOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("mouth", &O::mouth,
               "geodesics cut along the lip line (interpolate/geodesic_cut.h; measured worse on "
               "the synthetic face, docs/animate.md)")
          .Add("eyes", &O::eyes, "geodesics cut along each lid line");
  return table;
}

void GeodesicCutOptions::Check() const {
  if (!(reach > 0) || !std::isfinite(reach)) {
    throw InvalidInput("geodesic cut: reach must be positive (got " + FormatNumber(reach) + ")");
  }
}

namespace {

Eigen::Vector3d LandmarkPosition(const LandmarkSet& landmarks, const PositionsD& neutral,
                                 const char* name, const char* purpose) {
  const Landmark* l = landmarks.Find(name);
  if (!l || l->vertex < 0 || l->vertex >= neutral.rows()) {
    throw InvalidInput(std::string("geodesic cut: the landmarks have no ") + name + " (" + purpose +
                       ")");
  }
  return neutral.row(l->vertex).transpose();
}

// The edges crossing the plane through `a` and `b` with unit normal `normal`, between a and b.
void CutAcross(const VertexAdjacency& adjacency, const PositionsD& p, const Eigen::Vector3d& a,
               const Eigen::Vector3d& b, const Eigen::Vector3d& normal, double reach,
               std::vector<std::pair<int, int>>* edges) {
  const Eigen::Vector3d axis = b - a;
  const double length2 = axis.squaredNorm();
  const double max_offset = reach * std::sqrt(length2);
  auto inside = [&](int v) {
    const Eigen::Vector3d q = p.row(v).transpose() - a;
    const double t = q.dot(axis) / length2;
    return t >= 0 && t <= 1 && (q - t * axis).norm() <= max_offset;
  };
  auto side = [&](int v) { return (p.row(v).transpose() - a).dot(normal) >= 0; };
  for (int v = 0; v < adjacency.num_vertices(); ++v) {
    if (!inside(v)) continue;
    for (const int* u = adjacency.begin(v); u != adjacency.end(v); ++u) {
      if (*u > v && side(*u) != side(v) && inside(*u)) edges->emplace_back(v, *u);
    }
  }
}

}  // namespace

GeodesicCut FindMouthAndEyeCut(const Mesh& topology, const PositionsD& neutral,
                               const LandmarkSet& landmarks, const GeodesicCutOptions& options) {
  options.Check();
  if (neutral.rows() != static_cast<Eigen::Index>(topology.n_vertices())) {
    throw InvalidInput("geodesic cut: " + std::to_string(neutral.rows()) + " positions for " +
                       std::to_string(topology.n_vertices()) + " vertices");
  }
  GeodesicCut cut;
  if (!options.mouth && !options.eyes) return cut;
  const VertexAdjacency adjacency = BuildAdjacency(topology);
  const char* mouth_purpose = "the lip line of the mouth cut";
  const Eigen::Vector3d cheilion_l =
      LandmarkPosition(landmarks, neutral, "cheilion_left", mouth_purpose);
  const Eigen::Vector3d cheilion_r =
      LandmarkPosition(landmarks, neutral, "cheilion_right", mouth_purpose);
  if ((cheilion_l - cheilion_r).norm() <= 0) {
    throw InvalidInput("geodesic cut: cheilion_left and cheilion_right coincide");
  }
  if (options.mouth) {
    const Eigen::Vector3d upper =
        LandmarkPosition(landmarks, neutral, "labiale_superius", mouth_purpose);
    const Eigen::Vector3d lower =
        LandmarkPosition(landmarks, neutral, "labiale_inferius", mouth_purpose);
    const Eigen::Vector3d stomion = 0.5 * (upper + lower);
    Eigen::Vector3d normal = (cheilion_l - cheilion_r).cross(stomion - cheilion_r);
    if (!(normal.norm() > 1e-9 * (cheilion_l - cheilion_r).squaredNorm())) {
      throw InvalidInput("geodesic cut: the mouth corners and the lip midpoint are collinear");
    }
    normal.normalize();
    if (normal.dot(upper - lower) < 0) normal = -normal;
    const size_t before = cut.edges.size();
    CutAcross(adjacency, neutral, cheilion_r, cheilion_l, normal, options.reach, &cut.edges);
    cut.mouth_edges = static_cast<int>(cut.edges.size() - before);
  }
  if (options.eyes) {
    const char* eye_purpose = "the lid lines of the eye cut";
    const Eigen::Vector3d endo_l =
        LandmarkPosition(landmarks, neutral, "endocanthion_left", eye_purpose);
    const Eigen::Vector3d endo_r =
        LandmarkPosition(landmarks, neutral, "endocanthion_right", eye_purpose);
    const Eigen::Vector3d exo_l =
        LandmarkPosition(landmarks, neutral, "exocanthion_left", eye_purpose);
    const Eigen::Vector3d exo_r =
        LandmarkPosition(landmarks, neutral, "exocanthion_right", eye_purpose);
    const Eigen::Vector3d x = endo_l - endo_r;
    const Eigen::Vector3d up = 0.5 * (endo_l + endo_r) - 0.5 * (cheilion_l + cheilion_r);
    Eigen::Vector3d forward = x.cross(up);
    if (!(forward.norm() > 1e-9 * x.norm() * up.norm())) {
      throw InvalidInput("geodesic cut: the eye corners and the mouth corners give no face frame");
    }
    forward.normalize();
    const size_t before = cut.edges.size();
    for (const auto& [endo, exo] : {std::pair{endo_l, exo_l}, std::pair{endo_r, exo_r}}) {
      if ((exo - endo).norm() <= 0) {
        throw InvalidInput("geodesic cut: an endocanthion and its exocanthion coincide");
      }
      Eigen::Vector3d normal = (exo - endo).cross(forward).normalized();
      if (normal.dot(up) < 0) normal = -normal;
      CutAcross(adjacency, neutral, endo, exo, normal, options.reach, &cut.edges);
    }
    cut.eye_edges = static_cast<int>(cut.edges.size() - before);
  }
  std::sort(cut.edges.begin(), cut.edges.end());
  cut.edges.erase(std::unique(cut.edges.begin(), cut.edges.end()), cut.edges.end());
  return cut;
}

VertexAdjacency CutAdjacency(const VertexAdjacency& adjacency, const GeodesicCut& cut) {
  const int n = adjacency.num_vertices();
  std::vector<std::pair<int, int>> edges = cut.edges;
  for (auto& [a, b] : edges) {
    if (a > b) std::swap(a, b);
  }
  std::sort(edges.begin(), edges.end());
  auto removed = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    return std::binary_search(edges.begin(), edges.end(), std::pair<int, int>(a, b));
  };
  VertexAdjacency out;
  out.is_boundary = adjacency.is_boundary;
  out.offsets.assign(1, 0);
  out.offsets.reserve(n + 1);
  out.neighbors.reserve(adjacency.neighbors.size());
  for (int v = 0; v < n; ++v) {
    for (const int* u = adjacency.begin(v); u != adjacency.end(v); ++u) {
      if (!removed(v, *u)) out.neighbors.push_back(*u);
    }
    out.offsets.push_back(static_cast<int>(out.neighbors.size()));
  }
  return out;
}

}  // namespace facecap
