// `facecap export` as a user runs it: a tiny session in, the files out; bad input ends in one
// error line, a non-zero exit and no output folder.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/export/export_fixture.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

TEST(ExportCommand, OneErrorLineAndNonZeroExit) {
  TempDir dir;
  testing::WriteTinySession(dir.File("s"));
  std::string out;
  EXPECT_EQ(testing::RunFacecap("export " + dir.File("s") + " --format c3d,pc2,glb", &out), 0)
      << out;
  EXPECT_NE(out.find("sequence.glb"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(dir.File("s/export/feature_points.c3d")));

  EXPECT_EQ(testing::RunFacecap(
                "export " + dir.File("s") + " --format c3d,fbx --out " + dir.File("x"), &out),
            1);
  EXPECT_EQ(out,
            "facecap export: error: unknown export format 'fbx': use c3d, pc2, glb, obj or "
            "ply\n");
  std::ofstream(dir.File("big.json")) << R"({"points": [{"vertex": 99}]})";
  EXPECT_EQ(testing::RunFacecap("export " + dir.File("s") + " --format c3d --out " + dir.File("x") +
                                    " --feature-points " + dir.File("big.json"),
                                &out),
            1);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_NE(out.find("belong to another mesh"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir.File("x")));
}

}  // namespace
}  // namespace facecap
