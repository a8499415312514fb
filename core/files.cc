#include "core/files.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <utility>

#include "core/error.h"

namespace facecap {
namespace fs = std::filesystem;

std::string TemporaryPathFor(const std::string& path) {
  static std::atomic<int> counter{0};
  const fs::path p(path);
  const std::string name = "." + p.stem().string() + ".facecap-tmp-" + std::to_string(getpid()) +
                           "-" + std::to_string(counter++) + p.extension().string();
  return (p.parent_path() / name).string();
}

void WriteAtomically(const std::string& path,
                     const std::function<void(const std::string&)>& write) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent)) {
    throw IoError("cannot write " + path + ": folder " + parent.string() + " does not exist");
  }
  const std::string tmp = TemporaryPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw IoError("cannot write " + path + ": " + ec.message());
  }
}

std::string FileExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool FileExists(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

void WriteTextAtomically(const std::string& path, const std::string& text) {
  WriteAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw IoError("cannot write " + path);
  });
}

StagingFolder::StagingFolder(std::string path) : path_(std::move(path)) {
  while (path_.size() > 1 && path_.back() == '/') path_.pop_back();
  const fs::path p(path_);
  const fs::path parent = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(parent)) {
    throw IoError("cannot write " + path_ + ": folder " + parent.string() + " does not exist");
  }
  tmp_ = (parent / ("." + p.filename().string() + ".facecap-tmp-" + std::to_string(getpid())))
             .string();
  std::error_code ec;
  fs::remove_all(tmp_, ec);
  fs::create_directories(tmp_, ec);
  if (ec) throw IoError("cannot create " + tmp_ + ": " + ec.message());
}

StagingFolder::~StagingFolder() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove_all(tmp_, ignored);
}

void StagingFolder::Commit() {
  const fs::path p(path_);
  const fs::path old = p.parent_path() /
                       ("." + p.filename().string() + ".facecap-old-" + std::to_string(getpid()));
  std::error_code ec;
  fs::remove_all(old, ec);
  if (fs::exists(p)) {
    fs::rename(p, old, ec);
    if (ec) throw IoError("cannot replace " + path_ + ": " + ec.message());
  }
  fs::rename(tmp_, p, ec);
  if (ec) {
    std::error_code ignored;
    if (fs::exists(old)) fs::rename(old, p, ignored);  // put the previous output back
    throw IoError("cannot write " + path_ + ": " + ec.message());
  }
  committed_ = true;
  fs::remove_all(old, ec);
}

}  // namespace facecap
