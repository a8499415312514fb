// Writing files so that an interrupted or failed write never leaves a half-written output:
// write under a temporary name in the same folder, rename when complete.
#pragma once

#include <functional>
#include <string>

namespace facecap {

// A temporary path beside `path` that keeps its extension (writers choose the format by it),
// e.g. "out/mesh.ply" -> "out/.mesh.facecap-tmp-1234.ply".
std::string TemporaryPathFor(const std::string& path);

// Calls write(tmp_path), then renames tmp_path to path. If write throws, the temporary file is
// removed and the exception propagates; an existing file at `path` is left untouched.
// Throws IoError when the folder does not exist or the rename fails.
void WriteAtomically(const std::string& path, const std::function<void(const std::string&)>& write);

// Writes `text` to `path` atomically (WriteAtomically). Throws IoError.
void WriteTextAtomically(const std::string& path, const std::string& text);

// Lowercase extension without the dot ("PLY" -> "ply"); empty when there is none.
std::string FileExtension(const std::string& path);

bool FileExists(const std::string& path);

// A stage's output folder written as a whole: files go into a temporary folder beside `path`
// (".NAME.facecap-tmp-PID"), and Commit() replaces `path` with it (an existing folder there is
// moved aside first and removed afterwards), so that `path` only ever holds a complete output.
// Without Commit() (an exception on the way) the destructor removes the temporary folder and
// `path` is left as it was. Throws IoError when the parent folder does not exist or a rename
// fails.
class StagingFolder {
 public:
  explicit StagingFolder(std::string path);
  ~StagingFolder();
  StagingFolder(const StagingFolder&) = delete;
  StagingFolder& operator=(const StagingFolder&) = delete;

  // The temporary folder (created empty) and a path inside it.
  const std::string& dir() const { return tmp_; }
  std::string File(const std::string& name) const { return tmp_ + "/" + name; }
  void Commit();

 private:
  std::string path_;
  std::string tmp_;
  bool committed_ = false;
};

}  // namespace facecap
