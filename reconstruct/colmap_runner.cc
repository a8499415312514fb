#include "reconstruct/colmap_runner.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/log.h"
#include "core/process.h"
#include "reconstruct/colmap_internal.h"

extern char** environ;

namespace facecap {

using colmap_internal::Short;
using colmap_internal::Trim;

namespace {

// The last `count` non-empty lines of a file (at most its last 64 KiB are read).
std::vector<std::string> LastLines(const std::string& path, int count) {
  std::ifstream in(path, std::ios::binary);
  if (!in || count <= 0) return {};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - 65536);
  in.seekg(start);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> lines;
  std::istringstream stream(text);
  std::string line;
  while (std::getline(stream, line)) {
    // Progress bars and carriage returns: keep what follows the last '\r'.
    const size_t cr = line.find_last_of('\r', line.size() >= 1 ? line.size() - 1 : 0);
    if (cr != std::string::npos && cr + 1 < line.size()) line = line.substr(cr + 1);
    line = Trim(line);
    if (!line.empty()) lines.push_back(line);
  }
  if (static_cast<int>(lines.size()) > count) lines.erase(lines.begin(), lines.end() - count);
  return lines;
}

bool NeedsQuoting(const std::string& s) {
  if (s.empty()) return true;
  for (const char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_-./=:,+@%", c))) return true;
  }
  return false;
}

std::string Quote(const std::string& s) {
  if (!NeedsQuoting(s)) return s;
  std::string quoted = "'";
  for (const char c : s) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

}  // namespace

const OptionTable<ColmapRunOptions>& ColmapRunOptions::Describe() {
  using O = ColmapRunOptions;
  static const OptionTable<O> table =
      OptionTable<O>().Add("executable", &O::executable,
                           "the COLMAP program (a name in PATH or a path), for every COLMAP step");
  return table;
}

void ColmapRunOptions::Check() const {
  if (executable.empty()) throw InvalidInput("ColmapRunOptions.executable is empty");
  if (error_log_lines < 0 || error_log_lines > 100) {
    throw InvalidInput("ColmapRunOptions.error_log_lines must be in [0, 100], got " +
                       std::to_string(error_log_lines));
  }
}

std::string ColmapCommandLine(const std::string& executable, const std::string& command,
                              const ColmapArguments& arguments) {
  std::string line = Quote(executable) + " " + Quote(command);
  for (const auto& [name, value] : arguments) line += " --" + name + " " + Quote(value);
  return line;
}

void RunColmap(const std::string& command, const ColmapArguments& arguments,
               const std::string& log_path, const ColmapRunOptions& options) {
  options.Check();
  if (command.empty()) throw InvalidInput("RunColmap: the COLMAP command is empty");
  std::vector<std::string> args = {options.executable, command};
  for (const auto& [name, value] : arguments) {
    if (name.empty()) throw InvalidInput("RunColmap: an option of `" + command + "` has no name");
    args.push_back("--" + name);
    args.push_back(value);
  }
  const std::string line = ColmapCommandLine(options.executable, command, arguments);
  LogInfo(line);

  const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw IoError("cannot write the COLMAP log " + log_path + ": " + std::strerror(errno));
  }
  const std::string header = "$ " + line + "\n";
  if (::write(fd, header.data(), header.size()) != static_cast<ssize_t>(header.size())) {
    ::close(fd);
    throw IoError("cannot write the COLMAP log " + log_path + ": " + std::strerror(errno));
  }

  // The environment: ours, with Qt told to need no display, and OpenMP threads that sleep
  // rather than spin while they wait (on two shared cores poisson_mesher took 98 s with two
  // spinning threads, 5 s with passive ones), unless the caller chose a policy.
  std::vector<std::string> env;
  bool wait_policy = false;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    if (std::strncmp(*e, "QT_QPA_PLATFORM=", 16) == 0) continue;
    wait_policy = wait_policy || std::strncmp(*e, "OMP_WAIT_POLICY=", 16) == 0;
    env.emplace_back(*e);
  }
  env.emplace_back("QT_QPA_PLATFORM=offscreen");
  if (!wait_policy) env.emplace_back("OMP_WAIT_POLICY=PASSIVE");
  const Stopwatch watch;
  ProcessResult result;
  try {
    result = RunProcess(args, env, fd,
                        "COLMAP is not installed: `" + options.executable +
                            "` was not found (run scripts/setup.sh, which installs the Debian "
                            "package colmap, or set the path of the COLMAP program)");
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  LogVerbose("colmap " + command + " finished in " + Short(watch.Seconds(), 2) + " s");
  if (result.exited && result.exit_code == 0) return;

  std::string what = result.Describe();
  if (result.exited && result.exit_code == 134) what += ", an abort";
  std::string tail;
  for (const std::string& l : LastLines(log_path, options.error_log_lines)) {
    tail += (tail.empty() ? "" : " | ") + l;
  }
  throw ExternalToolError("COLMAP failed (" + what + "): " + line + "; last output: " +
                          (tail.empty() ? "(none)" : tail) + "; full log: " + log_path);
}

}  // namespace facecap
