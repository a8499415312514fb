// Cleanup of the reference frame's surface mesh after Poisson reconstruction: trims it to the
// face and brings it to a target resolution.
//
// A Poisson mesh is watertight by construction: besides the face it has a hull of spurious
// surface wherever there were no points (behind the head, across the backdrop), floating bits,
// and, after trimming, vertices where two fans of triangles meet only at a point. CleanupMesh
// keeps what the supporting points (the fused stereo points) vouch for:
//  1. drops faces the reader flagged as non-manifold (ReadMesh with check = false duplicates the
//     vertices of a face it cannot attach and marks it) and degenerate faces;
//  2. removes every face with a vertex farther than max_distance_mm from all supporting points;
//  3. removes non-manifold edges (edges of more than two faces, or of two faces that traverse it
//     in the same direction: all their faces go) and non-manifold vertices (all but the
//     largest fan of faces around the vertex go), repeated until none is left;
//  4. keeps the largest connected component (by area);
//  5. decimates to target_vertices by quadric edge collapses (OpenMesh's Decimater) with the
//     boundary held in place by boundary quadrics and collapses that would flip a face refused;
//  6. repeats 1, 3 and 4 on the result, so that it passes core/mesh_check.h's CheckMesh.
// Holes are left open (nothing is filled). Units: millimetres, one frame for mesh and points.
#pragma once

#include <string>

#include "core/mesh.h"

namespace facecap {

struct MeshCleanupOptions {
  // A face is kept only when each of its vertices lies within this distance of a supporting
  // point (mm). Between the stereo points' spacing (about 0.6 mm at 500 mm on the synthetic rig)
  // and the distance at which Poisson's spurious hull leaves the surface (several mm).
  double max_distance_mm = 2.0;
  // Keep only the connected component of largest area (false = keep every component that
  // survives the trimming).
  bool keep_largest_component = true;
  // Vertex count to decimate to; 0 = no decimation. A mesh already at or below it is left as it
  // is (no refinement).
  int target_vertices = 0;
  // Weight of the boundary quadrics relative to the surface quadrics (planes through each
  // boundary edge, perpendicular to its face): higher keeps the outline more exactly.
  double boundary_weight = 100.0;
  // A collapse that turns a face's normal by more than this is refused (degrees, 1 to 180).
  double max_normal_deviation_degrees = 60.0;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// What CleanupMesh did, for logs and reports.
struct MeshCleanupReport {
  int input_vertices = 0;
  int input_faces = 0;
  // Faces removed by each step (the last two summed over both passes).
  int reader_nonmanifold_faces = 0;
  int degenerate_faces = 0;
  int far_faces = 0;
  int nonmanifold_edge_faces = 0;
  int nonmanifold_vertex_faces = 0;
  // Connected components after trimming, and the faces of those that were dropped.
  int components = 0;
  int small_component_faces = 0;
  // Vertices before and after decimation (equal when there was none).
  int vertices_before_decimation = 0;
  int output_vertices = 0;
  int output_faces = 0;

  // One line for a log.
  std::string Summary() const;
};

// Trims `mesh` to the surface the #P by 3 `support_points_mm` cover and decimates it, as
// described above. The result has no isolated, non-manifold or degenerate elements, one
// connected component (with keep_largest_component) and passes CheckMesh. Throws InvalidInput
// for invalid options, no supporting points or a non-finite one, an empty mesh, or when no face
// lies within max_distance_mm of the points (the message says how far the nearest vertex is: a
// unit or frame mismatch between mesh and points is the usual cause).
Mesh CleanupMesh(const Mesh& mesh, const PositionsF& support_points_mm,
                 const MeshCleanupOptions& options = {}, MeshCleanupReport* report = nullptr);

}  // namespace facecap
