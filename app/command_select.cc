// `facecap select SESSION` (the selection stage on a session, options from session.yaml's
// select: section) and `facecap select --sequence ... --points N --out DIR` (on meshes one
// already has) (select/select_stage.h, pipeline/stage_options.h).
#include <cstdio>
#include <filesystem>
#include <optional>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "core/session_layout.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/stage_options.h"
#include "select/select_stage.h"

namespace facecap {

int RunSelectCommand(int argc, char** argv) {
  CLI::App app("Select N feature points on a face mesh sequence (the paper's sections "
               "\"Curvature-based segmentation\", \"Significance of range of motion\" and "
               "\"Vertices selection\"). N includes the characteristic points of --landmarks. "
               "With SESSION: on SESSION/reconstruct/sequence.ply + .pc2 with "
               "SESSION/landmarks/landmarks.json, into SESSION/select/ (as facecap run's select "
               "stage); " +
                   StageOptionsHelp("select") +
                   " Without SESSION: --sequence, --points and --out are needed.",
               "select");
  using O = SessionSelectOptions;
  SelectJob job;
  StageFlags<O> flags;
  std::string session;
  double mm_per_unit = 0, intercanthal = 0;
  std::string strategy = "paper", quota = "area", frames, rom = "auto", fit = "quadric",
              param = "projection";
  bool quiet = false, verbose = false, no_picture = false;
  app.add_option("SESSION", session, "Session folder (or its session.yaml)");
  auto* sequence = app.add_option(
      "--sequence", job.sequence,
      "A mesh (.ply/.obj), a folder of per-frame meshes, or a glob ('f/*.ply')");
  auto* cache =
      app.add_option("--cache", job.cache, "PC2 point cache with the frames of the --sequence mesh");
  auto* landmarks = app.add_option(
      "--landmarks", job.landmarks,
      "landmarks.json: characteristic points (endocanthion_left/right give the scale)");
  auto* scale = app.add_option("--mm-per-unit", mm_per_unit, "Millimetres per mesh unit");
  auto* ic = app.add_option("--intercanthal-mm", intercanthal,
                            "Intercanthal width for the scale (default: configs/anthropometry.yaml)");
  app.add_option("--population", job.population, "Population of configs/anthropometry.yaml");
  auto* points = flags.Add(app, "--points", [](O& o) -> auto& { return o.selection.num_points; },
                           "N, including the characteristic points (SESSION: default 500)");
  auto* out = app.add_option("--out", job.out_dir, "Output folder");
  bool force = false;
  AddForceFlag(app, &force);
  flags.OnGiven(app.add_option("--strategy", strategy,
                               "paper, fps (farthest-point), random or rom-greedy (the layout for "
                               "the training-free interpolant; needs the range of motion)")
                    ->capture_default_str(),
                [&strategy](O& o) { o.selection.strategy = ParseSelectionStrategy(strategy); });
  flags.OnGiven(app.add_option("--quota", quota, "Segment quotas by area (the paper) or motion")
                    ->capture_default_str(),
                [&quota](O& o) { o.selection.quota = ParseQuotaMode(quota); });
  app.add_option("--frames", frames, "Frame range a:b (half-open)");
  flags.Add(app, "--seed", [](O& o) -> auto& { return o.selection.seed; },
            "Seed of the random strategy");
  flags.OnGiven(
      app.add_option("--range-of-motion", rom, "Edge refinement over the frames: auto, on or off")
          ->capture_default_str(),
      [&rom](O& o) { o.range_of_motion_mode = ParseRangeOfMotionMode(rom); });
  flags.Add(app, "--patch-mm", [](O& o) -> auto& { return o.analysis.curvature.patch_mm; },
            "Curvature patch size, mm");
  flags.Add(app, "--max-rings", [](O& o) -> auto& { return o.analysis.curvature.max_rings; },
            "Largest curvature patch");
  flags.OnGiven(
      app.add_option("--fit", fit, "Curvature polynomial: quadric or cubic")->capture_default_str(),
      [&fit](O& o) { o.analysis.curvature.fit = ParseCurvatureFit(fit); });
  flags.OnGiven(app.add_option("--param", param, "Parameterization: projection or intrinsic")
                    ->capture_default_str(),
                [&param](O& o) { o.analysis.curvature.param = ParseParameterization(param); });
  flags.Add(app, "--flat-sagitta-mm", [](O& o) -> auto& { return o.analysis.hk.flat_sagitta_mm; },
            "HK zero bands: curvature whose sagitta over the patch is below this is zero");
  flags.Add(app, "--min-segment-mm2",
            [](O& o) -> auto& { return o.analysis.segmentation.min_area_mm2; },
            "Segments smaller than this merge into a neighbour");
  flags.Add(app, "--greedy-base", [](O& o) -> auto& { return o.greedy.base_fraction; },
            "rom-greedy: share of N placed as farthest points first");
  flags.Add(app, "--greedy-growth", [](O& o) -> auto& { return o.greedy.growth; },
            "rom-greedy: each round grows the layout by at most this factor");
  flags.Add(app, "--greedy-spacing", [](O& o) -> auto& { return o.greedy.spacing; },
            "rom-greedy: points of one round at least this many mean spacings apart");
  flags.Add(app, "--greedy-frames", [](O& o) -> auto& { return o.greedy.max_frames; },
            "rom-greedy: frames its residual is measured on, at most");
  flags.OnGiven(app.add_flag("--no-picture", no_picture, "Do not render selection.png"),
                [](O& o) { o.write_picture = false; });
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  O options;
  std::optional<SessionLock> lock;
  if (!session.empty()) {
    lock.emplace(SessionFolderArg(session), SessionAccess::kWrite, "select");
    for (CLI::Option* given : {sequence, cache, landmarks, out}) {
      if (given->count() > 0) {
        std::fprintf(stderr,
                     "facecap select: error: %s goes without SESSION (a session reads "
                     "SESSION/reconstruct/ and SESSION/landmarks/ and writes SESSION/select/)\n",
                     given->get_name().c_str());
        return 2;
      }
    }
    // session.yaml's select: section (checked as facecap run checks it), then the flags.
    const RunSession run = OpenRunSession(session);
    options = run.config.select;
    flags.Apply(&options);
    for (const SessionFile input :
         {SessionFile::kSequence, SessionFile::kSequenceCache, SessionFile::kLandmarks}) {
      const std::string path = SessionPath(run.folder, input);
      if (!std::filesystem::is_regular_file(path)) {
        throw IoError(path + " is missing (" +
                      (FolderOf(input) == SessionFolder::kReconstruct ? "facecap reconstruct"
                                                                      : "facecap landmarks") +
                      " writes it)");
      }
    }
    const std::string population = job.population;
    job = SessionSelectJob(run.folder, options);
    job.population = population;
  } else {
    for (CLI::Option* needed : {sequence, points, out}) {
      if (needed->count() == 0) {
        std::fprintf(stderr,
                     "facecap select: error: %s is required without SESSION (see --help)\n",
                     needed->get_name().c_str());
        return 2;
      }
    }
    options = flags.Defaults();
    ApplySelectOptions(options, &job);
  }
  if (scale->count() > 0) job.mm_per_unit = mm_per_unit;
  if (ic->count() > 0) job.intercanthal_mm = intercanthal;
  if (!frames.empty()) job.frames = FrameRange::Parse(frames);
  job.force = force;
  const SelectResult result = RunSelectJob(job);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/{feature_points.json,segments.ply,curvature.ply,report.json%s}\n",
              job.out_dir.c_str(), job.write_picture ? ",selection.png" : "");
  return 0;
}

}  // namespace facecap
