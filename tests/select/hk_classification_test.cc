#include "select/hk_classification.h"

#include <gtest/gtest.h>

#include <map>

#include "core/error.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/metrics.h"

namespace facecap {
namespace {

TEST(HkClassification, SignTableInFacecapConvention) {
  const double eh = 0.01, ek = 1e-4;
  EXPECT_EQ(ClassifyHk(0.1, 0.01, eh, ek), HkClass::kPeak);
  EXPECT_EQ(ClassifyHk(-0.1, 0.01, eh, ek), HkClass::kPit);
  EXPECT_EQ(ClassifyHk(0.1, 0.0, eh, ek), HkClass::kRidge);
  EXPECT_EQ(ClassifyHk(-0.1, 0.0, eh, ek), HkClass::kValley);
  EXPECT_EQ(ClassifyHk(0.1, -0.01, eh, ek), HkClass::kSaddleRidge);
  EXPECT_EQ(ClassifyHk(-0.1, -0.01, eh, ek), HkClass::kSaddleValley);
  EXPECT_EQ(ClassifyHk(0.0, -0.01, eh, ek), HkClass::kMinimal);
  EXPECT_EQ(ClassifyHk(0.005, 5e-5, eh, ek), HkClass::kFlat);  // both inside their bands
}

TEST(HkClassification, BandsScaleWithPatchSize) {
  HkOptions options;
  options.flat_sagitta_mm = 0.02;
  options.patch_mm = 3.0;
  EXPECT_NEAR(options.EpsH(), 2 * 0.02 / 9.0, 1e-12);
  EXPECT_NEAR(options.EpsK(), options.EpsH() * options.EpsH(), 1e-15);
  options.patch_mm = 6.0;
  EXPECT_NEAR(options.EpsH(), 2 * 0.02 / 36.0, 1e-12);
  options.eps_h_per_mm = 0.5;
  EXPECT_EQ(options.EpsH(), 0.5);
  options.flat_sagitta_mm = 0;
  EXPECT_THROW(options.Check(), InvalidInput);
}

std::map<HkClass, double> ClassShares(const SyntheticSurface& s, double patch, double sagitta) {
  CurvatureOptions c;
  c.max_rings = 3;
  const auto k = testing::CurvatureOf(s, patch, c);
  HkOptions hk;
  hk.patch_mm = 1.0;
  hk.flat_sagitta_mm = sagitta;
  const auto classes = ClassifyHk(k, 1.0, hk);
  std::map<HkClass, double> shares;
  for (const auto x : classes) shares[HkClass(x)] += 1.0 / classes.size();
  return shares;
}

TEST(HkClassification, AnalyticSurfacesGetTheirTypes) {
  // Sphere of radius 10 (outward normals): a peak everywhere; eps_H = 2e-4 << 0.1.
  EXPECT_GT(ClassShares(MakeIcosphere(10.0, 4), 100.0, 1e-4)[HkClass::kPeak], 0.999);
  // Cylinder r = 5: a ridge (K = 0 within the band eps_K = 4e-4, H = 0.1 > eps_H = 0.02).
  EXPECT_GT(ClassShares(MakeCylinder(5.0, 10.0, 100, 40), 100.0, 0.01)[HkClass::kRidge], 0.95);
  // The same cylinder seen from inside (flipped orientation) is a valley.
  SyntheticSurface inside = MakeCylinder(5.0, 10.0, 100, 40);
  Mesh flipped;
  const PositionsD p = MeshPositions(inside.mesh);
  Triangles t = MeshTriangles(inside.mesh);
  t.col(1).swap(t.col(2));
  inside.mesh = MakeMesh(p, t);
  EXPECT_GT(ClassShares(inside, 100.0, 0.01)[HkClass::kValley], 0.95);
  // A plane: flat.
  EXPECT_GT(ClassShares(MakeParaboloid(1e7, 1.0, 30), 100.0, 0.001)[HkClass::kFlat], 0.999);
  // A saddle: saddle types with K < 0 everywhere.
  auto saddle = ClassShares(MakeSaddle(1.0, 0.5, 41), 100.0, 1e-4);
  EXPECT_GT(saddle[HkClass::kSaddleRidge] + saddle[HkClass::kSaddleValley] +
                saddle[HkClass::kMinimal],
            0.99);
}

}  // namespace
}  // namespace facecap
