// Closest points on a triangle mesh's surface (not its vertices), exact, for registration,
// evaluation against ground truth, landmarks and retargeting. Positions and distances in mesh
// units.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/mesh.h"

namespace facecap {

// Closest points on a triangle surface, exact: a k-d tree over sample points of the triangles
// (the centroid, or the centroids of a regular subdivision of a large triangle, so that every
// point of a triangle lies within a fixed radius of one of its samples), searched out to a radius
// that provably contains the closest triangle. Positions and distances in mesh units.
class SurfaceLocator {
 public:
  // Throws InvalidInput for no triangles, an index outside `positions` or a non-finite position.
  SurfaceLocator(const Triangles& triangles, const PositionsD& positions);
  ~SurfaceLocator();
  SurfaceLocator(const SurfaceLocator&) = delete;
  SurfaceLocator& operator=(const SurfaceLocator&) = delete;

  struct Hit {
    Eigen::Vector3d point = Eigen::Vector3d::Zero();        // closest point of the surface
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();       // unit normal of its triangle (winding)
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // of `point` in the triangle
    int triangle = -1;
    double distance = 0.0;
    // The closest point lies on a boundary edge or a boundary vertex of the surface: the
    // surface probably ends there (a hole, the outline of the scan), it does not continue.
    bool on_boundary = false;
  };
  // Thread-safe.
  Hit Closest(const Eigen::Vector3d& query) const;

  int num_triangles() const { return static_cast<int>(triangles_.rows()); }

 private:
  Triangles triangles_;
  PositionsD positions_;
  PositionsD face_normals_;
  std::vector<uint8_t>
      boundary_;  // per triangle: bit k for edge k (corner k to k+1), bit 3+k for corner k
  // Every point of a triangle lies within sample_radius_ of one of its samples in the tree.
  double sample_radius_ = 0.0;
  struct Tree;
  Tree* tree_ = nullptr;
};

}  // namespace facecap
