#include "core/files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <streambuf>
#include <system_error>
#include <utility>
#include <vector>

#include "core/error.h"

namespace facecap {
namespace fs = std::filesystem;

std::string ErrnoMessage(int error) { return std::strerror(error); }

std::string ShownPath(const std::string& path) {
  std::string shown;
  size_t begin = 0;
  while (begin <= path.size()) {
    size_t end = path.find('/', begin);
    if (end == std::string::npos) end = path.size();
    std::string part = path.substr(begin, end - begin);
    const size_t tag = part.find(".facecap-tmp-");
    if (!part.empty() && part[0] == '.' && tag != std::string::npos && tag > 1) {
      size_t rest = tag + 13;
      while (rest < part.size() && (std::isdigit(static_cast<unsigned char>(part[rest])) ||
                                    part[rest] == '-')) {
        ++rest;
      }
      part = part.substr(1, tag - 1) + part.substr(rest);
    }
    shown += part;
    if (end == path.size()) break;
    shown += '/';
    begin = end + 1;
  }
  return shown;
}

std::string TemporaryPathFor(const std::string& path) {
  static std::atomic<int> counter{0};
  const fs::path p(path);
  const std::string name = "." + p.stem().string() + ".facecap-tmp-" + std::to_string(getpid()) +
                           "-" + std::to_string(counter++) + p.extension().string();
  return (p.parent_path() / name).string();
}

namespace {

// The folder of `path` ("." for a bare name).
std::string ParentOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void RequireParentFolder(const std::string& path) {
  const std::string parent = ParentOf(path);
  struct stat st;
  if (::stat(parent.c_str(), &st) != 0) {
    throw IoError("cannot write " + ShownPath(path) + ": folder " + ShownPath(parent) +
                  " does not exist");
  }
  if (!S_ISDIR(st.st_mode)) {
    throw IoError("cannot write " + ShownPath(path) + ": " + ShownPath(parent) + " is not a folder");
  }
}

// Writes all of data to fd, retrying short writes and EINTR; returns 0 or the errno.
int WriteAll(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    data += n;
    size -= static_cast<size_t>(n);
  }
  return 0;
}

// fsync + close with both results checked; returns 0 or the first errno.
int SyncAndClose(int fd) {
  int error = 0;
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) error = errno;
  if (::close(fd) != 0 && error == 0 && errno != EINTR) error = errno;
  return error;
}

}  // namespace

void SyncFolder(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open folder " + ShownPath(folder) + ": " + ErrnoMessage(errno));
  // Some file systems refuse fsync on a folder (EINVAL); the rename is then as durable as it gets.
  if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
    const int error = errno;
    ::close(fd);
    throw IoError("cannot sync folder " + ShownPath(folder) + ": " + ErrnoMessage(error));
  }
  ::close(fd);
}

// A stream buffer over a file descriptor that remembers the first write error.
class AtomicFile::Buffer : public std::streambuf {
 public:
  explicit Buffer(int fd) : fd_(fd), data_(1 << 16) {
    setp(data_.data(), data_.data() + data_.size());
  }
  int fd() const { return fd_; }
  int error() const { return error_; }
  // Writes what is buffered; false on an error (recorded).
  bool Drain() {
    const size_t n = static_cast<size_t>(pptr() - pbase());
    if (n > 0 && error_ == 0) error_ = WriteAll(fd_, pbase(), n);
    setp(data_.data(), data_.data() + data_.size());
    return error_ == 0;
  }
  void Release() { fd_ = -1; }

 protected:
  int_type overflow(int_type c) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  std::streamsize xsputn(const char* s, std::streamsize count) override {
    if (error_ != 0) return 0;
    const size_t n = static_cast<size_t>(count);
    if (n <= static_cast<size_t>(epptr() - pptr())) {
      std::memcpy(pptr(), s, n);
      pbump(static_cast<int>(n));
      return count;
    }
    if (!Drain()) return 0;
    if (n < data_.size() / 2) {
      std::memcpy(pptr(), s, n);
      pbump(static_cast<int>(n));
      return count;
    }
    error_ = WriteAll(fd_, s, n);
    return error_ == 0 ? count : 0;
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  int fd_;
  std::vector<char> data_;
  int error_ = 0;
};

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  RequireParentFolder(path_);
  tmp_ = TemporaryPathFor(path_);
  const int fd = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot write " + ShownPath(path_) + ": " + ErrnoMessage(errno));
  buffer_ = std::make_unique<Buffer>(fd);
  stream_ = std::make_unique<std::ostream>(buffer_.get());
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (buffer_ && buffer_->fd() >= 0) ::close(buffer_->fd());
  ::unlink(tmp_.c_str());
}

std::ostream& AtomicFile::stream() { return *stream_; }

void AtomicFile::Write(const void* data, size_t size) {
  stream_->write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

void AtomicFile::Commit() {
  if (committed_) return;
  stream_->flush();
  buffer_->Drain();
  int error = buffer_->error();
  if (error == 0 && stream_->bad()) error = EIO;
  const int fd = buffer_->fd();
  buffer_->Release();
  const int close_error = SyncAndClose(fd);
  if (error == 0) error = close_error;
  if (error != 0) {
    ::unlink(tmp_.c_str());
    committed_ = true;  // nothing left to clean up
    throw IoError("cannot write " + ShownPath(path_) + ": " + ErrnoMessage(error));
  }
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int rename_error = errno;
    ::unlink(tmp_.c_str());
    committed_ = true;
    throw IoError("cannot write " + ShownPath(path_) + ": " + ErrnoMessage(rename_error));
  }
  committed_ = true;
  SyncFolder(ParentOf(path_));
}

void WriteAtomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  AtomicFile file(path);
  write(file.stream());
  file.Commit();
}

void WriteTextAtomically(const std::string& path, const std::string& text) {
  AtomicFile file(path);
  file.Write(text.data(), text.size());
  file.Commit();
}

void WriteAtomicallyViaPath(const std::string& path,
                            const std::function<void(const std::string&)>& write) {
  RequireParentFolder(path);
  const std::string tmp = TemporaryPathFor(path);
  const std::string shown = ShownPath(path);
  try {
    write(tmp);
    struct stat st;
    if (::lstat(tmp.c_str(), &st) != 0) {
      throw IoError("cannot write " + shown + ": the writer left no file (" + ErrnoMessage(errno) +
                    ")");
    }
    if (!S_ISREG(st.st_mode)) throw IoError("cannot write " + shown + ": the writer left no file");
    const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError("cannot write " + shown + ": " + ErrnoMessage(errno));
    if (const int error = SyncAndClose(fd); error != 0) {
      throw IoError("cannot write " + shown + ": " + ErrnoMessage(error));
    }
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
      throw IoError("cannot write " + shown + ": " + ErrnoMessage(errno));
    }
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  SyncFolder(ParentOf(path));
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

namespace {

std::string KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a named pipe (FIFO)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISREG(mode)) return "a file";
  return "not a regular file";
}

std::string Named(const std::string& what, const std::string& path) {
  return what.empty() ? path : what + " " + path;
}

}  // namespace

void RequireRegularFile(const std::string& path, const std::string& what) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    const int error = errno;
    if (error == ENOENT || error == ENOTDIR) throw IoError(Named(what, path) + " does not exist");
    throw IoError("cannot read " + Named(what, path) + ": " + ErrnoMessage(error));
  }
  if (S_ISREG(st.st_mode)) return;
  throw IoError(Named(what, path) + " is " + KindOf(st.st_mode) + ", not a regular file");
}

void RequireFolder(const std::string& path, const std::string& what) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    const int error = errno;
    if (error == ENOENT || error == ENOTDIR) throw IoError(Named(what, path) + " does not exist");
    throw IoError("cannot open " + Named(what, path) + ": " + ErrnoMessage(error));
  }
  if (S_ISDIR(st.st_mode)) return;
  throw IoError(Named(what, path) + " is " + KindOf(st.st_mode) + ", not a folder");
}

}  // namespace facecap
