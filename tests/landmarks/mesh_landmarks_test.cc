// Mesh-only landmarks: pronasale and the inner eye corners of the canonical face (MediaPipe's
// mesh and its refinement, ground truth = canonical vertices 4, 362, 133) under random rotation,
// translation and scale, against the goal (endocanthion within 3 mm); the face-like
// procedural surface as a second, different face; and surfaces that are not faces.
#include "landmarks/mesh_landmarks.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/synthetic_surfaces.h"
#include "synth/canonical_face.h"

namespace facecap {
namespace {

struct Posed {
  Mesh mesh;
  double scale = 1;  // mesh units per mm
};

// The mesh rotated by a uniformly random rotation, scaled by 10^U(-2, 2) and moved.
Posed RandomPose(const Mesh& face_mm, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> exponent(-2.0, 2.0);
  Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
  q.normalize();
  const double scale = std::pow(10.0, exponent(rng));
  const Eigen::Vector3d shift(gauss(rng) * 100, gauss(rng) * 100, gauss(rng) * 100);
  Posed posed;
  posed.mesh = face_mm;
  posed.scale = scale;
  PositionsD p = MeshPositions(face_mm);
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    p.row(v) = (scale * (q * p.row(v).transpose()) + shift * scale).transpose();
  }
  SetMeshPositions(posed.mesh, p);
  return posed;
}

struct Errors {
  double left_mm = 0, right_mm = 0, nose_mm = 0, width_mm = 0;
};

Errors Measure(const Posed& posed, const MeshLandmarks& found, int left, int right, int nose) {
  const PositionsD p = MeshPositions(posed.mesh);
  auto at = [&](int v) { return Eigen::Vector3d(p.row(v).transpose()); };
  Errors e;
  e.left_mm = (found.endocanthion_left_position - at(left)).norm() / posed.scale;
  e.right_mm = (found.endocanthion_right_position - at(right)).norm() / posed.scale;
  e.nose_mm = (found.pronasale_position - at(nose)).norm() / posed.scale;
  e.width_mm = found.intercanthal_units / posed.scale;
  return e;
}

void RunPoses(const Mesh& face_mm, const char* name, int left, int right, int nose, int seeds,
              double max_corner_mm, double max_nose_mm) {
  double worst = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Posed posed = RandomPose(face_mm, seed);
    const MeshLandmarks found = FindMeshLandmarks(posed.mesh);
    const Errors e = Measure(posed, found, left, right, nose);
    std::printf(
        "%s seed %d scale %.4g: endocanthion L %.2f R %.2f mm, pronasale %.2f mm, "
        "width %.2f mm, prominence %.3f asymmetry %.3f mirror %.4f\n",
        name, seed, posed.scale, e.left_mm, e.right_mm, e.nose_mm, e.width_mm, found.prominence,
        found.asymmetry, found.mirror_rms);
    EXPECT_LT(e.left_mm, max_corner_mm) << name << " seed " << seed;
    EXPECT_LT(e.right_mm, max_corner_mm) << name << " seed " << seed;
    EXPECT_LT(e.nose_mm, max_nose_mm) << name << " seed " << seed;
    worst = std::max({worst, e.left_mm, e.right_mm});
  }
  std::printf("%s: worst endocanthion error %.2f mm over %d poses\n", name, worst, seeds);
}

TEST(MeshLandmarksTest, CanonicalFaceAnyPoseAndScale) {
  const CanonicalFace canonical = LoadCanonicalFace();
  RunPoses(canonical.mesh, "canonical-468", kCanonicalEndocanthionLeft, kCanonicalEndocanthionRight,
           kCanonicalPronasale, 6, 3.0, 3.0);
}

TEST(MeshLandmarksTest, RefinedCanonicalFaceAnyPoseAndScale) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 20000);
  RunPoses(face.mesh, "refined-20k", face.canonical_to_refined[kCanonicalEndocanthionLeft],
           face.canonical_to_refined[kCanonicalEndocanthionRight],
           face.canonical_to_refined[kCanonicalPronasale], 6, 1.5, 3.0);
}

TEST(MeshLandmarksTest, DenseRefinedFaceTellsTheBridgeFromTheLips) {
  // At 200 k vertices the front-most mid-line vertex between the mouth corners lay on the lip's
  // bulge (convex), and the mouth corners were taken for the eyes: the mid-line test now takes
  // the least smoothed H of a band. One pose (12 s).
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 200000);
  RunPoses(face.mesh, "refined-200k", kCanonicalEndocanthionLeft, kCanonicalEndocanthionRight,
           kCanonicalPronasale, 1, 1.5, 3.0);
}

TEST(MeshLandmarksTest, NoisyRefinedFace) {
  // Normal noise of 0.05 mm (a good scanner) on top of the relief.
  RefinedFace face = RefineFace(LoadCanonicalFace(), 20000);
  AddNormalNoise(face.mesh, 0.05, 7);
  RunPoses(face.mesh, "noisy-20k", kCanonicalEndocanthionLeft, kCanonicalEndocanthionRight,
           kCanonicalPronasale, 3, 2.0, 3.0);
}

TEST(MeshLandmarksTest, KnownUnitsMeasureTheWidthAndCheckIt) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 20000);
  MeshLandmarkOptions options;
  options.mm_per_unit = 1.0;
  const MeshLandmarks found = FindMeshLandmarks(face.mesh, options);
  const PositionsD p = MeshPositions(face.mesh);
  const double truth =
      (p.row(kCanonicalEndocanthionLeft) - p.row(kCanonicalEndocanthionRight)).norm();
  std::printf("known units: width %.2f mm, truth %.2f mm\n", found.intercanthal_units, truth);
  EXPECT_TRUE(found.scale_known);
  EXPECT_DOUBLE_EQ(found.mm_per_unit, 1.0);
  EXPECT_NEAR(found.intercanthal_units, truth, 2.0);
  // The same mesh declared in metres: 37 m between the eyes is no person.
  options.mm_per_unit = 1000.0;
  EXPECT_THROW(FindMeshLandmarks(face.mesh, options), InvalidInput);
}

TEST(MeshLandmarksTest, UnknownUnitsGiveTheScaleFromTheAnthropometricWidth) {
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 20000);
  const Posed posed = RandomPose(face.mesh, 11);
  const MeshLandmarks found = FindMeshLandmarks(posed.mesh);
  EXPECT_FALSE(found.scale_known);
  // mm_per_unit = 33.8 mm / width: the canonical face (37.3 mm) comes out 10 % small, as a face
  // of the mean width would.
  const double true_mm_per_unit = 1.0 / posed.scale;
  EXPECT_NEAR(found.mm_per_unit / true_mm_per_unit, 33.8 / 37.3, 0.05);
  const LandmarkSet set = found.ToLandmarkSet();
  ASSERT_TRUE(set.mm_per_unit.has_value());
  ASSERT_NE(set.Find("endocanthion_left"), nullptr);
  EXPECT_EQ(set.Find("endocanthion_left")->vertex, found.endocanthion_left);
}

void ExpectNotAFace(const Mesh& mesh, const std::string& words) {
  try {
    FindMeshLandmarks(mesh);
    ADD_FAILURE() << "no error";
  } catch (const InvalidInput& e) {
    std::printf("error: %s\n", e.what());
    EXPECT_NE(std::string(e.what()).find("not a face"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(MeshLandmarksTest, ASphereIsNotAFace) {
  ExpectNotAFace(MakeIcosphere(80.0, 4).mesh, "mean normal");
}

TEST(MeshLandmarksTest, AParaboloidCapIsNotAFace) {
  // Open and shell-like, but nothing sticks out like a nose.
  ExpectNotAFace(MakeParaboloid(150.0, 80.0, 80).mesh, "nose");
}

TEST(MeshLandmarksTest, ABumpOnAPlaneHasNoEyes) {
  // A nose without eyes: a Gaussian bump on a plane.
  const int n = 80;
  PositionsD p(n * n, 3);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double x = -80 + 160.0 * i / (n - 1), y = -80 + 160.0 * j / (n - 1);
      p.row(i * n + j) << x, y, 30 * std::exp(-(x * x + y * y) / (2 * 12.0 * 12.0));
    }
  }
  Triangles t(2 * (n - 1) * (n - 1), 3);
  int k = 0;
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j + 1 < n; ++j) {
      const int a = i * n + j, b = (i + 1) * n + j, c = (i + 1) * n + j + 1, d = i * n + j + 1;
      t.row(k++) << a, b, c;
      t.row(k++) << a, c, d;
    }
  }
  ExpectNotAFace(MakeMesh(p, t), "nasal bridge");
}

// no false positives on the procedural surfaces of core/synthetic_surfaces.h, clean and
// noisy, in random poses and scales, with the unit unknown and known: every one is refused with
// InvalidInput (the check that failed in its message), none returns corners. One TEST (the
// surfaces are cheap; about 2 s in all), a SCOPED_TRACE per case.
TEST(MeshLandmarksTest, ProceduralSurfacesAreNotFaces) {
  SurfaceOptions noisy;
  noisy.normal_noise = 0.2;  // of the mean edge length
  noisy.jitter = 0.2;
  noisy.seed = 3;
  const std::vector<std::pair<std::string, Mesh>> surfaces = {
      {"sphere", MakeIcosphere(80.0, 5).mesh},
      {"noisy sphere", MakeIcosphere(80.0, 5, noisy).mesh},
      {"torus", MakeTorus(80.0, 30.0, 160, 60).mesh},
      {"noisy torus", MakeTorus(80.0, 30.0, 160, 60, noisy).mesh},
      // z = (x^2 - y^2) / 2a with a = 1e9 mm: a plane, 200 mm wide.
      {"plane", MakeSaddle(1e9, 100.0, 100).mesh},
      {"noisy plane", MakeSaddle(1e9, 100.0, 100, noisy).mesh},
      {"saddle", MakeSaddle(150.0, 100.0, 100).mesh},
      {"cylinder", MakeCylinder(60.0, 180.0, 120, 90).mesh},
      {"paraboloid", MakeParaboloid(150.0, 80.0, 100, noisy).mesh},
  };
  for (const auto& [name, mesh] : surfaces) {
    for (uint32_t seed : {21u, 22u}) {
      const Posed posed = RandomPose(mesh, seed);
      for (const bool known_unit : {false, true}) {
        SCOPED_TRACE(name + ", pose " + std::to_string(seed) +
                     (known_unit ? ", unit known" : ", unit unknown"));
        MeshLandmarkOptions options;
        if (known_unit) options.mm_per_unit = 1.0 / posed.scale;
        try {
          const MeshLandmarks found = FindMeshLandmarks(posed.mesh, options);
          ADD_FAILURE() << "taken for a face: corners " << found.endocanthion_left << " "
                        << found.endocanthion_right << ", nose " << found.pronasale;
        } catch (const InvalidInput& e) {
          const std::string message = e.what();
          std::printf("%s, pose %u%s: %s\n", name.c_str(), seed, known_unit ? ", mm" : "",
                      message.c_str());
          EXPECT_TRUE(message.find("not a face") != std::string::npos ||
                      message.find("implausible") != std::string::npos)
              << message;
        }
      }
    }
  }
}

}  // namespace
}  // namespace facecap
