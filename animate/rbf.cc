#include "animate/rbf.h"

#include <tbb/parallel_for.h>

#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/geometry.h"

namespace facecap {

void RbfOptions::Check() const {
  if (!(support > 0) || !std::isfinite(support)) {
    throw InvalidInput("rbf: support must be positive (got " + FormatNumber(support) + ")");
  }
  if (!(regularization >= 0) || !std::isfinite(regularization)) {
    throw InvalidInput("rbf: regularization must be >= 0 (got " + FormatNumber(regularization) +
                       ")");
  }
}

namespace {

double Wendland(double r) {
  if (r >= 1) return 0;
  const double a = 1 - r;
  return a * a * a * a * (4 * r + 1);
}

}  // namespace

struct RbfInterpolator::Impl {
  int n = 0;
  Mesh topology;
  std::vector<int> feature_vertices;
  PositionsD rest_features;
  PositionsD neutral;
  Eigen::RowVector3d centre;
  double scale = 1;
  // Per vertex: (feature, phi) of the features within the support.
  std::vector<std::vector<std::pair<int, double>>> kernel;
  Eigen::SparseLU<Eigen::SparseMatrix<double>> solver;
};

RbfInterpolator::RbfInterpolator(const Mesh& topology, const PositionsD& neutral,
                                 const std::vector<int>& feature_vertices,
                                 const RbfOptions& options)
    : impl_(new Impl) {
  try {
    options.Check();
    const int num_vertices = static_cast<int>(topology.n_vertices());
    if (neutral.rows() != num_vertices) {
      throw InvalidInput("rbf: " + std::to_string(neutral.rows()) + " neutral positions for " +
                         std::to_string(num_vertices) + " vertices");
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
    m.n = n;
    m.topology = topology;
    m.feature_vertices = feature_vertices;
    m.neutral = neutral;
    m.rest_features.resize(n, 3);
    for (int i = 0; i < n; ++i) m.rest_features.row(i) = neutral.row(feature_vertices[i]);
    const double area = SurfaceArea(MeshTriangles(topology), neutral);
    support_radius_ = options.support * std::sqrt(area / n);
    m.centre = m.rest_features.colwise().mean();
    m.scale = support_radius_;

    const VertexAdjacency adjacency = BuildAdjacency(topology);
    const NearbySources nearby =
        FindNearbySources(adjacency, neutral, feature_vertices, n, support_radius_);
    m.kernel.resize(num_vertices);
    for (int v = 0; v < num_vertices; ++v) {
      for (const auto& [j, d] : nearby.of_vertex[v]) {
        const double phi = Wendland(d / support_radius_);
        if (phi > 0) m.kernel[v].emplace_back(j, phi);
      }
    }
    // [Phi + reg I, P; P^T, 0], P = [1, (x - c) / s].
    std::vector<Eigen::Triplet<double>> entries;
    for (int i = 0; i < n; ++i) {
      for (const auto& [j, phi] : m.kernel[feature_vertices[i]]) {
        entries.emplace_back(i, j, phi + (i == j ? options.regularization : 0.0));
      }
      const Eigen::RowVector3d x = (m.rest_features.row(i) - m.centre) / m.scale;
      const double p[4] = {1.0, x[0], x[1], x[2]};
      for (int c = 0; c < 4; ++c) {
        entries.emplace_back(i, n + c, p[c]);
        entries.emplace_back(n + c, i, p[c]);
      }
    }
    Eigen::SparseMatrix<double> system(n + 4, n + 4);
    system.setFromTriplets(entries.begin(), entries.end());
    m.solver.compute(system);
    if (m.solver.info() != Eigen::Success) {
      throw TopologyError("rbf: the interpolation system is singular (are the " +
                          std::to_string(n) + " feature points coplanar or repeated?)");
    }
  } catch (...) {
    delete impl_;
    throw;
  }
}

RbfInterpolator::~RbfInterpolator() { delete impl_; }

PositionsD RbfInterpolator::ReconstructFrame(const PositionsD& features) const {
  const Impl& m = *impl_;
  if (features.rows() != m.n || !features.allFinite()) {
    throw InvalidInput("rbf: a frame of feature points needs " + std::to_string(m.n) +
                       " finite points (got " + std::to_string(features.rows()) + ")");
  }
  // Robust head pose: uniform, then down-weighting what deforms.
  RigidTransform pose = FitRigid(features, m.rest_features);
  std::vector<double> r(m.n);
  for (int i = 0; i < m.n; ++i) {
    r[i] = (pose.Apply(features.row(i).transpose()) - m.rest_features.row(i).transpose()).norm();
  }
  std::vector<double> sorted = r;
  std::nth_element(sorted.begin(), sorted.begin() + m.n / 2, sorted.end());
  if (sorted[m.n / 2] > 0) {
    Eigen::VectorXd w(m.n);
    for (int i = 0; i < m.n; ++i) w[i] = 1.0 / (1.0 + std::pow(r[i] / sorted[m.n / 2], 2));
    pose = FitRigid(features, m.rest_features, w);
  }
  const RigidTransform back = pose.Inverse();
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(m.n + 4, 3);
  for (int i = 0; i < m.n; ++i) {
    rhs.row(i) = pose.Apply(features.row(i).transpose()).transpose() - m.rest_features.row(i);
  }
  const Eigen::MatrixXd coefficients = m.solver.solve(rhs);
  PositionsD out(m.neutral.rows(), 3);
  for (Eigen::Index v = 0; v < m.neutral.rows(); ++v) {
    const Eigen::RowVector3d x = (m.neutral.row(v) - m.centre) / m.scale;
    Eigen::RowVector3d d = coefficients.row(m.n) + x[0] * coefficients.row(m.n + 1) +
                           x[1] * coefficients.row(m.n + 2) + x[2] * coefficients.row(m.n + 3);
    for (const auto& [j, phi] : m.kernel[v]) d += phi * coefficients.row(j);
    out.row(v) = back.Apply((m.neutral.row(v) + d).transpose()).transpose();
  }
  return out;
}

MeshSequence RbfInterpolator::Reconstruct(const FeatureTrajectories& trajectories) const {
  if (trajectories.vertices != impl_->feature_vertices) {
    throw InvalidInput("rbf: the trajectories' feature points are not the interpolator's");
  }
  const int frames = trajectories.num_frames();
  std::vector<PositionsF> positions(frames);
  tbb::parallel_for(0, frames, [&](int f) {
    positions[f] = ReconstructFrame(trajectories.frames[f]).cast<float>();
  });
  MeshSequence out(impl_->topology);
  out.Clear();
  out.set_sample_rate(trajectories.sample_rate);
  for (auto& p : positions) out.AddFrame(p);
  return out;
}

}  // namespace facecap
