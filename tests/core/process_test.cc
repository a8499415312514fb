// Child processes (core/process.h) and the session lock (core/session_lock.h). Found in a review:
// facecap killed during COLMAP's poisson_mesher left COLMAP running, holding
// SESSION/.facecap-run.lock (the lock's descriptor was inherited), and the next run was refused
// until it ended.
#include "core/process.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/error.h"
#include "core/session_lock.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::TempDir;

std::vector<std::string> Environment() {
  std::vector<std::string> env;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) env.emplace_back(*e);
  return env;
}

// Whether process `pid` is gone (a zombie waiting for its reaper counts as gone).
bool Gone(pid_t pid) {
  if (::kill(pid, 0) != 0) return true;
  const std::string stat = ReadText("/proc/" + std::to_string(pid) + "/stat");
  const size_t close = stat.rfind(')');
  return close == std::string::npos || (close + 2 < stat.size() && stat[close + 2] == 'Z');
}

TEST(RunProcess, RunsTheProgramWithItsOutputInTheLog) {
  TempDir dir;
  const int fd = ::open(dir.File("log").c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  const ProcessResult ok = RunProcess({"sh", "-c", "echo out; echo err >&2; exit 3"}, Environment(), fd);
  ::close(fd);
  EXPECT_TRUE(ok.exited);
  EXPECT_EQ(ok.exit_code, 3);
  EXPECT_EQ(ok.Describe(), "exit status 3");
  EXPECT_EQ(ReadText(dir.File("log")), "out\nerr\n");
  try {
    RunProcess({"facecap-no-such-program"}, Environment(), 2, "the program is not installed");
    FAIL();
  } catch (const ExternalToolError& e) {
    EXPECT_EQ(std::string(e.what()), "the program is not installed");
  }
}

TEST(RunProcess, TheChildNeverHoldsTheSessionLock) {
  TempDir dir;
  const SessionLock lock(dir.path(), SessionAccess::kWrite, "test");
  const int fd = ::open(dir.File("fds").c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  RunProcess({"sh", "-c", "ls -l /proc/$$/fd"}, Environment(), fd);
  ::close(fd);
  const std::string fds = ReadText(dir.File("fds"));
  EXPECT_NE(fds.find("fds"), std::string::npos) << fds;  // the listing is there
  EXPECT_EQ(fds.find(".facecap-run.lock"), std::string::npos) << fds;
}

TEST(RunProcess, TheChildDiesWithFacecapAndTheLockIsFree) {
  TempDir dir;
  const std::string pid_file = dir.File("child.pid");
  const pid_t facecap = ::fork();
  ASSERT_GE(facecap, 0);
  if (facecap == 0) {
    // "facecap": takes the session lock, then runs a long program.
    try {
      const SessionLock lock(dir.path(), SessionAccess::kWrite, "run");
      RunProcess({"sh", "-c", "echo $$ > " + pid_file + ".tmp && mv " + pid_file + ".tmp " +
                                  pid_file + " && exec sleep 60"},
                 Environment(), 2);
    } catch (...) {
    }
    ::_exit(0);
  }
  pid_t child = 0;
  for (int i = 0; i < 500 && child == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (fs::exists(pid_file)) child = std::stoi(ReadText(pid_file));
  }
  ASSERT_GT(child, 0) << "the child never started";
  EXPECT_FALSE(Gone(child));
  ::kill(facecap, SIGKILL);  // as a user's kill -9, an OOM kill or a crash would
  ::waitpid(facecap, nullptr, 0);
  bool gone = false;
  for (int i = 0; i < 500 && !gone; ++i) {
    gone = Gone(child);
    if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(gone) << "the program facecap started outlived it";
  if (!gone) ::kill(child, SIGKILL);
  // The next command gets the lock at once.
  const int fd = ::open(dir.File(".facecap-run.lock").c_str(), O_RDWR | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  EXPECT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  ::close(fd);
}

TEST(SessionLock, WritersExcludeEachOtherReadersShare) {
  TempDir dir;
  const std::string lock_path = dir.File(".facecap-run.lock");
  {
    const SessionLock reader(dir.path(), SessionAccess::kRead, "export");
    // Another process's reader is fine, a writer is refused.
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CLOEXEC);
    EXPECT_EQ(::flock(fd, LOCK_SH | LOCK_NB), 0);
    ::flock(fd, LOCK_UN);
    EXPECT_NE(::flock(fd, LOCK_EX | LOCK_NB), 0);
    ::close(fd);
    // In this process it is reentrant, and a reader becomes a writer.
    const SessionLock writer(dir.path(), SessionAccess::kWrite, "run");
    EXPECT_EQ(ReadText(lock_path), "facecap run (pid " + std::to_string(::getpid()) + ")\n");
  }
  // Released: another process takes it.
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CLOEXEC);
  EXPECT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  try {
    const SessionLock refused(dir.path(), SessionAccess::kRead, "export");
    ADD_FAILURE() << "a reader got a session another process writes";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("facecap export cannot read"), std::string::npos)
        << e.what();
  }
  ::close(fd);
  EXPECT_THROW(SessionLock(dir.File("none"), SessionAccess::kWrite, "run"), IoError);
}

}  // namespace
}  // namespace facecap
