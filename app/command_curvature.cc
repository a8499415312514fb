#include <cstdio>
#include <optional>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/curvature_stage.h"

namespace facecap {

int RunCurvatureCommand(int argc, char** argv) {
  CLI::App app("Per-vertex curvature over adaptive N-ring patches (the paper's section "
               "\"Curvature-based segmentation\"). Writes a PLY with float vertex properties H, K, "
               "k1, k2 in inverse mesh units (convex = positive) and uchar `rings`.",
               "curvature");
  CurvatureJob job;
  double mm_per_unit = 0, intercanthal = 0;
  std::string fit = "quadric", param = "projection";
  bool quiet = false, verbose = false;
  app.add_option("mesh", job.mesh_path, "Input mesh (.ply or .obj)")->required();
  app.add_option("--out", job.out_path, "Output PLY")->required();
  auto* scale = app.add_option("--mm-per-unit", mm_per_unit, "Millimetres per mesh unit");
  app.add_option("--landmarks", job.landmarks_path,
                 "landmarks.json with endocanthion_left/right (scale from the inner eye corners)")
      ->excludes(scale);
  auto* ic = app.add_option("--intercanthal-mm", intercanthal,
                            "Intercanthal width for the landmark scale (default: configs/"
                            "anthropometry.yaml)");
  app.add_option("--population", job.population,
                 "Population of configs/anthropometry.yaml for the intercanthal width");
  app.add_option("--patch-mm", job.options.patch_mm,
                 "Largest edge-path distance from a vertex to its patch, mm")
      ->capture_default_str();
  app.add_option("--max-rings", job.options.max_rings, "Never grow a patch beyond this many rings")
      ->capture_default_str();
  app.add_option("--fit", fit, "Polynomial: quadric or cubic")->capture_default_str();
  app.add_option("--param", param, "Parameterization: projection or intrinsic (Desbrun)")
      ->capture_default_str();
  app.add_option("--weight-sigma", job.options.weight_sigma,
                 "Gaussian weights, sigma as a fraction of the patch radius (0 = uniform)")
      ->capture_default_str();
  app.add_flag("--ascii", job.ascii, "Write an ASCII PLY (default binary)");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  if (scale->count() > 0) job.mm_per_unit = mm_per_unit;
  if (ic->count() > 0) job.intercanthal_mm = intercanthal;
  job.options.fit = ParseCurvatureFit(fit);
  job.options.param = ParseParameterization(param);
  const CurvatureSummary summary = RunCurvatureJob(job);
  if (!quiet) std::printf("%s", summary.ToText().c_str());
  std::printf("wrote %s\n", job.out_path.c_str());
  return 0;
}

}  // namespace facecap
