#include "core/session_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <map>
#include <mutex>

#include "core/error.h"
#include "core/files.h"

namespace facecap {
namespace fs = std::filesystem;

namespace {

struct Held {
  int fd = -1;
  int count = 0;
  bool exclusive = false;
};

std::mutex g_mutex;
std::map<std::string, Held>& Registry() {
  static std::map<std::string, Held> registry;
  return registry;
}

std::string Holder(int fd) {
  char buffer[256] = {0};
  const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
  std::string text = n > 0 ? std::string(buffer, static_cast<size_t>(n)) : "";
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

void Refuse(int fd, const std::string& session, SessionAccess access, const std::string& command) {
  const std::string holder = Holder(fd);
  const std::string who = holder.empty() ? "another facecap command" : holder;
  throw InvalidInput("facecap " + command + " cannot " +
                     (access == SessionAccess::kWrite ? "write to " : "read ") + session + ": " +
                     who + " is " + (holder.empty() ? "using" : "writing to") +
                     " it (it holds .facecap-run.lock); wait for it or stop it");
}

void RecordHolder(int fd, const std::string& command) {
  const std::string text = "facecap " + command + " (pid " + std::to_string(::getpid()) + ")\n";
  if (::ftruncate(fd, 0) == 0) {
    const ssize_t ignored = ::pwrite(fd, text.data(), text.size(), 0);
    (void)ignored;
  }
}

}  // namespace

SessionLock::SessionLock(const std::string& session, SessionAccess access,
                         const std::string& command) {
  RequireFolder(session, "session folder");
  std::error_code ec;
  key_ = fs::weakly_canonical(fs::absolute(session), ec).string();
  if (ec) key_ = fs::absolute(session).lexically_normal().string();
  const std::string path = (fs::path(key_) / ".facecap-run.lock").string();
  const bool write = access == SessionAccess::kWrite;

  std::lock_guard<std::mutex> guard(g_mutex);
  auto it = Registry().find(key_);
  if (it != Registry().end()) {
    Held& h = it->second;
    if (write && !h.exclusive) {
      if (::flock(h.fd, LOCK_EX | LOCK_NB) != 0) Refuse(h.fd, session, access, command);
      h.exclusive = true;
      RecordHolder(h.fd, command);
    }
    ++h.count;
    held_ = true;
    return;
  }
  int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0 && !write) fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (!write) return;  // a session this user cannot write: nobody else writes it through us
    throw IoError("cannot lock " + session + ": cannot open " + path + ": " + ErrnoMessage(errno));
  }
  if (::flock(fd, (write ? LOCK_EX : LOCK_SH) | LOCK_NB) != 0) {
    const int error = errno;
    if (error == EWOULDBLOCK) {
      try {
        Refuse(fd, session, access, command);
      } catch (...) {
        ::close(fd);
        throw;
      }
    }
    ::close(fd);
    throw IoError("cannot lock " + path + ": " + ErrnoMessage(error));
  }
  if (write) RecordHolder(fd, command);
  Registry()[key_] = Held{fd, 1, write};
  held_ = true;
}

SessionLock::~SessionLock() {
  if (!held_) return;
  std::lock_guard<std::mutex> guard(g_mutex);
  auto it = Registry().find(key_);
  if (it == Registry().end()) return;
  if (--it->second.count > 0) return;
  if (it->second.exclusive && ::ftruncate(it->second.fd, 0) != 0) {
    // The holder's name stays in the file; harmless, the lock itself is released below.
  }
  ::close(it->second.fd);  // releases the flock
  Registry().erase(it);
}

}  // namespace facecap
