// Helpers shared by the commands: CLI11 parsing into one error line, log level flags.
#pragma once

#include <CLI/CLI.hpp>

#include "core/log.h"

namespace facecap {

// Adds --quiet / --verbose to a command.
inline void AddLogFlags(CLI::App& app, bool* quiet, bool* verbose) {
  app.add_flag("-q,--quiet", *quiet, "Print only results and errors");
  app.add_flag("-v,--verbose", *verbose, "Print more detail");
}

inline void ApplyLogFlags(bool quiet, bool verbose) {
  SetLogLevel(quiet ? LogLevel::kQuiet : verbose ? LogLevel::kVerbose : LogLevel::kInfo);
}

// Parses; returns -1 to continue, else the exit code (0 after --help, 2 on a usage error with one
// line on stderr).
inline int ParseCommand(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::printf("%s", app.help().c_str());
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "facecap %s: error: %s (see --help)\n", app.get_name().c_str(), e.what());
    return 2;
  }
  return -1;
}

}  // namespace facecap
