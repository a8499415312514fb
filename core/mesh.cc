#include "core/mesh.h"

#include <string>
#include <vector>

#include "core/error.h"

namespace facecap {

PositionsD MeshPositions(const Mesh& mesh) {
  PositionsD positions(mesh.n_vertices(), 3);
  for (const auto vh : mesh.vertices()) positions.row(vh.idx()) = mesh.point(vh).transpose();
  return positions;
}

Triangles MeshTriangles(const Mesh& mesh) {
  Triangles triangles(mesh.n_faces(), 3);
  for (const auto fh : mesh.faces()) {
    int k = 0;
    for (const auto vh : mesh.fv_range(fh)) {
      if (k < 3) triangles(fh.idx(), k) = vh.idx();
      ++k;
    }
  }
  return triangles;
}

template <typename Matrix>
static void SetPositionsImpl(Mesh& mesh, const Matrix& positions) {
  if (static_cast<size_t>(positions.rows()) != mesh.n_vertices()) {
    throw InvalidInput("positions have " + std::to_string(positions.rows()) +
                       " rows, the mesh has " + std::to_string(mesh.n_vertices()) + " vertices");
  }
  for (const auto vh : mesh.vertices()) {
    mesh.point(vh) = positions.row(vh.idx()).transpose().template cast<double>();
  }
}

void SetMeshPositions(Mesh& mesh, const PositionsD& positions) { SetPositionsImpl(mesh, positions); }
void SetMeshPositions(Mesh& mesh, const PositionsF& positions) { SetPositionsImpl(mesh, positions); }

Mesh MakeMesh(const PositionsD& positions, const Triangles& triangles) {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> handles(positions.rows());
  for (Eigen::Index i = 0; i < positions.rows(); ++i) {
    handles[i] = mesh.add_vertex(positions.row(i).transpose());
  }
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (triangles(f, k) < 0 || triangles(f, k) >= positions.rows()) {
        throw InvalidInput("triangle " + std::to_string(f) + " refers to vertex " +
                           std::to_string(triangles(f, k)) + " of " +
                           std::to_string(positions.rows()));
      }
    }
    const auto fh = mesh.add_face(handles[triangles(f, 0)], handles[triangles(f, 1)],
                                  handles[triangles(f, 2)]);
    if (!fh.is_valid()) {
      throw TopologyError("triangle " + std::to_string(f) + " (" +
                          std::to_string(triangles(f, 0)) + ", " + std::to_string(triangles(f, 1)) +
                          ", " + std::to_string(triangles(f, 2)) +
                          ") makes a non-manifold edge or vertex, or repeats a vertex");
    }
  }
  return mesh;
}

}  // namespace facecap
