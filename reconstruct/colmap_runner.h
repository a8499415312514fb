// Running COLMAP (version 3.8, driven through its command line only): `colmap COMMAND --name
// value ...` as a child process without a shell, everything it prints kept in a log file, and
// errors that quote the command line, the exit status and the log's last lines. What is run lives
// beside this: the sparse text model in reconstruct/colmap_model.h, the rig check in
// reconstruct/rig_check.h, fusion and meshing in reconstruct/colmap_dense.h.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/option_table.h"

namespace facecap {

struct ColmapRunOptions {
  // The COLMAP program: a name looked up in PATH, or a path.
  std::string executable = "colmap";
  // How many lines of COLMAP's output an error message quotes (0 to 100).
  int error_log_lines = 6;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<ColmapRunOptions>& Describe();
};

// Options of one COLMAP command, each passed as `--name value`, in order.
using ColmapArguments = std::vector<std::pair<std::string, std::string>>;

// Runs `colmap <command> --name value ...` as a child process (posix_spawn, no shell) with the
// environment of this process plus QT_QPA_PLATFORM=offscreen and OMP_WAIT_POLICY=PASSIVE (unless
// already set: spinning OpenMP threads made poisson_mesher 20x slower on two busy cores), and
// stdin from /dev/null. Logs the full command line (LogInfo) and its duration (LogVerbose), and
// writes the command line as the first line of `log_path`, followed by everything COLMAP prints
// (stdout and stderr). Throws ExternalToolError when the program is not
// found (naming scripts/setup.sh, which installs it), cannot be started, exits with a non-zero
// status or is killed by a signal (COLMAP's glog checks abort: exit 134); the message carries the
// command line, the exit status, the log's path and its last lines. Throws IoError when the log
// cannot be created (e.g. its folder is missing), InvalidInput for an empty command.
void RunColmap(const std::string& command, const ColmapArguments& arguments,
               const std::string& log_path, const ColmapRunOptions& options = {});

// The command line RunColmap runs, for messages: `colmap command --name value ...`, with
// arguments containing spaces or quotes single-quoted.
std::string ColmapCommandLine(const std::string& executable, const std::string& command,
                              const ColmapArguments& arguments);

}  // namespace facecap
