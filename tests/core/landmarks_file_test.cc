// landmarks.json and the anthropometric table: round trips, snapping, typed errors that name the
// file and the entry, and the scale from the inner eye corners.
#include "core/landmarks_file.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// A 4 x 3 grid of unit squares in z = 0, vertex (i, j) = j * 4 + i at (i, j, 0).
Mesh Grid() {
  PositionsD p(12, 3);
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 4; ++i) p.row(j * 4 + i) << i, j, 0;
  }
  Triangles t(12, 3);
  int f = 0;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 3; ++i) {
      const int a = j * 4 + i;
      t.row(f++) << a, a + 1, a + 5;
      t.row(f++) << a, a + 5, a + 4;
    }
  }
  return MakeMesh(p, t);
}

// Expects InvalidInput from ReadLandmarks whose message contains the path and `part`.
void ExpectBadLandmarks(const TempDir& dir, const std::string& json, const std::string& part) {
  const std::string path = dir.File("bad.json");
  WriteText(path, json);
  try {
    ReadLandmarks(path);
    ADD_FAILURE() << "accepted: " << json;
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
  }
}

TEST(Landmarks, RoundTrip) {
  TempDir dir;
  LandmarkSet set;
  set.mm_per_unit = 0.123456789012345;
  Landmark both{"endocanthion_left", 133, Eigen::Vector3d(1.0 / 3, -2.5e-7, 1e5 + 0.1)};
  Landmark vertex_only{"endocanthion_right", 362, std::nullopt};
  Landmark position_only{"pronasale", -1, Eigen::Vector3d(0.1, 0.2, 0.3)};
  set.landmarks = {both, vertex_only, position_only};
  WriteLandmarks(dir.File("l.json"), set);

  const LandmarkSet read = ReadLandmarks(dir.File("l.json"));
  ASSERT_TRUE(read.mm_per_unit.has_value());
  EXPECT_EQ(*read.mm_per_unit, *set.mm_per_unit);  // doubles survive the JSON text exactly
  ASSERT_EQ(read.landmarks.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(read.landmarks[i].name, set.landmarks[i].name);
    EXPECT_EQ(read.landmarks[i].vertex, set.landmarks[i].vertex);
    ASSERT_EQ(read.landmarks[i].position.has_value(), set.landmarks[i].position.has_value());
    if (set.landmarks[i].position) {
      EXPECT_EQ(*read.landmarks[i].position, *set.landmarks[i].position);
    }
  }
  EXPECT_EQ(read.Find("pronasale"), &read.landmarks[2]);
  EXPECT_EQ(read.Find("subnasale"), nullptr);
}

TEST(Landmarks, UnknownScaleStaysUnknown) {
  TempDir dir;
  LandmarkSet set;
  set.landmarks = {{"pronasale", 4, std::nullopt}};
  WriteLandmarks(dir.File("l.json"), set);
  EXPECT_FALSE(ReadLandmarks(dir.File("l.json")).mm_per_unit.has_value());
  WriteText(dir.File("null.json"), R"({"mm_per_unit": null, "landmarks": []})");
  EXPECT_FALSE(ReadLandmarks(dir.File("null.json")).mm_per_unit.has_value());
}

TEST(Landmarks, ResolveSnapsPositionsToTheNearestVertex) {
  LandmarkSet set;
  set.landmarks = {{"pronasale", -1, Eigen::Vector3d(2.2, 0.9, 0.3)},  // nearest: (2, 1) = 6
                   {"subnasale", 11, std::nullopt},
                   {"chin", 3, Eigen::Vector3d(50, 50, 50)}};  // a vertex wins over a position
  ResolveLandmarks(&set, Grid(), "grid");
  EXPECT_EQ(set.landmarks[0].vertex, 6);
  EXPECT_EQ(*set.landmarks[0].position, Eigen::Vector3d(2, 1, 0));
  EXPECT_EQ(set.landmarks[1].vertex, 11);
  EXPECT_EQ(*set.landmarks[1].position, Eigen::Vector3d(3, 2, 0));
  EXPECT_EQ(set.landmarks[2].vertex, 3);
  EXPECT_EQ(*set.landmarks[2].position, Eigen::Vector3d(3, 0, 0));
}

TEST(Landmarks, VertexOutsideTheMeshIsInvalidInput) {
  LandmarkSet set;
  set.landmarks = {{"endocanthion_left", 12, std::nullopt}};  // the grid has 12 vertices
  try {
    ResolveLandmarks(&set, Grid(), "l.json");
    FAIL() << "vertex 12 of 12 was accepted";
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("endocanthion_left"), std::string::npos) << message;
    EXPECT_NE(message.find("vertex 12"), std::string::npos) << message;
  }
}

TEST(Landmarks, MissingFileIsIoError) {
  TempDir dir;
  EXPECT_THROW(ReadLandmarks(dir.File("none.json")), IoError);
}

TEST(Landmarks, MalformedJsonIsInvalidInput) {
  TempDir dir;
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "pronasale", "vertex": 4})", "JSON");
  ExpectBadLandmarks(dir, "", "JSON");
  ExpectBadLandmarks(dir, "[1, 2, 3]", "object");
}

TEST(Landmarks, MissingNameIsInvalidInputNamingTheEntry) {
  TempDir dir;
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "a", "vertex": 1}, {"vertex": 4}]})",
                     "landmark 1");
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": 7, "vertex": 4}]})", "landmark 0");
}

TEST(Landmarks, UnknownKeyIsInvalidInputNamingTheKey) {
  TempDir dir;
  ExpectBadLandmarks(dir, R"({"landmarks": [], "mm_per_unti": 1.0})", "'mm_per_unti'");
}

TEST(Landmarks, BadEntriesAreInvalidInput) {
  TempDir dir;
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "pronasale"}]})", "neither");
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "pronasale", "vertex": -3}]})", "vertex");
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "pronasale", "vertex": 2.5}]})", "vertex");
  ExpectBadLandmarks(dir, R"({"landmarks": [{"name": "pronasale", "position": [1, 2]}]})",
                     "position");
  ExpectBadLandmarks(
      dir, R"({"landmarks": [{"name": "a", "vertex": 1}, {"name": "a", "vertex": 2}]})", "twice");
  ExpectBadLandmarks(dir, R"({"landmarks": {"name": "a"}})", "list");
  ExpectBadLandmarks(dir, R"({"mm_per_unit": 1.0})", "list");
  ExpectBadLandmarks(dir, R"({"mm_per_unit": -1.0, "landmarks": []})", "mm_per_unit");
  ExpectBadLandmarks(dir, R"({"mm_per_unit": "1", "landmarks": []})", "mm_per_unit");
}

std::string AnthropometryPath() {
  return std::string(FACECAP_SOURCE_DIR) + "/configs/anthropometry.yaml";
}

TEST(Anthropometry, ReadsTheShippedTable) {
  const Anthropometry table = ReadAnthropometry(AnthropometryPath());
  EXPECT_EQ(table.populations.size(), 7u);
  EXPECT_EQ(table.default_population, "international");
  // The published figures (Bouhadana et al. 2022, the source named in the YAML file).
  EXPECT_DOUBLE_EQ(table.Get("white").intercanthal_mean_mm, 31.4);
  EXPECT_DOUBLE_EQ(table.Get("white").intercanthal_sd_mm, 2.5);
  EXPECT_DOUBLE_EQ(table.Get("asian").intercanthal_mean_mm, 36.4);
  EXPECT_DOUBLE_EQ(table.Get("african").intercanthal_mean_mm, 38.5);
  EXPECT_DOUBLE_EQ(table.Get("african").intercanthal_sd_mm, 3.2);
  EXPECT_EQ(table.Get("").name, "international");
  EXPECT_DOUBLE_EQ(table.Get("").intercanthal_mean_mm, 33.8);
  for (const auto& p : table.populations) {
    EXPECT_GT(p.intercanthal_mean_mm, 25.0) << p.name;
    EXPECT_LT(p.intercanthal_mean_mm, 45.0) << p.name;
    EXPECT_GT(p.intercanthal_sd_mm, 0.0) << p.name;
  }
}

TEST(Anthropometry, UnknownPopulationListsTheChoices) {
  const Anthropometry table = ReadAnthropometry(AnthropometryPath());
  try {
    table.Get("martian");
    FAIL() << "an unknown population was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("martian"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hispanic"), std::string::npos) << e.what();
  }
}

TEST(Anthropometry, BadTablesAreErrors) {
  TempDir dir;
  EXPECT_THROW(ReadAnthropometry(dir.File("none.yaml")), IoError);
  WriteText(dir.File("a.yaml"), "default_population: [unclosed\n");
  EXPECT_THROW(ReadAnthropometry(dir.File("a.yaml")), InvalidInput);
  WriteText(dir.File("b.yaml"),
            "default_population: nobody\nintercanthal_width_mm:\n  white: {mean: 31.4, sd: 2.5}\n");
  EXPECT_THROW(ReadAnthropometry(dir.File("b.yaml")), InvalidInput);
  WriteText(dir.File("c.yaml"),
            "default_population: white\nintercanthal_width_mm:\n  white: {mean: -3, sd: 2.5}\n");
  EXPECT_THROW(ReadAnthropometry(dir.File("c.yaml")), InvalidInput);
  WriteText(dir.File("d.yaml"), "default_population: white\nintercanthal_width_mm: 31.4\n");
  EXPECT_THROW(ReadAnthropometry(dir.File("d.yaml")), InvalidInput);
  WriteText(dir.File("e.yaml"),
            "default_population: white\nintercanthal_width_mm:\n  white: {mean: wide, sd: 2}\n");
  EXPECT_THROW(ReadAnthropometry(dir.File("e.yaml")), InvalidInput);
}

TEST(Anthropometry, FindConfigFileHonoursTheEnvironment) {
  const std::string found = FindConfigFile("anthropometry.yaml");
  EXPECT_NO_THROW(ReadAnthropometry(found));
  TempDir dir;
  WriteText(dir.File("anthropometry.yaml"),
            "default_population: x\nintercanthal_width_mm:\n  x: {mean: 30, sd: 1}\n");
  const char* previous = std::getenv("FACECAP_CONFIG_DIR");
  const std::string saved = previous != nullptr ? previous : "";
  ASSERT_EQ(setenv("FACECAP_CONFIG_DIR", dir.path().c_str(), 1), 0);
  const std::string overridden = FindConfigFile("anthropometry.yaml");
  EXPECT_THROW(FindConfigFile("no-such-table.yaml"), IoError);
  if (previous != nullptr) {
    setenv("FACECAP_CONFIG_DIR", saved.c_str(), 1);
  } else {
    unsetenv("FACECAP_CONFIG_DIR");
  }
  EXPECT_EQ(fs::weakly_canonical(overridden), fs::weakly_canonical(dir.File("anthropometry.yaml")));
}

TEST(Scale, MmPerUnitFromEndocanthions) {
  LandmarkSet set;
  set.landmarks = {{"endocanthion_left", 0, Eigen::Vector3d(0.3, 0.4, 1.0)},
                   {"endocanthion_right", 1, Eigen::Vector3d(0.0, 0.0, 1.0)}};  // 0.5 apart
  EXPECT_DOUBLE_EQ(MmPerUnitFromEndocanthions(set, 31.4), 62.8);
  const Anthropometry table = ReadAnthropometry(AnthropometryPath());
  EXPECT_DOUBLE_EQ(MmPerUnitFromEndocanthions(set, table.Get("").intercanthal_mean_mm), 67.6);
}

TEST(Scale, ResolvedFromVerticesOfAMesh) {
  LandmarkSet set;
  set.landmarks = {{"endocanthion_left", 3, std::nullopt},
                   {"endocanthion_right", -1, Eigen::Vector3d(0.1, -0.1, 0.2)}};  // vertex 0
  ResolveLandmarks(&set, Grid(), "grid");
  EXPECT_DOUBLE_EQ(MmPerUnitFromEndocanthions(set, 33.0), 11.0);  // 3 units apart
}

TEST(Scale, MissingOrCoincidentCornersAreInvalidInput) {
  LandmarkSet set;
  set.landmarks = {{"endocanthion_left", 0, Eigen::Vector3d(1, 2, 3)}};
  EXPECT_THROW(MmPerUnitFromEndocanthions(set, 31.4), InvalidInput);
  set.landmarks.push_back({"endocanthion_right", 5, std::nullopt});  // not resolved: no position
  EXPECT_THROW(MmPerUnitFromEndocanthions(set, 31.4), InvalidInput);
  set.landmarks[1].position = Eigen::Vector3d(1, 2, 3);
  EXPECT_THROW(MmPerUnitFromEndocanthions(set, 31.4), InvalidInput);
}

// "vertex": 4294967301 became vertex 5, 1e400 was exit 3 "internal error", a
// position 1 m away snapped silently; duplicate keys kept the last.
TEST(LandmarksHostile, IntegersBeyondRangeAreRefusedNotWrapped) {
  TempDir dir;
  for (const char* vertex : {"4294967301", "2147483648", "-1", "18446744073709551615", "1.5"}) {
    SCOPED_TRACE(vertex);
    ExpectBadLandmarks(dir,
                       std::string("{\"landmarks\": [{\"name\": \"pronasale\", \"vertex\": ") +
                           vertex + "}]}",
                       "vertex must be a whole number from 0 to 2147483647");
  }
}

TEST(LandmarksHostile, NumbersBeyondDoubleAreInvalidJson) {
  TempDir dir;
  ExpectBadLandmarks(dir, "{\"landmarks\": [{\"name\": \"p\", \"position\": [1e400, 0, 0]}]}",
                     "not valid JSON");
  ExpectBadLandmarks(dir, "{\"mm_per_unit\": 1e400, \"landmarks\": []}", "not valid JSON");
}

TEST(LandmarksHostile, DuplicateKeysAndDeepNestingAreRefused) {
  TempDir dir;
  ExpectBadLandmarks(dir,
                     "{\"landmarks\": [{\"name\": \"p\", \"vertex\": 1, \"vertex\": 2}]}",
                     "the key \"vertex\" appears twice");
  ExpectBadLandmarks(dir, std::string(100000, '[') + std::string(100000, ']'),
                     "nested deeper than 64 levels");
}

TEST(LandmarksHostile, APositionFarOffTheMeshIsRefused) {
  LandmarkSet set;
  set.landmarks = {{"pronasale", -1, Eigen::Vector3d(1000, 0, 0)}};  // 1 m from a 3 x 2 grid
  try {
    ResolveLandmarks(&set, Grid(), "grid");
    FAIL() << "a position 1000 units off a 3 x 2 grid was snapped to vertex " << set.landmarks[0].vertex;
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("pronasale lies 997"), std::string::npos) << e.what();
  }
  // Within three edges of the surface it snaps.
  set.landmarks = {{"pronasale", -1, Eigen::Vector3d(2.2, 0.9, 2.5)}};
  ResolveLandmarks(&set, Grid(), "grid");
  EXPECT_EQ(set.landmarks[0].vertex, 6);
}

}  // namespace
}  // namespace facecap
