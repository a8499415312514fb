#include "select/range_of_motion.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <queue>
#include <string>
#include <unordered_map>
#include <utility>

#include "core/error.h"
#include "core/log.h"

namespace facecap {
namespace {

constexpr size_t kMaxFitPoints = 2000;


constexpr double kInf = std::numeric_limits<double>::infinity();
// Samples per B-spline span for distances to the curve: the chord of a span's sixteenth
// deviates from a cubic by far less than a mesh edge.
constexpr int kSamplesPerSpan = 16;

std::string Num(double value) { return std::to_string(value); }

// ---------------------------------------------------------------------------------------------
// Spatial hash of points with cubic cells of side `cell`: radius queries up to `cell` visit the
// 27 cells around the query.
class PointGrid {
 public:
  PointGrid(const std::vector<Eigen::Vector3d>& points, double cell)
      : points_(points), cell_(cell) {
    for (int i = 0; i < static_cast<int>(points.size()); ++i)
      cells_[Key(Cell(points[i]))].push_back(i);
  }

  // Indices of the points within `radius` (<= cell) of p, p's own index included.
  void Query(const Eigen::Vector3d& p, double radius, std::vector<int>* out) const {
    out->clear();
    const Eigen::Vector3i c = Cell(p);
    const double r2 = radius * radius;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (const int i : it->second) {
            if ((points_[i] - p).squaredNorm() <= r2) out->push_back(i);
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return Eigen::Vector3i(int(std::floor(p.x() / cell_)), int(std::floor(p.y() / cell_)),
                           int(std::floor(p.z() / cell_)));
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    // 21 bits per axis: +-1 M cells, far beyond any face at any eps.
    const auto wrap = [](int v) { return static_cast<int64_t>(v + (1 << 20)) & 0x1FFFFF; };
    return (wrap(c.x()) << 42) | (wrap(c.y()) << 21) | wrap(c.z());
  }

  const std::vector<Eigen::Vector3d>& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

// ---------------------------------------------------------------------------------------------
// Clamped uniform cubic B-spline basis: m control points, m - 3 spans, knots
// 0,0,0,0, 1/s, ..., (s-1)/s, 1,1,1,1 (s = m - 3). The four non-zero basis functions at t belong
// to control points first .. first + 3 (Piegl & Tiller, The NURBS Book, A2.2, with the
// derivative from the degree-2 functions of the same span).
struct Basis {
  int first = 0;
  double n[4] = {0, 0, 0, 0};
  double dn[4] = {0, 0, 0, 0};  // dN/dt
};

// Knot i of the clamped uniform cubic knot vector of m control points.
double Knot(int i, int m) {
  if (i <= 3) return 0.0;
  if (i >= m) return 1.0;
  return static_cast<double>(i - 3) / (m - 3);
}

// Greville abscissa of control point j: where a linearly parameterised line puts it.
double Greville(int j, int m) { return (Knot(j + 1, m) + Knot(j + 2, m) + Knot(j + 3, m)) / 3.0; }

// C''(t) is a linear B-spline whose control points are D2_j = a P_j + b P_{j+1} + c P_{j+2},
// j = 0 .. m-3: the second differences of the control points divided by their knot spacings
// (The NURBS Book, eq. 3.8 applied twice). Plain second differences would charge the clamped
// ends' uneven spacing as bending and pull an arc off its circle there.
void SecondDerivativeWeights(int j, int m, double* a, double* b, double* c) {
  const double outer = Knot(j + 4, m) - Knot(j + 2, m);
  *a = 6.0 / (outer * (Knot(j + 4, m) - Knot(j + 1, m)));
  *c = 6.0 / (outer * (Knot(j + 5, m) - Knot(j + 2, m)));
  *b = -(*a + *c);
}

Basis EvaluateBasis(double t, int m) {
  const int s = m - 3;
  t = std::clamp(t, 0.0, 1.0);
  const int k = 3 + std::min(static_cast<int>(std::floor(t * s)), s - 1);  // knot span
  const auto knot = [m](int i) { return Knot(i, m); };
  double n[4] = {1, 0, 0, 0}, n2[3] = {0, 0, 0};
  double left[4] = {0, 0, 0, 0}, right[4] = {0, 0, 0, 0};
  for (int j = 1; j <= 3; ++j) {
    left[j] = t - knot(k + 1 - j);
    right[j] = knot(k + j) - t;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      const double temp = n[r] / (right[r + 1] + left[j - r]);
      n[r] = saved + right[r + 1] * temp;
      saved = left[j - r] * temp;
    }
    n[j] = saved;
    if (j == 2) std::copy(n, n + 3, n2);  // N_{k-2..k, 2}
  }
  Basis b;
  b.first = k - 3;
  for (int r = 0; r < 4; ++r) {
    b.n[r] = n[r];
    const int i = k - 3 + r;
    double d = 0.0;
    const double lower = knot(i + 3) - knot(i), upper = knot(i + 4) - knot(i + 1);
    if (r >= 1 && lower > 0) d += n2[r - 1] / lower;
    if (r <= 2 && upper > 0) d -= n2[r] / upper;
    b.dn[r] = 3.0 * d;
  }
  return b;
}

// Residual sqrt(w) (C(t) - p) of one point; parameter blocks: t, then the m control points.
// Analytic: the span (and so which control points act) depends on t, which rules out a fixed
// autodiff arity; the Jacobian is the basis itself.
class FootPointCost : public ceres::CostFunction {
 public:
  FootPointCost(const Eigen::Vector3d& point, double sqrt_weight, int m)
      : point_(point), sqrt_weight_(sqrt_weight), m_(m) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(1);
    for (int k = 0; k < m; ++k) mutable_parameter_block_sizes()->push_back(3);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Basis b = EvaluateBasis(parameters[0][0], m_);
    Eigen::Vector3d c = Eigen::Vector3d::Zero(), dc = Eigen::Vector3d::Zero();
    for (int r = 0; r < 4; ++r) {
      const Eigen::Map<const Eigen::Vector3d> p(parameters[1 + b.first + r]);
      c += b.n[r] * p;
      dc += b.dn[r] * p;
    }
    Eigen::Map<Eigen::Vector3d> residual(residuals);
    residual = sqrt_weight_ * (c - point_);
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Vector3d> d_t(jacobians[0]);
      d_t = sqrt_weight_ * dc;
    }
    for (int k = 0; k < m_; ++k) {
      double* jac = jacobians[1 + k];
      if (jac == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jac);
      const int r = k - b.first;
      j.setZero();
      if (r >= 0 && r < 4) j.diagonal().setConstant(sqrt_weight_ * b.n[r]);
    }
    return true;
  }

 private:
  Eigen::Vector3d point_;
  double sqrt_weight_;
  int m_;
};

// sqrt(weight) D2_j: one control point of C''(t), the bending of the curve.
struct SecondDerivative {
  SecondDerivative(double a, double b, double c) : a(a), b(b), c(c) {}
  template <typename T>
  bool operator()(const T* p0, const T* p1, const T* p2, T* residual) const {
    for (int i = 0; i < 3; ++i) residual[i] = T(a) * p0[i] + T(b) * p1[i] + T(c) * p2[i];
    return true;
  }
  double a, b, c;  // the weights of SecondDerivativeWeights times sqrt(weight)
};

// Distance from q to the polyline through `samples`, and the (fractional) sample index of the
// closest point.
double DistanceToPolyline(const std::vector<Eigen::Vector3d>& samples, const Eigen::Vector3d& q,
                          double* at = nullptr) {
  double best = kInf, best_at = 0;
  for (size_t i = 0; i + 1 < samples.size(); ++i) {
    const Eigen::Vector3d d = samples[i + 1] - samples[i];
    const double len2 = d.squaredNorm();
    const double s = len2 > 0 ? std::clamp((q - samples[i]).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double dist2 = (samples[i] + s * d - q).squaredNorm();
    if (dist2 < best) best = dist2, best_at = i + s;
  }
  if (samples.size() == 1) best = (samples[0] - q).squaredNorm();
  if (at != nullptr) *at = best_at;
  return std::sqrt(best);
}

// Control points minimising the fit's objective for fixed foot parameters (linear least
// squares; the ends are fixed). The smoothness rows keep it full rank even for spans no point
// falls in.
void SolveControlPoints(const std::vector<Eigen::Vector3d>& points,
                        const std::vector<double>& sqrt_w, const std::vector<double>& t,
                        double sqrt_smooth, std::vector<Eigen::Vector3d>* control) {
  const int m = static_cast<int>(control->size());
  const int n = static_cast<int>(points.size());
  const int free = m - 2;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + m - 2, free);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + m - 2, 3);
  const auto add = [&](int row, int k, double value) {
    if (k == 0) {
      rhs.row(row) -= value * control->front().transpose();
    } else if (k == m - 1) {
      rhs.row(row) -= value * control->back().transpose();
    } else {
      a(row, k - 1) += value;
    }
  };
  for (int i = 0; i < n; ++i) {
    const Basis b = EvaluateBasis(t[i], m);
    rhs.row(i) += sqrt_w[i] * points[i].transpose();
    for (int r = 0; r < 4; ++r) add(i, b.first + r, sqrt_w[i] * b.n[r]);
  }
  for (int j = 0; j + 2 < m; ++j) {
    double wa, wb, wc;
    SecondDerivativeWeights(j, m, &wa, &wb, &wc);
    add(n + j, j, sqrt_smooth * wa);
    add(n + j, j + 1, sqrt_smooth * wb);
    add(n + j, j + 2, sqrt_smooth * wc);
  }
  const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(rhs);
  for (int k = 1; k + 1 < m; ++k) (*control)[k] = x.row(k - 1).transpose();
}

// ---------------------------------------------------------------------------------------------
// Dijkstra from `from` to `to` with the snapping cost; returns the vertex path (empty when `to`
// is unreachable).
std::vector<int> SnapPath(const VertexAdjacency& adjacency, const PositionsD& positions,
                          const std::vector<Eigen::Vector3d>& samples, double eps_units,
                          double weight, int from, int to) {
  const int n = adjacency.num_vertices();
  std::vector<double> cost(n, kInf);
  std::vector<int> previous(n, -1);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  cost[from] = 0;
  queue.emplace(0.0, from);
  while (!queue.empty()) {
    const auto [c, v] = queue.top();
    queue.pop();
    if (c > cost[v]) continue;
    if (v == to) break;
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      const int w = *it;
      const Eigen::Vector3d a = positions.row(v).transpose(), b = positions.row(w).transpose();
      const double d = DistanceToPolyline(samples, 0.5 * (a + b)) / eps_units;
      const double next = c + (a - b).norm() * (1.0 + weight * d * d);
      if (next < cost[w]) {
        cost[w] = next;
        previous[w] = v;
        queue.emplace(next, w);
      }
    }
  }
  std::vector<int> path;
  if (cost[to] == kInf) return path;
  for (int v = to; v != -1; v = previous[v]) path.push_back(v);
  std::reverse(path.begin(), path.end());
  return path;
}

// The two members of `members` extreme along the principal axis of their positions
// (lowest index on ties): the ends of a cluster that has no characteristic points near them.
std::pair<int, int> PrincipalExtremes(const PositionsD& positions,
                                      const std::vector<int>& members) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const int v : members) mean += positions.row(v).transpose();
  mean /= static_cast<double>(members.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const int v : members) {
    const Eigen::Vector3d d = positions.row(v).transpose() - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  const Eigen::Vector3d axis = solver.eigenvectors().col(2);  // largest eigenvalue
  int lo = members.front(), hi = members.front();
  double lo_s = kInf, hi_s = -kInf;
  for (const int v : members) {
    const double s = (positions.row(v).transpose() - mean).dot(axis);
    if (s < lo_s) lo_s = s, lo = v;
    if (s > hi_s) hi_s = s, hi = v;
  }
  return {lo, hi};
}

// Splits each base segment along the path vertices and hands every path vertex to the piece
// of its own base segment it touches along the longest edges (rounds, so that path vertices
// with only path neighbours follow their neighbours). Returns a piece id per vertex; pieces
// keep the class of their base segment in `piece_class`.
std::vector<int> CutAlongPaths(const VertexAdjacency& adjacency, const PositionsD& positions,
                               const Segmentation& base, const std::vector<uint8_t>& on_path,
                               std::vector<uint8_t>* piece_class) {
  const int n = adjacency.num_vertices();
  std::vector<int> piece(n, -1);
  piece_class->clear();
  std::vector<int> piece_base;
  std::vector<int> stack;
  for (int seed = 0; seed < n; ++seed) {
    if (on_path[seed] || piece[seed] >= 0) continue;
    const int id = static_cast<int>(piece_base.size());
    piece_base.push_back(base.segment_of[seed]);
    piece[seed] = id;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
        if (!on_path[*it] && piece[*it] < 0 && base.segment_of[*it] == base.segment_of[seed]) {
          piece[*it] = id;
          stack.push_back(*it);
        }
      }
    }
  }
  // Path vertices join an adjacent piece: first only pieces of their own base segment (so a path
  // never moves area between base segments), then, for what remains, any adjacent piece.
  for (const bool same_base_only : {true, false}) {
    for (bool changed = true; changed;) {
      std::vector<std::pair<int, int>> decided;
      for (int v = 0; v < n; ++v) {
        if (piece[v] >= 0) continue;
        std::map<int, double> contact;
        for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
          const int p = piece[*it];
          if (p < 0 || (same_base_only && piece_base[p] != base.segment_of[v])) continue;
          contact[p] += (positions.row(v) - positions.row(*it)).norm();
        }
        int best = -1;
        double longest = -1;
        for (const auto& [p, length] : contact) {  // ascending ids: ties keep the lowest
          if (length > longest) longest = length, best = p;
        }
        if (best >= 0) decided.emplace_back(v, best);
      }
      // Applied after the sweep so the result does not depend on the vertex order.
      for (const auto& [v, p] : decided) piece[v] = p;
      changed = !decided.empty();
    }
  }
  // Whatever is left (a base segment made only of path vertices) keeps its base segment.
  for (int v = 0; v < n; ++v) {
    if (piece[v] >= 0) continue;
    piece[v] = static_cast<int>(piece_base.size());
    piece_base.push_back(base.segment_of[v]);
  }
  piece_class->resize(piece_base.size());
  for (size_t p = 0; p < piece_base.size(); ++p) {
    const int b = piece_base[p];
    (*piece_class)[p] =
        b >= 0 && b < static_cast<int>(base.segment_class.size()) ? base.segment_class[b] : 0;
  }
  return piece;
}

// Merges segments below `min_area_units2` into the neighbour with the longest shared border,
// preferring neighbours that came from the same base segment (a sliver a cut produced goes back
// to where it was cut from). Returns per-vertex ids for SegmentationFromIds.
std::vector<int> MergeSmallSegments(const VertexAdjacency& adjacency, const PositionsD& positions,
                                    const Segmentation& cut, const Segmentation& base,
                                    double min_area_units2) {
  const int n = adjacency.num_vertices();
  const int count = cut.num_segments();
  std::vector<int> origin(count, -1);  // base segment of each cut segment
  for (int v = 0; v < n; ++v) origin[cut.segment_of[v]] = base.segment_of[v];
  std::vector<double> area = cut.area;
  std::vector<std::unordered_map<int, double>> border(count);
  for (int v = 0; v < n; ++v) {
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      const int a = cut.segment_of[v], b = cut.segment_of[*it];
      if (*it <= v || a == b) continue;
      const double length = (positions.row(v) - positions.row(*it)).norm();
      border[a][b] += length;
      border[b][a] += length;
    }
  }
  std::vector<int> parent(count);
  for (int s = 0; s < count; ++s) parent[s] = s;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  for (int s = 0; s < count; ++s) {
    if (area[s] < min_area_units2) queue.emplace(area[s], s);
  }
  while (!queue.empty()) {
    const auto [a, s] = queue.top();
    queue.pop();
    if (parent[s] != s || a != area[s] || area[s] >= min_area_units2 || border[s].empty()) {
      continue;
    }
    int target = -1;
    double longest = -1;
    bool target_same = false;
    for (const auto& [other, length] : border[s]) {
      const bool same = origin[other] == origin[s];
      const bool better =
          (same && !target_same) ||
          (same == target_same && (length > longest || (length == longest && other < target)));
      if (better) target = other, longest = length, target_same = same;
    }
    parent[s] = target;
    area[target] += area[s];
    for (const auto& [other, length] : border[s]) {
      if (other == target) continue;
      border[target][other] += length;
      border[other].erase(s);
      border[other][target] += length;
    }
    border[target].erase(s);
    border[s].clear();
    if (area[target] < min_area_units2) queue.emplace(area[target], target);
  }
  std::function<int(int)> find = [&](int s) {
    return parent[s] == s ? s : parent[s] = find(parent[s]);
  };
  std::vector<int> ids(n);
  for (int v = 0; v < n; ++v) ids[v] = find(cut.segment_of[v]);
  return ids;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const OptionTable<RangeOfMotionOptions>& RangeOfMotionOptions::Describe() {
  using O = RangeOfMotionOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_edge_frequency", &O::min_edge_frequency, Above(0, 1),
               "range of motion: fraction of frames an edge must appear in")
          .Add("dbscan_eps_mm", &O::dbscan_eps_mm, Above(0, 1e4),
               "range of motion: DBSCAN radius, mm")
          .Add("dbscan_min_points", &O::dbscan_min_points, Between(1, 1e6),
               "range of motion: DBSCAN core points");
  return table;
}

void RangeOfMotionOptions::Check() const {
  Describe().CheckRanges(*this, "range_of_motion");
  const auto fail = [](const std::string& field, const std::string& rule, double value) {
    throw InvalidInput("range_of_motion." + field + " must be " + rule + ", got " + Num(value));
  };
  if (!(anchor_distance_mm >= 0) || !std::isfinite(anchor_distance_mm)) {
    fail("anchor_distance_mm", ">= 0", anchor_distance_mm);
  }
  if (min_cluster_anchors < 0 || min_cluster_anchors > 2) {
    fail("min_cluster_anchors", "0, 1 or 2", min_cluster_anchors);
  }
  if (curve_control_points < 4) fail("curve_control_points", ">= 4", curve_control_points);
  if (!(curve_smoothing_mm > 0) || !std::isfinite(curve_smoothing_mm)) {
    fail("curve_smoothing_mm", "positive", curve_smoothing_mm);
  }
  if (!(path_distance_weight >= 0) || !std::isfinite(path_distance_weight)) {
    fail("path_distance_weight", ">= 0", path_distance_weight);
  }
  if (!(max_curve_rms_mm > 0)) fail("max_curve_rms_mm", "> 0", max_curve_rms_mm);
  if (!(min_area_mm2 >= 0) || !std::isfinite(min_area_mm2)) {
    fail("min_area_mm2", ">= 0", min_area_mm2);
  }
}

// ---------------------------------------------------------------------------------------------
// DBSCAN after Ester et al. (1996). The paper starts it "from characteristic point": seeds
// decide which clusters grow first and so their ids; clusters away from every seed are still
// found afterwards (the density criterion does not depend on the seeds).

std::vector<int> Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points,
                        const std::vector<Eigen::Vector3d>& seeds, double seed_radius,
                        std::vector<uint8_t>* is_core) {
  if (!(eps > 0) || !std::isfinite(eps))
    throw InvalidInput("dbscan eps must be positive, got " + Num(eps));
  if (min_points < 1) throw InvalidInput("dbscan min_points must be >= 1, got " + Num(min_points));
  const int n = static_cast<int>(points.size());
  const PointGrid grid(points, eps);
  std::vector<uint8_t> core(n, 0);
  std::vector<int> neighbours;
  for (int i = 0; i < n; ++i) {
    grid.Query(points[i], eps, &neighbours);
    core[i] = static_cast<int>(neighbours.size()) >= min_points;
  }
  std::vector<int> cluster(n, -1);
  int next = 0;
  const auto grow = [&](int start) {
    const int id = next++;
    cluster[start] = id;
    std::vector<int> queue{start};
    while (!queue.empty()) {
      const int q = queue.back();
      queue.pop_back();
      if (!core[q]) continue;  // border points join but do not extend
      grid.Query(points[q], eps, &neighbours);
      for (const int r : neighbours) {
        if (cluster[r] >= 0) continue;
        cluster[r] = id;
        queue.push_back(r);
      }
    }
  };
  for (const Eigen::Vector3d& seed : seeds) {
    int nearest = -1;
    double best = kInf;
    for (int i = 0; i < n; ++i) {
      if (!core[i] || cluster[i] >= 0) continue;
      const double d2 = (points[i] - seed).squaredNorm();
      if (d2 <= seed_radius * seed_radius && d2 < best) best = d2, nearest = i;  // ties: lowest
    }
    if (nearest >= 0) grow(nearest);
  }
  for (int i = 0; i < n; ++i) {
    if (core[i] && cluster[i] < 0) grow(i);
  }
  if (is_core != nullptr) *is_core = std::move(core);
  return cluster;
}

// ---------------------------------------------------------------------------------------------

Eigen::Vector3d CubicBSpline::Evaluate(double t) const {
  const int m = static_cast<int>(control_points.size());
  if (m < 4) throw InvalidInput("a cubic B-spline needs >= 4 control points, got " + Num(m));
  const Basis b = EvaluateBasis(t, m);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int r = 0; r < 4; ++r) c += b.n[r] * control_points[b.first + r];
  return c;
}

std::vector<Eigen::Vector3d> CubicBSpline::Sample(int count) const {
  if (count < 2) throw InvalidInput("curve sampling needs >= 2 samples, got " + Num(count));
  std::vector<Eigen::Vector3d> samples(count);
  for (int i = 0; i < count; ++i) samples[i] = Evaluate(static_cast<double>(i) / (count - 1));
  return samples;
}

// Fang & Gossard (1995) fit the curve and the points' parameters jointly by nonlinear
// minimisation; here with Ceres, the foot parameters bounded to [0, 1] and eliminated by the
// Schur complement (each touches one residual), started from a chord parameterisation refined
// by a few rounds of projection + linear least squares.
void CurveFitOptions::Check() const {
  if (control_points < 4) {
    throw InvalidInput("curve fit control_points must be >= 4, got " + Num(control_points));
  }
  if (!(smoothing_length > 0) || !std::isfinite(smoothing_length)) {
    throw InvalidInput("curve fit smoothing_length must be positive, got " + Num(smoothing_length));
  }
}

CurveFit FitCurve(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights,
                  const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                  const CurveFitOptions& options) {
  options.Check();
  const int n = static_cast<int>(points.size());
  const int m = options.control_points;
  if (n == 0) throw InvalidInput("curve fit: no points");
  const double length = (to - from).norm();
  if (!(length > 0)) throw InvalidInput("curve fit: the two ends coincide");
  if (!weights.empty() && static_cast<int>(weights.size()) != n) {
    throw InvalidInput("curve fit: " + Num(weights.size()) + " weights for " + Num(n) + " points");
  }
  double total = 0;
  for (int i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0) || !std::isfinite(w)) throw InvalidInput("curve fit: weights must be positive");
    total += w;
  }
  // Residual scales of the two terms of the objective (see the header).
  std::vector<double> sqrt_w(n);
  for (int i = 0; i < n; ++i) sqrt_w[i] = std::sqrt((weights.empty() ? 1.0 : weights[i]) / total);
  // l^4 mean |C''(s)|^2 with s = L t: (l / L)^4 mean_j |D2_j|^2.
  const double sqrt_smooth = std::pow(options.smoothing_length / length, 2) / std::sqrt(m - 2.0);

  CurveFit fit;
  std::vector<Eigen::Vector3d>& p = fit.curve.control_points;
  p.resize(m);
  // Start from the straight line at uniform speed (no bending at all).
  for (int k = 0; k < m; ++k) p[k] = from + (to - from) * Greville(k, m);
  std::vector<double>& t = fit.foot_parameters;
  t.resize(n);
  const Eigen::Vector3d chord = to - from;
  for (int i = 0; i < n; ++i) {
    t[i] = chord.squaredNorm() > 0
               ? std::clamp((points[i] - from).dot(chord) / chord.squaredNorm(), 0.0, 1.0)
               : 0.5;
  }
  const int samples = kSamplesPerSpan * (m - 3) + 1;
  for (int round = 0; round < 5; ++round) {
    SolveControlPoints(points, sqrt_w, t, sqrt_smooth, &p);
    const std::vector<Eigen::Vector3d> polyline = fit.curve.Sample(samples);
    for (int i = 0; i < n; ++i) {
      double at = 0;
      DistanceToPolyline(polyline, points[i], &at);
      t[i] = at / (samples - 1);
    }
  }

  ceres::Problem problem;
  for (int k = 0; k < m; ++k) problem.AddParameterBlock(p[k].data(), 3);
  problem.SetParameterBlockConstant(p.front().data());
  problem.SetParameterBlockConstant(p.back().data());
  std::vector<double*> blocks(m + 1);
  for (int k = 0; k < m; ++k) blocks[1 + k] = p[k].data();
  for (int i = 0; i < n; ++i) {
    blocks[0] = &t[i];
    problem.AddResidualBlock(new FootPointCost(points[i], sqrt_w[i], m), nullptr, blocks);
    problem.SetParameterLowerBound(&t[i], 0, 0.0);
    problem.SetParameterUpperBound(&t[i], 0, 1.0);
  }
  for (int j = 0; j + 2 < m; ++j) {
    double wa, wb, wc;
    SecondDerivativeWeights(j, m, &wa, &wb, &wc);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SecondDerivative, 3, 3, 3, 3>(
            new SecondDerivative(sqrt_smooth * wa, sqrt_smooth * wb, sqrt_smooth * wc)),
        nullptr, p[j].data(), p[j + 1].data(), p[j + 2].data());
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (int i = 0; i < n; ++i) ordering->AddElementToGroup(&t[i], 0);
  for (int k = 0; k < m; ++k) ordering->AddElementToGroup(p[k].data(), 1);
  solver.linear_solver_ordering = ordering;
  solver.max_num_iterations = 200;
  solver.function_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-14;
  solver.parameter_tolerance = 1e-12;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  fit.converged = summary.termination_type == ceres::CONVERGENCE;

  // Report the true point-to-curve distance: a foot point the solver left at a local minimum
  // is not allowed to flatter the RMS.
  const std::vector<Eigen::Vector3d> polyline = fit.curve.Sample(samples);
  double sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double d = std::min((fit.curve.Evaluate(t[i]) - points[i]).norm(),
                              DistanceToPolyline(polyline, points[i]));
    sum2 += d * d;
  }
  fit.rms = std::sqrt(sum2 / n);
  return fit;
}

// ---------------------------------------------------------------------------------------------

RangeOfMotionResult RefineWithRangeOfMotion(
    const VertexAdjacency& adjacency, const PositionsD& frame0, const Eigen::VectorXd& vertex_areas,
    const Segmentation& base, const std::vector<float>& edge_frequency,
    const std::vector<CharacteristicPoint>& characteristic, double mm_per_unit,
    const RangeOfMotionOptions& options) {
  options.Check();
  const int n = adjacency.num_vertices();
  if (!(mm_per_unit > 0) || !std::isfinite(mm_per_unit)) {
    throw InvalidInput("range of motion: mm_per_unit must be positive, got " + Num(mm_per_unit));
  }
  if (frame0.rows() != n || vertex_areas.size() != n ||
      static_cast<int>(base.segment_of.size()) != n ||
      static_cast<int>(edge_frequency.size()) != n) {
    throw InvalidInput(
        "range of motion: positions, areas, base segments and edge frequencies "
        "must have one entry per vertex (" +
        Num(n) + ")");
  }
  for (size_t k = 0; k < characteristic.size(); ++k) {
    const int v = characteristic[k].vertex;
    if (v < 0 || v >= n) {
      throw InvalidInput("range of motion: characteristic point " + Num(k) + " (" +
                         characteristic[k].name + ") has vertex " + Num(v) +
                         ", outside the mesh of " + Num(n) + " vertices");
    }
  }
  const double eps = options.dbscan_eps_mm / mm_per_unit;
  const double anchor_distance = options.anchor_distance_mm / mm_per_unit;
  const auto position = [&](int v) -> Eigen::Vector3d { return frame0.row(v).transpose(); };

  // Candidates: vertices on a segment edge in enough frames.
  std::vector<int> candidates;
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < n; ++v) {
    if (edge_frequency[v] >= options.min_edge_frequency) {
      candidates.push_back(v);
      points.push_back(position(v));
    }
  }
  std::vector<Eigen::Vector3d> seeds;
  for (const CharacteristicPoint& c : characteristic) seeds.push_back(position(c.vertex));
  const std::vector<int> labels =
      Dbscan(points, eps, options.dbscan_min_points, seeds, anchor_distance);

  RangeOfMotionResult result;
  result.cluster.assign(n, -1);
  std::vector<std::vector<int>> members;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (labels[i] < 0) continue;
    if (labels[i] >= static_cast<int>(members.size())) members.resize(labels[i] + 1);
    members[labels[i]].push_back(candidates[i]);
    result.cluster[candidates[i]] = labels[i];
  }
  result.num_clusters = static_cast<int>(members.size());
  result.on_path.assign(n, 0);

  for (int c = 0; c < result.num_clusters; ++c) {
    // Anchors: characteristic points whose nearest cluster member is within anchor_distance.
    std::vector<int> anchors;
    for (size_t k = 0; k < characteristic.size(); ++k) {
      double nearest = kInf;
      for (const int v : members[c]) {
        nearest = std::min(nearest, (position(v) - seeds[k]).norm());
      }
      if (nearest <= anchor_distance) anchors.push_back(static_cast<int>(k));
    }
    if (static_cast<int>(anchors.size()) < options.min_cluster_anchors) continue;
    RangeOfMotionCurve curve;
    curve.cluster = c;
    if (anchors.size() >= 2) {
      // The pair farthest apart spans the cluster; anchors between them lie on its way.
      double widest = -1;
      for (size_t a = 0; a < anchors.size(); ++a) {
        for (size_t b = a + 1; b < anchors.size(); ++b) {
          const double d = (seeds[anchors[a]] - seeds[anchors[b]]).norm();
          if (d > widest) widest = d, curve.from_point = anchors[a], curve.to_point = anchors[b];
        }
      }
      curve.from_vertex = characteristic[curve.from_point].vertex;
      curve.to_vertex = characteristic[curve.to_point].vertex;
    } else {
      const auto [lo, hi] = PrincipalExtremes(frame0, members[c]);
      if (anchors.size() == 1) {
        curve.from_point = anchors[0];
        curve.from_vertex = characteristic[anchors[0]].vertex;
        const Eigen::Vector3d a = seeds[anchors[0]];
        curve.to_vertex = (position(lo) - a).norm() >= (position(hi) - a).norm() ? lo : hi;
      } else {
        curve.from_vertex = lo;
        curve.to_vertex = hi;
      }
    }
    if (curve.from_vertex == curve.to_vertex) continue;  // a blob with no extent to follow

    std::vector<Eigen::Vector3d> cluster_points;
    std::vector<double> weights;
    // A curve of a few control points needs a few thousand points at most; larger clusters are
    // thinned by a fixed stride (deterministic), which keeps the fit's cost bounded.
    const size_t stride = std::max<size_t>(1, members[c].size() / kMaxFitPoints + 1);
    for (size_t k = 0; k < members[c].size(); k += stride) {
      const int v = members[c][k];
      cluster_points.push_back(position(v));
      // A vertex on an edge in more frames pulls harder: the weighted fit is the least-squares
      // curve to the edges of all frames pooled.
      weights.push_back(edge_frequency[v]);
    }
    CurveFitOptions fit_options;
    fit_options.control_points = options.curve_control_points;
    fit_options.smoothing_length = options.curve_smoothing_mm / mm_per_unit;
    const CurveFit fit = FitCurve(cluster_points, weights, position(curve.from_vertex),
                                  position(curve.to_vertex), fit_options);
    if (!fit.converged) {
      LogVerbose("range of motion: the curve fit of cluster " + Num(c) +
                 " stopped before convergence");
    }
    curve.control_points = fit.curve.control_points;
    curve.samples = fit.curve.Sample(kSamplesPerSpan * (options.curve_control_points - 3) + 1);
    curve.rms_fit_mm = fit.rms * mm_per_unit;
    // A cluster that a curve cannot follow (a network of edges spanning the face, not one
    // blurred boundary) would cut along an arbitrary path: keep the curve for the report, cut
    // nothing with it.
    if (curve.rms_fit_mm > options.max_curve_rms_mm) {
      curve.rejected = true;
      LogVerbose("range of motion: cluster " + Num(c) + " is not curve-like (RMS fit " +
                 std::to_string(curve.rms_fit_mm) + " mm); it cuts nothing");
      result.curves.push_back(std::move(curve));
      continue;
    }
    curve.path = SnapPath(adjacency, frame0, curve.samples, eps, options.path_distance_weight,
                          curve.from_vertex, curve.to_vertex);
    if (curve.path.empty()) {
      LogWarning("range of motion: the ends of curve " + Num(result.curves.size()) +
                 " lie on different mesh components; it cuts nothing");
    }
    for (const int v : curve.path) {
      result.on_path[v] = 1;
      curve.max_path_distance_mm = std::max(
          curve.max_path_distance_mm, DistanceToPolyline(curve.samples, position(v)) * mm_per_unit);
    }
    result.curves.push_back(std::move(curve));
  }

  // Cut the base segments along the paths, then fold slivers back.
  std::vector<uint8_t> piece_class;
  const std::vector<int> pieces =
      CutAlongPaths(adjacency, frame0, base, result.on_path, &piece_class);
  const Segmentation cut = SegmentationFromIds(adjacency, pieces, piece_class, vertex_areas);
  const double min_area = options.min_area_mm2 / (mm_per_unit * mm_per_unit);
  const std::vector<int> merged = MergeSmallSegments(adjacency, frame0, cut, base, min_area);
  result.segments = SegmentationFromIds(adjacency, merged, cut.segment_class, vertex_areas);
  result.segments.raw_regions = cut.num_segments();
  return result;
}

}  // namespace facecap
