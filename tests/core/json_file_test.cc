// Strict JSON reading and the timings split (core/json_file.h).
#include "core/json_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using nlohmann::json;

std::string ParseError(const std::string& text) {
  try {
    ParseJsonText(text, "x.json");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(JsonFile, RefusesDuplicateKeysDeepNestingAndHugeNumbers) {
  EXPECT_EQ(ParseJsonText("{\"a\": {\"b\": [1, 2]}, \"c\": \"[{\"}", "x.json")["a"]["b"][1], 2);
  EXPECT_NE(ParseError("{\"a\": 1, \"a\": 2}").find("the key \"a\" appears twice"), std::string::npos);
  EXPECT_NE(ParseError("[{\"a\": 1}, {\"b\": {\"b\": 1, \"b\": 2}}]").find("\"b\" appears twice"),
            std::string::npos);
  // The same key in two objects is fine.
  EXPECT_EQ(ParseError("[{\"a\": 1}, {\"a\": 2}]"), "");
  EXPECT_NE(ParseError(std::string(65, '[') + std::string(65, ']')).find("deeper than 64"),
            std::string::npos);
  EXPECT_EQ(ParseError(std::string(64, '[') + std::string(64, ']')), "");
  // Brackets inside strings do not count.
  EXPECT_EQ(ParseError("[\"" + std::string(100, '[') + "\"]"), "");
  EXPECT_NE(ParseError("{\"a\": 1e400}").find("not valid JSON"), std::string::npos);
  EXPECT_NE(ParseError("{\"a\": ").find("x.json: not valid JSON"), std::string::npos);
}

TEST(JsonFile, TimingsSplitOutAndMergeBack) {
  const json doc = {{"frames", 6},
                    {"seconds", {{"total", 1.5}}},
                    {"rows", {{{"n", 1}, {"seconds", {{"fit", 0.2}}}}, {{"n", 2}}}},
                    {"rom", {{"timings_s", {{"frames", 0.1}}}, {"kept", 3}}},
                    {"goals", {{{"figure", "rms"}, {"unit", "mm"}}, {{"figure", "time"}, {"unit", "s"}}}}};
  json figures = doc;
  const json timings = SplitTimings(&figures);
  EXPECT_EQ(figures, json({{"frames", 6},
                           {"rows", {{{"n", 1}}, {{"n", 2}}}},
                           {"rom", {{"kept", 3}}},
                           {"goals", {{{"figure", "rms"}, {"unit", "mm"}}}}}));
  EXPECT_EQ(timings["seconds"]["total"], 1.5);
  EXPECT_EQ(timings["rows"][0]["seconds"]["fit"], 0.2);
  EXPECT_TRUE(timings["rows"][1].is_null());
  EXPECT_EQ(timings["rom"]["timings_s"]["frames"], 0.1);
  EXPECT_EQ(timings["goals"][0]["figure"], "time");
  json merged = figures;
  MergeTimings(&merged, timings);
  EXPECT_EQ(merged["seconds"], doc["seconds"]);
  EXPECT_EQ(merged["rows"], doc["rows"]);
  EXPECT_EQ(merged["rom"], doc["rom"]);
  EXPECT_EQ(merged["goals"].size(), 2u);
  json none = {{"a", 1}};
  EXPECT_TRUE(SplitTimings(&none).is_null());
}

TEST(JsonFile, WritesTheTimingsBesideTheFigures) {
  testing::TempDir dir;
  WriteJsonWithTimings(dir.File("r.json"), json({{"a", 1}, {"seconds", {{"t", 2.0}}}}), 1);
  EXPECT_EQ(ParseJsonText(testing::ReadText(dir.File("r.json")), "r.json"), json({{"a", 1}}));
  EXPECT_EQ(ReadJsonFile(dir.File("r.timings.json"), "timings")["seconds"]["t"], 2.0);
  EXPECT_EQ(TimingsPathFor("a/b/evaluation.json"), "a/b/evaluation.timings.json");
  WriteJsonWithTimings(dir.File("plain.json"), json({{"a", 1}}), 1);
  EXPECT_FALSE(std::filesystem::exists(dir.File("plain.timings.json")));
  EXPECT_THROW(ReadJsonFile(dir.File("none.json"), "x"), IoError);
}

}  // namespace
}  // namespace facecap
