// `facecap landmarks --mesh M.ply --out L.json`: the mesh-only path through the executable, with
// unknown and known units, and its errors (one line, exit 1; usage errors exit 2).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <utility>

#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "synth/canonical_face.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using testing::RunFacecap;
using testing::TempDir;

TEST(LandmarksCliTest, MeshOnlyWithUnknownAndKnownUnits) {
  TempDir dir;
  const RefinedFace face = RefineFace(LoadCanonicalFace(), 20000);
  // In metres, turned and moved: a scan in another tool's frame.
  PositionsD p = MeshPositions(face.mesh);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    p.row(v) = (0.001 * (R * p.row(v).transpose()) + Eigen::Vector3d(0.3, 1.2, -0.4)).transpose();
  }
  Mesh metres = face.mesh;
  SetMeshPositions(metres, p);
  WriteMesh(dir.File("face.ply"), metres);

  std::string output;
  ASSERT_EQ(RunFacecap("landmarks --mesh " + dir.File("face.ply") + " --out " + dir.File("l.json"),
                       &output),
            0)
      << output;
  const LandmarkSet found = ReadLandmarks(dir.File("l.json"));
  ASSERT_TRUE(found.mm_per_unit.has_value());
  // Unknown units: 33.8 mm (the default population's mean) over the measured width, so about
  // 1000 * 33.8 / 37.3 for this face in metres.
  EXPECT_NEAR(*found.mm_per_unit, 1000.0 * 33.8 / 37.3, 40.0) << output;
  for (const auto& [name, canonical_id] :
       {std::pair<std::string, int>{"endocanthion_left", kCanonicalEndocanthionLeft},
        {"endocanthion_right", kCanonicalEndocanthionRight},
        {"pronasale", kCanonicalPronasale}}) {
    const Landmark* l = found.Find(name);
    ASSERT_NE(l, nullptr) << name;
    const double error_mm = 1000.0 * (*l->position - p.row(canonical_id).transpose()).norm();
    EXPECT_LT(error_mm, 3.0) << name;
  }

  ASSERT_EQ(RunFacecap("landmarks --mesh " + dir.File("face.ply") + " --units m --out " +
                           dir.File("m.json"),
                       &output),
            0)
      << output;
  EXPECT_NE(output.find("mm (measured"), std::string::npos) << output;
  EXPECT_DOUBLE_EQ(*ReadLandmarks(dir.File("m.json")).mm_per_unit, 1000.0);
}

TEST(LandmarksCliTest, NotAFaceIsOneLineAndExitOne) {
  TempDir dir;
  WriteMesh(dir.File("sphere.ply"), MakeIcosphere(80.0, 3).mesh);
  std::string output;
  EXPECT_EQ(
      RunFacecap("landmarks --mesh " + dir.File("sphere.ply") + " --out " + dir.File("l.json"),
                 &output),
      1);
  EXPECT_NE(output.find("not a face"), std::string::npos) << output;
  EXPECT_EQ(output.find('\n'), output.size() - 1) << output;
  EXPECT_FALSE(std::filesystem::exists(dir.File("l.json")));
}

TEST(LandmarksCliTest, UsageErrors) {
  std::string output;
  EXPECT_EQ(RunFacecap("landmarks", &output), 2) << output;
  EXPECT_EQ(RunFacecap("landmarks --mesh x.ply", &output), 2) << output;
}

}  // namespace
}  // namespace facecap
