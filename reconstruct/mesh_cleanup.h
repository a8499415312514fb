// Cleanup of the reference frame's surface mesh after Poisson reconstruction: trims it to the
// face and brings it to a target resolution.
//
// A Poisson mesh is watertight by construction: besides the face it has a hull of spurious
// surface wherever there were no points (behind the head, across the backdrop), floating bits,
// and, after trimming, vertices where two fans of triangles meet only at a point. CleanupMesh
// keeps what the supporting points (the fused stereo points) vouch for:
//  1. drops faces the reader flagged as non-manifold (ReadMesh with check = false duplicates the
//     vertices of a face it cannot attach and marks it) and degenerate faces (one with an edge
//     below 1e-3 of the mean edge length is welded: that edge collapsed, so no hole is left);
//  2. removes every face with a vertex farther than max_distance_mm from all supporting points,
//     except where such faces make a small gap that kept faces enclose: a region of far faces
//     (connected through edges) that touches neither the mesh's own boundary nor a non-manifold
//     edge, whose outline (its edges shared with kept faces) is shorter than
//     max_hole_perimeter_mm and whose area is at most twice that of a disc of that outline
//     stays: there the stereo points have a gap (little texture, a glint, a missed match) and
//     Poisson's surface spans it from the oriented points around it;
//  3. removes non-manifold edges (edges of more than two faces, or of two faces that traverse it
//     in the same direction: all their faces go) and non-manifold vertices (all but the
//     largest fan of faces around the vertex go), repeated until none is left;
//  4. keeps the largest connected component (by area);
//  5. decimates to target_vertices by quadric edge collapses (OpenMesh's Decimater) with the
//     boundary held in place by boundary quadrics and collapses that would flip a face refused;
//  6. repeats 1, 3 and 4 on the result, so that it passes core/mesh_check.h's CheckMesh.
// Larger holes (the mouth, the nostrils, what no camera sees under the nose) are left open and
// nothing is triangulated: the surface that bridges a gap is Poisson's, with its vertices (which
// no point supports) decimated like the rest.
//
// Measured on the default synthetic session (Poisson's mesh: one boundary, no hole; 46 758 fused
// points; max_distance_mm 1): without bridging and welding, step 2 made 83 of its 85 holes (5
// faces went at non-manifold edges, decimation made none): 78 of 3.3-17.0 mm perimeter scattered
// over cheeks, forehead and nose, then 31.5 mm (the temple), 65 and 67 mm (the nostrils), 130 mm
// (under the nose) and 145 mm (the mouth); the other 2 were 3-edge holes of degenerate faces
// (edges of 1e-5 mm) that step 1 cut out. The fan area of all 85: 1 750 mm^2. The default 40 mm
// keeps 82 gaps (1 631 faces, 369 mm^2) and leaves the four openings under the nose and at the
// mouth. Stereo and fusion differ a little from run to run: two more runs of the stage left,
// with 20 mm, holes of 64-145 mm, and 28-206 mm (two at the temple, 28 and 30 mm); one with
// 40 mm kept 81 gaps and left 3 holes (62, 142 and 208 mm), its 104 vertices spanning gaps
// 0.30 mm RMS from the true surface (the others 0.28).
// Units: millimetres, one frame for mesh and points.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/option_table.h"

namespace facecap {

struct MeshCleanupOptions {
  // A face is kept only when each of its vertices lies within this distance of a supporting
  // point (mm). Between the stereo points' spacing (about 0.6 mm at 500 mm on the synthetic rig)
  // and the distance at which Poisson's spurious hull leaves the surface (several mm).
  double max_distance_mm = 2.0;
  // A gap of unsupported faces enclosed by kept ones with an outline shorter than this stays
  // (mm; 0 = every unsupported face goes, as before). On the default synthetic session (three
  // runs) above every gap on the skin (3-17 mm, and 28-32 mm at the temple) and below the
  // openings under the nose (62-83 mm at the least) and the mouth (145-148 mm). A nostril
  // opening seen whole by the cameras can be shorter (an adult's is about 30 mm around): lower
  // it (e.g. to 20 mm) to keep such one open.
  double max_hole_perimeter_mm = 40.0;
  // Filling (0 = off): a vertex farther than max_distance_mm from every point but within
  // fill_distance_mm of some stays when points surround it: seen from the vertex in the points'
  // tangent plane, the points within 2.5 fill_distance_mm leave no empty angle wider than
  // fill_max_angle_degrees (at the outline, with points on one side only, the empty angle is
  // about 180 degrees). There the stereo has gaps (little texture, a shadow, a glint) and
  // Poisson's surface spans them from the oriented points around; such vertices are filled, not
  // measured (MeasuredVertices).
  double fill_distance_mm = 0.0;
  double fill_max_angle_degrees = 120.0;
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
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<MeshCleanupOptions>& Describe();
};

// What CleanupMesh did, for logs and reports.
struct MeshCleanupReport {
  int input_vertices = 0;
  int input_faces = 0;
  // Faces removed by each step (the last two summed over both passes).
  int reader_nonmanifold_faces = 0;
  int degenerate_faces = 0;
  int far_faces = 0;
  // Faces kept by the filling (step 2a) with a vertex beyond max_distance_mm, and their area
  // (mm^2, before decimation).
  int filled_faces = 0;
  double filled_area_mm2 = 0.0;
  // Enclosed gaps of far faces that stayed (step 2), their faces (not counted in far_faces) and
  // area (mm^2, before decimation).
  int bridged_gaps = 0;
  int bridged_faces = 0;
  double bridged_area_mm2 = 0.0;
  int nonmanifold_edge_faces = 0;
  int nonmanifold_vertex_faces = 0;
  // Connected components after trimming, and the faces of those that were dropped.
  int components = 0;
  int small_component_faces = 0;
  // Vertices before and after decimation (equal when there was none).
  int vertices_before_decimation = 0;
  int output_vertices = 0;
  int output_faces = 0;
  // Boundary loops of the result but the longest (the outline): the holes left open.
  int holes = 0;
  double holes_area_mm2 = 0.0;             // BoundaryLoop::area_mm2, summed
  double largest_hole_perimeter_mm = 0.0;  // 0 without holes
  double smallest_hole_perimeter_mm = 0.0;

  // One line for a log.
  std::string Summary() const;
};

// A closed chain of boundary edges.
struct BoundaryLoop {
  std::vector<int> vertices;  // vertex indices in the order of the boundary halfedges
  double perimeter_mm = 0.0;
  // Area of the fan from the centroid of the loop's vertices to its edges: about the area of
  // the hole it outlines (mm^2).
  double area_mm2 = 0.0;
  Eigen::Vector3d centroid_mm = Eigen::Vector3d::Zero();
};

// Every boundary loop of `mesh` (mm), longest perimeter first: on a face mesh of one component
// the first is the outline and the others are holes.
std::vector<BoundaryLoop> FindBoundaryLoops(const Mesh& mesh);

// Trims `mesh` to the surface the #P by 3 `support_points_mm` cover and decimates it, as
// described above. The result has no isolated, non-manifold or degenerate elements, one
// connected component (with keep_largest_component) and passes CheckMesh. Throws InvalidInput
// for invalid options, no supporting points or a non-finite one, an empty mesh, or when no face
// lies within max_distance_mm of the points (the message says how far the nearest vertex is: a
// unit or frame mismatch between mesh and points is the usual cause).
Mesh CleanupMesh(const Mesh& mesh, const PositionsF& support_points_mm,
                 const MeshCleanupOptions& options = {}, MeshCleanupReport* report = nullptr);

// 1 for each vertex of `mesh` within max_distance_mm of a supporting point (measured), 0 for
// the others (filled: the surface there is Poisson's interpolation, not a measurement).
std::vector<uint8_t> MeasuredVertices(const Mesh& mesh, const PositionsF& support_points_mm,
                                      double max_distance_mm);

}  // namespace facecap
