#include "core/curvature.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <atomic>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <queue>

#include "core/error.h"
#include "core/log.h"

namespace facecap {
namespace {

constexpr int kProgressVertices = 500000;

int NumCoefficients(CurvatureFit fit) { return fit == CurvatureFit::kCubic ? 10 : 6; }

// Fewest patch vertices for a determined fit: one more than the coefficients.
int MinPatchVertices(CurvatureFit fit) { return NumCoefficients(fit) + 1; }

// Per-thread scratch space for neighbourhood building.
struct BuildWorkspace {
  explicit BuildWorkspace(int n) : local_index(n, -1) {}
  std::vector<int> local_index;  // global vertex -> index in `vertices`, -1 when absent
  std::vector<int> vertices;
  std::vector<int> ring_starts;
  std::vector<double> bound;
  std::vector<double> exact;
};

// Ring-by-ring BFS up to `rings`, filling ws.vertices / ws.ring_starts and ws.local_index.
void CollectRings(const VertexAdjacency& adjacency, int center, int rings, BuildWorkspace& ws) {
  for (const int v : ws.vertices) ws.local_index[v] = -1;
  ws.vertices.clear();
  ws.ring_starts.assign({0, 1});
  ws.vertices.push_back(center);
  ws.local_index[center] = 0;
  for (int ring = 1; ring <= rings; ++ring) {
    const int from = ws.ring_starts[ring - 1];
    const int to = ws.ring_starts[ring];
    for (int i = from; i < to; ++i) {
      const int v = ws.vertices[i];
      for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
        if (ws.local_index[*it] < 0) {
          ws.local_index[*it] = static_cast<int>(ws.vertices.size());
          ws.vertices.push_back(*it);
        }
      }
    }
    if (static_cast<int>(ws.vertices.size()) == to) break;  // component exhausted
    ws.ring_starts.push_back(static_cast<int>(ws.vertices.size()));
  }
}

// Exact shortest edge-path distances from the centre through the first `count` patch vertices.
void PatchDijkstra(const VertexAdjacency& adjacency, const PositionsD& positions, int count,
                   BuildWorkspace& ws) {
  ws.exact.assign(count, std::numeric_limits<double>::infinity());
  ws.exact[0] = 0.0;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  queue.emplace(0.0, 0);
  while (!queue.empty()) {
    const auto [d, i] = queue.top();
    queue.pop();
    if (d > ws.exact[i]) continue;
    const int v = ws.vertices[i];
    for (const int* it = adjacency.begin(v); it != adjacency.end(v); ++it) {
      const int j = ws.local_index[*it];
      if (j < 0 || j >= count) continue;
      const double candidate = d + (positions.row(v) - positions.row(*it)).norm();
      if (candidate < ws.exact[j]) {
        ws.exact[j] = candidate;
        queue.emplace(candidate, j);
      }
    }
  }
}

}  // namespace

const OptionTable<CurvatureOptions>& CurvatureOptions::Describe() {
  using O = CurvatureOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("patch_mm", &O::patch_mm, Above(0), "curvature patch diameter, mm")
          .Add("max_rings", &O::max_rings, Between(1, 20), "largest curvature patch")
          .Choice("fit", &O::fit,
                  {{"quadric", CurvatureFit::kQuadric}, {"cubic", CurvatureFit::kCubic}},
                  "curvature polynomial")
          .Choice("param", &O::param,
                  {{"projection", Parameterization::kProjection},
                   {"intrinsic", Parameterization::kIntrinsic}},
                  "curvature parameterization");
  return table;
}

void CurvatureOptions::Check() const {
  Describe().CheckRanges(*this, "curvature");
  if (!(weight_sigma >= 0) || !std::isfinite(weight_sigma)) {
    throw InvalidInput("curvature weight_sigma must be >= 0 (0 = uniform), got " +
                       std::to_string(weight_sigma));
  }
  if (frame_iterations < 0 || frame_iterations > 10) {
    throw InvalidInput("curvature frame_iterations must be between 0 and 10, got " +
                       std::to_string(frame_iterations));
  }
  if (!(intrinsic_conformal_share >= 0 && intrinsic_conformal_share <= 1)) {
    throw InvalidInput("curvature intrinsic_conformal_share must be in [0, 1], got " +
                       std::to_string(intrinsic_conformal_share));
  }
}

std::string ToString(CurvatureFit fit) { return fit == CurvatureFit::kCubic ? "cubic" : "quadric"; }
std::string ToString(Parameterization param) {
  return param == Parameterization::kIntrinsic ? "intrinsic" : "projection";
}
CurvatureFit ParseCurvatureFit(const std::string& text) {
  if (text == "quadric") return CurvatureFit::kQuadric;
  if (text == "cubic") return CurvatureFit::kCubic;
  throw InvalidInput("unknown curvature fit '" + text + "' (choose quadric or cubic)");
}
Parameterization ParseParameterization(const std::string& text) {
  if (text == "projection") return Parameterization::kProjection;
  if (text == "intrinsic") return Parameterization::kIntrinsic;
  throw InvalidInput("unknown parameterization '" + text + "' (choose projection or intrinsic)");
}

std::vector<int64_t> CurvatureNeighbourhoods::RingHistogram() const {
  int most = max_rings;
  for (const uint8_t r : rings) most = std::max<int>(most, r);
  std::vector<int64_t> histogram(most + 1, 0);
  for (const uint8_t r : rings) ++histogram[r];
  return histogram;
}

size_t CurvatureNeighbourhoods::MemoryBytes() const {
  return offsets.size() * sizeof(int64_t) + patch_vertices.size() * sizeof(int) + rings.size() +
         forced.size() + outer_ring_start.size() * sizeof(int);
}

CurvatureNeighbourhoods BuildCurvatureNeighbourhoods(const Mesh& topology,
                                                     const VertexAdjacency& adjacency,
                                                     const PositionsD& positions,
                                                     double mm_per_unit,
                                                     const CurvatureOptions& options) {
  options.Check();
  if (!(mm_per_unit > 0) || !std::isfinite(mm_per_unit)) {
    throw InvalidInput("mm_per_unit must be positive, got " + std::to_string(mm_per_unit));
  }
  const int n = static_cast<int>(topology.n_vertices());
  if (positions.rows() != n) {
    throw InvalidInput("curvature: positions have " + std::to_string(positions.rows()) +
                       " rows for " + std::to_string(n) + " vertices");
  }
  const double limit = options.patch_mm / mm_per_unit;
  const int min_vertices = MinPatchVertices(options.fit);
  // A patch may grow past max_rings only to become determined; this caps that growth.
  const int hard_ring_cap = std::max(3 * options.max_rings, options.max_rings + 4);

  // Each vertex's patch is built independently into per-vertex lists, then packed.
  std::vector<std::vector<int>> patches(n);
  CurvatureNeighbourhoods result;
  result.rings.assign(n, 0);
  result.forced.assign(n, 0);
  result.outer_ring_start.assign(n, 1);
  result.patch_units = limit;
  result.max_rings = options.max_rings;

  // Long work shows progress (only big meshes: small ones finish before a bar is useful).
  std::unique_ptr<Progress> progress;
  if (n >= kProgressVertices) progress = std::make_unique<Progress>("curvature patches", n);
  tbb::enumerable_thread_specific<BuildWorkspace> workspaces([n] { return BuildWorkspace(n); });
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 256), [&](const tbb::blocked_range<int>& r) {
    if (progress) progress->Advance(static_cast<int64_t>(r.size()));
    BuildWorkspace& ws = workspaces.local();
    for (int v = r.begin(); v < r.end(); ++v) {
      CollectRings(adjacency, v, options.max_rings, ws);
      const int available = static_cast<int>(ws.ring_starts.size()) - 2;  // complete rings
      // Upper bounds on the edge-path distance along BFS-tree paths: cheap, and exact enough
      // to accept every ring whose bounds are all within the limit.
      ws.bound.assign(ws.vertices.size(), std::numeric_limits<double>::infinity());
      ws.bound[0] = 0.0;
      int rings = std::min(1, available);
      bool bounds_ok = true;
      for (int ring = 1; ring <= available; ++ring) {
        for (int i = ws.ring_starts[ring]; i < ws.ring_starts[ring + 1]; ++i) {
          const int vi = ws.vertices[i];
          double best = std::numeric_limits<double>::infinity();
          for (const int* it = adjacency.begin(vi); it != adjacency.end(vi); ++it) {
            const int j = ws.local_index[*it];
            if (j >= 0 && j < ws.ring_starts[ring]) {
              best = std::min(best, ws.bound[j] + (positions.row(vi) - positions.row(*it)).norm());
            }
          }
          ws.bound[i] = best;
          if (best > limit) bounds_ok = false;
        }
        if (!bounds_ok) break;
        rings = ring;
      }
      // Rings beyond the bound test: decide exactly with Dijkstra inside the candidate N-ring.
      for (int ring = rings + 1; ring <= available && !bounds_ok; ++ring) {
        const int count = ws.ring_starts[ring + 1];
        // A path is never shorter than the straight line: a ring with a vertex farther than the
        // limit in a straight line fails without a search (most rejections on face meshes).
        bool euclidean_ok = true;
        const Eigen::RowVector3d centre = positions.row(v);
        for (int i = ws.ring_starts[ring]; i < count && euclidean_ok; ++i) {
          euclidean_ok = (positions.row(ws.vertices[i]) - centre).squaredNorm() <= limit * limit;
        }
        if (!euclidean_ok) break;
        PatchDijkstra(adjacency, positions, count, ws);
        bool all_within = true;
        for (int i = 0; i < count && all_within; ++i) all_within = ws.exact[i] <= limit;
        if (!all_within) break;
        rings = ring;
      }
      rings = std::max(rings, std::min(1, available));
      // Too few vertices for the fit: add rings regardless of the distance rule.
      bool forced = false;
      while (rings < available && ws.ring_starts[rings + 1] < min_vertices) {
        ++rings;
        forced = true;
      }
      if (rings == available && ws.ring_starts[rings + 1] < min_vertices &&
          available == options.max_rings) {
        CollectRings(adjacency, v, hard_ring_cap, ws);
        const int more = static_cast<int>(ws.ring_starts.size()) - 2;
        while (rings < more && ws.ring_starts[rings + 1] < min_vertices) {
          ++rings;
          forced = true;
        }
      }
      const int count = ws.ring_starts[rings + 1];
      patches[v].assign(ws.vertices.begin(), ws.vertices.begin() + count);
      result.rings[v] = static_cast<uint8_t>(rings);
      result.forced[v] = forced ? 1 : 0;
      result.outer_ring_start[v] = ws.ring_starts[rings];
    }
  });

  result.offsets.resize(n + 1, 0);
  for (int v = 0; v < n; ++v) result.offsets[v + 1] = result.offsets[v] + patches[v].size();
  result.patch_vertices.resize(result.offsets[n]);
  tbb::parallel_for(0, n, [&](int v) {
    std::copy(patches[v].begin(), patches[v].end(),
              result.patch_vertices.begin() + result.offsets[v]);
  });
  return result;
}

namespace {

// Vertex -> incident triangles, for the intrinsic parameterization's weights.
struct VertexFaces {
  std::vector<int> offsets, faces;
};

VertexFaces BuildVertexFaces(const Triangles& triangles, int n) {
  VertexFaces vf;
  vf.offsets.assign(n + 1, 0);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) ++vf.offsets[triangles(f, k) + 1];
  }
  for (int v = 0; v < n; ++v) vf.offsets[v + 1] += vf.offsets[v];
  vf.faces.resize(vf.offsets[n]);
  std::vector<int> fill(vf.offsets.begin(), vf.offsets.end() - 1);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) vf.faces[fill[triangles(f, k)]++] = static_cast<int>(f);
  }
  return vf;
}

// A local orthonormal frame: rows t1, t2, n.
Eigen::Matrix3d FrameFromNormal(const Eigen::Vector3d& normal) {
  Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t1 = n.cross(helper).normalized();
  const Eigen::Vector3d t2 = n.cross(t1);
  Eigen::Matrix3d frame;
  frame.row(0) = t1;
  frame.row(1) = t2;
  frame.row(2) = n;
  return frame;
}

// Polynomial basis in scaled parameters (a, b): 1, a, b, a^2, ab, b^2 [, a^3, a^2 b, a b^2, b^3].
inline void Basis(double a, double b, int num, double* phi) {
  phi[0] = 1.0;
  phi[1] = a;
  phi[2] = b;
  phi[3] = a * a;
  phi[4] = a * b;
  phi[5] = b * b;
  if (num == 10) {
    phi[6] = a * a * a;
    phi[7] = a * a * b;
    phi[8] = a * b * b;
    phi[9] = b * b * b;
  }
}

struct FitWorkspace {
  std::vector<Eigen::Vector3d> local;  // patch points in the local frame
  std::vector<Eigen::Vector2d> uv;     // parameters
  std::vector<double> weight;
  Eigen::MatrixXd system;
  Eigen::MatrixXd rhs;
  std::vector<int> local_index;
  explicit FitWorkspace(int n) : local_index(n, -1) {}
};

struct Derivatives {
  // First and second derivatives of the surface X(u, v) at the centre, in the local frame.
  Eigen::Vector3d xu, xv, xuu, xuv, xvv;
};

// Weighted least squares of the patch points' local coordinates (dimensions first_dim..2)
// against the polynomial basis (N terms) of the parameters; returns the coefficients (N x 3,
// unused columns zero) in unscaled parameters around the centre parameter `center_uv`.
// Fixed sizes keep the per-vertex work free of heap allocation.
template <int N, int D>
bool FitPolynomialsN(const FitWorkspace& ws, int count, const Eigen::Vector2d& center_uv,
                     double weight_sigma, Eigen::Matrix<double, 10, 3>* out) {
  // Scale parameters to about [-1, 1] for conditioning.
  double radius2 = 0.0;
  for (int i = 0; i < count; ++i) radius2 = std::max(radius2, (ws.uv[i] - center_uv).squaredNorm());
  if (!(radius2 > 0)) return false;
  const double inv_radius = 1.0 / std::sqrt(radius2);
  const double inv_two_s2 = weight_sigma > 0 ? 1.0 / (2.0 * weight_sigma * weight_sigma) : 0.0;
  // Upper triangle of the normal equations, accumulated in plain arrays (unrolled by the
  // compiler for the fixed N); D value columns: z only for a height field, x y z otherwise.
  double ata[N][N] = {};
  double atb[N][D] = {};
  double phi[10];
  for (int i = 0; i < count; ++i) {
    const double a = (ws.uv[i].x() - center_uv.x()) * inv_radius;
    const double b = (ws.uv[i].y() - center_uv.y()) * inv_radius;
    const double w = inv_two_s2 > 0 ? std::exp(-(a * a + b * b) * inv_two_s2) : 1.0;
    Basis(a, b, N, phi);
    const Eigen::Vector3d& value = ws.local[i];
    for (int r = 0; r < N; ++r) {
      const double wr = w * phi[r];
      for (int c = r; c < N; ++c) ata[r][c] += wr * phi[c];
      for (int d = 0; d < D; ++d) atb[r][d] += wr * value[3 - D + d];
    }
  }
  Eigen::Matrix<double, N, N> full;
  Eigen::Matrix<double, N, D> rhs;
  for (int r = 0; r < N; ++r) {
    for (int c = r; c < N; ++c) full(r, c) = full(c, r) = ata[r][c];
    for (int d = 0; d < D; ++d) rhs(r, d) = atb[r][d];
  }
  Eigen::LDLT<Eigen::Matrix<double, N, N>> ldlt(full);
  Eigen::Matrix<double, N, D> solution;
  // Well posed when every pivot is positive and not negligible against the largest (cheaper
  // than LDLT::rcond, which needs several extra solves and took a third of the fit's time).
  const auto pivots = ldlt.vectorD();
  if (ldlt.info() == Eigen::Success && pivots.minCoeff() > 1e-12 * pivots.maxCoeff()) {
    solution = ldlt.solve(rhs);
  } else {
    // Nearly singular (points almost on a line): a small ridge keeps the answer finite.
    full.diagonal().array() += 1e-8 * full.trace() / N + 1e-12;
    solution = full.ldlt().solve(rhs);
  }
  if (!solution.allFinite()) return false;
  // Undo the parameter scaling: the coefficient of a^i b^j scales by inv_radius^(i+j).
  static const int degree[10] = {0, 1, 1, 2, 2, 2, 3, 3, 3, 3};
  out->setZero();
  for (int r = 0; r < N; ++r) {
    double scale = 1.0;
    for (int k = 0; k < degree[r]; ++k) scale *= inv_radius;
    for (int d = 0; d < D; ++d) (*out)(r, 3 - D + d) = scale * solution(r, d);
  }
  return true;
}

bool FitPolynomials(const FitWorkspace& ws, int count, const Eigen::Vector2d& center_uv, int num,
                    int first_dim, double weight_sigma, Eigen::Matrix<double, 10, 3>* out) {
  if (first_dim == 2) {
    return num == 10 ? FitPolynomialsN<10, 1>(ws, count, center_uv, weight_sigma, out)
                     : FitPolynomialsN<6, 1>(ws, count, center_uv, weight_sigma, out);
  }
  return num == 10 ? FitPolynomialsN<10, 3>(ws, count, center_uv, weight_sigma, out)
                   : FitPolynomialsN<6, 3>(ws, count, center_uv, weight_sigma, out);
}

struct CurvatureAtVertex {
  double k1 = 0, k2 = 0, H = 0, K = 0;
  Eigen::Vector3d dir1 = Eigen::Vector3d::UnitX(), dir2 = Eigen::Vector3d::UnitY();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // local frame
};

// Curvature of a parametric surface from its derivatives (local frame whose z is the outward
// reference normal). facecap's sign: k = -eig(I^-1 II) with the outward normal, so convex > 0.
CurvatureAtVertex FromDerivatives(const Derivatives& d) {
  CurvatureAtVertex c;
  Eigen::Vector3d normal = d.xu.cross(d.xv);
  const double length = normal.norm();
  if (!(length > 0)) return c;
  normal /= length;
  if (normal.z() < 0) normal = -normal;
  const double E = d.xu.dot(d.xu), F = d.xu.dot(d.xv), G = d.xv.dot(d.xv);
  const double L = d.xuu.dot(normal), M = d.xuv.dot(normal), N = d.xvv.dot(normal);
  const double det_i = E * G - F * F;
  if (!(det_i > 0)) return c;
  c.K = (L * N - M * M) / det_i;
  c.H = -(E * N - 2 * F * M + G * L) / (2 * det_i);
  const double disc = std::sqrt(std::max(0.0, c.H * c.H - c.K));
  c.k1 = c.H + disc;
  c.k2 = c.H - disc;
  c.normal = normal;
  // Principal direction of k1: (II + k1 I) x = 0 (eigenvalue -k1 of I^-1 II).
  const Eigen::Vector2d row_a(-(M + c.k1 * F), L + c.k1 * E);
  const Eigen::Vector2d row_b(N + c.k1 * G, -(M + c.k1 * F));
  Eigen::Vector2d x = row_a.squaredNorm() > row_b.squaredNorm() ? row_a : row_b;
  Eigen::Vector3d dir1 = x.x() * d.xu + x.y() * d.xv;
  if (dir1.squaredNorm() < 1e-300) dir1 = d.xu;  // umbilic: any direction
  dir1 = (dir1 - dir1.dot(normal) * normal).normalized();
  c.dir1 = dir1;
  c.dir2 = normal.cross(dir1);
  return c;
}

// Derivatives at the centre from fitted coefficients (rows: basis terms; columns: x, y, z or z).
Derivatives DerivativesFromCoefficients(const Eigen::Matrix<double, 10, 3>& coefficients,
                                        bool height_field) {
  Derivatives d;
  auto column = [&](int term) -> Eigen::Vector3d {
    if (height_field) return Eigen::Vector3d(0, 0, coefficients(term, 2));
    return coefficients.row(term).transpose();
  };
  d.xu = column(1);
  d.xv = column(2);
  d.xuu = 2.0 * column(3);
  d.xuv = column(4);
  d.xvv = 2.0 * column(5);
  if (height_field) {
    d.xu.x() = 1.0;
    d.xv.y() = 1.0;
  }
  return d;
}

// Intrinsic (Desbrun) parameters of the patch: outer ring at its projection, the interior from
// the discrete conformal / authalic equations. Fills ws.uv; returns false when singular.
bool IntrinsicParameters(const Triangles& triangles, const VertexFaces& vf,
                         const PositionsD& positions, const int* patch, int count, int outer_start,
                         double conformal_share, FitWorkspace& ws) {
  for (int i = 0; i < count; ++i) ws.uv[i] = ws.local[i].head<2>();
  const int interior = outer_start;
  if (interior <= 0 || interior >= count) return true;  // nothing to solve
  for (int i = 0; i < count; ++i) ws.local_index[patch[i]] = i;
  ws.system.setZero(interior, interior);
  ws.rhs.setZero(interior, 2);
  const double authalic_share = 1.0 - conformal_share;
  double mean_sq_edge = 0.0;
  int edges = 0;
  for (int i = 0; i < interior && authalic_share > 0; ++i) {
    const int gi = patch[i];
    for (int k = vf.offsets[gi]; k < vf.offsets[gi + 1]; ++k) {
      const int f = vf.faces[k];
      for (int c = 0; c < 3; ++c) {
        if (triangles(f, c) == gi) continue;
        mean_sq_edge += (positions.row(triangles(f, c)) - positions.row(gi)).squaredNorm();
        ++edges;
      }
    }
  }
  if (edges > 0) mean_sq_edge /= edges;
  auto cotangent = [](const Eigen::Vector3d& apex, const Eigen::Vector3d& p,
                      const Eigen::Vector3d& q) {
    const Eigen::Vector3d a = p - apex, b = q - apex;
    const double cross = a.cross(b).norm();
    return cross > 1e-300 ? a.dot(b) / cross : 0.0;
  };
  bool ok = true;
  for (int i = 0; i < interior; ++i) {
    const int gi = patch[i];
    const Eigen::Vector3d xi = positions.row(gi);
    for (int k = vf.offsets[gi]; k < vf.offsets[gi + 1]; ++k) {
      const int f = vf.faces[k];
      int c = 0;
      while (triangles(f, c) != gi) ++c;
      const int gj = triangles(f, (c + 1) % 3), gk = triangles(f, (c + 2) % 3);
      const int j = ws.local_index[gj], kk = ws.local_index[gk];
      if (j < 0 || kk < 0) {
        ok = false;  // an interior vertex's face leaves the patch: cannot happen for N-rings
        continue;
      }
      const Eigen::Vector3d xj = positions.row(gj), xk = positions.row(gk);
      const double cot_j = cotangent(xj, xi, xk);  // angle at j
      const double cot_k = cotangent(xk, xi, xj);  // angle at k
      double w_ij = conformal_share * cot_k;
      double w_ik = conformal_share * cot_j;
      if (authalic_share > 0) {
        w_ij += authalic_share * mean_sq_edge * cot_j / (xi - xj).squaredNorm();
        w_ik += authalic_share * mean_sq_edge * cot_k / (xi - xk).squaredNorm();
      }
      for (const auto& [other, w] : {std::pair<int, double>(j, w_ij), {kk, w_ik}}) {
        ws.system(i, i) += w;
        if (other < interior) {
          ws.system(i, other) -= w;
        } else {
          ws.rhs.row(i) += w * ws.uv[other].transpose();
        }
      }
    }
  }
  for (int i = 0; i < count; ++i) ws.local_index[patch[i]] = -1;
  if (!ok) return false;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(ws.system);
  const Eigen::MatrixXd solution = lu.solve(ws.rhs);
  if (!solution.allFinite()) return false;
  for (int i = 0; i < interior; ++i) ws.uv[i] = solution.row(i).transpose();
  return true;
}

}  // namespace

VertexCurvatures EstimateCurvature(const Triangles& triangles,
                                   const CurvatureNeighbourhoods& neighbourhoods,
                                   const PositionsD& positions, const CurvatureOptions& options) {
  options.Check();
  const int n = neighbourhoods.num_vertices();
  if (positions.rows() != n) {
    throw InvalidInput("curvature: the frame has " + std::to_string(positions.rows()) +
                       " vertices, the neighbourhoods were built for " + std::to_string(n));
  }
  const PositionsD normals = VertexNormals(triangles, positions);
  const bool intrinsic = options.param == Parameterization::kIntrinsic;
  VertexFaces vf;
  if (intrinsic) vf = BuildVertexFaces(triangles, n);
  const int num = NumCoefficients(options.fit);

  VertexCurvatures out;
  out.k1.resize(n);
  out.k2.resize(n);
  out.H.resize(n);
  out.K.resize(n);
  out.dir1.resize(n, 3);
  out.dir2.resize(n, 3);
  out.normal.resize(n, 3);
  std::atomic<int> undetermined{0};

  std::unique_ptr<Progress> progress;
  if (n >= kProgressVertices) progress = std::make_unique<Progress>("curvature fit", n);
  tbb::enumerable_thread_specific<FitWorkspace> workspaces([n, intrinsic] {
    return FitWorkspace(intrinsic ? n : 0);
  });
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 512), [&](const tbb::blocked_range<int>& r) {
    if (progress) progress->Advance(static_cast<int64_t>(r.size()));
    FitWorkspace& ws = workspaces.local();
    Eigen::Matrix<double, 10, 3> coefficients;
    for (int v = r.begin(); v < r.end(); ++v) {
      const int64_t begin = neighbourhoods.offsets[v];
      const int count = static_cast<int>(neighbourhoods.offsets[v + 1] - begin);
      const int* patch = neighbourhoods.patch_vertices.data() + begin;
      CurvatureAtVertex result;
      bool ok = count >= num;
      Eigen::Vector3d reference = normals.row(v).transpose();
      if (ok && !(reference.squaredNorm() > 0)) reference = Eigen::Vector3d::UnitZ();
      Eigen::Matrix3d frame = FrameFromNormal(reference);
      const Eigen::Vector3d origin = positions.row(v).transpose();
      ws.local.resize(count);
      ws.uv.resize(count);
      for (int iteration = 0; ok && iteration <= options.frame_iterations; ++iteration) {
        for (int i = 0; i < count; ++i) {
          ws.local[i] = frame * (positions.row(patch[i]).transpose() - origin);
          ws.uv[i] = ws.local[i].head<2>();
        }
        if (intrinsic) {
          ok = IntrinsicParameters(triangles, vf, positions, patch, count,
                                   neighbourhoods.outer_ring_start[v],
                                   options.intrinsic_conformal_share, ws);
          if (!ok) break;
          // Fit x, y, z as functions of (u, v) around the centre's parameters.
          ok = FitPolynomials(ws, count, ws.uv[0], num, 0, options.weight_sigma, &coefficients);
          if (!ok) break;
          result = FromDerivatives(DerivativesFromCoefficients(coefficients, false));
        } else {
          ok = FitPolynomials(ws, count, Eigen::Vector2d::Zero(), num, 2, options.weight_sigma,
                              &coefficients);
          if (!ok) break;
          result = FromDerivatives(DerivativesFromCoefficients(coefficients, true));
        }
        // World-frame results, then re-aim the frame at the fitted normal.
        const Eigen::Matrix3d to_world = frame.transpose();
        result.dir1 = to_world * result.dir1;
        result.dir2 = to_world * result.dir2;
        result.normal = to_world * result.normal;
        if (iteration < options.frame_iterations) frame = FrameFromNormal(result.normal);
      }
      if (!ok) {
        result = CurvatureAtVertex();
        result.normal = reference.squaredNorm() > 0 ? reference : Eigen::Vector3d::UnitZ();
        ++undetermined;
      }
      out.k1[v] = static_cast<float>(result.k1);
      out.k2[v] = static_cast<float>(result.k2);
      out.H[v] = static_cast<float>(result.H);
      out.K[v] = static_cast<float>(result.K);
      out.dir1.row(v) = result.dir1.cast<float>().transpose();
      out.dir2.row(v) = result.dir2.cast<float>().transpose();
      out.normal.row(v) = result.normal.cast<float>().transpose();
    }
  });
  out.num_undetermined = undetermined.load();
  return out;
}

VertexCurvatures EstimateCurvature(const Mesh& mesh, double mm_per_unit,
                                   const CurvatureOptions& options,
                                   CurvatureNeighbourhoods* neighbourhoods_out) {
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  const PositionsD positions = MeshPositions(mesh);
  CurvatureNeighbourhoods neighbourhoods =
      BuildCurvatureNeighbourhoods(mesh, adjacency, positions, mm_per_unit, options);
  VertexCurvatures curvatures =
      EstimateCurvature(MeshTriangles(mesh), neighbourhoods, positions, options);
  if (neighbourhoods_out != nullptr) *neighbourhoods_out = std::move(neighbourhoods);
  return curvatures;
}

}  // namespace facecap
