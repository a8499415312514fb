#include "interpolate/influence.h"

#include <tbb/parallel_for.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <queue>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

const OptionTable<AnimateOptions>& AnimateOptions::Describe() {
  using O = AnimateOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("k", &O::k, Between(1, 64),
               "feature points each vertex depends on (its k geodesically nearest; needs 3k + 1 "
               "tracked frames)")
          .Add("regularization", &O::regularization, Between(0, 1e6),
               "relative ridge term of the weights (0 = plain least squares)")
          .Add("stable_fraction", &O::stable_fraction, Above(0, 1),
               "share of the feature points (the least moving) that carry the head pose");
  return table;
}

void AnimateOptions::Check() const { Describe().CheckRanges(*this, "animate"); }

namespace {

void CheckFeatureVertices(const std::vector<int>& vertices, int num_vertices) {
  if (vertices.empty()) throw InvalidInput("animate: no feature points");
  std::vector<uint8_t> seen(num_vertices, 0);
  for (size_t i = 0; i < vertices.size(); ++i) {
    const int v = vertices[i];
    if (v < 0 || v >= num_vertices) {
      throw InvalidInput("animate: feature point " + std::to_string(i) + " is vertex " +
                         std::to_string(v) + ", outside the topology (" +
                         std::to_string(num_vertices) + " vertices)");
    }
    if (seen[v]) {
      throw InvalidInput("animate: vertex " + std::to_string(v) +
                         " is given twice as a feature point");
    }
    seen[v] = 1;
  }
}

PositionsD Rows(const PositionsD& positions, const std::vector<int>& rows) {
  PositionsD out(rows.size(), 3);
  for (size_t i = 0; i < rows.size(); ++i) out.row(i) = positions.row(rows[i]);
  return out;
}

PositionsD Transformed(const RigidTransform& t, const PositionsD& p) {
  PositionsD out(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) out.row(i) = t.Apply(p.row(i).transpose());
  return out;
}

// Per feature point, RMS over frames of its distance from frame 0 after the poses.
std::vector<double> MotionRms(const std::vector<PositionsD>& frames,
                              const std::vector<RigidTransform>& poses) {
  const Eigen::Index n = frames[0].rows();
  std::vector<double> sum(n, 0.0);
  for (size_t f = 0; f < frames.size(); ++f) {
    for (Eigen::Index i = 0; i < n; ++i) {
      sum[i] += (poses[f].Apply(frames[f].row(i).transpose()) - frames[0].row(i).transpose())
                    .squaredNorm();
    }
  }
  for (double& s : sum) s = std::sqrt(s / frames.size());
  return sum;
}

// Weight 1 on the `fraction` of points with the smallest motion (at least 3), 0 elsewhere.
Eigen::VectorXd StableWeights(const std::vector<double>& motion, double fraction) {
  const int n = static_cast<int>(motion.size());
  const int count = std::min(n, std::max(3, static_cast<int>(std::lround(fraction * n))));
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return motion[a] < motion[b]; });
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < count; ++i) w[order[i]] = 1.0;
  return w;
}

}  // namespace

FeatureTrajectories SampleTrajectories(const MeshSequence& sequence,
                                       const std::vector<int>& vertices) {
  CheckFeatureVertices(vertices, sequence.num_vertices());
  FeatureTrajectories t;
  t.vertices = vertices;
  t.sample_rate = sequence.sample_rate();
  t.frames.reserve(sequence.num_frames());
  for (int f = 0; f < sequence.num_frames(); ++f) {
    const auto frame = sequence.Frame(f);
    PositionsD p(vertices.size(), 3);
    for (size_t i = 0; i < vertices.size(); ++i) p.row(i) = frame.row(vertices[i]).cast<double>();
    t.frames.push_back(std::move(p));
  }
  return t;
}

NearbySources FindNearbySources(const VertexAdjacency& adjacency, const PositionsD& positions,
                                const std::vector<int>& sources, int k, double max_distance) {
  const int n = adjacency.num_vertices();
  NearbySources result;
  result.of_vertex.resize(n);
  struct Entry {
    double distance;
    int vertex;
    int source;
    bool operator>(const Entry& o) const {
      return distance != o.distance ? distance > o.distance : source > o.source;
    }
  };
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
  for (size_t s = 0; s < sources.size(); ++s) heap.push({0.0, sources[s], static_cast<int>(s)});
  auto settled = [&](int v, int s) {
    for (const auto& e : result.of_vertex[v]) {
      if (e.first == s) return true;
    }
    return false;
  };
  while (!heap.empty()) {
    const Entry e = heap.top();
    heap.pop();
    auto& list = result.of_vertex[e.vertex];
    if (static_cast<int>(list.size()) >= k || settled(e.vertex, e.source)) continue;
    list.emplace_back(e.source, e.distance);
    for (const int* u = adjacency.begin(e.vertex); u != adjacency.end(e.vertex); ++u) {
      const auto& lu = result.of_vertex[*u];
      if (static_cast<int>(lu.size()) >= k || settled(*u, e.source)) continue;
      const double d = e.distance + (positions.row(*u) - positions.row(e.vertex)).norm();
      if (d <= max_distance) heap.push({d, *u, e.source});
    }
  }
  return result;
}

RigidTransform FeaturePose(const PositionsD& points, const PositionsD& rest,
                           const Eigen::VectorXd& weights) {
  return FitRigid(points, rest, weights);
}

int64_t InfluenceWeights::StoredBytes() const {
  const int64_t n = num_points(), v = num_vertices;
  return 8 + 3 * 4 + n * 4 + n * 4 + n * 12 + v * 12 + v * k * 4 + v * k * 9 * 4;
}

InfluenceWeights TrainInfluenceWeights(const MeshSequence& training,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options) {
  std::vector<PositionsD> frames(training.num_frames());
  for (int f = 0; f < training.num_frames(); ++f) frames[f] = training.Frame(f).cast<double>();
  return TrainInfluenceWeights(training.topology(), frames, feature_vertices, options);
}

InfluenceWeights TrainInfluenceWeights(const Mesh& topology,
                                       const std::vector<PositionsD>& training,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options) {
  return TrainInfluenceWeights(topology, training, feature_vertices, options,
                               BuildAdjacency(topology));
}

InfluenceWeights TrainInfluenceWeights(const Mesh& topology,
                                       const std::vector<PositionsD>& training,
                                       const std::vector<int>& feature_vertices,
                                       const AnimateOptions& options,
                                       const VertexAdjacency& adjacency) {
  options.Check();
  if (adjacency.num_vertices() != static_cast<int>(topology.n_vertices())) {
    throw InvalidInput("animate: the graph has " + std::to_string(adjacency.num_vertices()) +
                       " vertices, the topology " + std::to_string(topology.n_vertices()));
  }
  const int num_vertices = static_cast<int>(topology.n_vertices());
  CheckFeatureVertices(feature_vertices, num_vertices);
  const int n = static_cast<int>(feature_vertices.size());
  const int k = std::min(options.k, n);
  const int frames = static_cast<int>(training.size());
  for (int f = 0; f < frames; ++f) {
    if (training[f].rows() != num_vertices || !training[f].allFinite()) {
      throw InvalidInput("animate: training frame " + std::to_string(f) + " needs " +
                         std::to_string(num_vertices) + " finite positions");
    }
  }
  if (frames < 3 * k + 1) {
    throw InvalidInput("animate: k = " + std::to_string(k) + " needs at least " +
                       std::to_string(3 * k + 1) +
                       " training frames (3k + 1 unknowns per coordinate), the training sequence "
                       "has " +
                       std::to_string(frames));
  }
  if (n < 3) throw InvalidInput("animate: at least 3 feature points are needed for the head pose");

  FeatureTrajectories trajectories;
  trajectories.vertices = feature_vertices;
  for (int f = 0; f < frames; ++f)
    trajectories.frames.push_back(Rows(training[f], feature_vertices));
  // Head pose: a robust fit of all feature points first, then the stable ones, twice.
  const PositionsD& rest = trajectories.frames[0];
  std::vector<RigidTransform> poses(frames);
  for (int f = 0; f < frames; ++f) poses[f] = FitRigidRobust(trajectories.frames[f], rest);
  Eigen::VectorXd stable;
  for (int pass = 0; pass < 2; ++pass) {
    stable = StableWeights(MotionRms(trajectories.frames, poses), options.stable_fraction);
    for (int f = 0; f < frames; ++f) poses[f] = FitRigid(trajectories.frames[f], rest, stable);
  }

  InfluenceWeights w;
  w.num_vertices = num_vertices;
  w.k = k;
  w.feature_vertices = feature_vertices;
  w.stable_weight.assign(stable.data(), stable.data() + n);
  w.rest_features = rest;
  w.rest_vertices.resize(num_vertices, 3);
  w.neighbours.resize(static_cast<size_t>(num_vertices) * k);
  w.maps.resize(static_cast<size_t>(num_vertices) * k * 9);

  // Head-frame positions of every frame (float, as sequences store them).
  std::vector<PositionsD> head(frames);
  std::vector<PositionsD> head_features(frames);
  tbb::parallel_for(0, frames, [&](int f) {
    head[f] = Transformed(poses[f], training[f]);
    head_features[f] = Transformed(poses[f], trajectories.frames[f]);
  });

  const NearbySources nearby = FindNearbySources(adjacency, training[0], feature_vertices, k);
  for (int v = 0; v < num_vertices; ++v) {
    if (static_cast<int>(nearby.of_vertex[v].size()) < k) {
      throw TopologyError("animate: vertex " + std::to_string(v) + " reaches only " +
                          std::to_string(nearby.of_vertex[v].size()) + " of the " +
                          std::to_string(k) +
                          " feature points it needs along edges (a separate component?)");
    }
  }

  tbb::parallel_for(tbb::blocked_range<int>(0, num_vertices, 256), [&](const auto& range) {
    Eigen::MatrixXd X(frames, 3 * k);
    Eigen::MatrixXd Y(frames, 3);
    for (int v = range.begin(); v < range.end(); ++v) {
      const auto& list = nearby.of_vertex[v];
      for (int j = 0; j < k; ++j) w.neighbours[static_cast<size_t>(v) * k + j] = list[j].first;
      for (int f = 0; f < frames; ++f) {
        for (int j = 0; j < k; ++j) X.block<1, 3>(f, 3 * j) = head_features[f].row(list[j].first);
        Y.row(f) = head[f].row(v);
      }
      const Eigen::RowVectorXd x_mean = X.colwise().mean();
      const Eigen::RowVector3d y_mean = Y.colwise().mean();
      X.rowwise() -= x_mean;
      Y.rowwise() -= y_mean;
      Eigen::MatrixXd A;
      const double lambda = options.regularization * X.squaredNorm() / (3 * k);
      if (lambda > 0) {
        Eigen::MatrixXd normal = X.transpose() * X;
        normal.diagonal().array() += lambda;
        A = normal.ldlt().solve(X.transpose() * Y);
      } else {
        A = X.completeOrthogonalDecomposition().solve(Y);
      }
      // The fitted neutral: the model evaluated at the training frame 0 features.
      Eigen::RowVectorXd x0(3 * k);
      for (int j = 0; j < k; ++j) x0.segment<3>(3 * j) = head_features[0].row(list[j].first);
      w.rest_vertices.row(v) = y_mean + (x0 - x_mean) * A;
      double* out = w.maps.data() + static_cast<size_t>(v) * k * 9;
      for (int r = 0; r < 3 * k; ++r) {
        for (int c = 0; c < 3; ++c) out[r * 3 + c] = A(r, c);
      }
    }
  });
  // rest_features are the head-frame frame-0 positions (poses[0] is the identity up to rounding).
  w.rest_features = head_features[0];
  return w;
}

PositionsD ReconstructFrame(const InfluenceWeights& weights, const PositionsD& features) {
  const int n = weights.num_points(), k = weights.k;
  if (features.rows() != n || !features.allFinite()) {
    throw InvalidInput("animate: a frame of feature points needs " + std::to_string(n) +
                       " finite points (got " + std::to_string(features.rows()) + ")");
  }
  Eigen::VectorXd stable(n);
  for (int i = 0; i < n; ++i) stable[i] = weights.stable_weight[i];
  const RigidTransform pose = FitRigid(features, weights.rest_features, stable);
  const RigidTransform back = pose.Inverse();
  const PositionsD delta = Transformed(pose, features) - weights.rest_features;
  PositionsD p(weights.num_vertices, 3);
  Eigen::VectorXd x(3 * k);
  for (int v = 0; v < weights.num_vertices; ++v) {
    const int32_t* nb = weights.neighbours.data() + static_cast<size_t>(v) * k;
    for (int j = 0; j < k; ++j) x.segment<3>(3 * j) = delta.row(nb[j]).transpose();
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> A(
        weights.maps.data() + static_cast<size_t>(v) * k * 9, 3 * k, 3);
    const Eigen::Vector3d y = weights.rest_vertices.row(v).transpose() + A.transpose() * x;
    p.row(v) = back.Apply(y).transpose();
  }
  return p;
}

MeshSequence ReconstructFromFeatures(const InfluenceWeights& weights, const Mesh& topology,
                                     const FeatureTrajectories& trajectories) {
  if (static_cast<int>(topology.n_vertices()) != weights.num_vertices) {
    throw InvalidInput("animate: the topology has " + std::to_string(topology.n_vertices()) +
                       " vertices, the weights " + std::to_string(weights.num_vertices));
  }
  if (trajectories.vertices != weights.feature_vertices) {
    throw InvalidInput("animate: the trajectories' feature points (" +
                       std::to_string(trajectories.num_points()) +
                       ") are not the weights' feature points (" +
                       std::to_string(weights.num_points()) + ") in the same order");
  }
  const int frames = trajectories.num_frames();
  std::vector<PositionsF> positions(frames);
  tbb::parallel_for(0, frames, [&](int f) {
    positions[f] = ReconstructFrame(weights, trajectories.frames[f]).cast<float>();
  });
  MeshSequence out(topology);
  out.Clear();
  out.set_sample_rate(trajectories.sample_rate);
  for (auto& p : positions) out.AddFrame(p);
  return out;
}

namespace {

constexpr char kMagic[8] = {'F', 'C', 'A', 'P', 'W', 'T', 'S', '1'};

template <typename T>
void Put(std::ostream& out, const T* data, size_t count) {
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * sizeof(T)));
}

template <typename T>
void Get(std::ifstream& in, T* data, size_t count, const std::string& path) {
  in.read(reinterpret_cast<char*>(data), static_cast<std::streamsize>(count * sizeof(T)));
  if (!in) throw IoError(path + " is truncated");
}

}  // namespace

void WriteInfluenceWeights(const std::string& path, const InfluenceWeights& w) {
  WriteAtomically(path, [&](std::ostream& out) {
    const int32_t header[3] = {w.num_vertices, w.k, w.num_points()};
    Put(out, kMagic, 8);
    Put(out, header, 3);
    std::vector<int32_t> fv(w.feature_vertices.begin(), w.feature_vertices.end());
    Put(out, fv.data(), fv.size());
    Put(out, w.stable_weight.data(), w.stable_weight.size());
    const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> rf =
        w.rest_features.cast<float>();
    const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> rv =
        w.rest_vertices.cast<float>();
    Put(out, rf.data(), rf.size());
    Put(out, rv.data(), rv.size());
    Put(out, w.neighbours.data(), w.neighbours.size());
    const std::vector<float> maps(w.maps.begin(), w.maps.end());
    Put(out, maps.data(), maps.size());
  });
}

InfluenceWeights ReadInfluenceWeights(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open " + path);
  char magic[8];
  Get(in, magic, 8, path);
  if (std::memcmp(magic, kMagic, 8) != 0) {
    throw InvalidInput(path + " is not a facecap weights file (no FCAPWTS1 header)");
  }
  int32_t header[3];
  Get(in, header, 3, path);
  InfluenceWeights w;
  w.num_vertices = header[0];
  w.k = header[1];
  const int n = header[2];
  if (w.num_vertices < 1 || w.k < 1 || w.k > 64 || n < 1 || n > w.num_vertices) {
    throw InvalidInput(path + ": bad sizes (vertices " + std::to_string(w.num_vertices) + ", k " +
                       std::to_string(w.k) + ", points " + std::to_string(n) + ")");
  }
  // The sizes against the file's length before anything is allocated (a damaged header must
  // not ask for gigabytes).
  {
    const uint64_t V = static_cast<uint64_t>(w.num_vertices), K = static_cast<uint64_t>(w.k),
                   N = static_cast<uint64_t>(n);
    const uint64_t expected = 8 + 12 + N * 4 + N * 4 + N * 12 + V * 12 + V * K * 4 + V * K * 36;
    std::error_code ec;
    const uint64_t actual = std::filesystem::file_size(path, ec);
    if (!ec && actual < expected) {
      throw IoError(path + " is truncated: " + std::to_string(actual) + " bytes, its header (" +
                    std::to_string(V) + " vertices, k " + std::to_string(K) + ", " +
                    std::to_string(N) + " points) needs " + std::to_string(expected));
    }
    if (ec || actual != expected) {
      throw InvalidInput(path + ": " + std::to_string(actual) + " bytes, its header (" +
                         std::to_string(V) + " vertices, k " + std::to_string(K) + ", " +
                         std::to_string(N) + " points) needs " + std::to_string(expected) +
                         " (truncated or not a weights file)");
    }
  }
  std::vector<int32_t> fv(n);
  Get(in, fv.data(), fv.size(), path);
  w.feature_vertices.assign(fv.begin(), fv.end());
  CheckFeatureVertices(w.feature_vertices, w.num_vertices);
  w.stable_weight.resize(n);
  Get(in, w.stable_weight.data(), n, path);
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> rf(n, 3), rv(w.num_vertices, 3);
  Get(in, rf.data(), rf.size(), path);
  Get(in, rv.data(), rv.size(), path);
  w.rest_features = rf.cast<double>();
  w.rest_vertices = rv.cast<double>();
  w.neighbours.resize(static_cast<size_t>(w.num_vertices) * w.k);
  Get(in, w.neighbours.data(), w.neighbours.size(), path);
  std::vector<float> maps(static_cast<size_t>(w.num_vertices) * w.k * 9);
  Get(in, maps.data(), maps.size(), path);
  w.maps.assign(maps.begin(), maps.end());
  for (const int32_t j : w.neighbours) {
    if (j < 0 || j >= n) throw InvalidInput(path + ": a neighbour index is outside the points");
  }
  const bool finite =
      rf.allFinite() && rv.allFinite() &&
      std::all_of(w.maps.begin(), w.maps.end(), [](double x) { return std::isfinite(x); });
  if (!finite) throw InvalidInput(path + " holds non-finite values");
  return w;
}

}  // namespace facecap
