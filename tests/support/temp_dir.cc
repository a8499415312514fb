#include "tests/support/temp_dir.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#ifndef FACECAP_BINARY
#define FACECAP_BINARY "facecap"
#endif

namespace facecap::testing {

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "facecap-test-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string TempDir::File(const std::string& name) const { return path_ + "/" + name; }

std::set<std::string> FolderEntries(const std::string& folder) {
  std::set<std::string> names;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    names.insert(it->path().filename().string());
  }
  return names;
}

std::string FacecapBinary() {
  const char* other = std::getenv("FACECAP_TEST_BINARY");
  return other != nullptr && *other != '\0' ? other : FACECAP_BINARY;
}

int RunFacecap(const std::string& arguments, std::string* output) {
  return RunFacecapAfter("", arguments, output);
}

int RunFacecapAfter(const std::string& shell_prefix, const std::string& arguments,
                    std::string* output) {
  const std::string command = shell_prefix + FacecapBinary() + " " + arguments + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buffer;
  output->clear();
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) output->append(buffer.data(), n);
  const int status = pclose(pipe);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace facecap::testing
