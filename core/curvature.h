// Per-vertex curvature by polynomial fitting over adaptive N-ring neighbourhoods, as the paper's
// section "Curvature-based segmentation" describes (after Gatzke & Grimm's N-ring polynomial
// fit, with Desbrun et al.'s intrinsic parameterization as an alternative to the tangent-plane
// projection).
//
// Neighbourhood rule (the paper: "if any of the two-ring vertices is connected to the analysed
// vertex by edges of distance shorter than 10 % of intercanthal width ... N-ring"): the patch of
// a vertex is its N-ring with the largest N <= max_rings such that EVERY vertex of the N-ring is
// within `patch_mm` of the centre, where the distance is the length of the shortest path along
// mesh edges between the centre and that vertex, through vertices of the N-ring. The 1-ring is
// always used. `patch_mm` defaults to 3 mm, the paper's figure (slightly below or above 10 % of
// the intercanthal width of men and women); it is converted to mesh units with mm_per_unit.
// If a patch has too few vertices for the fit (boundary corners, 1-rings of low valence), rings
// are added beyond the distance rule up to max_rings, then beyond it until the fit is determined.
//
// Sign convention (used everywhere in facecap): normals point out of the face, convex surfaces
// have positive curvature: a sphere of radius R with outward normals has k1 = k2 = H = 1/R and
// K = 1/R^2. k1 >= k2. Curvatures are in inverse mesh units.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/mesh.h"
#include "core/option_table.h"

namespace facecap {

enum class CurvatureFit {
  kQuadric,  // degree 2 with constant term: 6 coefficients
  kCubic,    // degree 3 with constant term: 10 coefficients
};

enum class Parameterization {
  // Orthogonal projection of the patch onto the plane of the vertex normal; the fit is a height
  // field over that plane (a Monge patch).
  kProjection,
  // Desbrun, Meyer & Alliez's intrinsic parameterization: the patch's outer ring is fixed at its
  // tangent-plane projection, interior vertices minimise lambda * E_conformal + (1 - lambda) *
  // E_authalic; x, y and z are then fitted as polynomials of (u, v) and the curvature follows
  // from the fundamental forms of that parametric surface.
  kIntrinsic,
};

struct CurvatureOptions {
  // Largest edge-path distance, in millimetres, from the centre to a vertex of its patch.
  // The paper: 3 mm, about 10 % of the intercanthal width.
  double patch_mm = 3.0;
  // Never grow the neighbourhood beyond this many rings (the paper: 5).
  int max_rings = 5;
  CurvatureFit fit = CurvatureFit::kQuadric;
  Parameterization param = Parameterization::kProjection;
  // Weight of a patch vertex: exp(-d^2 / (2 s^2)) with d its distance from the centre in the
  // parameter plane and s = weight_sigma times the patch's largest such distance; 0 = uniform.
  double weight_sigma = 0.0;
  // After the first fit, rotate the local frame to the fitted surface normal and fit again
  // (this many times). The fit's linear terms already absorb a tilted frame: on the noisy torus
  // one iteration changed the relative error of H by under 2 % at twice the cost, so 0.
  int frame_iterations = 0;
  // Intrinsic parameterization only: lambda, the share of the conformal energy (1 = discrete
  // conformal / harmonic map, 0 = discrete authalic).
  double intrinsic_conformal_share = 1.0;

  // Throws InvalidInput naming the field and its bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<CurvatureOptions>& Describe();
};

std::string ToString(CurvatureFit fit);
std::string ToString(Parameterization param);
// Parse "quadric"/"cubic" and "projection"/"intrinsic"; throw InvalidInput listing the choices.
CurvatureFit ParseCurvatureFit(const std::string& text);
Parameterization ParseParameterization(const std::string& text);

// The patch of every vertex: patch_vertices[offsets[v] .. offsets[v+1]) with v first, then
// the rest ring by ring. Depends on topology and the positions it was built from (the first
// frame), so a sequence builds it once and reuses it for every frame.
struct CurvatureNeighbourhoods {
  std::vector<int64_t> offsets;
  std::vector<int> patch_vertices;
  // Rings used per vertex, and whether the ring count had to exceed the distance rule.
  std::vector<uint8_t> rings;
  std::vector<uint8_t> forced;
  // Intrinsic parameterization only: index into patch_vertices where the outer ring starts.
  std::vector<int> outer_ring_start;
  double patch_units = 0.0;  // patch_mm in mesh units
  int max_rings = 0;

  int num_vertices() const { return static_cast<int>(offsets.size()) - 1; }
  // Histogram: how many vertices use 1, 2, ... max_rings rings (index = rings).
  std::vector<int64_t> RingHistogram() const;
  size_t MemoryBytes() const;
};

// Builds the patches. mm_per_unit converts patch_mm to mesh units. Throws InvalidInput for a
// non-positive scale or bad options.
CurvatureNeighbourhoods BuildCurvatureNeighbourhoods(const Mesh& topology,
                                                     const VertexAdjacency& adjacency,
                                                     const PositionsD& positions,
                                                     double mm_per_unit,
                                                     const CurvatureOptions& options);

// Per-vertex curvature, #V each, inverse mesh units (k1 >= k2; dir1/dir2 unit principal
// directions in the world frame; normal the fitted surface normal).
struct VertexCurvatures {
  Eigen::VectorXf k1, k2, H, K;
  PositionsF dir1, dir2, normal;
  // Vertices whose fit was underdetermined even with every reachable ring (tiny components):
  // curvature 0 there, reported rather than NaN.
  int num_undetermined = 0;
};

// Curvature of one frame over prebuilt neighbourhoods. Parallel over vertices (TBB).
// `positions` are the frame's #V by 3 positions in mesh units; `triangles` the topology's.
VertexCurvatures EstimateCurvature(const Triangles& triangles,
                                   const CurvatureNeighbourhoods& neighbourhoods,
                                   const PositionsD& positions, const CurvatureOptions& options);

// Convenience: neighbourhoods and curvature of a mesh in one call.
VertexCurvatures EstimateCurvature(const Mesh& mesh, double mm_per_unit,
                                   const CurvatureOptions& options,
                                   CurvatureNeighbourhoods* neighbourhoods_out = nullptr);

}  // namespace facecap
