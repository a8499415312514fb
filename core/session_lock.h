// One lock per session folder (SESSION/.facecap-run.lock, flock): every command that writes into
// a session holds it exclusively for its whole run, a command that only reads a session holds
// it shared, so that no command reads a stage's output while another replaces it and no two
// commands write one session at once. The lock is taken without waiting: a second command is
// refused with one line naming the holder. Its descriptor is close-on-exec, so child processes
// (COLMAP) never hold it; it is released when the holder exits, however it ends.
//
// Within one process the lock is reentrant: `facecap run` holds it and the stages it calls take
// it again without blocking themselves.
#pragma once

#include <string>

namespace facecap {

enum class SessionAccess { kRead, kWrite };

class SessionLock {
 public:
  // Throws InvalidInput when another process holds the lock in a conflicting mode ("facecap run
  // (pid 1234) is writing to SESSION; wait for it or stop it"), IoError when the lock file cannot
  // be opened (for kWrite; a read-only session is read without a lock).
  SessionLock(const std::string& session, SessionAccess access, const std::string& command);
  ~SessionLock();
  SessionLock(const SessionLock&) = delete;
  SessionLock& operator=(const SessionLock&) = delete;

 private:
  std::string key_;
  bool held_ = false;
};

}  // namespace facecap
