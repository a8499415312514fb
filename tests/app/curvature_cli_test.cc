// The `facecap` executable as a user runs it: help, `facecap curvature` on a sphere (with an
// explicit scale and with the scale from the inner eye corners), and bad input, which must end
// in one error line, a non-zero exit and no output file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/landmarks_file.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::RunFacecap;
using testing::TempDir;

constexpr double kRadius = 10.0;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::set<std::string> FolderEntries(const std::string& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) {
    names.insert(entry.path().filename().string());
  }
  return names;
}

// Reads the curvature PLY and checks what every run must give: the input's vertices, finite
// H, K, k1, k2 with k1 >= k2 and H = (k1 + k2) / 2. Returns the properties.
VertexProperties ReadCurvature(const std::string& path, const Mesh& input) {
  VertexProperties properties;
  const Mesh mesh = ReadMesh(path, {}, nullptr, &properties);
  EXPECT_EQ(mesh.n_vertices(), input.n_vertices());
  EXPECT_EQ(mesh.n_faces(), input.n_faces());
  for (const char* name : {"H", "K", "k1", "k2"}) {
    const std::vector<float>* values = properties.Float(name);
    EXPECT_NE(values, nullptr) << "no float property " << name;
    if (values == nullptr) return properties;
    EXPECT_EQ(values->size(), input.n_vertices()) << name;
  }
  EXPECT_NE(properties.Uchar("rings"), nullptr);
  const auto& H = *properties.Float("H");
  const auto& k1 = *properties.Float("k1");
  const auto& k2 = *properties.Float("k2");
  const auto& K = *properties.Float("K");
  for (size_t v = 0; v < H.size(); ++v) {
    EXPECT_TRUE(std::isfinite(H[v]) && std::isfinite(K[v])) << "vertex " << v;
    EXPECT_GE(k1[v], k2[v]) << "vertex " << v;
    EXPECT_NEAR(H[v], 0.5f * (k1[v] + k2[v]), 1e-5f * (1 + std::abs(H[v]))) << "vertex " << v;
  }
  return properties;
}

class CurvatureCli : public ::testing::Test {
 protected:
  void SetUp() override {
    sphere_ = MakeIcosphere(kRadius, 4).mesh;  // 2562 vertices, edges ~0.75 units
    sphere_path_ = dir_.File("sphere.ply");
    WriteMesh(sphere_path_, sphere_);
  }

  // Runs a command that must fail; checks the one error line and that nothing was written.
  void ExpectFailure(const std::string& arguments, const std::string& why) {
    SCOPED_TRACE(why + ": facecap " + arguments);
    const std::set<std::string> before = FolderEntries(dir_.path());
    std::string output;
    const int code = RunFacecap(arguments, &output);
    EXPECT_NE(code, 0);
    EXPECT_GT(code, 0) << "killed by a signal or not run";
    const std::vector<std::string> lines = Lines(output);
    ASSERT_EQ(lines.size(), 1u) << "output:\n" << output;
    EXPECT_EQ(lines[0].rfind("facecap curvature: error:", 0), 0u) << lines[0];
    EXPECT_FALSE(fs::exists(dir_.File("out.ply")));
    EXPECT_EQ(FolderEntries(dir_.path()), before) << "a file was left behind";
  }

  TempDir dir_;
  Mesh sphere_;
  std::string sphere_path_;
};

TEST(FacecapCli, HelpListsTheCommands) {
  std::string output;
  EXPECT_EQ(RunFacecap("--help", &output), 0);
  EXPECT_NE(output.find("usage: facecap COMMAND"), std::string::npos) << output;
  EXPECT_NE(output.find("curvature"), std::string::npos) << output;
  EXPECT_NE(output.find("demo"), std::string::npos) << output;

  EXPECT_EQ(RunFacecap("curvature --help", &output), 0);
  EXPECT_NE(output.find("--mm-per-unit"), std::string::npos) << output;
  EXPECT_NE(output.find("--landmarks"), std::string::npos) << output;
}

TEST(FacecapCli, NoCommandOrUnknownCommandIsAUsageError) {
  std::string output;
  EXPECT_EQ(RunFacecap("", &output), 2);
  EXPECT_NE(output.find("usage"), std::string::npos) << output;
  EXPECT_EQ(RunFacecap("frobnicate", &output), 2);
  EXPECT_NE(output.find("unknown command 'frobnicate'"), std::string::npos) << output;
}

TEST_F(CurvatureCli, SphereWithExplicitScale) {
  const std::string out = dir_.File("out.ply");
  std::string output;
  ASSERT_EQ(
      RunFacecap("curvature " + sphere_path_ + " --out " + out + " --mm-per-unit 1 -q", &output), 0)
      << output;
  EXPECT_NE(output.find("wrote " + out), std::string::npos) << output;
  const VertexProperties c = ReadCurvature(out, sphere_);
  const auto& H = *c.Float("H");
  const auto& K = *c.Float("K");
  for (size_t v = 0; v < H.size(); ++v) {
    ASSERT_NEAR(H[v], 1 / kRadius, 0.05 / kRadius) << "vertex " << v;
    ASSERT_NEAR(K[v], 1 / (kRadius * kRadius), 0.1 / (kRadius * kRadius)) << "vertex " << v;
  }
  // 3 mm patches over ~0.75 mm edges take several rings.
  const auto& rings = *c.Uchar("rings");
  EXPECT_GE(*std::min_element(rings.begin(), rings.end()), 2);
  // Only the two meshes: no temporary file left beside the output.
  EXPECT_EQ(FolderEntries(dir_.path()), (std::set<std::string>{"sphere.ply", "out.ply"}));
}

TEST_F(CurvatureCli, AsciiOutputReadsTheSame) {
  std::string output;
  ASSERT_EQ(RunFacecap("curvature " + sphere_path_ + " --out " + dir_.File("b.ply") +
                           " --mm-per-unit 1 -q",
                       &output),
            0)
      << output;
  ASSERT_EQ(RunFacecap("curvature " + sphere_path_ + " --out " + dir_.File("a.ply") +
                           " --mm-per-unit 1 -q --ascii",
                       &output),
            0)
      << output;
  const VertexProperties binary = ReadCurvature(dir_.File("b.ply"), sphere_);
  const VertexProperties ascii = ReadCurvature(dir_.File("a.ply"), sphere_);
  const auto& hb = *binary.Float("H");
  const auto& ha = *ascii.Float("H");
  for (size_t v = 0; v < hb.size(); ++v) ASSERT_NEAR(ha[v], hb[v], 1e-6 * std::abs(hb[v]));
  EXPECT_EQ(*ascii.Uchar("rings"), *binary.Uchar("rings"));
}

TEST_F(CurvatureCli, SphereWithScaleFromTheInnerEyeCorners) {
  // Two vertices about 3.4 units apart play the inner eye corners: with the default (mean)
  // intercanthal width that makes about 10 mm per unit.
  int left = -1, right = -1;
  double best_left = 1e9, best_right = 1e9;
  for (const auto vh : sphere_.vertices()) {
    const Eigen::Vector3d& p = sphere_.point(vh);
    const double dl =
        (p - Eigen::Vector3d(1.7, 0, std::sqrt(kRadius * kRadius - 1.7 * 1.7))).norm();
    const double dr =
        (p - Eigen::Vector3d(-1.7, 0, std::sqrt(kRadius * kRadius - 1.7 * 1.7))).norm();
    if (dl < best_left) best_left = dl, left = vh.idx();
    if (dr < best_right) best_right = dr, right = vh.idx();
  }
  LandmarkSet landmarks;
  landmarks.landmarks = {{"endocanthion_left", left, std::nullopt},
                         {"endocanthion_right", -1,
                          sphere_.point(Mesh::VertexHandle(right)) + Eigen::Vector3d(0.01, 0, 0)}};
  WriteLandmarks(dir_.File("landmarks.json"), landmarks);
  const double width_units =
      (sphere_.point(Mesh::VertexHandle(left)) - sphere_.point(Mesh::VertexHandle(right))).norm();
  const double table_mm =
      ReadAnthropometry(std::string(FACECAP_SOURCE_DIR) + "/configs/anthropometry.yaml")
          .Get("")
          .intercanthal_mean_mm;

  const std::string out = dir_.File("out.ply");
  std::string output;
  ASSERT_EQ(RunFacecap("curvature " + sphere_path_ + " --out " + out + " --landmarks " +
                           dir_.File("landmarks.json"),
                       &output),
            0)
      << output;
  // The summary states the scale and where it came from.
  std::smatch match;
  ASSERT_TRUE(std::regex_search(output, match, std::regex("scale +([0-9.eE+-]+) mm per unit")))
      << output;
  EXPECT_NEAR(std::stod(match[1]), table_mm / width_units, 1e-4 * table_mm / width_units) << output;
  EXPECT_NE(output.find("inner eye corners"), std::string::npos) << output;
  const VertexProperties c = ReadCurvature(out, sphere_);
  const auto& H = *c.Float("H");
  for (size_t v = 0; v < H.size(); ++v) ASSERT_NEAR(H[v], 1 / kRadius, 0.05 / kRadius);

  // An explicit intercanthal width changes the scale in proportion.
  ASSERT_EQ(RunFacecap("curvature " + sphere_path_ + " --out " + out + " --landmarks " +
                           dir_.File("landmarks.json") + " --intercanthal-mm 30",
                       &output),
            0)
      << output;
  ASSERT_TRUE(std::regex_search(output, match, std::regex("scale +([0-9.eE+-]+) mm per unit")));
  EXPECT_NEAR(std::stod(match[1]), 30.0 / width_units, 1e-4 * 30.0 / width_units) << output;
}

TEST_F(CurvatureCli, MissingMeshFile) {
  ExpectFailure(
      "curvature " + dir_.File("none.ply") + " --out " + dir_.File("out.ply") + " --mm-per-unit 1",
      "missing mesh");
}

TEST_F(CurvatureCli, CorruptPly) {
  std::mt19937 rng(1);
  std::string noise(3000, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  std::ofstream(dir_.File("corrupt.ply"), std::ios::binary) << noise;
  ExpectFailure("curvature " + dir_.File("corrupt.ply") + " --out " + dir_.File("out.ply") +
                    " --mm-per-unit 1",
                "random bytes");
  // A real PLY cut in half.
  std::ifstream in(sphere_path_, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(dir_.File("half.ply"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  ExpectFailure(
      "curvature " + dir_.File("half.ply") + " --out " + dir_.File("out.ply") + " --mm-per-unit 1",
      "truncated");
}

TEST_F(CurvatureCli, NanVertex) {
  Mesh bad = sphere_;
  bad.point(Mesh::VertexHandle(17)).y() = std::numeric_limits<double>::quiet_NaN();
  WriteMesh(dir_.File("nan.ply"), bad);
  ExpectFailure(
      "curvature " + dir_.File("nan.ply") + " --out " + dir_.File("out.ply") + " --mm-per-unit 1",
      "NaN");
  std::string output;
  RunFacecap(
      "curvature " + dir_.File("nan.ply") + " --out " + dir_.File("out.ply") + " --mm-per-unit 1",
      &output);
  EXPECT_NE(output.find("vertex 17"), std::string::npos) << output;
}

TEST_F(CurvatureCli, NoScale) {
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.ply"), "no scale");
}

TEST_F(CurvatureCli, BadOptionValues) {
  const std::string base =
      "curvature " + sphere_path_ + " --out " + dir_.File("out.ply") + " --mm-per-unit 1";
  ExpectFailure(base + " --max-rings 0", "--max-rings 0");
  ExpectFailure(base + " --fit septic", "unknown --fit");
  ExpectFailure(base + " --param conformal", "unknown --param");
  ExpectFailure(base + " --patch-mm -2", "negative patch");
  ExpectFailure(
      "curvature " + sphere_path_ + " --out " + dir_.File("out.ply") + " --mm-per-unit -1",
      "negative scale");
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.ply") +
                    " --mm-per-unit 1 --landmarks " + dir_.File("l.json"),
                "two scales");
}

TEST_F(CurvatureCli, UnknownOption) {
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.ply") +
                    " --mm-per-unit 1 --smoothness 3",
                "unknown option");
}

TEST_F(CurvatureCli, OutputMustBePly) {
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.obj") + " --mm-per-unit 1",
                "OBJ output");
  EXPECT_FALSE(fs::exists(dir_.File("out.obj")));
}

TEST_F(CurvatureCli, BadLandmarksFile) {
  std::ofstream(dir_.File("l.json")) << R"({"landmarks": [{"name": "endocanthion_left"}]})";
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.ply") + " --landmarks " +
                    dir_.File("l.json"),
                "landmark without vertex or position");
  std::ofstream(dir_.File("l.json")) << R"({"landmarks": [{"name": "pronasale", "vertex": 3}]})";
  ExpectFailure("curvature " + sphere_path_ + " --out " + dir_.File("out.ply") + " --landmarks " +
                    dir_.File("l.json"),
                "no eye corners");
}

}  // namespace
}  // namespace facecap
