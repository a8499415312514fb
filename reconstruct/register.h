// Non-rigid registration of meshes without correspondence: optimal step non-rigid ICP (Amberg,
// Romdhani & Vetter, "Optimal Step Nonrigid ICP Algorithms for Surface Registration", CVPR 2007)
// and, on top of it, the registration of a sequence of independently meshed frames into one
// topology the way the paper ("Significance of range of motion") asks for it: frame 0's mesh is
// the template, it is deformed onto frame 1, the result onto frame 2, and so on, because an
// expression can change a frame's meshing too much for a match against the neutral frame.
//
// The deformation (Amberg, section 3): every template vertex v_i carries an affine transform X_i
// (3 x 4), and the deformed vertex is X_i [v_i; 1]. The cost
//   E(X) = sum_i w_i |X_i [v_i; 1] - u_i|^2                       data: u_i the closest point of
//                                                                  the target SURFACE (point on
//                                                                  a triangle), w_i = 0 where
//                                                                  rejected
//        + alpha^2 sum_(i,j) w_ij |(X_i - X_j) diag(1, 1, 1, gamma)|^2   stiffness, per edge
//        + beta sum_l |X_l [v_l; 1] - y_l|^2                      optional landmarks
// is quadratic in X for fixed correspondences and is minimised exactly (Eigen's sparse LDLT; the
// 4 #V unknowns per coordinate share one matrix, factorised once per stiffness while the kept
// correspondences stay the same); correspondences are found again and the solve repeated, with
// Anderson acceleration, until the template stops moving, then alpha steps down the schedule.
// A point-to-plane rigid ICP comes first.
//
// Units and scale: positions are in mesh units; distances in the options are millimetres (with
// `mm_per_unit`). Internally the template is centred and divided by its RMS radius, so the
// stiffness schedule does not depend on the mesh's units, and the data weights sum to 1 (a mean
// over the vertices), so it hardly depends on the resolution: alpha is roughly the smoothing
// length of the deformation over the square root of the face's area in RMS radii (on a face of
// ~20 000 mm^2 and 60 mm RMS radius, alpha = 0.1 smooths over ~13 mm, alpha = 0.01 over ~1.3 mm).
//
// What geometry can and cannot tell (measured in tests/reconstruct/register_test.cc): the
// registered template lies on the target surface to a few hundredths of a millimetre, but
// motion ALONG the surface (skin sliding, a jaw that opens downwards along the chin's front) is
// seen only through the shape it changes. On a synthetic jaw drop + smile meshed independently
// per frame, consecutive registration lies on the targets to 0.01 mm but finds only ~60 % of the
// true motion: correspondence error ~1.9-2.1 mm RMS (p95 4.5-4.9 mm) at 4.4 mm RMS of motion,
// growing with every frame of sliding. 46 landmarks per frame (a 2D detector's points,
// triangulated; 0.5 mm noise) bring it to ~1.2 mm RMS (p95 2.5-2.7 mm), 85 % of the motion.
// Without landmarks, treat correspondence in sliding regions as approximate.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/rigid.h"
#include "core/sequence.h"
#include "core/surface_locator.h"

namespace facecap {

// Stiffness weights of the template's edges.
enum class EdgeWeighting {
  // Every edge alike, as in Amberg et al. (scaled by 1/sqrt(3), an equilateral triangle's
  // cotangent weight, so that alpha means the same under both choices).
  kUniform,
  // Half the sum of the cotangents opposite the edge (the discrete Dirichlet energy of the
  // affine field, which stays the same when a region is meshed more finely), clamped to
  // [0.05, 2] so that obtuse and sliver triangles neither cancel nor dominate stiffness.
  kCotangent,
};

struct NonrigidIcpOptions {
  // Stiffness schedule alpha, strictly decreasing and positive (Amberg, section 3.4: start
  // stiff so the template moves almost affinely onto the target, then relax). See the header
  // comment for what alpha means in millimetres.
  std::vector<double> stiffness = {2.0, 1.0, 0.5, 0.25, 0.1, 0.05, 0.025, 0.01, 0.005};
  // Weight of the translation column against the linear part in the stiffness term (Amberg's
  // gamma; translations are in template RMS radii).
  double gamma = 1.0;
  EdgeWeighting edge_weighting = EdgeWeighting::kUniform;
  // Iterations of correspondence search + solve per stiffness at most, and the change of the
  // deformed template (RMS over the vertices, mm) below which a stiffness is done.
  int max_iterations_per_stiffness = 30;
  double convergence_mm = 0.002;
  // Anderson acceleration of the iterations at one stiffness: how many previous iterates it
  // combines (0 = plain iterations). Closest-point ICP slides along the surface by only a
  // fraction of the remaining way per iteration; acceleration cuts the iterations several-fold.
  int anderson_history = 5;

  // Correspondence rejection (Amberg, section 3.3): a template vertex gets no data term when its
  // closest target point is farther than this (mm) ...
  double max_distance_mm = 5.0;
  // ... when the target triangle's normal and the deformed template's vertex normal differ by
  // more than this (degrees; 180 disables the test) ...
  double max_normal_angle_deg = 60.0;
  // ... or when the closest point lies on the target's boundary (the target does not continue
  // there: the template vertex lies beyond the scanned surface).
  bool reject_target_boundary = true;
  // Weight the data term by the template's vertex areas (true: each region pulls by its area) or
  // count every vertex alike (false, Amberg: where the template is meshed densely, around mouth
  // and eyes, the surface pulls harder against stiffness, which fits their detail closer; on the
  // test faces the surface distance is 3x smaller this way at the same correspondence error).
  bool area_weighted_data = false;

  // Weight of each landmark, in units of the whole surface's data term (1 = one landmark pulls
  // as hard as all vertices together at the same distance). Landmarks are optional.
  double landmark_weight = 0.01;
  // Multiply the landmark weight by alpha / alpha_0 as the stiffness relaxes (Amberg, section
  // 3.4, for hand-placed landmarks that only guide the coarse alignment). Off by default: the
  // surface says nothing about sliding, so landmarks that fade leave it to stiffness again
  // (measured: 10 % larger correspondence error with 0.5 mm landmark noise).
  bool fade_landmarks = false;

  // Rigid pre-alignment: iterations of point-to-plane rigid ICP (closest points, the same
  // rejection) before the non-rigid steps; 0 = none. With 3 or more landmarks, a rigid fit to them
  // (weighted Kabsch, core/rigid.h) comes first.
  int rigid_iterations = 10;

  // Millimetres per mesh unit of both meshes (the distances above are in mm).
  double mm_per_unit = 1.0;

  // Throws InvalidInput naming the field and its bad value.
  void Check() const;
};

// A landmark correspondence: template vertex `vertex` should land on `target_position`
// (target mesh units).
struct RegistrationLandmark {
  int vertex = -1;
  Eigen::Vector3d target_position = Eigen::Vector3d::Zero();
};

struct NonrigidIcpResult {
  // #V by 3 deformed template positions (target mesh units).
  PositionsD positions;
  // The rigid pre-alignment that was applied to the template before the non-rigid steps.
  RigidTransform rigid;
  // Distances (mm) from each deformed template vertex to the target surface, over the vertices
  // whose final correspondence was kept; the number kept out of the template's vertices.
  double rms_distance_mm = 0.0;
  double max_distance_mm = 0.0;
  int kept = 0;
  int num_vertices = 0;
  // Iterations (correspondence search + solve) over the whole schedule.
  int iterations = 0;
  double kept_percent() const { return num_vertices > 0 ? 100.0 * kept / num_vertices : 0.0; }
};

// Deforms `template_mesh` (with `template_positions`, #V by 3, or its own points when empty)
// onto the surface of `target`. Throws InvalidInput for bad options, a landmark vertex outside
// the template, mismatched sizes or non-finite positions, and when (almost) no correspondence
// survives rejection: the meshes do not overlap, or are in different units or frames (the
// message says how many were kept and the median distance).
NonrigidIcpResult RegisterNonrigid(const Mesh& template_mesh, const PositionsD& template_positions,
                                   const Mesh& target, const NonrigidIcpOptions& options,
                                   const std::vector<RegistrationLandmark>& landmarks = {});

// Per-frame figures of a sequence registration.
struct FrameRegistration {
  int frame = 0;
  std::string source;  // the file (or "frame N")
  int target_vertices = 0;
  int target_triangles = 0;
  double rms_distance_mm = 0.0;  // deformed template to target surface, kept correspondences
  double max_distance_mm = 0.0;
  double kept_percent = 100.0;  // correspondences kept at the final positions
  int iterations = 0;
  double seconds = 0.0;
};

struct SequenceRegistration {
  // One topology (the template's) and a frame per input frame, in target units.
  MeshSequence sequence;
  std::vector<FrameRegistration> frames;
  // A table of the per-frame figures for people.
  std::string ToText() const;
};

struct SequenceRegistrationOptions {
  NonrigidIcpOptions icp;
  // Frames per second of the sequence (PC2 sample rate).
  float frames_per_second = 30.0f;
  // Throws InvalidInput naming the field and its bad value.
  void Check() const;
};

// The frames of a sequence without correspondence, read one at a time so that a long take never
// sits in memory at once.
struct FrameSource {
  int num_frames = 0;
  // The mesh of frame f (0 <= f < num_frames); may throw.
  std::function<Mesh(int)> mesh;
  // A name for messages and the report ("take1/f_0003.ply"); default "frame f".
  std::function<std::string(int)> name;
  // Optional landmarks of frame f (template vertex -> position in frame f).
  std::function<std::vector<RegistrationLandmark>(int)> landmarks;
};

// The paper's consecutive registration: frame 0 is the template (its positions are frame 0 of the
// result exactly), then each frame's template is the previous frame's result. Reports progress
// (core/log.h). Throws what RegisterNonrigid and the source throw, naming the frame.
SequenceRegistration RegisterSequence(const FrameSource& frames,
                                      const SequenceRegistrationOptions& options);

// The same on mesh files (see ExpandMeshFiles for folders and globs), read one at a time with
// the usual checks (NaN, degenerate or non-manifold input is refused, naming the file).
// `landmark_files` is empty or has one landmarks.json per mesh (core/landmarks_file.h): frame 0's
// landmarks give template vertices (a position snaps to the nearest vertex), every other frame's
// give positions in that frame (a vertex id names a vertex of that frame's own mesh); landmarks
// are matched by name and used where both files have them. Throws IoError / InvalidInput /
// TopologyError naming the file, InvalidInput when the counts of meshes and landmark files
// differ.
SequenceRegistration RegisterMeshFiles(const std::vector<std::string>& files,
                                       const SequenceRegistrationOptions& options,
                                       const std::vector<std::string>& landmark_files = {});

}  // namespace facecap
