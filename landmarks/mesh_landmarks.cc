#include "landmarks/mesh_landmarks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nanoflann.hpp>
#include <vector>

#include "core/curvature.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"

namespace facecap {

void MeshLandmarkOptions::Check() const {
  auto positive = [](double value, const char* name) {
    if (!(value > 0) || !std::isfinite(value)) {
      throw InvalidInput(std::string("mesh landmarks: ") + name + " must be positive, got " +
                         FormatNumber(value));
    }
  };
  positive(min_shell, "min_shell");
  positive(prominence_radius, "prominence_radius");
  positive(min_prominence, "min_prominence");
  positive(curvature_patch_mm, "curvature_patch_mm");
  positive(corner_smoothing, "corner_smoothing");
  if (!(corner_boundary_margin >= 0) || !std::isfinite(corner_boundary_margin)) {
    throw InvalidInput("mesh landmarks: corner_boundary_margin must be non-negative, got " +
                       FormatNumber(corner_boundary_margin));
  }
  positive(intercanthal_mean_mm, "intercanthal_mean_mm");
  positive(min_intercanthal_mm, "min_intercanthal_mm");
  positive(max_asymmetry, "max_asymmetry");
  positive(min_nose_depth_mm, "min_nose_depth_mm");
  if (mm_per_unit) positive(*mm_per_unit, "mm_per_unit");
  if (!(max_intercanthal_mm > min_intercanthal_mm)) {
    throw InvalidInput("mesh landmarks: max_intercanthal_mm (" + FormatNumber(max_intercanthal_mm) +
                       ") must exceed min_intercanthal_mm (" + FormatNumber(min_intercanthal_mm) +
                       ")");
  }
  if (!(max_nose_depth_mm > min_nose_depth_mm)) {
    throw InvalidInput("mesh landmarks: max_nose_depth_mm must exceed min_nose_depth_mm");
  }
  if (min_shell >= 1.0) throw InvalidInput("mesh landmarks: min_shell must be below 1");
}

LandmarkSet MeshLandmarks::ToLandmarkSet() const {
  LandmarkSet set;
  set.mm_per_unit = mm_per_unit;
  set.landmarks.push_back({"endocanthion_left", endocanthion_left, endocanthion_left_position});
  set.landmarks.push_back({"endocanthion_right", endocanthion_right, endocanthion_right_position});
  set.landmarks.push_back({"pronasale", pronasale, pronasale_position});
  return set;
}

namespace {

struct PointCloud {
  const PositionsD* points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points->rows()); }
  double kdtree_get_pt(size_t i, size_t d) const {
    return (*points)(Eigen::Index(i), Eigen::Index(d));
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using VertexTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud>,
                                        PointCloud, 3, uint32_t>;

// Vertices and their geometry, with a kd-tree for ball and nearest-vertex queries.
struct Surface {
  PositionsD positions;
  PositionsD normals;
  Eigen::VectorXd areas;
  PointCloud cloud{nullptr};
  std::unique_ptr<VertexTree> tree;

  void Build() {
    cloud.points = &positions;
    tree = std::make_unique<VertexTree>(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    tree->buildIndex();
  }
  std::vector<std::pair<uint32_t, double>> Ball(const Eigen::Vector3d& centre,
                                                double radius) const {
    std::vector<std::pair<uint32_t, double>> found;
    nanoflann::SearchParams params;
    params.sorted = false;
    tree->radiusSearch(centre.data(), radius * radius, found, params);
    return found;
  }
  int Nearest(const Eigen::Vector3d& query, double* distance = nullptr) const {
    uint32_t index = 0;
    double squared = 0;
    tree->knnSearch(query.data(), 1, &index, &squared);
    if (distance) *distance = std::sqrt(squared);
    return static_cast<int>(index);
  }
  Eigen::Vector3d P(int v) const { return positions.row(v).transpose(); }
};

// Height of vertex v above the area-weighted centroid of the surface within `radius`, along
// that neighbourhood's mean normal; also gives the (unit) mean normal.
double Prominence(const Surface& s, int v, double radius, Eigen::Vector3d* normal_out = nullptr) {
  const Eigen::Vector3d p = s.P(v);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
  double area = 0;
  for (const auto& [u, d2] : s.Ball(p, radius)) {
    const double a = s.areas[u];
    centroid += a * s.P(static_cast<int>(u));
    normal += a * s.normals.row(u).transpose();
    area += a;
  }
  if (!(area > 0) || normal.norm() == 0) return 0.0;
  centroid /= area;
  normal.normalize();
  if (normal_out) *normal_out = normal;
  return (p - centroid).dot(normal);
}

Eigen::Vector3d Reflect(const Eigen::Vector3d& p, const Eigen::Vector3d& origin,
                        const Eigen::Vector3d& normal) {
  return p - 2.0 * (p - origin).dot(normal) * normal;
}

// Trimmed mean (the smallest `keep` share) of values.
double TrimmedMean(std::vector<double> values, double keep) {
  if (values.empty()) return 0;
  const size_t n = std::max<size_t>(1, static_cast<size_t>(values.size() * keep));
  std::nth_element(values.begin(), values.begin() + (n - 1), values.end());
  double sum = 0;
  for (size_t i = 0; i < n; ++i) sum += values[i];
  return sum / n;
}

struct SymmetryPlane {
  Eigen::Vector3d origin;
  Eigen::Vector3d normal;
  double rms = 0;  // trimmed RMS distance of the mirrored sample from the surface
};

// The plane through (about) `origin`, containing `forward`, that best maps the sample onto the
// surface's mirror image: a search over the angle about `forward`, then mirror-ICP.
SymmetryPlane FindSymmetryPlane(const Surface& s, const std::vector<int>& sample,
                                const Eigen::Vector3d& origin, const Eigen::Vector3d& forward) {
  Eigen::Vector3d a = forward.unitOrthogonal();
  Eigen::Vector3d b = forward.cross(a).normalized();
  auto cost = [&](const Eigen::Vector3d& o, const Eigen::Vector3d& n) {
    std::vector<double> d2;
    d2.reserve(sample.size());
    for (int v : sample) {
      double d = 0;
      s.Nearest(Reflect(s.P(v), o, n), &d);
      d2.push_back(d * d);
    }
    return std::sqrt(TrimmedMean(d2, 0.8));
  };
  SymmetryPlane best{origin, a, std::numeric_limits<double>::infinity()};
  for (int step = 0; step < 90; ++step) {
    const double phi = M_PI * step / 90.0;
    const Eigen::Vector3d n = std::cos(phi) * a + std::sin(phi) * b;
    const double c = cost(origin, n);
    if (c < best.rms) best = {origin, n, c};
  }
  // Mirror-ICP: pair each sample vertex p with the vertex m nearest its mirror image; for the
  // true plane p - m is along the normal and (p + m) / 2 lies in the plane.
  for (int iteration = 0; iteration < 15; ++iteration) {
    struct Pair {
      Eigen::Vector3d p, m;
      double d;
    };
    std::vector<Pair> pairs;
    pairs.reserve(sample.size());
    for (int v : sample) {
      const Eigen::Vector3d p = s.P(v);
      double d = 0;
      const int m = s.Nearest(Reflect(p, best.origin, best.normal), &d);
      pairs.push_back({p, s.P(m), d});
    }
    std::vector<double> ds;
    for (const Pair& q : pairs) ds.push_back(q.d);
    std::vector<double> sorted = ds;
    const size_t k = static_cast<size_t>(sorted.size() * 0.8);
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    const double limit = sorted[k];
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (const Pair& q : pairs) {
      if (q.d > limit) continue;
      Eigen::Vector3d diff = q.p - q.m;
      if (diff.dot(best.normal) < 0) diff = -diff;
      n += diff;
    }
    if (n.norm() == 0) break;
    n.normalize();
    double offset = 0;
    int count = 0;
    for (const Pair& q : pairs) {
      if (q.d > limit) continue;
      offset += (0.5 * (q.p + q.m) - best.origin).dot(n);
      ++count;
    }
    const Eigen::Vector3d o = best.origin + (offset / std::max(1, count)) * n;
    const double c = cost(o, n);
    if (c >= best.rms * 0.9999) break;
    best = {o, n, c};
  }
  return best;
}

struct CornerPair {
  int left = -1, right = -1;
  double score = std::numeric_limits<double>::infinity();
};

}  // namespace

MeshLandmarks FindMeshLandmarks(const Mesh& mesh, const MeshLandmarkOptions& options) {
  options.Check();
  if (mesh.n_vertices() < 100 || mesh.n_faces() == 0) {
    throw TopologyError("mesh landmarks: the mesh has " + std::to_string(mesh.n_vertices()) +
                        " vertices and " + std::to_string(mesh.n_faces()) +
                        " triangles; a face needs at least 100 vertices");
  }
  Surface s;
  s.positions = MeshPositions(mesh);
  const Triangles triangles = MeshTriangles(mesh);
  s.normals = VertexNormals(triangles, s.positions);
  s.areas = VertexAreas(triangles, s.positions);
  const int n = static_cast<int>(s.positions.rows());
  for (int v = 0; v < n; ++v) {
    if (!s.positions.row(v).allFinite()) {
      throw InvalidInput("mesh landmarks: vertex " + std::to_string(v) +
                         " has a non-finite coordinate");
    }
  }
  s.Build();

  MeshLandmarks out;
  const double area = s.areas.sum();
  const double size = std::sqrt(area);
  out.face_size = size;
  // 1. An open shell.
  Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero();
  for (int v = 0; v < n; ++v) mean_normal += s.areas[v] * s.normals.row(v).transpose();
  const double shell = mean_normal.norm() / area;
  if (!(shell >= options.min_shell)) {
    throw InvalidInput("mesh landmarks: not a face: the surface's area-weighted mean normal is " +
                       FormatNumber(std::round(shell * 1000) / 1000) +
                       " of its area (a face mesh, an open shell, gives about 0.8; at least " +
                       FormatNumber(options.min_shell) + " is needed; a closed surface gives 0)");
  }
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  // The boundary's loops (connected boundary vertices): the outline is the longest, the others
  // are holes (a stereo reconstruction leaves the nostrils, the mouth slit and the alar creases
  // open). Only the outline limits the nose search: the nose tip of a reconstruction lies 10 mm
  // from the nostrils' holes, well within the prominence radius (34 mm).
  std::vector<int> outline, holes;
  {
    std::vector<int> loop_of(n, -1);
    std::vector<std::vector<int>> loops;
    for (int v = 0; v < n; ++v) {
      if (!adjacency.is_boundary[v] || loop_of[v] >= 0) continue;
      std::vector<int> loop = {v};
      loop_of[v] = static_cast<int>(loops.size());
      for (size_t k = 0; k < loop.size(); ++k) {
        for (const int* w = adjacency.begin(loop[k]); w != adjacency.end(loop[k]); ++w) {
          if (adjacency.is_boundary[*w] && loop_of[*w] < 0) {
            loop_of[*w] = loop_of[v];
            loop.push_back(*w);
          }
        }
      }
      loops.push_back(std::move(loop));
    }
    size_t longest = 0;
    for (size_t k = 1; k < loops.size(); ++k) {
      if (loops[k].size() > loops[longest].size()) longest = k;
    }
    for (size_t k = 0; k < loops.size(); ++k) {
      std::vector<int>& to = k == longest ? outline : holes;
      to.insert(to.end(), loops[k].begin(), loops[k].end());
    }
  }
  std::vector<double> from_boundary(n, std::numeric_limits<double>::infinity());
  if (!outline.empty()) from_boundary = GeodesicDistances(adjacency, s.positions, outline);
  // Distance from any boundary (outline or hole): the curvature at a boundary is that of a
  // one-sided patch, and a hole's rim can look like a pit; corners are not taken there.
  std::vector<double> from_any_boundary = from_boundary;
  if (!holes.empty()) {
    const std::vector<double> from_holes = GeodesicDistances(adjacency, s.positions, holes);
    for (int v = 0; v < n; ++v)
      from_any_boundary[v] = std::min(from_any_boundary[v], from_holes[v]);
  }
  const double corner_margin = options.corner_boundary_margin * size;

  // 2. Pronasale: the most prominent vertex away from the boundary, first on a subsample.
  const double radius = options.prominence_radius * size;
  const int stride = std::max(1, n / 4000);
  int nose = -1;
  double best_prominence = -std::numeric_limits<double>::infinity();
  for (int v = 0; v < n; v += stride) {
    if (!(from_boundary[v] > radius)) continue;
    const double h = Prominence(s, v, radius);
    if (h > best_prominence) {
      best_prominence = h;
      nose = v;
    }
  }
  if (nose < 0) {
    throw InvalidInput("mesh landmarks: not a face: no vertex lies " +
                       FormatNumber(options.prominence_radius) +
                       " x sqrt(area) from the boundary (the surface is too narrow)");
  }
  for (const auto& [u, d2] : s.Ball(s.P(nose), radius / 4)) {
    if (!(from_boundary[u] > radius)) continue;
    const double h = Prominence(s, static_cast<int>(u), radius);
    if (h > best_prominence) {
      best_prominence = h;
      nose = static_cast<int>(u);
    }
  }
  out.prominence = best_prominence / radius;
  {
    char line[160];
    std::snprintf(
        line, sizeof line,
        "mesh landmarks: s = sqrt(area) %.4g, shell %.3f, nose vertex %d, prominence %.3f", size,
        shell, nose, out.prominence);
    LogVerbose(line);
  }
  if (!(out.prominence >= options.min_prominence)) {
    throw InvalidInput(
        "mesh landmarks: not a face: nothing sticks out like a nose (the most "
        "prominent point rises " +
        FormatNumber(std::round(out.prominence * 1000) / 1000) +
        " x the neighbourhood radius above its surroundings; a nose gives "
        "about 0.3, at least " +
        FormatNumber(options.min_prominence) + " is needed)");
  }
  Eigen::Vector3d forward;
  Prominence(s, nose, 2 * radius, &forward);

  // 3. The mid-sagittal plane.
  std::vector<int> sample;
  {
    const auto ball = s.Ball(s.P(nose), 2.5 * radius);
    const size_t step = std::max<size_t>(1, ball.size() / 2500);
    for (size_t i = 0; i < ball.size(); i += step)
      sample.push_back(static_cast<int>(ball[i].first));
  }
  const SymmetryPlane plane = FindSymmetryPlane(s, sample, s.P(nose), forward);
  out.mirror_rms = plane.rms / size;
  forward = (forward - forward.dot(plane.normal) * plane.normal).normalized();

  // 4. Curvature at a provisional scale: only the patch size depends on it. The canonical face's
  // intercanthal width is 0.20 of sqrt(area) (37 mm, 188 mm); the corners found give the scale.
  const double guess_mm_per_unit =
      options.mm_per_unit ? *options.mm_per_unit : options.intercanthal_mean_mm / (0.2 * size);
  CurvatureOptions curvature_options;
  curvature_options.patch_mm = options.curvature_patch_mm / 2.0;  // a radius
  const VertexCurvatures curvature = EstimateCurvature(mesh, guess_mm_per_unit, curvature_options);
  // Mean curvature smoothed over a ball (area-weighted) for the corner search: the minimum of
  // the raw H is a single vertex and moves with noise (0.05 mm of noise moved it by 11 mm).
  const double smoothing_radius = options.corner_smoothing * size;
  std::vector<double> smoothed_H(n, std::numeric_limits<double>::quiet_NaN());
  auto AverageH = [&](int v, double ball_radius) {
    double sum = 0, weight = 0;
    for (const auto& [u, d2] : s.Ball(s.P(v), ball_radius)) {
      const double w = s.areas[u] * std::exp(-d2 / (0.5 * ball_radius * ball_radius));
      sum += w * curvature.H[u];
      weight += w;
    }
    return weight > 0 ? sum / weight : double(curvature.H[v]);
  };
  auto SmoothedH = [&](int v) {
    if (std::isnan(smoothed_H[v])) smoothed_H[v] = AverageH(v, smoothing_radius);
    return smoothed_H[v];
  };
  // Coarse to fine: the smoothed minimum lies a little into the eye (the ball straddles the
  // corner); the minimum at half the smoothing within one smoothing radius of it is the corner.
  auto Refine = [&](int v) {
    int best = v;
    double best_H = AverageH(v, 0.5 * smoothing_radius);
    for (const auto& [u, d2] : s.Ball(s.P(v), smoothing_radius)) {
      if (from_any_boundary[u] < corner_margin) continue;
      const double h = AverageH(static_cast<int>(u), 0.5 * smoothing_radius);
      if (h < best_H) {
        best_H = h;
        best = static_cast<int>(u);
      }
    }
    return best;
  };

  // Both senses of "up" along the symmetry plane: in each, the most concave mirror pair in the
  // window above the nose tip (face frame, relative to s: the canonical face's corners lie at
  // |x| 0.10, y 0.15, z -0.20), and the mid-line between them must be convex across (the nasal
  // bridge: H > 0; between the mouth corners, the other sense's candidates, the lips meet in a
  // concave seam or the mouth is open).
  const Eigen::Vector3d tip = s.P(nose);
  struct Candidate {
    CornerPair pair;
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    int bridge = -1;  // the mid-line vertex of least smoothed H
    double bridge_H = -std::numeric_limits<double>::infinity();
  };
  std::vector<Candidate> candidates;
  for (int sense : {1, -1}) {
    const Eigen::Vector3d left = sense * plane.normal;
    Candidate c;
    c.up = forward.cross(left);
    for (int v = 0; v < n; ++v) {
      const Eigen::Vector3d d = s.P(v) - tip;
      const double x = d.dot(left) / size, y = d.dot(c.up) / size, z = d.dot(forward) / size;
      if (x < 0.04 || x > 0.22 || y < 0.08 || y > 0.4 || z > -0.03) continue;
      if (from_any_boundary[v] < corner_margin) continue;
      const int w = s.Nearest(Reflect(s.P(v), plane.origin, plane.normal));
      if (from_any_boundary[w] < corner_margin) continue;
      const double score = SmoothedH(v) + SmoothedH(w);
      if (score < c.pair.score) c.pair = {v, w, score};
    }
    if (c.pair.left < 0) continue;
    // The mid-line between them: the smoothed H of the mid-line vertices (|x| < 0.01 s) within
    // 0.025 s of the pair's height. Its minimum: nasal bridge +5.6 to +7.3 / s on the refined
    // canonical face (50 k and 200 k vertices); between the mouth corners -32 / s (the seam).
    // (The front-most mid-line vertex alone was not enough: on 200 k vertices it lay on the lip's
    // bulge, H +8.)
    const double height = 0.5 * (s.P(c.pair.left) + s.P(c.pair.right) - 2 * tip).dot(c.up);
    for (const auto& [u, d2] : s.Ball(tip + height * c.up, 0.3 * size)) {
      const Eigen::Vector3d e = s.P(static_cast<int>(u)) - tip;
      if (std::abs(e.dot(left)) > 0.01 * size || std::abs(e.dot(c.up) - height) > 0.025 * size) {
        continue;
      }
      const double h = SmoothedH(static_cast<int>(u)) * size;
      if (c.bridge < 0 || h < c.bridge_H) {
        c.bridge_H = h;
        c.bridge = static_cast<int>(u);
      }
    }
    {
      const Eigen::Vector3d d = s.P(c.pair.left) - tip;
      char line[256];
      std::snprintf(line, sizeof line,
                    "mesh landmarks: up sense %d: corners %d %d at x %.3f y %.3f z %.3f (of s), "
                    "smoothed H sum %.1f / s, mid-line min smoothed H %.1f / s at vertex %d",
                    sense, c.pair.left, c.pair.right, d.dot(left) / size, d.dot(c.up) / size,
                    d.dot(forward) / size, c.pair.score * size, c.bridge_H, c.bridge);
      LogVerbose(line);
    }
    candidates.push_back(c);
  }
  const Candidate* chosen = nullptr;
  for (const Candidate& c : candidates) {
    if (!(c.bridge_H > 0)) continue;
    if (!chosen || c.pair.score < chosen->pair.score) chosen = &c;
  }
  if (!chosen) {
    throw InvalidInput(
        "mesh landmarks: not a face: no pair of concave points either side of a "
        "convex nasal bridge above or below the nose tip");
  }
  CornerPair best_pair = chosen->pair;
  if (options.refine_corners) {
    best_pair.left = Refine(best_pair.left);
    best_pair.right = Refine(best_pair.right);
  }
  const Eigen::Vector3d best_up = chosen->up;
  out.pronasale = nose;
  out.pronasale_position = tip;
  out.forward_axis = forward;
  out.up_axis = best_up;
  out.left_axis = best_up.cross(forward);
  out.endocanthion_left = best_pair.left;
  out.endocanthion_right = best_pair.right;
  out.endocanthion_left_position = s.P(best_pair.left);
  out.endocanthion_right_position = s.P(best_pair.right);
  out.intercanthal_units =
      (out.endocanthion_left_position - out.endocanthion_right_position).norm();
  const double dl = std::abs((out.endocanthion_left_position - plane.origin).dot(plane.normal));
  const double dr = std::abs((out.endocanthion_right_position - plane.origin).dot(plane.normal));
  out.asymmetry = std::abs(dl - dr) / std::max(out.intercanthal_units, 1e-300);
  const Eigen::Vector3d mid =
      0.5 * (out.endocanthion_left_position + out.endocanthion_right_position);
  out.nose_depth_ratio = (tip - mid).dot(forward) / std::max(out.intercanthal_units, 1e-300);
  out.scale_known = options.mm_per_unit.has_value();
  out.mm_per_unit = out.scale_known ? *options.mm_per_unit
                                    : options.intercanthal_mean_mm / out.intercanthal_units;

  // 5. Plausibility.
  auto rounded = [](double value, int decimals) {
    const double f = std::pow(10.0, decimals);
    return FormatNumber(std::round(value * f) / f);
  };
  if (!(out.asymmetry <= options.max_asymmetry)) {
    throw InvalidInput(
        "mesh landmarks: implausible inner eye corners: their distances from the "
        "symmetry plane differ by " +
        rounded(out.asymmetry, 3) + " of their distance (at most " +
        FormatNumber(options.max_asymmetry) + ")");
  }
  if (out.scale_known) {
    const double width_mm = out.intercanthal_units * out.mm_per_unit;
    if (!(width_mm >= options.min_intercanthal_mm && width_mm <= options.max_intercanthal_mm)) {
      throw InvalidInput("mesh landmarks: implausible inner eye corners: " + rounded(width_mm, 1) +
                         " mm apart at " + FormatNumber(out.mm_per_unit) +
                         " mm per unit (people: " + FormatNumber(options.min_intercanthal_mm) +
                         " to " + FormatNumber(options.max_intercanthal_mm) +
                         " mm; is the unit right?)");
    }
  }
  const double nose_depth_mm = out.nose_depth_ratio * options.intercanthal_mean_mm;
  if (!(nose_depth_mm >= options.min_nose_depth_mm && nose_depth_mm <= options.max_nose_depth_mm)) {
    throw InvalidInput("mesh landmarks: implausible landmarks: the nose tip lies " +
                       rounded(out.nose_depth_ratio, 2) +
                       " intercanthal widths in front of the inner eye corners (" +
                       rounded(nose_depth_mm, 1) +
                       " mm at the mean width; a nose: " + FormatNumber(options.min_nose_depth_mm) +
                       " to " + FormatNumber(options.max_nose_depth_mm) + " mm)");
  }
  return out;
}

}  // namespace facecap
