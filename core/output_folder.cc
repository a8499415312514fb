#include "core/output_folder.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <system_error>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/session_layout.h"

namespace facecap {
namespace fs = std::filesystem;

namespace {

// What a marker says. `all`: every entry below counts as facecap's (a staging folder, or an
// output written before markers existed, recognised by its .fingerprint).
struct Manifest {
  std::string written_by;
  bool all = false;
  std::set<std::string> files, folders;
};

// Names facecap keeps beside its outputs.
bool IsBookkeeping(const std::string& name) {
  return name == kOutputMarker || name == ".fingerprint" || name == ".facecap-run.lock" ||
         name == "run.log";
}

bool PidRunning(long pid) {
  if (pid <= 0) return false;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

}  // namespace

// The PID in a ".NAME.facecap-tmp-PID..." / ".NAME.facecap-old-PID..." name, or -1.
long FacecapLeftoverPid(const std::string& name) {
  if (name.empty() || name[0] != '.') return -1;
  for (const char* tag : {".facecap-tmp-", ".facecap-old-"}) {
    const size_t at = name.find(tag);
    if (at == std::string::npos || at == 0) continue;
    const size_t start = at + std::char_traits<char>::length(tag);
    size_t end = start;
    while (end < name.size() && end - start < 10 &&
           std::isdigit(static_cast<unsigned char>(name[end]))) {
      ++end;
    }
    if (end > start) return std::stol(name.substr(start, end - start));
  }
  return -1;
}

namespace {

bool IsDeadLeftover(const std::string& name) {
  const long pid = FacecapLeftoverPid(name);
  return pid > 0 && !PidRunning(pid);
}

std::optional<Manifest> ReadMarker(const fs::path& folder) {
  std::error_code ec;
  const fs::path marker = folder / kOutputMarker;
  if (fs::is_regular_file(fs::symlink_status(marker, ec))) {
    std::ifstream in(marker);
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      Manifest m;
      m.written_by = j.at("written_by").get<std::string>();
      m.all = j.value("staging", false);
      for (const auto& f : j.value("files", nlohmann::json::array()))
        m.files.insert(f.get<std::string>());
      for (const auto& f : j.value("folders", nlohmann::json::array())) {
        m.folders.insert(f.get<std::string>());
      }
      if (m.written_by.rfind("facecap", 0) != 0) return std::nullopt;
      return m;
    } catch (const std::exception&) {
      return std::nullopt;  // unreadable: not a marker facecap trusts
    }
  }
  // An output of `facecap run` from before markers: its .fingerprint names the stage.
  const fs::path fingerprint = folder / ".fingerprint";
  if (fs::is_regular_file(fs::symlink_status(fingerprint, ec))) {
    std::ifstream in(fingerprint);
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      Manifest m;
      m.written_by = "facecap " + j.at("stage").get<std::string>();
      m.all = true;
      return m;
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

std::vector<fs::path> SortedEntries(const fs::path& folder) {
  std::vector<fs::path> entries;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    entries.push_back(it->path());
  }
  if (ec) throw IoError("cannot list " + folder.string() + ": " + ec.message());
  std::sort(entries.begin(), entries.end());
  return entries;
}

std::string Join(const std::string& rel, const std::string& name) {
  return rel.empty() ? name : rel + "/" + name;
}

// Walks `dir`, whose path relative to the marker root of `manifest` is `rel` (manifest may be
// null: a folder facecap did not mark). Appends what is not facecap's to `foreign` (as `shown`
// + name) and, when `remove`, removes what is. Returns whether `dir` held only facecap's entries.
bool Walk(const fs::path& dir, const Manifest* manifest, const std::string& rel,
          const std::string& shown, bool remove, std::vector<std::string>* foreign, size_t limit) {
  bool all_ours = true;
  auto note = [&](const std::string& what) {
    all_ours = false;
    if (foreign != nullptr && foreign->size() < limit) foreign->push_back(what);
  };
  for (const fs::path& entry : SortedEntries(dir)) {
    const std::string name = entry.filename().string();
    const std::string relpath = Join(rel, name);
    const std::string shown_path = Join(shown, name);
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(entry, ec);
    if (ec) {
      note(shown_path);
      continue;
    }
    // facecap never makes symbolic links, devices or pipes: never its own, never followed.
    if (fs::is_symlink(st) || !(fs::is_regular_file(st) || fs::is_directory(st))) {
      note(shown_path);
      continue;
    }
    const bool bookkeeping = manifest != nullptr && rel.empty() && IsBookkeeping(name);
    const bool leftover = IsDeadLeftover(name);
    if (fs::is_directory(st)) {
      bool ours = false;
      if (leftover) {
        Manifest everything;
        everything.all = true;
        ours = Walk(entry, &everything, "", shown_path, remove, foreign, limit);
      } else if (const std::optional<Manifest> sub = ReadMarker(entry)) {
        ours = Walk(entry, &*sub, "", shown_path, remove, foreign, limit);
      } else if (manifest != nullptr && (manifest->all || manifest->folders.count(relpath))) {
        ours = Walk(entry, manifest, relpath, shown_path, remove, foreign, limit);
      } else if (fs::is_empty(entry, ec)) {
        note(shown_path + "/");  // an empty folder that no marker lists
        continue;
      } else {
        // Not listed: facecap's only through markers further down.
        ours = Walk(entry, manifest, relpath, shown_path, remove, foreign, limit);
      }
      if (!ours) {
        all_ours = false;
        continue;
      }
      if (remove && ::rmdir(entry.c_str()) != 0 && errno != ENOENT) {
        throw IoError("cannot remove folder " + entry.string() + ": " + ErrnoMessage(errno));
      }
      continue;
    }
    const bool listed = manifest != nullptr && (manifest->all || manifest->files.count(relpath));
    if (!(bookkeeping || leftover || listed)) {
      note(shown_path);
      continue;
    }
    if (remove && ::unlink(entry.c_str()) != 0 && errno != ENOENT) {
      throw IoError("cannot remove " + entry.string() + ": " + ErrnoMessage(errno));
    }
  }
  return all_ours;
}

// Lists every file and folder under `dir` (relative), for the marker.
void ListTree(const fs::path& dir, const std::string& rel, std::vector<std::string>* files,
              std::vector<std::string>* folders) {
  for (const fs::path& entry : SortedEntries(dir)) {
    const std::string name = entry.filename().string();
    if (rel.empty() && name == kOutputMarker) continue;
    const std::string relpath = Join(rel, name);
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(entry, ec);
    if (fs::is_directory(st)) {
      folders->push_back(relpath);
      ListTree(entry, relpath, files, folders);
    } else {
      files->push_back(relpath);
    }
  }
}

// fsyncs every file and folder of a tree (files first, the folder last).
void SyncTree(const fs::path& dir) {
  for (const fs::path& entry : SortedEntries(dir)) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(entry, ec);
    if (fs::is_directory(st)) {
      SyncTree(entry);
    } else if (fs::is_regular_file(st)) {
      const int fd = ::open(entry.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) {
        throw IoError("cannot write " + ShownPath(entry.string()) + ": " + ErrnoMessage(errno));
      }
      if (::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) {
        const int error = errno;
        ::close(fd);
        throw IoError("cannot write " + ShownPath(entry.string()) + ": " + ErrnoMessage(error));
      }
      ::close(fd);
    }
  }
  SyncFolder(dir.string());
}

void WriteMarker(const fs::path& dir, const std::string& written_by, bool staging) {
  nlohmann::json j;
  j["written_by"] = written_by;
  if (staging) {
    j["staging"] = true;
  } else {
    std::vector<std::string> files, folders;
    ListTree(dir, "", &files, &folders);
    j["files"] = files;
    j["folders"] = folders;
  }
  WriteTextAtomically((dir / kOutputMarker).string(), j.dump(1) + "\n");
}

// a == b or a lies inside b (both absolute and normalised).
bool IsInsideOrSame(const fs::path& a, const fs::path& b) {
  auto ai = a.begin();
  for (auto bi = b.begin(); bi != b.end(); ++bi, ++ai) {
    if (bi->empty()) continue;  // a trailing separator
    if (ai == a.end() || *ai != *bi) return false;
  }
  return true;
}

fs::path Canonical(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  if (ec) p = fs::absolute(path).lexically_normal();
  std::string s = p.string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return fs::path(s);
}

void CheckNotAnInput(const std::string& shown, const fs::path& out,
                     const std::vector<std::string>& inputs, const std::string& command,
                     const std::string& flag) {
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    const fs::path in = Canonical(input);
    const std::string prefix = (flag.empty() ? "" : flag + " ") + shown;
    if (in == out) {
      throw InvalidInput(prefix + " is an input of facecap " + command +
                         ": it would overwrite what it reads; choose another output");
    }
    if (IsInsideOrSame(in, out)) {
      throw InvalidInput(prefix + " holds an input of facecap " + command + " (" + input +
                         "); choose another output");
    }
    if (IsInsideOrSame(out, in)) {
      throw InvalidInput(prefix + " lies inside an input of facecap " + command + " (" + input +
                         "); choose another output");
    }
  }
}

std::string ListForeign(const std::vector<std::string>& foreign, size_t total_limit) {
  std::string list;
  for (size_t i = 0; i < foreign.size() && i < 3; ++i) list += (i ? ", " : "") + foreign[i];
  if (foreign.size() > 3) {
    list += foreign.size() >= total_limit ? " and more"
                                          : " and " + std::to_string(foreign.size() - 3) + " more";
  }
  return list;
}

std::atomic<int> g_staging_counter{0};

}  // namespace

std::vector<std::string> ForeignEntries(const std::string& folder, size_t limit) {
  std::vector<std::string> foreign;
  const std::optional<Manifest> m = ReadMarker(folder);
  Walk(folder, m ? &*m : nullptr, "", "", /*remove=*/false, &foreign, limit);
  return foreign;
}

bool RemoveFacecapOutput(const std::string& folder) {
  const std::optional<Manifest> m = ReadMarker(folder);
  if (!Walk(folder, m ? &*m : nullptr, "", "", /*remove=*/true, nullptr, 0)) return false;
  if (::rmdir(folder.c_str()) != 0 && errno != ENOENT) {
    if (errno == ENOTEMPTY || errno == EEXIST) return false;
    throw IoError("cannot remove folder " + folder + ": " + ErrnoMessage(errno));
  }
  return true;
}

bool WrittenBy(const std::string& folder, const std::string& command) {
  const std::optional<Manifest> m = ReadMarker(folder);
  return m && m->written_by == "facecap " + command;
}

bool IsFacecapFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  const std::string ext = FileExtension(path);
  if (ext == "ply") {
    std::string line;
    for (int i = 0; i < 200 && std::getline(in, line); ++i) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.rfind("comment written by facecap", 0) == 0) return true;
      if (line == "end_header") break;
    }
    return false;
  }
  if (ext == "pc2") {
    // A point cache has no room for a signature: it is facecap's when the topology beside it is.
    const fs::path p(path);
    return IsFacecapFile((p.parent_path() / (p.stem().string() + ".ply")).string());
  }
  if (ext == "obj") {
    std::string line;
    return std::getline(in, line) && line.rfind("# written by facecap", 0) == 0;
  }
  if (ext == "json") {
    try {
      const nlohmann::json j = nlohmann::json::parse(in);
      return j.is_object() && j.contains("written_by") && j["written_by"].is_string() &&
             j["written_by"].get<std::string>().rfind("facecap", 0) == 0;
    } catch (const std::exception&) {
      return false;
    }
  }
  return false;
}

void CheckOutputFile(const std::string& path, const std::string& command,
                     const std::vector<std::string>& inputs) {
  const fs::path out = Canonical(path);
  for (const std::string& input : inputs) {
    if (!input.empty() && Canonical(input) == out) {
      throw InvalidInput(path + " is an input of facecap " + command +
                         ": it would overwrite what it reads; choose another output");
    }
  }
  struct stat st;
  if (::lstat(path.c_str(), &st) != 0) return;  // a new file
  if (S_ISLNK(st.st_mode)) {
    throw InvalidInput(path + " is a symbolic link; facecap " + command +
                       " writes only a file of its own (give another name)");
  }
  if (!S_ISREG(st.st_mode)) {
    throw InvalidInput(path + " exists and is not a file; choose another output");
  }
  if (!IsFacecapFile(path)) {
    throw InvalidInput(path + " exists and was not written by facecap; facecap " + command +
                       " replaces only its own files (choose another name or move it away)");
  }
}

bool CheckOutputFolder(const std::string& path_in, const OutputFolderOptions& options) {
  std::string path = path_in;
  while (path.size() > 1 && path.back() == '/') path.pop_back();
  if (path.empty()) throw InvalidInput("the output folder is empty");
  if (options.command.empty()) throw InvalidInput("CheckOutputFolder: no command named");
  const std::string& cmd = options.command;
  const std::string flag = options.flag.empty() ? "" : options.flag + " ";
  const fs::path p = fs::absolute(path).lexically_normal();
  const fs::path parent = p.parent_path();
  {
    struct stat st;
    if (::stat(parent.c_str(), &st) != 0) {
      throw IoError("cannot write " + path + ": folder " + parent.string() + " does not exist");
    }
    if (!S_ISDIR(st.st_mode)) {
      throw IoError("cannot write " + path + ": " + parent.string() + " is not a folder");
    }
  }
  CheckNotAnInput(path, Canonical(p.string()), options.inputs, cmd, options.flag);
  bool beside = false;
  struct stat st;
  if (::lstat(p.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode)) {
      throw InvalidInput(flag + path + " is a symbolic link; give the folder itself");
    }
    if (!S_ISDIR(st.st_mode)) {
      throw InvalidInput(flag + path + " exists and is not a folder; choose another output");
    }
    std::error_code ec;
    if (!options.is_session &&
        fs::exists(fs::symlink_status(p / RelativePath(SessionFile::kSessionYaml), ec))) {
      throw InvalidInput(flag + path + " is a session folder (it holds session.yaml); facecap " +
                         cmd + " does not write into a session itself: choose another output");
    }
    const std::optional<Manifest> m = ReadMarker(p);
    if (m && m->written_by != "facecap " + cmd) {
      throw InvalidInput(flag + path + " holds the output of " + m->written_by +
                         ", not of facecap " + cmd + "; choose another output");
    }
    constexpr size_t kLimit = 8;
    const std::vector<std::string> foreign = ForeignEntries(p.string(), kLimit);
    if (!foreign.empty()) {
      if (!options.force) {
        const std::string fix = options.flag.empty() ? "move them away"
                                                     : "choose another " + options.flag +
                                                           ", or give --force to write beside them";
        throw InvalidInput(flag + path + " holds files that facecap " + cmd + " did not write (" +
                           ListForeign(foreign, kLimit) + "): " + fix +
                           " (facecap never deletes a file it did not write)");
      }
      beside = true;
    }
  }
  return beside;
}

StagingFolder::StagingFolder(std::string path, OutputFolderOptions options)
    : path_(std::move(path)), options_(std::move(options)) {
  while (path_.size() > 1 && path_.back() == '/') path_.pop_back();
  beside_ = CheckOutputFolder(path_, options_);
  const std::string& cmd = options_.command;
  const fs::path p = fs::absolute(path_).lexically_normal();
  const fs::path parent = p.parent_path();
  const std::string name = p.filename().string();
  for (int attempt = 0;; ++attempt) {
    const fs::path tmp = parent / ("." + name + ".facecap-tmp-" + std::to_string(::getpid()) + "-" +
                                   std::to_string(g_staging_counter++));
    if (::mkdir(tmp.c_str(), 0755) == 0) {
      tmp_ = tmp.string();
      break;
    }
    if (errno != EEXIST || attempt > 1000) {
      throw IoError("cannot write " + path_ + ": cannot create " + tmp.string() + ": " +
                    ErrnoMessage(errno));
    }
  }
  try {
    WriteMarker(tmp_, "facecap " + cmd, /*staging=*/true);
  } catch (...) {
    ::rmdir(tmp_.c_str());
    throw;
  }
}

StagingFolder::~StagingFolder() {
  if (committed_ || tmp_.empty()) return;
  try {
    Manifest everything;
    everything.all = true;
    Walk(tmp_, &everything, "", "", /*remove=*/true, nullptr, 0);
    ::rmdir(tmp_.c_str());
  } catch (const std::exception&) {
    // Left for the next run's leftover cleanup.
  }
}

void StagingFolder::Commit() {
  if (committed_) return;
  const std::string written_by = "facecap " + options_.command;
  const fs::path p = fs::absolute(path_).lexically_normal();
  const fs::path parent = p.parent_path();
  const std::string name = p.filename().string();
  WriteMarker(tmp_, written_by, /*staging=*/false);
  SyncTree(tmp_);

  std::error_code ec;
  struct stat st;
  const bool exists = ::lstat(p.c_str(), &st) == 0;
  if (!exists) {
    if (::rename(tmp_.c_str(), p.c_str()) != 0) {
      throw IoError("cannot write " + path_ + ": " + ErrnoMessage(errno));
    }
    committed_ = true;
    SyncFolder(parent.string());
    return;
  }
  if (!S_ISDIR(st.st_mode)) throw InvalidInput(path_ + " exists and is not a folder");

  if (!beside_) {
    // The folder held only facecap's earlier output when the command started; check again (a
    // user may have put a file there meanwhile) before moving it aside.
    const std::vector<std::string> foreign = ForeignEntries(p.string(), 8);
    if (!foreign.empty()) {
      throw InvalidInput(path_ + " changed while facecap " + options_.command +
                         " ran: it now holds " + ListForeign(foreign, 8) +
                         ", which facecap did not write; nothing was replaced");
    }
    const fs::path old = parent / ("." + name + ".facecap-old-" + std::to_string(::getpid()) + "-" +
                                   std::to_string(g_staging_counter++));
    if (::rename(p.c_str(), old.c_str()) != 0) {
      throw IoError("cannot replace " + path_ + ": " + ErrnoMessage(errno));
    }
    if (::rename(tmp_.c_str(), p.c_str()) != 0) {
      const int error = errno;
      ::rename(old.c_str(), p.c_str());  // put the previous output back
      throw IoError("cannot write " + path_ + ": " + ErrnoMessage(error));
    }
    committed_ = true;
    SyncFolder(parent.string());
    if (!RemoveFacecapOutput(old.string())) {
      LogWarning("kept " + old.string() + ": it holds files facecap did not write");
    }
    return;
  }

  // --force beside other files: entry by entry, refusing before anything moves.
  const std::optional<Manifest> previous = ReadMarker(p);
  const Manifest* m = previous ? &*previous : nullptr;
  std::vector<fs::path> entries;
  for (const fs::path& e : SortedEntries(tmp_)) {
    if (e.filename() != kOutputMarker) entries.push_back(e);
  }
  for (const fs::path& e : entries) {
    const std::string n = e.filename().string();
    const fs::path dest = p / n;
    struct stat dst;
    if (::lstat(dest.c_str(), &dst) != 0) continue;
    bool ours = false;
    if (S_ISDIR(dst.st_mode) && !S_ISLNK(dst.st_mode) && fs::is_directory(e)) {
      std::vector<std::string> foreign;
      ours = m != nullptr && (m->folders.count(n) || m->all) &&
             Walk(dest, m, n, n, false, &foreign, 1);
    } else if (S_ISREG(dst.st_mode) && !fs::is_directory(e)) {
      ours = m != nullptr && (m->all || m->files.count(n));
    }
    if (!ours) {
      throw InvalidInput("facecap " + options_.command + " would replace " + dest.string() +
                         ", which it did not write; nothing was written (choose another output)");
    }
  }
  std::set<std::string> written;
  for (const fs::path& e : entries) {
    const std::string n = e.filename().string();
    written.insert(n);
    const fs::path dest = p / n;
    if (fs::is_directory(e) && fs::is_directory(fs::symlink_status(dest, ec))) {
      const fs::path aside = p / ("." + n + ".facecap-old-" + std::to_string(::getpid()) + "-" +
                                  std::to_string(g_staging_counter++));
      if (::rename(dest.c_str(), aside.c_str()) != 0) {
        throw IoError("cannot replace " + dest.string() + ": " + ErrnoMessage(errno));
      }
      if (::rename(e.c_str(), dest.c_str()) != 0) {
        const int error = errno;
        ::rename(aside.c_str(), dest.c_str());
        throw IoError("cannot write " + dest.string() + ": " + ErrnoMessage(error));
      }
      if (Walk(aside, m, n, n, true, nullptr, 0)) ::rmdir(aside.c_str());
    } else if (::rename(e.c_str(), dest.c_str()) != 0) {
      throw IoError("cannot write " + dest.string() + ": " + ErrnoMessage(errno));
    }
  }
  // What facecap's previous output had and the new one does not.
  if (m != nullptr && !m->all) {
    for (const std::string& f : m->files) {
      if (f.find('/') != std::string::npos || written.count(f)) continue;
      const fs::path old = p / f;
      if (fs::is_regular_file(fs::symlink_status(old, ec))) ::unlink(old.c_str());
    }
    for (const std::string& d : m->folders) {
      if (d.find('/') != std::string::npos || written.count(d)) continue;
      const fs::path old = p / d;
      if (fs::is_directory(fs::symlink_status(old, ec)) && Walk(old, m, d, d, true, nullptr, 0)) {
        ::rmdir(old.c_str());
      }
    }
  }
  if (::rename((fs::path(tmp_) / kOutputMarker).c_str(), (p / kOutputMarker).c_str()) != 0) {
    throw IoError("cannot write " + (p / kOutputMarker).string() + ": " + ErrnoMessage(errno));
  }
  ::rmdir(tmp_.c_str());
  committed_ = true;
  SyncFolder(p.string());
}

std::vector<std::string> RemoveLeftovers(const std::string& folder) {
  std::vector<std::string> removed;
  std::error_code ec;
  std::vector<fs::path> folders = {fs::path(folder)};
  for (const fs::path& e : SortedEntries(folder)) {
    const std::string name = e.filename().string();
    if (!name.empty() && name[0] != '.' && fs::is_directory(fs::symlink_status(e, ec))) {
      folders.push_back(e);
    }
  }
  for (const fs::path& f : folders) {
    for (const fs::path& e : SortedEntries(f)) {
      if (!IsDeadLeftover(e.filename().string())) continue;
      const fs::file_status st = fs::symlink_status(e, ec);
      const std::string shown = fs::relative(e, folder, ec).string();
      if (fs::is_directory(st)) {
        Manifest everything;
        everything.all = true;
        if (Walk(e, &everything, "", "", /*remove=*/true, nullptr, 0) && ::rmdir(e.c_str()) == 0) {
          removed.push_back(shown);
        }
      } else if (fs::is_regular_file(st) && ::unlink(e.c_str()) == 0) {
        removed.push_back(shown);
      }
    }
  }
  return removed;
}

}  // namespace facecap
