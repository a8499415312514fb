// Influence weights: exact on motion that is linear in the feature points, rigid head motion
// removed and restored exactly, the stored file reads back, and bad input is one clear
// InvalidInput.
#include "interpolate/influence.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <random>

#include "core/error.h"
#include "core/files.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

constexpr int kGrid = 31;  // vertices per side; y = 0 on row 15

// A gently curved 31 x 31 grid, 20 mm wide.
Mesh GridMesh() {
  PositionsD p(kGrid * kGrid, 3);
  for (int i = 0; i < kGrid; ++i) {
    for (int j = 0; j < kGrid; ++j) {
      const double x = (j - 15) / 15.0, y = (i - 15) / 15.0;
      p.row(i * kGrid + j) << 10 * x, 10 * y, 0.3 * x * x + 0.2 * y * y;
    }
  }
  Triangles t(2 * (kGrid - 1) * (kGrid - 1), 3);
  int f = 0;
  for (int i = 0; i + 1 < kGrid; ++i) {
    for (int j = 0; j + 1 < kGrid; ++j) {
      const int a = i * kGrid + j, b = a + 1, c = a + kGrid, d = c + 1;
      t.row(f++) << a, b, d;
      t.row(f++) << a, d, c;
    }
  }
  return MakeMesh(p, t);
}

// Every third vertex in both directions (rows and columns 1, 4, ..., 28: x is never 0, and row
// 16 lies just above y = 0).
std::vector<int> GridFeatures() {
  std::vector<int> v;
  for (int i = 1; i < kGrid; i += 3) {
    for (int j = 1; j < kGrid; j += 3) v.push_back(i * kGrid + j);
  }
  return v;
}

// Motion linear in three coefficients, zero on the lower half (y <= 0, the "stable" part):
// s(y) (a0, a1 x, a2) with s(y) = y^2 for y > 0.
PositionsD LinearFrame(const PositionsD& rest, const Eigen::Vector3d& a) {
  PositionsD p = rest;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    const double x = rest(v, 0) / 10, y = rest(v, 1) / 10;
    const double s = y > 0 ? y * y : 0.0;
    p.row(v) += s * Eigen::RowVector3d(a[0], a[1] * x, a[2]);
  }
  return p;
}

std::vector<Eigen::Vector3d> Coefficients(int frames, uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<Eigen::Vector3d> a(frames);
  a[0].setZero();
  for (int f = 1; f < frames; ++f) a[f] = Eigen::Vector3d(u(random), u(random), u(random));
  return a;
}

RigidTransform RandomRigid(std::mt19937& random) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RigidTransform t;
  t.rotation =
      Eigen::AngleAxisd(0.35 * u(random), Eigen::Vector3d(u(random), u(random), 1).normalized())
          .toRotationMatrix();
  t.translation = Eigen::Vector3d(30 * u(random), 30 * u(random), 30 * u(random));
  return t;
}

PositionsD Moved(const RigidTransform& t, const PositionsD& p) {
  PositionsD out(p.rows(), 3);
  for (Eigen::Index v = 0; v < p.rows(); ++v) out.row(v) = t.Apply(p.row(v).transpose());
  return out;
}

PositionsD Rows(const PositionsD& p, const std::vector<int>& rows) {
  PositionsD out(rows.size(), 3);
  for (size_t i = 0; i < rows.size(); ++i) out.row(i) = p.row(rows[i]);
  return out;
}

AnimateOptions ExactOptions() {
  AnimateOptions o;
  o.k = 6;
  o.regularization = 0;  // plain least squares: exact on linear data
  return o;
}

TEST(InfluenceTest, ReconstructsLinearMotionExactly) {
  const Mesh mesh = GridMesh();
  const PositionsD rest = MeshPositions(mesh);
  const std::vector<int> features = GridFeatures();
  std::vector<PositionsD> training;
  for (const auto& a : Coefficients(30, 1)) training.push_back(LinearFrame(rest, a));
  const InfluenceWeights w = TrainInfluenceWeights(mesh, training, features, ExactOptions());
  EXPECT_EQ(w.k, 6);
  EXPECT_EQ(w.num_points(), static_cast<int>(features.size()));
  EXPECT_TRUE(w.rest_vertices.isApprox(rest, 1e-12));
  double worst = 0;
  for (const auto& a : Coefficients(10, 2)) {
    const PositionsD truth = LinearFrame(rest, a);
    const PositionsD x = ReconstructFrame(w, Rows(truth, features));
    worst = std::max(worst, (x - truth).rowwise().norm().maxCoeff());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(InfluenceTest, RemovesAndRestoresRigidMotionExactly) {
  const Mesh mesh = GridMesh();
  const PositionsD rest = MeshPositions(mesh);
  const std::vector<int> features = GridFeatures();
  std::mt19937 random(7);
  std::vector<PositionsD> training;
  for (const auto& a : Coefficients(30, 1)) {
    training.push_back(Moved(RandomRigid(random), LinearFrame(rest, a)));
  }
  const InfluenceWeights w = TrainInfluenceWeights(mesh, training, features, ExactOptions());
  // The pose rests on the points that do not deform (y <= 0).
  for (int i = 0; i < w.num_points(); ++i) {
    if (w.stable_weight[i] > 0) {
      EXPECT_LE(rest(features[i], 1), 1e-12) << i;
    }
  }
  double worst = 0;
  for (const auto& a : Coefficients(10, 3)) {
    const RigidTransform m = RandomRigid(random);
    const PositionsD truth = Moved(m, LinearFrame(rest, a));
    const PositionsD x = ReconstructFrame(w, Rows(truth, features));
    worst = std::max(worst, (x - truth).rowwise().norm().maxCoeff());
    // The head pose brings the stable points back onto their rest positions.
    Eigen::VectorXd stable(w.num_points());
    for (int i = 0; i < w.num_points(); ++i) stable[i] = w.stable_weight[i];
    const PositionsD back =
        Moved(FeaturePose(Rows(truth, features), w.rest_features, stable), Rows(truth, features));
    for (int i = 0; i < w.num_points(); ++i) {
      if (stable[i] > 0) {
        EXPECT_LT((back.row(i) - w.rest_features.row(i)).norm(), 1e-9);
      }
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(InfluenceTest, SequenceReconstructionAndStoredWeights) {
  const Mesh mesh = GridMesh();
  const PositionsD rest = MeshPositions(mesh);
  const std::vector<int> features = GridFeatures();
  MeshSequence training(mesh);
  training.Clear();
  for (const auto& a : Coefficients(30, 1)) training.AddFrame(LinearFrame(rest, a).cast<float>());
  AnimateOptions options;  // the defaults, with their regularization
  const InfluenceWeights w = TrainInfluenceWeights(training, features, options);

  MeshSequence test(mesh);
  test.Clear();
  for (const auto& a : Coefficients(5, 4)) test.AddFrame(LinearFrame(rest, a).cast<float>());
  const MeshSequence out = ReconstructFromFeatures(w, mesh, SampleTrajectories(test, features));
  ASSERT_EQ(out.num_frames(), 5);
  ASSERT_EQ(out.num_vertices(), test.num_vertices());
  double worst = 0;
  for (int f = 0; f < 5; ++f) {
    worst = std::max(worst, double((out.Frame(f) - test.Frame(f)).rowwise().norm().maxCoeff()));
  }
  EXPECT_LT(worst, 0.01);  // mm, on up to 2 mm of motion, float input, regularised

  testing::TempDir dir;
  const std::string path = dir.File("weights.bin");
  WriteInfluenceWeights(path, w);
  EXPECT_EQ(static_cast<int64_t>(std::filesystem::file_size(path)), w.StoredBytes());
  const InfluenceWeights r = ReadInfluenceWeights(path);
  EXPECT_EQ(r.feature_vertices, w.feature_vertices);
  EXPECT_EQ(r.neighbours, w.neighbours);
  const PositionsD q = Rows(test.Frame(3).cast<double>(), features);
  EXPECT_LT((ReconstructFrame(r, q) - ReconstructFrame(w, q)).cwiseAbs().maxCoeff(), 1e-4);

  // A file that is not weights, and a truncated one.
  WriteTextAtomically(dir.File("bad.bin"), "not weights");
  EXPECT_THROW(ReadInfluenceWeights(dir.File("bad.bin")), InvalidInput);
  std::filesystem::resize_file(path, 100);
  EXPECT_THROW(ReadInfluenceWeights(path), IoError);
}

TEST(InfluenceTest, BadInputIsOneClearInvalidInput) {
  const Mesh mesh = GridMesh();
  const PositionsD rest = MeshPositions(mesh);
  std::vector<PositionsD> training;
  for (const auto& a : Coefficients(30, 1)) training.push_back(LinearFrame(rest, a));
  std::vector<int> features = GridFeatures();
  features.push_back(kGrid * kGrid + 5);  // outside the topology
  try {
    TrainInfluenceWeights(mesh, training, features, ExactOptions());
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("outside the topology"), std::string::npos) << e.what();
  }
  features.pop_back();
  features.push_back(features.front());  // repeated
  EXPECT_THROW(TrainInfluenceWeights(mesh, training, features, ExactOptions()), InvalidInput);
  features.pop_back();

  // k = 12 has 37 unknowns per coordinate: 30 frames are too few.
  AnimateOptions big = ExactOptions();
  big.k = 12;
  try {
    TrainInfluenceWeights(mesh, training, features, big);
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("at least 37 training frames"), std::string::npos)
        << e.what();
  }
  AnimateOptions bad;
  bad.regularization = -1;
  EXPECT_THROW(bad.Check(), InvalidInput);
  bad = AnimateOptions();
  bad.k = 0;
  EXPECT_THROW(bad.Check(), InvalidInput);

  // Trajectories of other points, a frame with the wrong row count.
  const InfluenceWeights w = TrainInfluenceWeights(mesh, training, GridFeatures(), ExactOptions());
  EXPECT_THROW(ReconstructFrame(w, PositionsD::Zero(3, 3)), InvalidInput);
  FeatureTrajectories other;
  other.vertices = {0, 1, 2};
  other.frames = {PositionsD::Zero(3, 3)};
  EXPECT_THROW(ReconstructFromFeatures(w, mesh, other), InvalidInput);
}

TEST(InfluenceTest, NearbySourcesAreTheGeodesicallyNearest) {
  const Mesh mesh = GridMesh();
  const PositionsD rest = MeshPositions(mesh);
  const VertexAdjacency adjacency = BuildAdjacency(mesh);
  const std::vector<int> sources = GridFeatures();
  const NearbySources nearby = FindNearbySources(adjacency, rest, sources, 4);
  for (const int v : {0, 200, 480, 960}) {
    const auto& list = nearby.of_vertex[v];
    ASSERT_EQ(list.size(), 4u);
    // Against one Dijkstra per source.
    std::vector<double> all;
    for (const int s : sources) all.push_back(GeodesicDistances(adjacency, rest, {s})[v]);
    std::sort(all.begin(), all.end());
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(list[j].second, all[j], 1e-9) << v << " " << j;
  }
  // A source is its own nearest.
  EXPECT_EQ(nearby.of_vertex[sources[5]][0].first, 5);
}

}  // namespace
}  // namespace facecap
