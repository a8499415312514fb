// Geometry kernels on a fixed topology: vertex adjacency, N-ring neighbourhoods, edge lengths,
// vertex areas, normals and geodesic distances along edges. Functions take positions as a
// #V by 3 matrix so that every frame of a sequence reuses one topology.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "core/mesh.h"

namespace facecap {

// Vertex-vertex adjacency in compressed rows: the neighbours of v are
// neighbors[offsets[v] .. offsets[v+1]), in the mesh's circulation order.
struct VertexAdjacency {
  std::vector<int> offsets;
  std::vector<int> neighbors;
  std::vector<uint8_t> is_boundary;  // 1 for vertices on a mesh boundary

  int num_vertices() const { return static_cast<int>(offsets.size()) - 1; }
  int Degree(int v) const { return offsets[v + 1] - offsets[v]; }
  const int* begin(int v) const { return neighbors.data() + offsets[v]; }
  const int* end(int v) const { return neighbors.data() + offsets[v + 1]; }
};

VertexAdjacency BuildAdjacency(const Mesh& mesh);

// Collects N-ring neighbourhoods by breadth-first search. Reusable (one per thread): it keeps a
// visit stamp per vertex so that a collection costs only the size of the neighbourhood.
class RingCollector {
 public:
  explicit RingCollector(const VertexAdjacency& adjacency);
  // The vertices within `rings` edge hops of `center`, ring by ring, the centre first;
  // ring_starts[k] is where ring k begins in `vertices` (ring_starts has rings + 2 entries,
  // fewer when the component is exhausted first).
  void Collect(int center, int rings, std::vector<int>* vertices, std::vector<int>* ring_starts);

 private:
  const VertexAdjacency& adjacency_;
  std::vector<uint32_t> stamp_;
  uint32_t current_ = 0;
};

// Length of every edge of the topology, in mesh units, #E (OpenMesh edge order).
Eigen::VectorXd EdgeLengths(const Mesh& mesh, const PositionsD& positions);
double MeanEdgeLength(const Mesh& mesh, const PositionsD& positions);

// Barycentric vertex areas (a third of each incident triangle), #V, in squared mesh units.
Eigen::VectorXd VertexAreas(const Triangles& triangles, const PositionsD& positions);
// Total surface area.
double SurfaceArea(const Triangles& triangles, const PositionsD& positions);

// Area-weighted vertex normals (unit length; zero for a vertex of zero area), #V by 3, oriented
// by the triangles' winding (counter-clockwise seen from outside the face).
PositionsD VertexNormals(const Triangles& triangles, const PositionsD& positions);

// Geodesic distance along edges (Dijkstra from several sources). Vertices not reached before
// `max_distance` (or never) get +infinity. With `targets`, the search stops as soon as every
// target is settled. Distances are in mesh units.
struct GeodesicOptions {
  double max_distance = std::numeric_limits<double>::infinity();
  const std::vector<int>* targets = nullptr;
};
std::vector<double> GeodesicDistances(const VertexAdjacency& adjacency, const PositionsD& positions,
                                      const std::vector<int>& sources,
                                      const GeodesicOptions& options = {},
                                      std::vector<int>* nearest_source = nullptr);

}  // namespace facecap
