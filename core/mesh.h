// The mesh type of facecap: an OpenMesh triangle mesh whose points and normals are Eigen
// vectors, so geometry code uses Eigen directly with no conversion layer.
// Faces are open surfaces: boundaries are expected everywhere.
#pragma once

#include <Eigen/Core>
// OpenMesh's vector traits must be declared before its Eigen adaptor.
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/Geometry/EigenVectorT.hh>

namespace facecap {

struct EigenMeshTraits : public OpenMesh::DefaultTraits {
  using Point = Eigen::Vector3d;
  using Normal = Eigen::Vector3d;
  using TexCoord2D = Eigen::Vector2f;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
};

using Mesh = OpenMesh::TriMesh_ArrayKernelT<EigenMeshTraits>;

// #V by 3 vertex positions, single precision (what sequences store per frame).
using PositionsF = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
// #V by 3 vertex positions, double precision.
using PositionsD = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
// #F by 3 vertex indices of triangles.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Vertex positions of a mesh as a #V by 3 matrix.
PositionsD MeshPositions(const Mesh& mesh);
// Triangle vertex indices of a mesh as a #F by 3 matrix (in face order).
Triangles MeshTriangles(const Mesh& mesh);
// Sets every vertex position from a #V by 3 matrix; throws InvalidInput on a size mismatch.
void SetMeshPositions(Mesh& mesh, const PositionsD& positions);
void SetMeshPositions(Mesh& mesh, const PositionsF& positions);
// Builds a mesh from positions and triangles; throws TopologyError when a triangle cannot be
// added (a complex edge or vertex), naming the triangle.
Mesh MakeMesh(const PositionsD& positions, const Triangles& triangles);

}  // namespace facecap
