// `facecap synth`: a synthetic capture session with exact ground truth (synth/synth_session.h).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "synth/synth_session.h"

namespace facecap {

int RunSynthCommand(int argc, char** argv) {
  CLI::App app("Render a synthetic capture session: the canonical face performing FACS-like "
               "expressions, filmed by a calibrated arc of cameras into video files, a ChArUco "
               "calibration take, a sync flash, and the exact ground truth (rig, every vertex in "
               "every frame, landmarks, expression weights) in SESSION/ground_truth.",
               "synth");
  std::string out_dir, config, size;
  int cameras = 0, frames = 0, vertices = 0;
  long long seed = -1;
  bool overwrite = false, quiet = false, verbose = false;
  app.add_option("--out", out_dir, "Session folder to create")->required();
  app.add_option("--config", config,
                 "Synth config (configs/synth/default.yaml is the built-in demo; "
                 "configs/synth/hd.yaml 8 cameras at 1280x1024); without one, the defaults");
  app.add_option("--cameras", cameras, "Number of cameras (1 to 16), overrides the config");
  app.add_option("--size", size, "Image size WxH, e.g. 640x480, overrides the config");
  app.add_option("--frames", frames, "Frames of the performance, overrides the config");
  app.add_option("--vertices", vertices, "Approximate vertex count of the face");
  app.add_option("--seed", seed, "Seed of every random choice");
  app.add_flag("--overwrite", overwrite, "Replace an existing session folder (once complete)");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  SynthOptions options = config.empty() ? SynthOptions() : LoadSynthConfig(config);
  if (cameras != 0) options.rig.camera_count = cameras;
  if (!size.empty()) {
    int w = 0, h = 0;
    char x = 0, rest = 0;
    if (std::sscanf(size.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || (x != 'x' && x != 'X')) {
      throw InvalidInput("--size must be WIDTHxHEIGHT, e.g. 640x480, got '" + size + "'");
    }
    options.rig.width = w;
    options.rig.height = h;
  }
  if (frames != 0) options.frames = frames;
  if (vertices != 0) options.vertices = vertices;
  if (seed >= 0) {
    if (seed > 0xffffffffLL) throw InvalidInput("--seed must be below 2^32");
    options.seed = static_cast<uint32_t>(seed);
  }
  options.Check();
  const SynthSummary summary = RunSynthSession(options, out_dir, overwrite);
  if (!quiet) std::printf("%s", summary.ToText().c_str());
  std::printf("wrote %s (session.yaml, videos/, ground_truth/)\n", out_dir.c_str());
  return 0;
}

}  // namespace facecap
