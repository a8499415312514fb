// Helpers shared by the commands: CLI11 parsing into one error line, log level flags.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

#include "core/log.h"
#include "core/session_lock.h"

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

// The session folder a SESSION argument names (the folder, or its session.yaml).
inline std::string SessionFolderArg(const std::string& session_or_yaml) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(session_or_yaml, ec)) {
    const std::filesystem::path parent = std::filesystem::path(session_or_yaml).parent_path();
    return parent.empty() ? "." : parent.string();
  }
  return session_or_yaml;
}

// Adds --force (write into an --out folder that holds other files, beside them).
inline void AddForceFlag(CLI::App& app, bool* force) {
  app.add_flag("--force", *force,
               "Write into an existing --out folder that holds files facecap did not write, "
               "beside them (facecap never deletes or replaces a file it did not write)");
}

}  // namespace facecap
