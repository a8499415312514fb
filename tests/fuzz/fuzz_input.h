// Shared by the libFuzzer targets (tests/fuzz/fuzz_*.cc): the readers under test take a file path,
// so each input is written to a per-process file under /dev/shm (or $TMPDIR when /dev/shm is
// missing) with the name the reader expects (x.ply, session.yaml, ...), removed at exit. A process
// that crashed, timed out or ended as libFuzzer's fork-mode jobs do (_Exit) leaves its folder: the
// next target to start removes the folders of processes that no longer run.
//
// Expected outcome for bad input: a facecap::Error (core/error.h). Any other exception escapes
// LLVMFuzzerTestOneInput and aborts the run (a finding), like a crash, a sanitizer report, a leak,
// a timeout (-timeout) or memory beyond -rss_limit_mb / -malloc_limit_mb.
#pragma once

#include <dirent.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/stat.h>

#include "core/error.h"

namespace facecap::fuzz {

class InputFile {
 public:
  // `name`: the file's name inside the per-process folder ("x.ply", "session.yaml").
  explicit InputFile(const std::string& name) {
    const char* base = "/dev/shm";
    struct stat st;
    if (stat(base, &st) != 0 || !S_ISDIR(st.st_mode)) {
      base = std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp";
    }
    RemoveStale(base);
    dir_ = std::string(base) + "/facecap_fuzz_" + std::to_string(getpid());
    mkdir(dir_.c_str(), 0700);
    path_ = dir_ + "/" + name;
  }
  ~InputFile() {
    std::remove(path_.c_str());
    rmdir(dir_.c_str());
  }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // Writes the input (replacing the previous one) and returns the path.
  const std::string& Write(const uint8_t* data, size_t size) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) {
      std::perror(path_.c_str());
      std::abort();  // the harness itself failed: not a finding of the reader
    }
    if (size > 0 && std::fwrite(data, 1, size, f) != size) {
      std::perror(path_.c_str());
      std::abort();
    }
    std::fclose(f);
    return path_;
  }
  const std::string& path() const { return path_; }
  const std::string& dir() const { return dir_; }

 private:
  // Removes BASE/facecap_fuzz_PID (and the files in it) for every PID that is not running.
  static void RemoveStale(const std::string& base) {
    const std::string prefix = "facecap_fuzz_";
    DIR* d = opendir(base.c_str());
    if (!d) return;
    while (const dirent* entry = readdir(d)) {
      const std::string name = entry->d_name;
      if (name.compare(0, prefix.size(), prefix) != 0) continue;
      const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
      if (pid <= 0 || kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
      const std::string dir = base + "/" + name;
      if (DIR* inner = opendir(dir.c_str())) {
        while (const dirent* file = readdir(inner)) {
          if (file->d_name[0] != '.') std::remove((dir + "/" + file->d_name).c_str());
        }
        closedir(inner);
      }
      rmdir(dir.c_str());
    }
    closedir(d);
  }

  std::string dir_;
  std::string path_;
};

// Called with the facecap::Error a reader threw: prints it when FACECAP_FUZZ_VERBOSE is set
// (for triage: build-fuzz/fuzz/fuzz_ply FILE... shows what each input was refused for).
inline void Rejected(const facecap::Error& error) {
  static const bool verbose = std::getenv("FACECAP_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "facecap::Error: %s\n", error.what());
}

}  // namespace facecap::fuzz
