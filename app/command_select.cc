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
  using O = SelectOptions;
  SelectInputs inputs;
  StageFlags<O> flags;
  std::string session;
  double mm_per_unit = 0, intercanthal = 0;
  std::string frames;
  bool quiet = false, verbose = false, no_picture = false;
  app.add_option("SESSION", session, "Session folder (or its session.yaml)");
  auto* sequence = app.add_option(
      "--sequence", inputs.sequence,
      "A mesh (.ply/.obj), a folder of per-frame meshes, or a glob ('f/*.ply')");
  auto* cache =
      app.add_option("--cache", inputs.cache, "PC2 point cache with the frames of the --sequence mesh");
  auto* landmarks = app.add_option(
      "--landmarks", inputs.landmarks,
      "landmarks.json: characteristic points (endocanthion_left/right give the scale)");
  auto* scale = app.add_option("--mm-per-unit", mm_per_unit, "Millimetres per mesh unit");
  auto* ic = app.add_option("--intercanthal-mm", intercanthal,
                            "Intercanthal width for the scale (default: configs/anthropometry.yaml)");
  app.add_option("--population", inputs.population, "Population of configs/anthropometry.yaml");
  auto* points = flags.Add(app, "--points", "selection.num_points");
  auto* out = app.add_option("--out", inputs.out_dir, "Output folder");
  bool force = false;
  AddForceFlag(app, &force);
  flags.Add(app, "--strategy", "selection.strategy");
  flags.Add(app, "--quota", "selection.quota");
  app.add_option("--frames", frames, "Frame range a:b (half-open)");
  flags.Add(app, "--seed", "selection.seed");
  flags.Add(app, "--range-of-motion", "range_of_motion_mode");
  flags.Add(app, "--patch-mm", "analysis.curvature.patch_mm");
  flags.Add(app, "--max-rings", "analysis.curvature.max_rings");
  flags.Add(app, "--fit", "analysis.curvature.fit");
  flags.Add(app, "--param", "analysis.curvature.param");
  flags.Add(app, "--flat-sagitta-mm", "analysis.hk.flat_sagitta_mm");
  flags.Add(app, "--min-segment-mm2", "analysis.segmentation.min_area_mm2");
  flags.Add(app, "--greedy-base", "greedy.base_fraction");
  flags.Add(app, "--greedy-growth", "greedy.growth");
  flags.Add(app, "--greedy-spacing", "greedy.spacing");
  flags.Add(app, "--greedy-frames", "greedy.max_frames");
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
    const std::string population = inputs.population;
    inputs = SessionSelectInputs(run.folder);
    inputs.population = population;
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
  }
  if (scale->count() > 0) inputs.mm_per_unit = mm_per_unit;
  if (ic->count() > 0) inputs.intercanthal_mm = intercanthal;
  if (!frames.empty()) inputs.frames = FrameRange::Parse(frames);
  inputs.force = force;
  const SelectResult result = RunSelect(inputs, options);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/{feature_points.json,segments.ply,curvature.ply,report.json%s}\n",
              inputs.out_dir.c_str(), options.write_picture ? ",selection.png" : "");
  return 0;
}

}  // namespace facecap
