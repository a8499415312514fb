#include "interpolate/rbf.h"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "core/error.h"
#include "core/geometry.h"

namespace facecap {

std::string RbfKernelName(RbfKernel kernel) {
  switch (kernel) {
    case RbfKernel::kBiharmonic:
      return "biharmonic";
    case RbfKernel::kWendlandEuclidean:
      return "wendland-euclidean";
    case RbfKernel::kWendlandGeodesic:
      return "wendland-geodesic";
  }
  return "?";
}

RbfKernel ParseRbfKernel(const std::string& name) {
  for (const RbfKernel k :
       {RbfKernel::kBiharmonic, RbfKernel::kWendlandEuclidean, RbfKernel::kWendlandGeodesic}) {
    if (RbfKernelName(k) == name) return k;
  }
  throw InvalidInput("rbf: unknown kernel '" + name +
                     "' (choose biharmonic, wendland-euclidean, wendland-geodesic)");
}

const OptionTable<RbfOptions>& RbfOptions::Describe() {
  using O = RbfOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Choice("kernel", &O::kernel,
                  {{"biharmonic", RbfKernel::kBiharmonic},
                   {"wendland-euclidean", RbfKernel::kWendlandEuclidean},
                   {"wendland-geodesic", RbfKernel::kWendlandGeodesic}},
                  "kernel of the training-free interpolant")
          .Add("support", &O::support, Above(0, 100),
               "Wendland kernels: support radius in mean feature-point spacings")
          .Add("regularization", &O::regularization, Between(0, 1),
               "Wendland kernels: added to the kernel matrix's diagonal");
  return table;
}

void RbfOptions::Check() const { Describe().CheckRanges(*this, "rbf"); }

namespace {

using SparseD = Eigen::SparseMatrix<double>;

double Wendland(double r) {
  if (r >= 1) return 0;
  const double a = 1 - r;
  return a * a * a * a * (4 * r + 1);
}

bool HasEdge(const VertexAdjacency& graph, int a, int b) {
  return std::find(graph.begin(a), graph.end(a), b) != graph.end(a);
}

// Per vertex, the points (indices into `points`) within Euclidean `radius`, with their distance:
// a uniform grid of cell `radius` over the points, 27 cells per vertex.
std::vector<std::vector<std::pair<int, double>>> EuclideanNeighbours(const PositionsD& positions,
                                                                     const PositionsD& points,
                                                                     double radius) {
  auto cell = [&](const Eigen::RowVector3d& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p[0] / radius)),
                           static_cast<int>(std::floor(p[1] / radius)),
                           static_cast<int>(std::floor(p[2] / radius)));
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c[0]) * 73856093) ^ (static_cast<int64_t>(c[1]) * 19349663) ^
           (static_cast<int64_t>(c[2]) * 83492791);
  };
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (Eigen::Index j = 0; j < points.rows(); ++j) {
    grid[key(cell(points.row(j)))].push_back(static_cast<int>(j));
  }
  std::vector<std::vector<std::pair<int, double>>> out(positions.rows());
  tbb::parallel_for(Eigen::Index(0), positions.rows(), [&](Eigen::Index v) {
    const Eigen::Vector3i c = cell(positions.row(v));
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = grid.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == grid.end()) continue;
          for (const int j : it->second) {
            const double d = (positions.row(v) - points.row(j)).norm();
            if (d < radius) out[v].emplace_back(j, d);
          }
        }
      }
    }
    // Hash collisions may list a point twice.
    std::sort(out[v].begin(), out[v].end());
    out[v].erase(std::unique(out[v].begin(), out[v].end()), out[v].end());
  });
  return out;
}

// The cotangent Laplacian L = D - W of `positions` (positive semidefinite convention), on the
// triangles' edges that `graph` holds.
SparseD CotangentLaplacian(const Triangles& triangles, const PositionsD& positions,
                           const VertexAdjacency& graph) {
  const int n = static_cast<int>(positions.rows());
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(triangles.rows() * 6);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const int i = triangles(f, (c + 1) % 3), j = triangles(f, (c + 2) % 3), k = triangles(f, c);
      const Eigen::Vector3d a = positions.row(i) - positions.row(k);
      const Eigen::Vector3d b = positions.row(j) - positions.row(k);
      const double sine = a.cross(b).norm();
      if (!(sine > 0)) continue;  // a degenerate triangle adds nothing
      const double half_cot = 0.5 * a.dot(b) / sine;
      entries.emplace_back(i, j, half_cot);
      entries.emplace_back(j, i, half_cot);
    }
  }
  SparseD w(n, n);
  w.setFromTriplets(entries.begin(), entries.end());
  entries.clear();
  Eigen::VectorXd degree = Eigen::VectorXd::Zero(n);
  for (int col = 0; col < n; ++col) {
    for (SparseD::InnerIterator it(w, col); it; ++it) {
      if (!HasEdge(graph, static_cast<int>(it.row()), col)) continue;
      entries.emplace_back(static_cast<int>(it.row()), col, -it.value());
      degree[col] += it.value();
    }
  }
  for (int v = 0; v < n; ++v) entries.emplace_back(v, v, degree[v]);
  SparseD laplacian(n, n);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  return laplacian;
}

}  // namespace

struct RbfInterpolator::Impl {
  RbfKernel kernel = RbfKernel::kBiharmonic;
  int n = 0;
  Mesh topology;
  std::vector<int> feature_vertices;
  PositionsD rest_features;
  PositionsD neutral;
  Eigen::RowVector3d centre;
  double scale = 1;

  // Wendland: per vertex (feature, phi) of the features within the support; the saddle system.
  std::vector<std::vector<std::pair<int, double>>> kernel_rows;
  Eigen::SparseLU<SparseD> saddle;

  // Biharmonic: the affine least squares (4 by N: beta = fit * d), the free vertices' index
  // (-1 for feature points and vertices fixed to the affine part), -A_fc and A_ff's factor.
  Eigen::MatrixXd affine_fit;
  std::vector<int> free_of_vertex;
  SparseD minus_a_fc;
  Eigen::SimplicialLDLT<SparseD> bending;

  Eigen::RowVector4d Basis(const Eigen::RowVector3d& p) const {
    const Eigen::RowVector3d x = (p - centre) / scale;
    return Eigen::RowVector4d(1.0, x[0], x[1], x[2]);
  }
};

RbfInterpolator::RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                                 const std::vector<int>& feature_vertices,
                                 const RbfOptions& options)
    : impl_(new Impl) {
  try {
    Build(topology, neutral, feature_vertices, options, BuildAdjacency(topology));
  } catch (...) {
    delete impl_;
    throw;
  }
}

RbfInterpolator::RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                                 const std::vector<int>& feature_vertices,
                                 const RbfOptions& options, const VertexAdjacency& graph)
    : impl_(new Impl) {
  try {
    Build(topology, neutral, feature_vertices, options, graph);
  } catch (...) {
    delete impl_;
    throw;
  }
}

void RbfInterpolator::Build(const Mesh& topology, const PositionsD& neutral,
                            const std::vector<int>& feature_vertices, const RbfOptions& options,
                            const VertexAdjacency& graph) {
  options.Check();
  const int num_vertices = static_cast<int>(topology.n_vertices());
  if (neutral.rows() != num_vertices) {
    throw InvalidInput("rbf: " + std::to_string(neutral.rows()) + " neutral positions for " +
                       std::to_string(num_vertices) + " vertices");
  }
  if (graph.num_vertices() != num_vertices) {
    throw InvalidInput("rbf: the graph has " + std::to_string(graph.num_vertices()) +
                       " vertices, the topology " + std::to_string(num_vertices));
  }
  const int n = static_cast<int>(feature_vertices.size());
  if (n < 4) throw InvalidInput("rbf: at least 4 feature points are needed");
  std::vector<uint8_t> seen(num_vertices, 0);
  for (int i = 0; i < n; ++i) {
    const int v = feature_vertices[i];
    if (v < 0 || v >= num_vertices) {
      throw InvalidInput("rbf: feature point " + std::to_string(i) + " is vertex " +
                         std::to_string(v) + ", outside the topology (" +
                         std::to_string(num_vertices) + " vertices)");
    }
    if (seen[v]) throw InvalidInput("rbf: vertex " + std::to_string(v) + " is given twice");
    seen[v] = 1;
  }
  Impl& m = *impl_;
  m.kernel = options.kernel;
  m.n = n;
  m.topology = topology;
  m.feature_vertices = feature_vertices;
  m.neutral = neutral;
  m.rest_features.resize(n, 3);
  for (int i = 0; i < n; ++i) m.rest_features.row(i) = neutral.row(feature_vertices[i]);
  const Triangles triangles = MeshTriangles(topology);
  const double area = SurfaceArea(triangles, neutral);
  const double spacing = std::sqrt(area / n);
  m.centre = m.rest_features.colwise().mean();
  m.scale = spacing > 0 ? spacing : 1.0;
  Eigen::MatrixXd p(n, 4);
  for (int i = 0; i < n; ++i) p.row(i) = m.Basis(m.rest_features.row(i));
  const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> affine(p);

  if (m.kernel == RbfKernel::kBiharmonic) {
    support_radius_ = 0;
    // Vertices that reach no feature point along the graph keep the affine part only.
    std::vector<uint8_t> reached(num_vertices, 0);
    std::vector<int> stack(feature_vertices.begin(), feature_vertices.end());
    for (const int v : stack) reached[v] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (const int* u = graph.begin(v); u != graph.end(v); ++u) {
        if (!reached[*u]) reached[*u] = 1, stack.push_back(*u);
      }
    }
    m.free_of_vertex.assign(num_vertices, -1);
    std::vector<int> constrained_of_vertex(num_vertices, -1);
    int free = 0;
    for (int v = 0; v < num_vertices; ++v) {
      if (reached[v] && !seen[v]) m.free_of_vertex[v] = free++;
    }
    for (int i = 0; i < n; ++i) constrained_of_vertex[feature_vertices[i]] = i;
    // Minimum-norm least squares: coplanar points (a flat patch) leave the normal part zero.
    m.affine_fit = affine.pseudoInverse();
    if (free > 0) {
      const SparseD laplacian = CotangentLaplacian(triangles, neutral, graph);
      Eigen::VectorXd inverse_mass = VertexAreas(triangles, neutral);
      for (Eigen::Index v = 0; v < inverse_mass.size(); ++v) {
        inverse_mass[v] = inverse_mass[v] > 0 ? 1.0 / inverse_mass[v] : 0.0;
      }
      const SparseD bilaplacian =
          SparseD(laplacian.transpose()) * (inverse_mass.asDiagonal() * laplacian);
      std::vector<Eigen::Triplet<double>> ff, fc;
      for (int col = 0; col < num_vertices; ++col) {
        const int fcol = m.free_of_vertex[col], ccol = constrained_of_vertex[col];
        if (fcol < 0 && ccol < 0) continue;
        for (SparseD::InnerIterator it(bilaplacian, col); it; ++it) {
          const int frow = m.free_of_vertex[it.row()];
          if (frow < 0) continue;
          if (fcol >= 0) {
            ff.emplace_back(frow, fcol, it.value());
          } else {
            fc.emplace_back(frow, ccol, -it.value());
          }
        }
      }
      SparseD a_ff(free, free);
      a_ff.setFromTriplets(ff.begin(), ff.end());
      m.minus_a_fc.resize(free, n);
      m.minus_a_fc.setFromTriplets(fc.begin(), fc.end());
      m.bending.compute(a_ff);
      bool positive = m.bending.info() == Eigen::Success;
      if (positive) positive = (m.bending.vectorD().array() > 0).all();
      if (!positive) {
        throw TopologyError(
            "rbf: the bending energy is singular on this mesh (degenerate "
            "triangles?)");
      }
    }
    return;
  }

  if (affine.rank() < 4) {
    throw TopologyError("rbf: the " + std::to_string(n) +
                        " feature points are coplanar: the Wendland kernels' affine part is "
                        "undetermined (the biharmonic interpolant takes them)");
  }
  support_radius_ = options.support * spacing;
  m.kernel_rows.resize(num_vertices);
  if (m.kernel == RbfKernel::kWendlandGeodesic) {
    const NearbySources nearby =
        FindNearbySources(graph, neutral, feature_vertices, n, support_radius_);
    for (int v = 0; v < num_vertices; ++v) {
      for (const auto& [j, d] : nearby.of_vertex[v]) {
        const double phi = Wendland(d / support_radius_);
        if (phi > 0) m.kernel_rows[v].emplace_back(j, phi);
      }
    }
  } else {
    const auto nearby = EuclideanNeighbours(neutral, m.rest_features, support_radius_);
    for (int v = 0; v < num_vertices; ++v) {
      for (const auto& [j, d] : nearby[v]) {
        const double phi = Wendland(d / support_radius_);
        if (phi > 0) m.kernel_rows[v].emplace_back(j, phi);
      }
    }
  }
  // [Phi + reg I, P; P^T, 0], P = [1, (x - c) / s].
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < n; ++i) {
    for (const auto& [j, phi] : m.kernel_rows[feature_vertices[i]]) {
      entries.emplace_back(i, j, phi + (i == j ? options.regularization : 0.0));
    }
    for (int c = 0; c < 4; ++c) {
      entries.emplace_back(i, n + c, p(i, c));
      entries.emplace_back(n + c, i, p(i, c));
    }
  }
  SparseD system(n + 4, n + 4);
  system.setFromTriplets(entries.begin(), entries.end());
  m.saddle.compute(system);
  if (m.saddle.info() != Eigen::Success) {
    throw TopologyError("rbf: the interpolation system is singular (are the " + std::to_string(n) +
                        " feature points coplanar or repeated?)");
  }
}

RbfInterpolator::~RbfInterpolator() { delete impl_; }

namespace {

// One frame's head pose and the displacements of its points in the head frame.
struct FramePose {
  RigidTransform back;           // head frame -> world
  Eigen::MatrixXd displacement;  // #points by 3
};

}  // namespace

PositionsD RbfInterpolator::ReconstructFrame(const PositionsD& features) const {
  return ReconstructFrames({features})[0];
}

std::vector<PositionsD> RbfInterpolator::ReconstructFrames(
    const std::vector<PositionsD>& frames) const {
  const Impl& m = *impl_;
  const int count = static_cast<int>(frames.size());
  for (const auto& features : frames) {
    if (features.rows() != m.n || !features.allFinite()) {
      throw InvalidInput("rbf: a frame of feature points needs " + std::to_string(m.n) +
                         " finite points (got " + std::to_string(features.rows()) + ")");
    }
  }
  std::vector<FramePose> poses(count);
  tbb::parallel_for(0, count, [&](int f) {
    const PositionsD& features = frames[f];
    // Robust head pose: uniform, then down-weighting what deforms.
    const RigidTransform pose = FitRigidRobust(features, m.rest_features);
    poses[f].back = pose.Inverse();
    poses[f].displacement.resize(m.n, 3);
    for (int i = 0; i < m.n; ++i) {
      poses[f].displacement.row(i) =
          pose.Apply(features.row(i).transpose()).transpose() - m.rest_features.row(i);
    }
  });
  std::vector<PositionsD> out(count);
  auto finish = [&](int f) {
    for (Eigen::Index v = 0; v < out[f].rows(); ++v) {
      out[f].row(v) = poses[f].back.Apply(out[f].row(v).transpose()).transpose();
    }
  };
  if (m.kernel != RbfKernel::kBiharmonic) {
    tbb::parallel_for(0, count, [&](int f) {
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m.n + 4, 3);
      rhs.topRows(m.n) = poses[f].displacement;
      const Eigen::MatrixXd coefficients = m.saddle.solve(rhs);
      out[f].resize(m.neutral.rows(), 3);
      for (Eigen::Index v = 0; v < m.neutral.rows(); ++v) {
        Eigen::RowVector3d d = m.Basis(m.neutral.row(v)) * coefficients.bottomRows(4);
        for (const auto& [j, phi] : m.kernel_rows[v]) d += phi * coefficients.row(j);
        out[f].row(v) = m.neutral.row(v) + d;
      }
      finish(f);
    });
    return out;
  }
  // Biharmonic: blocks of frames share one pass over the factor (a column-by-column solve
  // streams the whole factor once per right-hand side, 3 per frame).
  const int block = 8;
  const int free = static_cast<int>(m.minus_a_fc.rows());
  tbb::parallel_for(0, (count + block - 1) / block, [&](int b) {
    const int f0 = b * block, f1 = std::min(count, f0 + block);
    std::vector<Eigen::Matrix<double, 4, 3>> beta(f1 - f0);
    using RowMajorX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    RowMajorX x(free, 3 * (f1 - f0));
    for (int f = f0; f < f1; ++f) {
      beta[f - f0] = m.affine_fit * poses[f].displacement;
      Eigen::MatrixXd residual = poses[f].displacement;
      for (int i = 0; i < m.n; ++i)
        residual.row(i) -= m.Basis(m.rest_features.row(i)) * beta[f - f0];
      if (free > 0) x.middleCols(3 * (f - f0), 3) = m.minus_a_fc * residual;
    }
    if (free > 0) {
      // x = P^T L^-T D^-1 L^-1 P x, L unit lower (column-major, strictly lower entries stored).
      x = m.bending.permutationP() * x;
      const SparseD& l = m.bending.matrixL().nestedExpression();
      const Eigen::VectorXd& diagonal = m.bending.vectorD();
      for (int j = 0; j < free; ++j) {
        for (SparseD::InnerIterator it(l, j); it; ++it) {
          if (it.row() > j) x.row(it.row()) -= it.value() * x.row(j);
        }
      }
      for (int j = 0; j < free; ++j) x.row(j) /= diagonal[j];
      for (int j = free - 1; j >= 0; --j) {
        for (SparseD::InnerIterator it(l, j); it; ++it) {
          if (it.row() > j) x.row(j) -= it.value() * x.row(it.row());
        }
      }
      x = m.bending.permutationPinv() * x;
    }
    for (int f = f0; f < f1; ++f) {
      out[f].resize(m.neutral.rows(), 3);
      for (Eigen::Index v = 0; v < m.neutral.rows(); ++v) {
        Eigen::RowVector3d d = m.Basis(m.neutral.row(v)) * beta[f - f0];
        const int k = m.free_of_vertex[v];
        if (k >= 0) d += x.block<1, 3>(k, 3 * (f - f0));
        out[f].row(v) = m.neutral.row(v) + d;
      }
      for (int i = 0; i < m.n; ++i) {
        const int v = m.feature_vertices[i];
        out[f].row(v) = m.neutral.row(v) + poses[f].displacement.row(i);
      }
      finish(f);
    }
  });
  return out;
}

MeshSequence RbfInterpolator::Reconstruct(const FeatureTrajectories& trajectories) const {
  if (trajectories.vertices != impl_->feature_vertices) {
    throw InvalidInput("rbf: the trajectories' feature points are not the interpolator's");
  }
  MeshSequence out(impl_->topology);
  out.Clear();
  out.set_sample_rate(trajectories.sample_rate);
  for (const auto& p : ReconstructFrames(trajectories.frames)) out.AddFrame(p.cast<float>());
  return out;
}

std::vector<PositionsD> FeatureRows(const std::vector<PositionsD>& frames,
                                    const std::vector<int>& vertices) {
  std::vector<PositionsD> out(frames.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    out[f].resize(vertices.size(), 3);
    for (size_t i = 0; i < vertices.size(); ++i) out[f].row(i) = frames[f].row(vertices[i]);
  }
  return out;
}

}  // namespace facecap
