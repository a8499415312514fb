#include "tests/support/small_disk.h"

#include <signal.h>
#include <stdlib.h>
#include <sys/mount.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>

namespace facecap::testing {

SmallDisk::SmallDisk(long bytes) {
  std::string pattern = (std::filesystem::temp_directory_path() / "facecap-disk-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
  const std::string options = "size=" + std::to_string(bytes) + ",mode=0777";
  mounted_ = ::mount("tmpfs", path_.c_str(), "tmpfs", 0, options.c_str()) == 0;
}

SmallDisk::~SmallDisk() {
  if (mounted_) ::umount2(path_.c_str(), MNT_DETACH);
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

FileSizeLimit::FileSizeLimit(long bytes) {
  getrlimit(RLIMIT_FSIZE, &saved_);
  saved_handler_ = signal(SIGXFSZ, SIG_IGN);
  rlimit limit = saved_;
  limit.rlim_cur = static_cast<rlim_t>(bytes);
  setrlimit(RLIMIT_FSIZE, &limit);
}

FileSizeLimit::~FileSizeLimit() {
  setrlimit(RLIMIT_FSIZE, &saved_);
  signal(SIGXFSZ, saved_handler_);
}

std::string ShellFileSizeLimit(long bytes) {
  return "trap '' XFSZ; ulimit -f " + std::to_string((bytes + 1023) / 1024) + "; ";
}

}  // namespace facecap::testing
