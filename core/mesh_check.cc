#include "core/mesh_check.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace facecap {
namespace {

std::string FormatPoint(const Eigen::Vector3d& p) {
  std::ostringstream out;
  out << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return out.str();
}

}  // namespace

void CheckMesh(const Mesh& mesh, const std::string& name, double degenerate_area_ratio) {
  if (mesh.n_vertices() == 0) throw InvalidInput(name + ": the mesh has no vertices");
  if (mesh.n_faces() == 0) throw InvalidInput(name + ": the mesh has no faces");

  for (const auto vh : mesh.vertices()) {
    const Eigen::Vector3d& p = mesh.point(vh);
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      throw InvalidInput(name + ": vertex " + std::to_string(vh.idx()) +
                         " has a non-finite coordinate " + FormatPoint(p));
    }
  }
  // The reader's marks first: when it cannot attach a face it re-creates the face from copies of
  // its vertices, which can leave an original vertex unused; the face is the real problem and
  // names an element of the file, an "isolated vertex" error would send the user astray.
  for (const auto fh : mesh.faces()) {
    if (mesh.status(fh).fixed_nonmanifold()) {
      throw TopologyError(name + ": face " + std::to_string(fh.idx()) +
                          " makes a non-manifold edge (an edge shared by more than two faces) or "
                          "vertex");
    }
  }
  for (const auto vh : mesh.vertices()) {
    if (mesh.status(vh).fixed_nonmanifold()) {
      throw TopologyError(name + ": vertex " + std::to_string(vh.idx()) +
                          " was duplicated by the reader because a face at it makes a "
                          "non-manifold edge or vertex");
    }
  }
  for (const auto vh : mesh.vertices()) {
    if (mesh.is_isolated(vh)) {
      throw InvalidInput(name + ": vertex " + std::to_string(vh.idx()) +
                         " is isolated (no face uses it); remove it from the file");
    }
    if (!mesh.is_manifold(vh)) {
      throw TopologyError(name + ": vertex " + std::to_string(vh.idx()) + " at " +
                          FormatPoint(mesh.point(vh)) +
                          " is non-manifold (separate fans of faces meet only there)");
    }
  }

  double edge_sum = 0.0;
  for (const auto eh : mesh.edges()) edge_sum += mesh.calc_edge_length(eh);
  const double mean_edge = edge_sum / std::max<size_t>(1, mesh.n_edges());
  const double min_area = degenerate_area_ratio * mean_edge * mean_edge;
  for (const auto fh : mesh.faces()) {
    auto it = mesh.cfv_iter(fh);
    const Eigen::Vector3d a = mesh.point(*it++);
    const Eigen::Vector3d b = mesh.point(*it++);
    const Eigen::Vector3d c = mesh.point(*it);
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (!(area > min_area)) {
      std::ostringstream out;
      out << name << ": face " << fh.idx() << " is degenerate (area " << area
          << ", its vertices are collinear or coincide)";
      throw InvalidInput(out.str());
    }
  }
}

void CheckFinitePositions(const float* xyz, size_t num_points, const std::string& name) {
  for (size_t i = 0; i < num_points; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(xyz[3 * i + k])) {
        throw InvalidInput(name + ": point " + std::to_string(i) + " has a non-finite coordinate");
      }
    }
  }
}

void CheckFinitePositions(const PositionsD& positions, const std::string& name) {
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    if (!positions.row(v).allFinite()) {
      throw InvalidInput(name + ": vertex " + std::to_string(v) + " has a non-finite coordinate");
    }
  }
}

}  // namespace facecap
