// `facecap run` end to end on natural skin: the small synthetic session of
// tests/support/small_session.h, rendered as configs/synth/natural.yaml renders (no make-up
// speckle, pores, mottling, stubble, subsurface softening, one key light with cast shadows and a
// specular sheen, unequal exposure and white balance, MJPEG video, motion blur). Before the
// coarse-to-fine stereo and the filling, the reference mesh was a patch beside the nose and the
// chain stopped at landmarks ("no inner eye corners"). Every stage must now run; the reference
// mesh must cover the face well enough for the landmarks, mark what it filled, and stay
// within its measured accuracy of the truth.
//
// Measured (natural.yaml's seed 1): reference RMS 0.73 mm (the 4 212 measured vertices 0.66, the
// 1 788 filled 0.89; 35 % of the area filled), coverage 46 % of the seen face, inner eye
// corners 37.9 mm apart against 37.35 true; the last frame's drift 2.7 mm (tracking on natural
// skin is not solved: not asserted here).
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "synth/synth_session.h"
#include "tests/support/session_text.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

TEST(RunNaturalSkin, EveryStageRunsAndTheFilledSurfaceIsMarked) {
  testing::TempDir dir;
  const std::string s = dir.File("s");
  SynthOptions options = LoadSynthConfig(std::string(FACECAP_SOURCE_DIR) +
                                             "/configs/synth/natural.yaml",
                                         testing::SmallSessionOptions());
  ASSERT_EQ(options.skin.speckle_coverage, 0.0) << "natural.yaml must turn the speckle off";
  options.texture_size = 2048;  // pores are a tenth of a pixel at 640x480 either way
  RunSynthSession(options, s);
  testing::AppendSmallStageOptions(s, /*check_rig=*/false);
  std::string out;
  ASSERT_EQ(testing::RunFacecap("run " + s, &out), 0) << out;
  for (const char* stage : {"capture", "reconstruct", "landmarks", "select", "retarget",
                            "animate", "evaluate", "export", "report"}) {
    EXPECT_EQ(testing::StageStatus(out, stage), "ran") << stage << "\n" << out;
  }

  const nlohmann::json rec =
      nlohmann::json::parse(testing::ReadText(s + "/reconstruct/reconstruct.json"));
  const int vertices = rec.at("vertices").get<int>();
  const int filled = rec.at("filled_vertices").get<int>();
  EXPECT_GT(filled, 0) << "natural skin leaves gaps the filling spans";
  EXPECT_LT(filled, vertices / 2);
  EXPECT_GT(rec.at("filled_area_fraction").get<double>(), 0.0);
  // Tracking on natural skin: most vertices have no texture for the flow's 7x7 patch (15 %
  // with data here; TrackingOptions::large_patch_radius_px is the opt-in remedy). Printed, not
  // a goal yet, so not asserted.
  double coverage = 0.0;
  for (const auto& f : rec.at("frames")) coverage += f.at("coverage").get<double>();
  coverage /= std::max<size_t>(1, rec.at("frames").size());
  std::printf("tracking: mean coverage %.3f\n", coverage);

  const nlohmann::json ev = nlohmann::json::parse(
      testing::ReadText(s + "/evaluation/reconstruct/evaluation.json"));
  const nlohmann::json& ref = ev.at("reference");
  EXPECT_EQ(ref.at("filled_vertices").get<int>(), filled);
  EXPECT_EQ(ref.at("measured_vertices").get<int>() + filled, vertices);
  EXPECT_LT(ref.at("geometry").at("rms_mm").get<double>(), 0.95);
  EXPECT_LT(ref.at("geometry_measured").at("rms_mm").get<double>(), 0.85);
  EXPECT_GT(ref.at("coverage").get<double>(), 0.3);

  // The inner eye corners were found on the mesh; their distance (the scale) is the true one
  // within 2 mm.
  const nlohmann::json lm =
      nlohmann::json::parse(testing::ReadText(s + "/landmarks/landmarks.json"));
  const nlohmann::json truth =
      nlohmann::json::parse(testing::ReadText(s + "/ground_truth/landmarks.json"));
  auto inner = [](const nlohmann::json& j) {
    Eigen::Vector3d l = Eigen::Vector3d::Zero(), r = Eigen::Vector3d::Zero();
    int found = 0;
    for (const auto& m : j.at("landmarks")) {
      const auto p = m.at("position");
      const Eigen::Vector3d v(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      if (m.at("name") == "endocanthion_left") l = v, ++found;
      if (m.at("name") == "endocanthion_right") r = v, ++found;
    }
    EXPECT_EQ(found, 2);
    return (l - r).norm();
  };
  const double measured = inner(lm), expected = inner(truth);
  std::printf("inner eye corners %.2f mm apart, true %.2f\n", measured, expected);
  EXPECT_NEAR(measured, expected, 2.0);
}

}  // namespace
}  // namespace facecap
