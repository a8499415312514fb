// A fresh temporary folder per test, removed afterwards.
#pragma once

#include <set>
#include <string>

namespace facecap::testing {

class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  // path() + "/" + name
  std::string File(const std::string& name) const;

 private:
  std::string path_;
};

// The names of a folder's entries (empty when it cannot be listed): to prove that nothing was
// left behind or lost.
std::set<std::string> FolderEntries(const std::string& folder);

// Runs the facecap binary with arguments (a shell command line); returns the exit code and
// fills `output` with stdout and stderr combined.
int RunFacecap(const std::string& arguments, std::string* output);

// The facecap binary the tests run: FACECAP_TEST_BINARY when set (another build, for
// comparisons), else the one this build made.
std::string FacecapBinary();

// The same after a shell prefix ("trap '' XFSZ; ulimit -f 100; ", "cd X && ").
int RunFacecapAfter(const std::string& shell_prefix, const std::string& arguments,
                    std::string* output);

}  // namespace facecap::testing
