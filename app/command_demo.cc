// The built-in demo, `facecap demo`: the default synthetic capture session
// (configs/synth/default.yaml: the canonical face through the range of motion, four calibrated
// cameras, a calibration take, exact ground truth) rendered into OUT/session unless it is there,
// then the whole chain on it (`facecap run OUT/session`). scripts/demo.sh is setup + this.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/session_layout.h"
#include "synth/synth_session.h"

namespace facecap {

int RunDemoCommand(int argc, char** argv) {
  CLI::App app("The built-in demo: render the default synthetic capture session (the canonical "
               "face through a range of motion, filmed by four calibrated cameras, with a "
               "calibration take and exact ground truth) into OUT/session unless it is there, "
               "then run the whole chain on it (facecap run OUT/session). Running it again "
               "skips every stage whose inputs and options are unchanged.",
               "demo");
  std::string out_dir = "demo";
  std::string config = std::string(FACECAP_SOURCE_DIR) + "/configs/synth/default.yaml";
  bool quiet = false, verbose = false, fresh = false;
  app.add_option("--out", out_dir, "Output folder; the session is OUT/session")
      ->capture_default_str();
  app.add_option("--config", config, "Synth config of the session")->capture_default_str();
  app.add_flag("--fresh", fresh, "Render the session again even when OUT/session exists");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  const std::string session = out_dir + "/session";
  if (fresh || !std::filesystem::exists(SessionPath(session, SessionFile::kSessionYaml))) {
    // The shipped default config holds the defaults of SynthOptions: a binary moved away from
    // the source tree renders the same session without it.
    const bool shipped = !app.get_option("--config")->count();
    const SynthOptions options = shipped && !std::filesystem::exists(config)
                                     ? SynthOptions()
                                     : LoadSynthConfig(config);
    std::filesystem::create_directories(out_dir);
    const SynthSummary synth = RunSynthSession(options, session, /*overwrite=*/true);
    if (!quiet) std::printf("synthetic session:\n%s\n", synth.ToText().c_str());
  } else if (!quiet) {
    std::printf("using the session in %s (--fresh renders it again)\n", session.c_str());
  }

  std::vector<std::string> args = {"run", session};
  if (quiet) args.push_back("--quiet");
  if (verbose) args.push_back("--verbose");
  std::vector<char*> run_argv;
  for (std::string& a : args) run_argv.push_back(a.data());
  run_argv.push_back(nullptr);
  return RunRunCommand(static_cast<int>(args.size()), run_argv.data());
}

}  // namespace facecap
