#include "core/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

std::string ProcessResult::Describe() const {
  if (exited) return "exit status " + std::to_string(exit_code);
  return "killed by signal " + std::to_string(signal);
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env,
                         int output_fd, const std::string& missing_message) {
  if (argv.empty() || argv[0].empty()) throw InvalidInput("RunProcess: no program given");
  // Everything the child needs is prepared before fork: after it, only async-signal-safe calls.
  std::vector<std::string> args = argv, vars = env;
  std::vector<char*> c_argv, c_env;
  for (std::string& s : args) c_argv.push_back(s.data());
  c_argv.push_back(nullptr);
  for (std::string& s : vars) c_env.push_back(s.data());
  c_env.push_back(nullptr);

  // The child reports a failed exec through this pipe (close-on-exec: closed by a good exec).
  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0) {
    throw ExternalToolError("cannot start `" + argv[0] + "`: " + ErrnoMessage(errno));
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int error = errno;
    ::close(report[0]);
    ::close(report[1]);
    throw ExternalToolError("cannot start `" + argv[0] + "`: " + ErrnoMessage(error));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // facecap died before the line above
    const int in = ::open("/dev/null", O_RDONLY);
    if (in >= 0) ::dup2(in, 0);
    ::dup2(output_fd, 1);
    ::dup2(output_fd, 2);
    ::execvpe(c_argv[0], c_argv.data(), c_env.data());
    const int error = errno;
    ssize_t ignored = ::write(report[1], &error, sizeof error);
    (void)ignored;
    ::_exit(127);
  }
  ::close(report[1]);
  int exec_error = 0;
  ssize_t n;
  do {
    n = ::read(report[0], &exec_error, sizeof exec_error);
  } while (n < 0 && errno == EINTR);
  ::close(report[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      ::kill(-pid, SIGKILL);
      throw ExternalToolError("lost the process of `" + argv[0] + "`: " + ErrnoMessage(errno));
    }
  }
  if (n == static_cast<ssize_t>(sizeof exec_error)) {
    if (exec_error == ENOENT) {
      throw ExternalToolError(missing_message.empty() ? "`" + argv[0] + "` was not found"
                                                      : missing_message);
    }
    throw ExternalToolError("cannot start `" + argv[0] + "`: " + ErrnoMessage(exec_error));
  }
  ProcessResult result;
  result.exited = WIFEXITED(status);
  result.exit_code = result.exited ? WEXITSTATUS(status) : 0;
  result.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return result;
}

}  // namespace facecap
