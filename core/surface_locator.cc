#include "core/surface_locator.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <nanoflann.hpp>
#include <string>

#include "core/error.h"
#include "core/geometry.h"
#include "core/mesh_check.h"

namespace facecap {
namespace {

// Where on a triangle the closest point lies (Ericson, Real-Time Collision Detection, 5.1.5).
enum class Feature { kInside, kVertex, kEdge };

struct TrianglePoint {
  Eigen::Vector3d point;
  Eigen::Vector3d barycentric;
  Feature feature = Feature::kInside;
  int index = 0;  // the corner (kVertex) or the edge from corner index to index + 1 (kEdge)
};

TrianglePoint ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  TrianglePoint r;
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    r.point = a, r.barycentric = {1, 0, 0}, r.feature = Feature::kVertex, r.index = 0;
    return r;
  }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    r.point = b, r.barycentric = {0, 1, 0}, r.feature = Feature::kVertex, r.index = 1;
    return r;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    r.point = a + v * ab, r.barycentric = {1 - v, v, 0}, r.feature = Feature::kEdge, r.index = 0;
    return r;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    r.point = c, r.barycentric = {0, 0, 1}, r.feature = Feature::kVertex, r.index = 2;
    return r;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    r.point = a + w * ac, r.barycentric = {1 - w, 0, w}, r.feature = Feature::kEdge, r.index = 2;
    return r;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    r.point = b + w * (c - b), r.barycentric = {0, 1 - w, w}, r.feature = Feature::kEdge,
    r.index = 1;
    return r;
  }
  const double denominator = va + vb + vc;
  if (!(std::abs(denominator) > 0)) {  // a degenerate triangle: fall back to its corners
    r.point = a, r.barycentric = {1, 0, 0}, r.feature = Feature::kVertex, r.index = 0;
    return r;
  }
  const double v = vb / denominator, w = vc / denominator;
  r.point = a + ab * v + ac * w;
  r.barycentric = {1 - v - w, v, w};
  r.feature = Feature::kInside;
  return r;
}

// nanoflann's view of the triangle samples.
struct SampleCloud {
  PositionsD points;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(points.rows()); }
  double kdtree_get_pt(size_t i, size_t d) const {
    return points(Eigen::Index(i), Eigen::Index(d));
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using SampleTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, SampleCloud>,
                                        SampleCloud, 3, uint32_t>;

}  // namespace

struct SurfaceLocator::Tree {
  SampleCloud cloud;
  std::vector<int> triangle_of_sample;
  std::unique_ptr<SampleTree> index;
};

SurfaceLocator::SurfaceLocator(const Triangles& triangles, const PositionsD& positions)
    : triangles_(triangles), positions_(positions) {
  if (triangles_.rows() == 0) throw InvalidInput("surface has no triangles");
  CheckFinitePositions(positions_, "surface");
  const Eigen::Index n = positions_.rows();
  if (triangles_.minCoeff() < 0 || triangles_.maxCoeff() >= n) {
    throw InvalidInput("surface: a triangle names a vertex outside its " + std::to_string(n) +
                       " vertices");
  }
  const Eigen::Index f_count = triangles_.rows();
  face_normals_.resize(f_count, 3);
  boundary_.assign(size_t(f_count), 0);
  std::vector<double> radius(
      static_cast<size_t>(f_count));  // largest distance of a corner from the centroid
  // An edge used by one triangle only is a boundary edge; its corners are boundary vertices.
  std::vector<std::pair<uint64_t, int>> edges;  // (key, triangle * 3 + edge)
  edges.reserve(size_t(f_count) * 3);
  for (Eigen::Index f = 0; f < f_count; ++f) {
    const Eigen::Vector3d a = positions_.row(triangles_(f, 0));
    const Eigen::Vector3d b = positions_.row(triangles_(f, 1));
    const Eigen::Vector3d c = positions_.row(triangles_(f, 2));
    const Eigen::Vector3d centroid = (a + b + c) / 3.0;
    radius[size_t(f)] =
        std::max({(a - centroid).norm(), (b - centroid).norm(), (c - centroid).norm()});
    const Eigen::Vector3d normal = (b - a).cross(c - a);
    const double length = normal.norm();
    face_normals_.row(f) =
        (length > 0 ? Eigen::Vector3d(normal / length) : Eigen::Vector3d::Zero()).transpose();
    for (int k = 0; k < 3; ++k) {
      const uint64_t i = uint64_t(triangles_(f, k)), j = uint64_t(triangles_(f, (k + 1) % 3));
      edges.emplace_back(std::min(i, j) << 32 | std::max(i, j), int(f * 3 + k));
    }
  }
  std::sort(edges.begin(), edges.end());
  std::vector<uint8_t> boundary_vertex(size_t(n), 0);
  for (size_t e = 0; e < edges.size();) {
    size_t end = e + 1;
    while (end < edges.size() && edges[end].first == edges[e].first) ++end;
    if (end - e == 1) {
      const int f = edges[e].second / 3, k = edges[e].second % 3;
      boundary_[size_t(f)] |= uint8_t(1u << k);
      boundary_vertex[size_t(triangles_(f, k))] = 1;
      boundary_vertex[size_t(triangles_(f, (k + 1) % 3))] = 1;
    }
    e = end;
  }
  for (Eigen::Index f = 0; f < f_count; ++f) {
    for (int k = 0; k < 3; ++k) {
      if (boundary_vertex[size_t(triangles_(f, k))]) boundary_[size_t(f)] |= uint8_t(1u << (3 + k));
    }
  }

  // Samples: a triangle up to twice the median size is represented by its centroid; a larger
  // one (a stretched mouth sheet, a hole's filling) by the centroids of an m x m subdivision
  // into similar triangles, each m times smaller, so one big triangle does not widen every search.
  std::vector<double> sorted = radius;
  std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
  const double target_radius = std::max(1.0 * sorted[sorted.size() / 2], 1e-300);
  tree_ = new Tree;
  std::vector<Eigen::Vector3d> samples;
  samples.reserve(size_t(f_count));
  for (Eigen::Index f = 0; f < f_count; ++f) {
    const Eigen::Vector3d a = positions_.row(triangles_(f, 0));
    const Eigen::Vector3d b = positions_.row(triangles_(f, 1));
    const Eigen::Vector3d c = positions_.row(triangles_(f, 2));
    const int m = int(std::clamp(std::ceil(radius[size_t(f)] / target_radius), 1.0, 64.0));
    sample_radius_ = std::max(sample_radius_, radius[size_t(f)] / m);
    auto add = [&](double u, double v) {  // barycentric coordinates of b and c
      samples.push_back(a + u * (b - a) + v * (c - a));
      tree_->triangle_of_sample.push_back(int(f));
    };
    for (int i = 0; i < m; ++i) {
      for (int j = 0; i + j < m; ++j) {
        add((i + 1.0 / 3.0) / m, (j + 1.0 / 3.0) / m);                     // upright sub-triangle
        if (i + j < m - 1) add((i + 2.0 / 3.0) / m, (j + 2.0 / 3.0) / m);  // inverted one
      }
    }
  }
  tree_->cloud.points.resize(Eigen::Index(samples.size()), 3);
  for (size_t i = 0; i < samples.size(); ++i) {
    tree_->cloud.points.row(Eigen::Index(i)) = samples[i].transpose();
  }
  tree_->index =
      std::make_unique<SampleTree>(3, tree_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree_->index->buildIndex();
}

SurfaceLocator::~SurfaceLocator() { delete tree_; }

SurfaceLocator::Hit SurfaceLocator::Closest(const Eigen::Vector3d& query) const {
  constexpr int kNearest = 12;
  const int samples = int(tree_->triangle_of_sample.size());
  const int k = std::min(kNearest, samples);
  uint32_t indices[kNearest];
  double squared[kNearest];
  const int found = int(tree_->index->knnSearch(query.data(), size_t(k), indices, squared));
  Hit best;
  best.distance = std::numeric_limits<double>::infinity();
  TrianglePoint best_point;
  auto consider = [&](int f) {
    const TrianglePoint t =
        ClosestPointOnTriangle(query, positions_.row(triangles_(f, 0)),
                               positions_.row(triangles_(f, 1)), positions_.row(triangles_(f, 2)));
    const double d = (t.point - query).norm();
    if (d < best.distance) {
      best.distance = d;
      best.triangle = f;
      best_point = t;
    }
  };
  for (int i = 0; i < found; ++i) consider(tree_->triangle_of_sample[indices[i]]);
  // The closest point of any triangle closer than `best` lies within sample_radius_ of one of
  // that triangle's samples, so that sample lies within best + sample_radius_: when the k
  // nearest samples do not reach that far, the answer is among them.
  const double reach = best.distance + sample_radius_;
  if (found == k && k < samples && squared[found - 1] <= reach * reach) {
    std::vector<std::pair<uint32_t, double>> within;
    nanoflann::SearchParams params;
    params.sorted = false;
    tree_->index->radiusSearch(query.data(), reach * reach, within, params);
    int last = -1;
    for (const auto& entry : within) {
      const int f = tree_->triangle_of_sample[entry.first];
      if (f != last) consider(f);
      last = f;
    }
  }
  best.point = best_point.point;
  best.barycentric = best_point.barycentric;
  best.normal = face_normals_.row(best.triangle).transpose();
  const uint8_t flags = boundary_[size_t(best.triangle)];
  switch (best_point.feature) {
    case Feature::kInside:
      best.on_boundary = false;
      break;
    case Feature::kEdge:
      best.on_boundary = (flags >> best_point.index) & 1u;
      break;
    case Feature::kVertex:
      best.on_boundary = (flags >> (3 + best_point.index)) & 1u;
      break;
  }
  return best;
}

}  // namespace facecap
