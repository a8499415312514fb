// Analytic surfaces with exact curvature, and a procedural face-like surface: the ground truth
// of the curvature tests and benchmarks, and the built-in demo. Library code (not test code) so
// that the CLI demo and the benchmarks use the same generators as the tests.
//
// All surfaces are oriented with outward normals (counter-clockwise triangles seen from
// outside), and their truths use facecap's sign convention (convex = positive curvature).
#pragma once

#include <cstdint>
#include <string>

#include "core/mesh.h"
#include "core/sequence.h"

namespace facecap {

// Exact curvature per vertex, evaluated at the noise-free surface point of each vertex.
struct CurvatureTruth {
  Eigen::VectorXd k1, k2, H, K;
};

struct SyntheticSurface {
  std::string name;
  Mesh mesh;
  CurvatureTruth truth;
  PositionsD clean_positions;  // before any noise
};

struct SurfaceOptions {
  // Tangential jitter of the vertices as a fraction of the local edge length (0 = regular);
  // jittered vertices stay on the analytic surface.
  double jitter = 0.0;
  // Gaussian noise along the vertex normal, sigma as a fraction of the mean edge length.
  double normal_noise = 0.0;
  uint32_t seed = 1;
};

// Icosahedron subdivided `subdivisions` times, radius R (10 * 4^s + 2 vertices).
SyntheticSurface MakeIcosphere(double radius, int subdivisions, const SurfaceOptions& options = {});
// Torus with tube radius r around a circle of radius R, nu x nv vertices (closed).
SyntheticSurface MakeTorus(double major_radius, double minor_radius, int nu, int nv,
                           const SurfaceOptions& options = {});
// Open cylinder (two boundary circles) of radius r and height h, nu around, nv along.
SyntheticSurface MakeCylinder(double radius, double height, int nu, int nv,
                              const SurfaceOptions& options = {});
// Height fields z = f(x, y) over the square [-half, half]^2 with n x n vertices (open, one
// boundary): a saddle z = (x^2 - y^2) / (2 a) and a paraboloid cap z = -(x^2 + y^2) / (2 a).
SyntheticSurface MakeSaddle(double a, double half_size, int n, const SurfaceOptions& options = {});
SyntheticSurface MakeParaboloid(double a, double half_size, int n,
                                const SurfaceOptions& options = {});

// A procedural face-like surface in millimetres (about 150 x 190 mm), a height field over an
// ellipse facing +z (towards the viewer) with a nose (a peak), eye sockets, inner eye corners,
// brows, lips and chin. `approx_vertices` sets the density. The inner eye corners are exact
// vertices, returned in `inner_eye_corners` (left, right as seen by the face).
struct FaceLikeSurface {
  SyntheticSurface surface;
  int endocanthion_left = -1;
  int endocanthion_right = -1;
  int pronasale = -1;
};
FaceLikeSurface MakeFaceLikeSurface(int approx_vertices, const SurfaceOptions& options = {});

// The face-like surface animated through a small range of motion: a jaw drop, a smile, brow
// raises and nasolabial folds that deepen with the smile (a crease that moves and sharpens),
// each in turn and then together, with magnitudes of a few millimetres. Frame 0 is neutral.
struct FaceLikeSequence {
  MeshSequence sequence;
  int endocanthion_left = -1;
  int endocanthion_right = -1;
  int pronasale = -1;
  int cheilion_left = -1;
  int cheilion_right = -1;
};
FaceLikeSequence MakeFaceLikeSequence(int approx_vertices, int frames,
                                      const SurfaceOptions& options = {});

// Moves every vertex along its (area-weighted) normal by Gaussian noise of `sigma` mesh units.
void AddNormalNoise(Mesh& mesh, double sigma, uint32_t seed);

}  // namespace facecap
