// A real client: Blender 3.4 in background mode imports facecap's .glb (vertex count, shape
// keys, the animation's frame range, the morph-target playback at key frames) and reads the PC2
// through a Mesh Cache modifier (evaluated positions against facecap's own within 1e-4 mm).
// Skipped only where Blender is not installed (Debian: apt-get install blender).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/log.h"
#include "export/export_stage.h"
#include "tests/export/export_fixture.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

using testing::TempDir;

bool HaveBlender() { return std::system("command -v blender >/dev/null 2>&1") == 0; }

TEST(ExportBlender, GlbAndPc2PlayInBlender) {
  if (!HaveBlender()) {
    GTEST_SKIP() << "blender is not installed: apt-get install blender (scripts/setup.sh does)";
  }
  TempDir dir;
  const MeshSequence s = testing::WriteTinySession(dir.File("s"), 25.0);
  ExportInputs inputs;
  inputs.session = dir.File("s");
  ExportOptions options;
  options.formats = "pc2,glb";
  RunExport(inputs, options);

  Stopwatch watch;
  const std::string script = std::string(FACECAP_SOURCE_DIR) + "/tests/export/blender_check.py";
  const std::string command = "blender -b --factory-startup --python-exit-code 1 --python " +
                              script + " -- " + dir.File("s/export/sequence.glb") + " " +
                              dir.File("s/export/sequence.pc2") + " 25 " + dir.File("b.json") +
                              " 0 1 2 3 4 > " + dir.File("blender.log") + " 2>&1";
  const int code = std::system(command.c_str());
  std::ifstream log(dir.File("blender.log"));
  const std::string log_text((std::istreambuf_iterator<char>(log)),
                             std::istreambuf_iterator<char>());
  ASSERT_EQ(code, 0) << log_text;
  std::printf("blender: %.1f s\n", watch.Seconds());
  std::ifstream in(dir.File("b.json"));
  ASSERT_TRUE(in) << log_text;
  const nlohmann::json r = nlohmann::json::parse(in);

  EXPECT_EQ(r["mesh_objects"], 1);
  EXPECT_EQ(r["vertices"], s.num_vertices());  // no vertex split on import
  EXPECT_EQ(r["polygons"], 40);
  EXPECT_EQ(r["shape_keys"], 5);  // the basis and one per frame after the first
  // Keys at t = i / 25 s in a 25 fps scene: the importer puts them on Blender frames 0..4
  // (t * fps), the frames at which the Mesh Cache below reads the same samples.
  EXPECT_EQ(r["frame_range"], nlohmann::json::array({0.0, 4.0})) << r["frame_range"];

  // Morph playback: Blender frame i shows facecap frame i, in metres, with the importer's
  // axis conversion (glTF +y up -> Blender +z up: (x, y, z) -> (x, -z, y)).
  for (int i : {0, 2, 4}) {
    const auto& got = r["animated"][std::to_string(i)];
    ASSERT_EQ(int(got.size()), s.num_vertices());
    double worst = 0;
    for (int v = 0; v < s.num_vertices(); ++v) {
      const auto x = s.Frame(i).row(v).cast<double>() * 1e-3;
      worst = std::max({worst, std::abs(got[size_t(v)][0].get<double>() - x(0)),
                        std::abs(got[size_t(v)][1].get<double>() + x(2)),
                        std::abs(got[size_t(v)][2].get<double>() - x(1))});
    }
    EXPECT_LT(worst, 1e-6) << "glb frame " << i;  // metres: 1e-3 mm
  }
  // Mesh Cache (PC2, default time mode): scene frame f reads sample f - frame_start (0).
  for (int f : {0, 1, 3, 4}) {
    const auto& got = r["cached"][std::to_string(f)];
    ASSERT_EQ(int(got.size()), s.num_vertices());
    double worst = 0;
    for (int v = 0; v < s.num_vertices(); ++v) {
      for (int c = 0; c < 3; ++c) {
        worst = std::max(
            worst, std::abs(got[size_t(v)][size_t(c)].get<double>() - double(s.Frame(f)(v, c))));
      }
    }
    EXPECT_LT(worst, 1e-4) << "PC2 sample " << f;  // millimetres
  }
}

}  // namespace
}  // namespace facecap
