// Range-of-motion refinement of the segment edges (the paper's section "Significance of range of
// motion"): edges that move between frames blur into bands; DBSCAN, started from the
// characteristic points, gathers the edge vertices into clusters, a 3D curve is fitted through
// the clusters between characteristic points (nonlinear least squares with Ceres, after Fang &
// Gossard), and each curve is snapped to the mesh path of vertices closest to it. The paths cut
// the base segments into the final, smaller segments. docs/method.md ("Range of motion") gives
// the exact reading; the building blocks (DBSCAN, the curve fit) are exposed for testing.
#pragma once

#include <cstdint>
#include <vector>

#include "core/geometry.h"
#include "core/option_table.h"
#include "select/segmentation.h"
#include "select/selection.h"

namespace facecap {

struct RangeOfMotionOptions {
  // A vertex takes part when it lies on a segment edge in at least this share of the frames.
  double min_edge_frequency = 0.2;
  // DBSCAN: neighbourhood radius (mm, Euclidean on the first frame) and core-point count (the
  // point itself included, as in Ester et al.).
  double dbscan_eps_mm = 1.5;
  int dbscan_min_points = 4;
  // A characteristic point seeds DBSCAN from the nearest core point within this distance (mm),
  // and anchors a cluster when the cluster's nearest member lies within it.
  double anchor_distance_mm = 3.0;
  // Curves are fitted to clusters with at least this many anchoring characteristic points
  // (2: strictly "between characteristic points", the paper). With 1 or 0, the missing ends are
  // the cluster's extreme members along its principal axis.
  int min_cluster_anchors = 2;
  // Curve fitted through a cluster between its two anchors (see FitCurve): control points of the
  // clamped cubic B-spline (>= 4; the first and last are pinned to the anchors) and its
  // smoothing length in mm (> 0). Segment edges come from curvature over 3 mm patches and say
  // nothing about bends finer than that. Measured on the moving crease (docs/method.md): a
  // 21 mm wide band of four moving edges pulls the curve into S-bends, the path 1.5-2 mm off
  // at 3 mm and 0.5-1.05 mm at 5 mm. The price is a bias towards straight of ~0.6 kappa l^2
  // near the ends of a bent curve (radius 10 mm: 0.24 mm at l = 2); the crease's centre line
  // (radius ~40 mm) came out within 0.15 mm.
  int curve_control_points = 8;
  double curve_smoothing_mm = 5.0;
  // Mesh path: the cost of an edge is its length times 1 + path_distance_weight * (the distance
  // of its midpoint to the curve / dbscan_eps_mm)^2.
  double path_distance_weight = 10.0;
  // A curve whose RMS distance to its cluster's points exceeds this (mm) does not describe one
  // boundary (on the face-like demo a cluster spanning the face fitted at 25 mm RMS, the moving
  // crease's band at 1.8 mm) and cuts nothing.
  double max_curve_rms_mm = 4.0;
  // Segments that cutting leaves smaller than this (mm^2) merge back into a neighbour (the
  // longest shared border, preferring pieces of the same base segment). Default: the
  // segmentation's limit, one 3 mm curvature patch.
  double min_area_mm2 = 7.07;
  void Check() const;  // throws InvalidInput naming the field and its value
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<RangeOfMotionOptions>& Describe();
};

struct RangeOfMotionCurve {
  int from_point = -1, to_point = -1;    // indices into the characteristic points, -1 for an
                                         // end taken from the cluster's extreme members
  int from_vertex = -1, to_vertex = -1;  // the anchor vertices the path joins
  int cluster = -1;
  std::vector<Eigen::Vector3d> control_points;  // the B-spline's, mesh units
  std::vector<Eigen::Vector3d> samples;         // the fitted curve, sampled, mesh units
  std::vector<int> path;                        // mesh vertices of the snapped path, from -> to
                                                // (empty when the anchors are not connected)
  double rms_fit_mm = 0;                        // RMS distance of the cluster points to the curve
  double max_path_distance_mm = 0;              // largest distance of a path vertex to the curve
  bool rejected = false;                        // not curve-like (max_curve_rms_mm): no path
};

struct RangeOfMotionResult {
  std::vector<int> cluster;  // #V DBSCAN cluster id, -1 for none
  int num_clusters = 0;      // those seeded from characteristic points first, in their order
  std::vector<RangeOfMotionCurve> curves;
  std::vector<uint8_t> on_path;  // #V 1 on a snapped path
  Segmentation segments;         // the base segments cut along the paths
};

// `frame0` and `vertex_areas` are the first frame's positions and barycentric areas (mesh
// units); `edge_frequency` is SequenceAnalysis::edge_frequency. Throws InvalidInput (bad
// options, sizes that differ from the vertex count, a characteristic point outside the mesh,
// a non-positive scale).
RangeOfMotionResult RefineWithRangeOfMotion(
    const VertexAdjacency& adjacency, const PositionsD& frame0, const Eigen::VectorXd& vertex_areas,
    const Segmentation& base, const std::vector<float>& edge_frequency,
    const std::vector<CharacteristicPoint>& characteristic, double mm_per_unit,
    const RangeOfMotionOptions& options);

// DBSCAN (Ester et al. 1996) over `points` with radius `eps` and `min_points` (the point itself
// included). Clusters are grown first from the not yet clustered core point nearest each seed
// (within `seed_radius`), in the order of the seeds, then from the remaining core points in index
// order, so cluster ids follow the seeds. Returns the cluster id per point (-1 = noise);
// `is_core` (optional) receives the core flags. Throws InvalidInput for eps <= 0 or
// min_points < 1.
std::vector<int> Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points,
                        const std::vector<Eigen::Vector3d>& seeds = {}, double seed_radius = 0,
                        std::vector<uint8_t>* is_core = nullptr);

// A clamped uniform cubic B-spline over t in [0, 1]; it passes through its first and last
// control points.
struct CubicBSpline {
  std::vector<Eigen::Vector3d> control_points;  // >= 4
  Eigen::Vector3d Evaluate(double t) const;
  // count >= 2 points at equally spaced t, ends included.
  std::vector<Eigen::Vector3d> Sample(int count) const;
};

struct CurveFitOptions {
  // Control points of the clamped cubic B-spline (>= 4); the first and last are the ends.
  int control_points = 8;
  // Smoothing length l (input units, > 0): bends of the curve whose wavelength is below about
  // 2 pi l cost more than they gain (see FitCurve).
  double smoothing_length = 3.0;
  void Check() const;  // throws InvalidInput
};

struct CurveFit {
  CubicBSpline curve;
  std::vector<double> foot_parameters;  // t of each point's foot point
  double rms = 0;                       // RMS point-to-curve distance (unweighted), input units
  bool converged = false;               // Ceres reported convergence
};

// Fits a curve from `from` to `to` (pinned) to `points` by minimising, after Fang & Gossard,
//   sum_i w_i |C(t_i) - p_i|^2 / sum_i w_i  +  (l / L)^4 * mean_j |D2_j|^2
// over the free control points P_j and the foot-point parameters t_i in [0, 1] jointly (Ceres).
// D2_j (j = 0 .. m-3) are the control points of C''(t): second differences of the P_j divided
// by the knot spacings; l is the smoothing length and L = |to - from|, so the second term is
// about l^4 * mean |d^2 C / ds^2|^2 along the curve (s = arc length ~ L t), whatever the number
// of control points. `weights` may be empty (all 1). Throws InvalidInput for no points,
// coinciding ends, bad options, or weights of the wrong size or not positive.
CurveFit FitCurve(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights,
                  const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                  const CurveFitOptions& options);

}  // namespace facecap
