// A full disk for the tests of facecap's writes (a full disk truncated files and
// facecap said "wrote"). SmallDisk mounts a tmpfs of a few megabytes where the machine allows
// mounting (root, as in CI); FileSizeLimit makes every write past a size fail with EFBIG in
// this process and the programs it starts (RLIMIT_FSIZE, SIGXFSZ ignored), which needs no
// privilege: the tests use the first where they can and the second otherwise.
#pragma once

#include <sys/resource.h>

#include <string>

namespace facecap::testing {

class SmallDisk {
 public:
  // Mounts a tmpfs of `bytes` at a new temporary folder; ok() is false when mounting is not
  // allowed here (then nothing was mounted).
  explicit SmallDisk(long bytes);
  ~SmallDisk();
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  bool ok() const { return mounted_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool mounted_ = false;
};

class FileSizeLimit {
 public:
  explicit FileSizeLimit(long bytes);
  ~FileSizeLimit();
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit saved_{};
  void (*saved_handler_)(int) = nullptr;
};

// A shell prefix that runs the command after it with writes limited to `bytes` per file
// ("trap '' XFSZ; ulimit -f N; "), for tests that run the facecap binary.
std::string ShellFileSizeLimit(long bytes);

}  // namespace facecap::testing
