#include <cstdio>

#include "app/cli_common.h"
#include "app/commands.h"
#include "select/select_stage.h"

namespace facecap {

int RunSelectCommand(int argc, char** argv) {
  CLI::App app("Select N feature points on a face mesh sequence (the paper's sections "
               "\"Curvature-based segmentation\", \"Significance of range of motion\" and "
               "\"Vertices selection\"). N includes the characteristic points of --landmarks.",
               "select");
  SelectJob job;
  double mm_per_unit = 0, intercanthal = 0;
  std::string strategy = "paper", quota = "area", frames, rom = "auto", fit = "quadric",
              param = "projection";
  bool quiet = false, verbose = false, no_picture = false;
  app.add_option("--sequence", job.sequence,
                 "A mesh (.ply/.obj), a folder of per-frame meshes, or a glob ('f/*.ply')")
      ->required();
  app.add_option("--cache", job.cache, "PC2 point cache with the frames of the --sequence mesh");
  app.add_option("--landmarks", job.landmarks,
                 "landmarks.json: characteristic points (endocanthion_left/right give the scale)");
  auto* scale = app.add_option("--mm-per-unit", mm_per_unit, "Millimetres per mesh unit");
  auto* ic = app.add_option("--intercanthal-mm", intercanthal,
                            "Intercanthal width for the scale (default: configs/anthropometry.yaml)");
  app.add_option("--population", job.population, "Population of configs/anthropometry.yaml");
  app.add_option("--points", job.selection.num_points, "N, including the characteristic points")
      ->required();
  app.add_option("--out", job.out_dir, "Output folder")->required();
  app.add_option("--strategy", strategy, "paper, fps (farthest-point) or random")
      ->capture_default_str();
  app.add_option("--quota", quota, "Segment quotas by area (the paper) or motion")
      ->capture_default_str();
  app.add_option("--frames", frames, "Frame range a:b (half-open)");
  app.add_option("--seed", job.selection.seed, "Seed of the random strategy")->capture_default_str();
  app.add_option("--range-of-motion", rom, "Edge refinement over the frames: auto, on or off")
      ->capture_default_str();
  app.add_option("--patch-mm", job.analysis.curvature.patch_mm, "Curvature patch size, mm")
      ->capture_default_str();
  app.add_option("--max-rings", job.analysis.curvature.max_rings, "Largest curvature patch")
      ->capture_default_str();
  app.add_option("--fit", fit, "Curvature polynomial: quadric or cubic")->capture_default_str();
  app.add_option("--param", param, "Parameterization: projection or intrinsic")
      ->capture_default_str();
  app.add_option("--flat-sagitta-mm", job.analysis.hk.flat_sagitta_mm,
                 "HK zero bands: curvature whose sagitta over the patch is below this is zero")
      ->capture_default_str();
  app.add_option("--min-segment-mm2", job.analysis.segmentation.min_area_mm2,
                 "Segments smaller than this merge into a neighbour")
      ->capture_default_str();
  app.add_flag("--no-picture", no_picture, "Do not render selection.png");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  if (scale->count() > 0) job.mm_per_unit = mm_per_unit;
  if (ic->count() > 0) job.intercanthal_mm = intercanthal;
  if (!frames.empty()) job.frames = FrameRange::Parse(frames);
  job.selection.strategy = ParseSelectionStrategy(strategy);
  job.selection.quota = ParseQuotaMode(quota);
  job.range_of_motion_mode = ParseRangeOfMotionMode(rom);
  job.analysis.curvature.fit = ParseCurvatureFit(fit);
  job.analysis.curvature.param = ParseParameterization(param);
  job.write_picture = !no_picture;
  const SelectResult result = RunSelectJob(job);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/{feature_points.json,segments.ply,curvature.ply,report.json%s}\n",
              job.out_dir.c_str(), no_picture ? "" : ",selection.png");
  return 0;
}

}  // namespace facecap
