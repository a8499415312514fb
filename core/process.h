// Running another program (COLMAP) as a child process that cannot outlive facecap: no shell,
// stdin from /dev/null, stdout and stderr into a log file, its own process group, and
// PR_SET_PDEATHSIG so that the kernel kills it when facecap dies (killed, crashed or
// interrupted) instead of leaving it running with the session's files open. facecap's own file
// descriptors (the session lock among them) are close-on-exec, so the child never holds them.
#pragma once

#include <string>
#include <vector>

namespace facecap {

struct ProcessResult {
  bool exited = false;  // ended by exit(); else killed by a signal
  int exit_code = 0;    // when exited
  int signal = 0;       // when not exited
  // "exit status 1", "killed by signal 9"
  std::string Describe() const;
};

// Runs argv[0] (looked up in PATH) with `argv` and the environment `env` ("NAME=value"), its
// output appended to the open descriptor `output_fd`, and waits for it. Throws
// ExternalToolError when the program cannot be started (`missing_message` when it is not found,
// if given), and never returns before the child has ended.
ProcessResult RunProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env,
                         int output_fd, const std::string& missing_message = "");

}  // namespace facecap
