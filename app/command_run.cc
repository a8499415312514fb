// `facecap run SESSION`: the whole chain on one session folder, resumable (pipeline/pipeline.h,
// pipeline/pipeline_stages.h), and `facecap config`: the stage sections of a session config
// (pipeline/run_config.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "core/error.h"
#include "core/session_layout.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/run_config.h"

namespace facecap {

int RunRunCommand(int argc, char** argv) {
  CLI::App app(
      "Run the chain on one session folder: capture -> reconstruct -> landmarks -> select -> "
      "evaluate (when the session has ground truth) -> report. Options come from the stage "
      "sections of SESSION/session.yaml (facecap config --print-defaults lists them); the "
      "resolved config is written back there. A stage whose inputs and options are unchanged "
      "since it last completed is skipped. Logs to SESSION/run.log; the report is "
      "SESSION/report/index.html.",
      "run");
  std::string session, from, only;
  bool quiet = false, verbose = false;
  app.add_option("SESSION", session, "Session folder or its session.yaml")->required();
  app.add_option("--from", from, "Run this stage and every later one, whatever changed");
  app.add_option("--only", only, "Run only this stage, whatever changed");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  ApplyLogFlags(quiet, verbose);

  // No other command may work on the session meanwhile (core/session_lock.h); then everything
  // is read and checked before any work.
  const SessionLock lock(SessionFolderArg(session), SessionAccess::kWrite, "run");
  const RunSession run = OpenRunSession(session);
  // Every stage reads SESSION/session.yaml (landmarks and evaluate take the folder).
  if (std::filesystem::path(run.config_path).filename() !=
      RelativePath(SessionFile::kSessionYaml)) {
    throw InvalidInput(run.config_path +
                       ": facecap run works on a session folder, whose config "
                       "is its session.yaml: copy this file to " +
                       SessionPath(run.folder, SessionFile::kSessionYaml));
  }
  const std::vector<PipelineStage> stages = FacecapStages();
  SetLogFile(run.folder + "/run.log");
  std::string command = "facecap run";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  LogToFile("==== " + command + " (pid " + std::to_string(getpid()) + ")");
  if (WriteResolvedConfig(run)) LogInfo("wrote the resolved config to " + run.config_path);
  PipelineRunOptions options;
  options.from = from;
  options.only = only;
  options.quiet = quiet;
  PipelineReport report;
  try {
    report = RunPipeline(stages, run.Context(), options);
  } catch (const Error& e) {
    LogToFile(std::string("error: ") + e.what());
    throw;
  }
  const std::string text = report.ToText();
  LogToFile(text);
  if (!quiet) std::printf("stages:\n%s", text.c_str());
  std::printf("report: %s/report/index.html\n", run.folder.c_str());
  SetLogFile("");
  return 0;
}

int RunConfigCommand(int argc, char** argv) {
  CLI::App app(
      "The stage sections of a session config (session.yaml): every key maps onto a field of "
      "the stage's Options struct.",
      "config");
  bool print_defaults = false;
  std::string check;
  app.add_flag("--print-defaults", print_defaults,
               "Print every key of every stage section with its default and comment");
  app.add_option("--check", check,
                 "Check a session config (its session and stage sections) and print it resolved");
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  if (print_defaults == !check.empty()) {
    std::fprintf(stderr, "facecap config: error: give --print-defaults or --check FILE\n");
    return 2;
  }
  if (print_defaults) {
    std::printf(
        "# Stage sections of a session config (SESSION/session.yaml), with their defaults.\n"
        "# Each key is a field of the stage's Options struct; every key is optional.\n%s",
        RunConfigYaml(RunConfig{}, true).c_str());
    return 0;
  }
  const RunSession run = OpenRunSession(check);
  std::printf("%s", RunConfigYaml(run.config, true).c_str());
  std::printf("%s: ok\n", run.config_path.c_str());
  return 0;
}

}  // namespace facecap
