// Writing files so that an interrupted or failed write never leaves a half-written output, and
// a write that failed is never reported as done: every output is written under a temporary name
// in its folder, each write is checked, the file is flushed, fsync'd and closed with the result
// checked, then renamed onto its name, and the folder is fsync'd. Every error names the file and
// gives the operating system's reason ("cannot write out/c.ply: No space left on device").
//
// Output folders (who may write where) are core/output_folder.h; reading files that must be
// regular files with a useful message when they are not is RequireRegularFile below.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <ostream>
#include <string>

namespace facecap {

// A temporary path beside `path` that keeps its extension (writers choose the format by it),
// e.g. "out/mesh.ply" -> "out/.mesh.facecap-tmp-1234-0.ply".
std::string TemporaryPathFor(const std::string& path);

// An output file written under TemporaryPathFor(path) and renamed onto `path` by Commit().
// Writes go through stream() (buffered; the first failing write records the OS's error and
// sets badbit) or Write(). Commit() flushes, fsyncs and closes the file, checking each step,
// renames it onto `path` and fsyncs the folder; it throws IoError with the OS's reason, and
// then, as when the object is destroyed without Commit(), the temporary file is removed and an
// existing file at `path` is left untouched.
class AtomicFile {
 public:
  // Throws IoError when the folder does not exist or the temporary file cannot be created.
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream();
  void Write(const void* data, size_t size);
  void Commit();
  const std::string& path() const { return path_; }

 private:
  class Buffer;
  std::string path_, tmp_;
  std::unique_ptr<Buffer> buffer_;
  std::unique_ptr<std::ostream> stream_;
  bool committed_ = false;
};

// Writes `path` through an AtomicFile: write(stream), then Commit(). If write throws, nothing is
// left and the exception propagates. Throws IoError.
void WriteAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// Writes `text` to `path` atomically. Throws IoError.
void WriteTextAtomically(const std::string& path, const std::string& text);

// For writers that insist on a file name (a video encoder, an external program): calls
// write(tmp_path), then checks that tmp_path is a regular file, fsyncs it, renames it onto `path`
// and fsyncs the folder. The writer must report its own failures by throwing (the caller checks
// what such writers wrote, e.g. by reading it back); on any exception the temporary file is
// removed. Throws IoError.
void WriteAtomicallyViaPath(const std::string& path,
                            const std::function<void(const std::string& tmp_path)>& write);

// fsyncs a folder so that renames and new names in it are durable. Throws IoError.
void SyncFolder(const std::string& folder);

// Lowercase extension without the dot ("PLY" -> "ply"); empty when there is none.
std::string FileExtension(const std::string& path);

// Whether `path` is a regular file (following symbolic links).
bool FileExists(const std::string& path);

// Throws IoError unless `path` is a regular file, saying what it is instead: "video X does not
// exist", "video X is a folder, not a file", "video X is a character device, not a regular
// file". `what` names the role ("video", "point cache"), may be empty.
void RequireRegularFile(const std::string& path, const std::string& what);

// The same for a folder: "session folder X does not exist", "... X is a file, not a folder".
void RequireFolder(const std::string& path, const std::string& what);

// The OS's message for errno `error` ("No space left on device").
std::string ErrnoMessage(int error);

// `path` as a user knows it: every temporary name in it (a staging folder
// ".select.facecap-tmp-12-0", a file ".mesh.facecap-tmp-12-3.ply") shown as the name it will
// take ("select", "mesh.ply"). For messages.
std::string ShownPath(const std::string& path);

}  // namespace facecap
