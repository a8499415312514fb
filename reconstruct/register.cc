#include "reconstruct/register.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <memory>
#include <sstream>

#include "core/error.h"
#include "core/geometry.h"
#include "core/landmarks_file.h"
#include "core/log.h"
#include "core/mesh_check.h"
#include "core/mesh_io.h"
#include "core/stats.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Fmt(double value, int decimals) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(decimals) << value;
  return out.str();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Options

void NonrigidIcpOptions::Check() const {
  auto bad = [](const std::string& field, const std::string& value, const std::string& why) {
    throw InvalidInput("non-rigid registration option " + field + " = " + value + ": " + why);
  };
  if (stiffness.empty()) bad("stiffness", "[]", "give at least one stiffness");
  for (size_t i = 0; i < stiffness.size(); ++i) {
    if (!(stiffness[i] > 0) || !std::isfinite(stiffness[i])) {
      bad("stiffness[" + std::to_string(i) + "]", FormatNumber(stiffness[i]),
          "must be positive and finite");
    }
    if (i > 0 && !(stiffness[i] < stiffness[i - 1])) {
      bad("stiffness[" + std::to_string(i) + "]", FormatNumber(stiffness[i]),
          "the schedule must decrease strictly (previous " + FormatNumber(stiffness[i - 1]) + ")");
    }
  }
  if (!(gamma > 0) || !std::isfinite(gamma)) bad("gamma", FormatNumber(gamma), "must be positive");
  if (max_iterations_per_stiffness < 1) {
    bad("max_iterations_per_stiffness", std::to_string(max_iterations_per_stiffness),
        "must be at least 1");
  }
  if (!(convergence_mm >= 0) || !std::isfinite(convergence_mm)) {
    bad("convergence_mm", FormatNumber(convergence_mm), "must be finite and >= 0");
  }
  if (!(max_distance_mm > 0)) {  // +inf is allowed: no distance test
    bad("max_distance_mm", FormatNumber(max_distance_mm), "must be positive");
  }
  if (!(max_normal_angle_deg > 0 && max_normal_angle_deg <= 180)) {
    bad("max_normal_angle_deg", FormatNumber(max_normal_angle_deg), "must be in (0, 180]");
  }
  if (!(landmark_weight >= 0) || !std::isfinite(landmark_weight)) {
    bad("landmark_weight", FormatNumber(landmark_weight), "must be finite and >= 0");
  }
  if (anderson_history < 0 || anderson_history > 20) {
    bad("anderson_history", std::to_string(anderson_history), "must be in [0, 20]");
  }
  if (rigid_iterations < 0) {
    bad("rigid_iterations", std::to_string(rigid_iterations), "must be >= 0");
  }
  if (!(mm_per_unit > 0) || !std::isfinite(mm_per_unit)) {
    bad("mm_per_unit", FormatNumber(mm_per_unit), "must be positive and finite");
  }
}

// ---------------------------------------------------------------------------------------------
// Optimal step non-rigid ICP

namespace {

// Correspondences of every template vertex; weight 0 where rejected.
struct Correspondences {
  PositionsD target;       // #V by 3, mesh units
  PositionsD normal;       // #V by 3 unit normals of the target triangles
  Eigen::VectorXd weight;  // #V, the data weight (0 = rejected)
  Eigen::VectorXd distance;
  int kept = 0;
};

class Matcher {
 public:
  Matcher(const SurfaceLocator& locator, const Triangles& template_triangles,
          const Eigen::VectorXd& base_weight, const NonrigidIcpOptions& options)
      : locator_(locator),
        triangles_(template_triangles),
        base_weight_(base_weight),
        max_distance_(options.max_distance_mm / options.mm_per_unit),
        min_cos_(options.max_normal_angle_deg >= 180
                     ? -2.0
                     : std::cos(options.max_normal_angle_deg * kPi / 180.0)),
        reject_boundary_(options.reject_target_boundary) {}

  Correspondences Match(const PositionsD& positions) const {
    const Eigen::Index n = positions.rows();
    const PositionsD normals = VertexNormals(triangles_, positions);
    Correspondences c;
    c.target.resize(n, 3);
    c.normal.resize(n, 3);
    c.weight = Eigen::VectorXd::Zero(n);
    c.distance.resize(n);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 512),
                      [&](const tbb::blocked_range<Eigen::Index>& range) {
                        for (Eigen::Index v = range.begin(); v < range.end(); ++v) {
                          const SurfaceLocator::Hit hit =
                              locator_.Closest(positions.row(v).transpose());
                          c.target.row(v) = hit.point.transpose();
                          c.normal.row(v) = hit.normal.transpose();
                          c.distance[v] = hit.distance;
                          const bool keep = hit.distance <= max_distance_ &&
                                            normals.row(v).dot(hit.normal) >= min_cos_ &&
                                            !(reject_boundary_ && hit.on_boundary);
                          c.weight[v] = keep ? base_weight_[v] : 0.0;
                        }
                      });
    for (Eigen::Index v = 0; v < n; ++v) c.kept += c.weight[v] > 0 ? 1 : 0;
    return c;
  }

 private:
  const SurfaceLocator& locator_;
  const Triangles& triangles_;
  const Eigen::VectorXd& base_weight_;
  double max_distance_;
  double min_cos_;
  bool reject_boundary_;
};

// Throws when too few correspondences survive to constrain the deformation.
void CheckOverlap(const Correspondences& c, const NonrigidIcpOptions& options, const char* stage) {
  const Eigen::Index n = c.weight.size();
  const int needed = std::max<int>(4, int(std::ceil(0.1 * double(n))));
  if (c.kept >= needed) return;
  const double median_mm =
      Median(std::vector<double>(c.distance.data(), c.distance.data() + n)) * options.mm_per_unit;
  throw InvalidInput(std::string(stage) + ": only " + std::to_string(c.kept) + " of " +
                     std::to_string(n) + " template vertices found the target surface within " +
                     FormatNumber(options.max_distance_mm) + " mm (median distance " +
                     Fmt(median_mm, 2) +
                     " mm): the meshes do not overlap, or are in different frames or units, or "
                     "their triangles wind oppositely");
}

// Rigid alignment of the template positions onto the target (applied to `positions`): a fit to
// the landmarks when there are 3 or more, then point-to-plane ICP.
RigidTransform RigidPrealign(PositionsD* positions, const Matcher& matcher,
                             const std::vector<RegistrationLandmark>& landmarks,
                             const NonrigidIcpOptions& options) {
  RigidTransform total;
  auto apply = [&](const RigidTransform& t) {
    for (Eigen::Index v = 0; v < positions->rows(); ++v) {
      positions->row(v) = t.Apply(positions->row(v).transpose()).transpose();
    }
    total.rotation = t.rotation * total.rotation;
    total.translation = t.rotation * total.translation + t.translation;
  };
  if (landmarks.size() >= 3) {
    PositionsD from(landmarks.size(), 3), to(landmarks.size(), 3);
    for (size_t l = 0; l < landmarks.size(); ++l) {
      from.row(Eigen::Index(l)) = positions->row(landmarks[l].vertex);
      to.row(Eigen::Index(l)) = landmarks[l].target_position.transpose();
    }
    apply(FitRigid(from, to));
  }
  // Point-to-plane steps (Chen & Medioni 1992): linearised in the rotation, a 6 x 6 solve each.
  // Point-to-point (Kabsch on closest points) creeps along a face as slowly as the non-rigid
  // steps do: a face turning about its vertical axis slides along itself.
  const double tolerance = options.convergence_mm / options.mm_per_unit;
  for (int it = 0; it < options.rigid_iterations; ++it) {
    const Correspondences c = matcher.Match(*positions);
    CheckOverlap(c, options, "rigid pre-alignment");
    const Eigen::RowVector3d centre = (c.weight.transpose() * *positions) / c.weight.sum();
    Eigen::Matrix<double, 6, 6> normal_matrix = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (Eigen::Index v = 0; v < positions->rows(); ++v) {
      if (!(c.weight[v] > 0)) continue;
      const Eigen::Vector3d p = (positions->row(v) - centre).transpose();
      const Eigen::Vector3d n = c.normal.row(v).transpose();
      Eigen::Matrix<double, 6, 1> j;
      j << p.cross(n), n;
      normal_matrix += c.weight[v] * j * j.transpose();
      rhs -= c.weight[v] * j * n.dot(positions->row(v) - c.target.row(v));
    }
    // A tiny damping keeps the system solvable where the normals leave a direction free (a flat
    // patch sliding in its own plane): that direction then does not move.
    normal_matrix.diagonal().array() += 1e-9 * normal_matrix.trace();
    const Eigen::Matrix<double, 6, 1> step = normal_matrix.ldlt().solve(rhs);
    if (!step.allFinite()) break;
    const Eigen::Vector3d omega = step.head<3>();
    RigidTransform t;
    if (omega.norm() > 0) {
      t.rotation = Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix();
    }
    t.translation = centre.transpose() + step.tail<3>() - t.rotation * centre.transpose();
    PositionsD before = *positions;
    apply(t);
    const double change = std::sqrt((*positions - before).rowwise().squaredNorm().mean());
    if (change < tolerance) break;
  }
  return total;
}

}  // namespace

NonrigidIcpResult RegisterNonrigid(const Mesh& template_mesh, const PositionsD& template_positions,
                                   const Mesh& target, const NonrigidIcpOptions& options,
                                   const std::vector<RegistrationLandmark>& landmarks) {
  options.Check();
  const int n = static_cast<int>(template_mesh.n_vertices());
  if (n < 4 || template_mesh.n_faces() == 0) {
    throw InvalidInput("the template needs at least 4 vertices and one triangle, it has " +
                       std::to_string(n) + " vertices and " +
                       std::to_string(template_mesh.n_faces()) + " triangles");
  }
  PositionsD positions =
      template_positions.rows() == 0 ? MeshPositions(template_mesh) : template_positions;
  if (positions.rows() != n) {
    throw InvalidInput("template positions have " + std::to_string(positions.rows()) +
                       " rows, the template mesh has " + std::to_string(n) + " vertices");
  }
  CheckFinitePositions(positions, "template");
  for (const RegistrationLandmark& l : landmarks) {
    if (l.vertex < 0 || l.vertex >= n) {
      throw InvalidInput("landmark vertex " + std::to_string(l.vertex) +
                         " is outside the template of " + std::to_string(n) + " vertices");
    }
    if (!l.target_position.allFinite()) {
      throw InvalidInput("landmark of template vertex " + std::to_string(l.vertex) +
                         " has a non-finite target position");
    }
  }
  const Triangles triangles = MeshTriangles(template_mesh);
  const SurfaceLocator locator(MeshTriangles(target), MeshPositions(target));

  // Data weights: vertex areas over the total (or 1/#V each), so the data term is a mean.
  Eigen::VectorXd base_weight(n);
  if (options.area_weighted_data) {
    base_weight = VertexAreas(triangles, positions);
    const double total = base_weight.sum();
    if (!(total > 0)) throw InvalidInput("the template has zero area");
    base_weight /= total;
  } else {
    base_weight.setConstant(1.0 / n);
  }
  const Matcher matcher(locator, triangles, base_weight, options);

  NonrigidIcpResult result;
  result.num_vertices = n;
  result.rigid = RigidPrealign(&positions, matcher, landmarks, options);

  // Normalised template coordinates: centred, in RMS radii (see the header).
  const Eigen::RowVector3d centre = positions.colwise().mean();
  const double radius = std::sqrt((positions.rowwise() - centre).rowwise().squaredNorm().mean());
  if (!(radius > 0)) throw InvalidInput("the template's vertices all coincide");
  const PositionsD unit = (positions.rowwise() - centre) / radius;
  auto to_unit = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return (p - centre.transpose()) / radius;
  };

  // Edges and their stiffness weights.
  struct Edge {
    int i, j;
    double weight;
  };
  std::vector<Edge> edges;
  edges.reserve(template_mesh.n_edges());
  for (const auto e : template_mesh.edges()) {
    const auto h0 = template_mesh.halfedge_handle(e, 0);
    const int i = template_mesh.to_vertex_handle(h0).idx();
    const int j = template_mesh.from_vertex_handle(h0).idx();
    double weight = 1.0 / std::sqrt(3.0);
    if (options.edge_weighting == EdgeWeighting::kCotangent) {
      double cot = 0.0;
      for (const auto h : {h0, template_mesh.halfedge_handle(e, 1)}) {
        if (template_mesh.is_boundary(h)) continue;
        const int k = template_mesh.to_vertex_handle(template_mesh.next_halfedge_handle(h)).idx();
        const Eigen::Vector3d a = unit.row(i) - unit.row(k), b = unit.row(j) - unit.row(k);
        const double sine = a.cross(b).norm();
        if (sine > 0) cot += a.dot(b) / sine;
      }
      weight = std::clamp(0.5 * cot, 0.05, 2.0);
    }
    edges.push_back({i, j, weight});
  }

  // The normal equations: 4 #V unknowns (X_i as 4 rows: the linear part's rows, then the
  // translation, acting on [v 1]), one column per coordinate. Off-diagonal blocks are diagonal
  // (stiffness couples only like entries); diagonal blocks are dense (data).
  const int unknowns = 4 * n;
  const Eigen::Vector4d g2(1.0, 1.0, 1.0, options.gamma * options.gamma);
  // A tiny pull towards the current transforms keeps the system definite where no vertex of a
  // connected component has a correspondence; far below every other term.
  const double damping = 1e-9;
  auto homogeneous = [&](int v) {
    return Eigen::Vector4d(unit(v, 0), unit(v, 1), unit(v, 2), 1.0);
  };
  auto deformed = [&](const Eigen::MatrixXd& transforms) {
    PositionsD p(n, 3);
    for (int v = 0; v < n; ++v) {
      p.row(v) =
          (transforms.block<4, 3>(4 * v, 0).transpose() * homogeneous(v)).transpose() * radius +
          centre;
    }
    return p;
  };
  auto assemble = [&](const Eigen::VectorXd& weight, double a2, double landmark_weight) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(size_t(10) * n + size_t(4) * edges.size());
    std::vector<Eigen::Matrix4d> blocks(static_cast<size_t>(n));
    for (int v = 0; v < n; ++v) {
      const Eigen::Vector4d h = homogeneous(v);
      blocks[size_t(v)] = weight[v] * h * h.transpose();
      blocks[size_t(v)].diagonal().array() += damping;
    }
    for (const RegistrationLandmark& l : landmarks) {
      const Eigen::Vector4d h = homogeneous(l.vertex);
      blocks[size_t(l.vertex)] += landmark_weight * h * h.transpose();
    }
    for (const Edge& e : edges) {
      const double w = a2 * e.weight;
      for (int k = 0; k < 4; ++k) {
        blocks[size_t(e.i)](k, k) += w * g2[k];
        blocks[size_t(e.j)](k, k) += w * g2[k];
        triplets.emplace_back(4 * std::max(e.i, e.j) + k, 4 * std::min(e.i, e.j) + k, -w * g2[k]);
      }
    }
    for (int v = 0; v < n; ++v) {
      for (int r = 0; r < 4; ++r) {
        for (int col = 0; col <= r; ++col) {
          triplets.emplace_back(4 * v + r, 4 * v + col, blocks[size_t(v)](r, col));
        }
      }
    }
    Eigen::SparseMatrix<double> lhs(unknowns, unknowns);
    lhs.setFromTriplets(triplets.begin(), triplets.end());
    return lhs;
  };
  // Data targets (unit coordinates) under the weights the matrix was built with: a vertex whose
  // correspondence has since been rejected is held where it is rather than pulled anywhere.
  auto data_targets = [&](const Correspondences& c, const Eigen::VectorXd& weight,
                          const PositionsD& current) {
    PositionsD targets(n, 3);
    for (int v = 0; v < n; ++v) {
      const bool pull = weight[v] > 0 && c.weight[v] > 0;
      targets.row(v) = to_unit((pull ? c.target : current).row(v).transpose()).transpose();
    }
    return targets;
  };
  auto right_side = [&](const PositionsD& targets, const Eigen::VectorXd& weight,
                        const Eigen::MatrixXd& transforms, double landmark_weight) {
    Eigen::MatrixXd rhs(unknowns, 3);
    for (int v = 0; v < n; ++v) {
      rhs.block<4, 3>(4 * v, 0) =
          weight[v] * homogeneous(v) * targets.row(v) + damping * transforms.block<4, 3>(4 * v, 0);
    }
    for (const RegistrationLandmark& l : landmarks) {
      rhs.block<4, 3>(4 * l.vertex, 0) +=
          landmark_weight * homogeneous(l.vertex) * to_unit(l.target_position).transpose();
    }
    return rhs;
  };
  // The cost the iterations decrease (unit coordinates), for Anderson acceleration's safeguard.
  auto energy = [&](const Eigen::MatrixXd& transforms, const PositionsD& current,
                    const Correspondences& c, const Eigen::VectorXd& weight, double a2,
                    double landmark_weight) {
    double e = 0.0;
    for (int v = 0; v < n; ++v) {
      if (weight[v] > 0 && c.weight[v] > 0) {
        e += weight[v] * ((c.target.row(v) - current.row(v)) / radius).squaredNorm();
      }
    }
    for (const Edge& edge : edges) {
      const Eigen::Matrix<double, 4, 3> d =
          transforms.block<4, 3>(4 * edge.i, 0) - transforms.block<4, 3>(4 * edge.j, 0);
      e += a2 * edge.weight * (g2.asDiagonal() * d.cwiseAbs2()).sum();
    }
    for (const RegistrationLandmark& l : landmarks) {
      e += landmark_weight *
           ((current.row(l.vertex).transpose() - l.target_position) / radius).squaredNorm();
    }
    return e;
  };

  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(unknowns, 3);
  for (int v = 0; v < n; ++v) x.block<3, 3>(4 * v, 0).setIdentity();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver;
  bool analysed = false;
  const double alpha0 = options.stiffness.front();
  const double tolerance = options.convergence_mm / options.mm_per_unit;
  const int history = options.anderson_history;
  Correspondences c = matcher.Match(positions);
  double match_seconds = 0, factor_seconds = 0, solve_seconds = 0;
  int factorisations = 0, rejected_accelerations = 0;
  for (const double alpha : options.stiffness) {
    const double a2 = alpha * alpha;
    const double landmark_weight =
        landmarks.empty()
            ? 0.0
            : options.landmark_weight * (options.fade_landmarks ? alpha / alpha0 : 1.0);
    Eigen::VectorXd weight;
    auto factorise = [&]() {
      CheckOverlap(c, options, "non-rigid registration");
      weight = c.weight;
      Stopwatch watch;
      const Eigen::SparseMatrix<double> lhs = assemble(weight, a2, landmark_weight);
      if (!analysed) {
        solver.analyzePattern(lhs);
        analysed = true;
      }
      solver.factorize(lhs);
      if (solver.info() != Eigen::Success) {
        throw InvalidInput("non-rigid registration: the system is singular at stiffness " +
                           FormatNumber(alpha) + " (a degenerate template?)");
      }
      factor_seconds += watch.Seconds();
      ++factorisations;
    };
    factorise();
    // Anderson acceleration (Walker & Ni 2011) of the fixed-point map x -> solve(match(x)), with
    // the energy safeguard of Peng et al. 2018: an accelerated step that does not lower the cost
    // is replaced by the plain one. Point-to-point ICP slides tangentially by a fraction of the
    // remaining way per iteration; acceleration recovers the slow, smooth sliding modes.
    std::vector<Eigen::MatrixXd> g_history, f_history;
    double current_energy = energy(x, positions, c, weight, a2, landmark_weight);
    for (int it = 0; it < options.max_iterations_per_stiffness; ++it) {
      Stopwatch solve_watch;
      const Eigen::MatrixXd g =
          solver.solve(right_side(data_targets(c, weight, positions), weight, x, landmark_weight));
      solve_seconds += solve_watch.Seconds();
      ++result.iterations;
      Eigen::MatrixXd next = g;
      bool accelerated = false;
      if (history > 0) {
        g_history.push_back(g);
        f_history.push_back(g - x);
        if (int(g_history.size()) > history + 1) {
          g_history.erase(g_history.begin());
          f_history.erase(f_history.begin());
        }
        const int m = int(g_history.size()) - 1;
        if (m > 0) {
          Eigen::MatrixXd normal(m, m);
          Eigen::VectorXd rhs(m);
          std::vector<Eigen::MatrixXd> df(static_cast<size_t>(m));
          for (int j = 0; j < m; ++j)
            df[size_t(j)] = f_history[size_t(j + 1)] - f_history[size_t(j)];
          for (int j = 0; j < m; ++j) {
            for (int k = 0; k <= j; ++k) {
              normal(j, k) = normal(k, j) = (df[size_t(j)].array() * df[size_t(k)].array()).sum();
            }
            rhs[j] = (df[size_t(j)].array() * f_history.back().array()).sum();
          }
          normal.diagonal().array() += 1e-10 * (normal.diagonal().maxCoeff() + 1e-300);
          const Eigen::VectorXd theta = normal.ldlt().solve(rhs);
          if (theta.allFinite()) {
            for (int j = 0; j < m; ++j) {
              next -= theta[j] * (g_history[size_t(j + 1)] - g_history[size_t(j)]);
            }
            accelerated = true;
          }
        }
      }
      PositionsD next_positions = deformed(next);
      Stopwatch match_watch;
      Correspondences next_c = matcher.Match(next_positions);
      double next_energy = energy(next, next_positions, next_c, weight, a2, landmark_weight);
      if (accelerated && !(next_energy <= current_energy)) {
        ++rejected_accelerations;
        next = g;
        next_positions = deformed(next);
        next_c = matcher.Match(next_positions);
        next_energy = energy(next, next_positions, next_c, weight, a2, landmark_weight);
        g_history.assign(1, g);
        f_history.assign(1, g - x);
      }
      match_seconds += match_watch.Seconds();
      const double change = std::sqrt((next_positions - positions).rowwise().squaredNorm().mean());
      x = std::move(next);
      positions = std::move(next_positions);
      c = std::move(next_c);
      current_energy = next_energy;
      LogVerbose("  stiffness " + FormatNumber(alpha) + ", iteration " + std::to_string(it) +
                 ": moved " + Fmt(change * options.mm_per_unit, 4) + " mm RMS, kept " +
                 std::to_string(c.kept) + ", energy " + FormatNumber(current_energy));
      if (change < tolerance) break;
      // Rebuild the matrix when the kept correspondences have changed noticeably.
      int changed = 0;
      for (int v = 0; v < n; ++v) changed += (weight[v] > 0) != (c.weight[v] > 0) ? 1 : 0;
      if (changed > std::max(1, n / 200)) {
        factorise();
        current_energy = energy(x, positions, c, weight, a2, landmark_weight);
        g_history.clear();
        f_history.clear();
      }
    }
  }
  LogVerbose("  " + std::to_string(result.iterations) + " iterations, " +
             std::to_string(factorisations) + " factorisations, " +
             std::to_string(rejected_accelerations) +
             " accelerations rejected; seconds: " + "correspondences " + Fmt(match_seconds, 2) +
             ", factorisation " + Fmt(factor_seconds, 2) + ", solves " + Fmt(solve_seconds, 2));

  // Final figures at the final positions.
  c = matcher.Match(positions);  // final figures
  result.kept = c.kept;
  double sum = 0.0, max = 0.0;
  for (int v = 0; v < n; ++v) {
    if (!(c.weight[v] > 0)) continue;
    sum += c.distance[v] * c.distance[v];
    max = std::max(max, c.distance[v]);
  }
  result.rms_distance_mm = c.kept > 0 ? std::sqrt(sum / c.kept) * options.mm_per_unit : 0.0;
  result.max_distance_mm = max * options.mm_per_unit;
  result.positions = std::move(positions);
  return result;
}

// ---------------------------------------------------------------------------------------------
// Sequences

std::string SequenceRegistration::ToText() const {
  std::ostringstream out;
  out << "registered " << frames.size() << " frames onto one topology of "
      << sequence.num_vertices() << " vertices\n";
  out << "  frame  target V  RMS mm   max mm   kept %  solves  seconds  source\n";
  for (const FrameRegistration& f : frames) {
    out << "  " << std::setw(5) << f.frame << "  " << std::setw(8) << f.target_vertices << "  "
        << std::setw(7) << Fmt(f.rms_distance_mm, 4) << "  " << std::setw(7)
        << Fmt(f.max_distance_mm, 4) << "  " << std::setw(6) << Fmt(f.kept_percent, 1) << "  "
        << std::setw(6) << f.iterations << "  " << std::setw(7) << Fmt(f.seconds, 2) << "  "
        << f.source << "\n";
  }
  return out.str();
}

void SequenceRegistrationOptions::Check() const {
  icp.Check();
  if (!(frames_per_second > 0) || !std::isfinite(frames_per_second)) {
    throw InvalidInput("sequence registration option frames_per_second = " +
                       FormatNumber(frames_per_second) + ": must be positive and finite");
  }
}

SequenceRegistration RegisterSequence(const FrameSource& frames,
                                      const SequenceRegistrationOptions& options) {
  options.Check();
  if (frames.num_frames < 1 || !frames.mesh) {
    throw InvalidInput("sequence registration needs at least one frame");
  }
  auto name = [&](int f) { return frames.name ? frames.name(f) : "frame " + std::to_string(f); };
  SequenceRegistration result;
  Progress progress("registering frames", frames.num_frames);
  Stopwatch first_watch;
  Mesh template_mesh = frames.mesh(0);
  if (template_mesh.n_vertices() < 4 || template_mesh.n_faces() == 0) {
    throw InvalidInput(name(0) +
                       ": the template (frame 0) needs at least 4 vertices and a "
                       "triangle");
  }
  result.sequence = MeshSequence(template_mesh);
  result.sequence.set_sample_rate(options.frames_per_second);
  FrameRegistration first;
  first.frame = 0;
  first.source = name(0);
  first.target_vertices = int(template_mesh.n_vertices());
  first.target_triangles = int(template_mesh.n_faces());
  first.seconds = first_watch.Seconds();
  result.frames.push_back(first);
  progress.Advance();

  PositionsD previous = MeshPositions(template_mesh);
  for (int f = 1; f < frames.num_frames; ++f) {
    Stopwatch watch;
    const Mesh target = frames.mesh(f);
    const std::vector<RegistrationLandmark> landmarks =
        frames.landmarks ? frames.landmarks(f) : std::vector<RegistrationLandmark>{};
    NonrigidIcpResult r;
    try {
      r = RegisterNonrigid(template_mesh, previous, target, options.icp, landmarks);
    } catch (const InvalidInput& e) {
      throw InvalidInput(name(f) + " (frame " + std::to_string(f) + "): " + e.what());
    }
    result.sequence.AddFrame(r.positions.cast<float>());
    FrameRegistration figures;
    figures.frame = f;
    figures.source = name(f);
    figures.target_vertices = int(target.n_vertices());
    figures.target_triangles = int(target.n_faces());
    figures.rms_distance_mm = r.rms_distance_mm;
    figures.max_distance_mm = r.max_distance_mm;
    figures.kept_percent = r.kept_percent();
    figures.iterations = r.iterations;
    figures.seconds = watch.Seconds();
    result.frames.push_back(figures);
    LogVerbose(name(f) + ": RMS " + Fmt(r.rms_distance_mm, 4) + " mm, kept " +
               Fmt(r.kept_percent(), 1) + " %, " + std::to_string(r.iterations) + " solves");
    previous = std::move(r.positions);
    progress.Advance();
  }
  progress.Finish();
  return result;
}

SequenceRegistration RegisterMeshFiles(const std::vector<std::string>& files,
                                       const SequenceRegistrationOptions& options,
                                       const std::vector<std::string>& landmark_files) {
  if (files.empty()) throw InvalidInput("no mesh files to register");
  if (!landmark_files.empty() && landmark_files.size() != files.size()) {
    throw InvalidInput(std::to_string(landmark_files.size()) + " landmark files for " +
                       std::to_string(files.size()) +
                       " meshes: give one landmarks.json per mesh, in the same order");
  }
  // The mesh of the frame being registered, for landmarks given as vertex ids of that mesh.
  auto current = std::make_shared<Mesh>();
  auto template_landmarks = std::make_shared<LandmarkSet>();
  FrameSource source;
  source.num_frames = int(files.size());
  source.name = [&files](int f) { return files[size_t(f)]; };
  source.mesh = [&files, &landmark_files, current, template_landmarks](int f) {
    *current = ReadMesh(files[size_t(f)]);
    if (f == 0 && !landmark_files.empty()) {
      *template_landmarks = ReadLandmarks(landmark_files[0]);
      ResolveLandmarks(template_landmarks.get(), *current, landmark_files[0]);
    }
    return *current;
  };
  if (!landmark_files.empty()) {
    source.landmarks = [&landmark_files, current, template_landmarks](int f) {
      const std::string& path = landmark_files[size_t(f)];
      const LandmarkSet set = ReadLandmarks(path);
      std::vector<RegistrationLandmark> landmarks;
      for (const Landmark& l : set.landmarks) {
        const Landmark* on_template = template_landmarks->Find(l.name);
        if (on_template == nullptr) continue;
        RegistrationLandmark r;
        r.vertex = on_template->vertex;
        if (l.position) {
          r.target_position = *l.position;
        } else {
          if (l.vertex < 0 || l.vertex >= int(current->n_vertices())) {
            throw InvalidInput(path + ": landmark " + l.name + " names vertex " +
                               std::to_string(l.vertex) + ", the frame's mesh has " +
                               std::to_string(current->n_vertices()) + " vertices");
          }
          r.target_position = current->point(current->vertex_handle(unsigned(l.vertex)));
        }
        landmarks.push_back(r);
      }
      return landmarks;
    };
  }
  return RegisterSequence(source, options);
}

}  // namespace facecap
