// Who may write where. facecap writes a command's output only into a folder it creates, or into
// one that holds the same command's earlier output; anything else is refused with one line that
// names the folder and --force, and --force only lets it write beside files it did not write,
// never delete or replace them. It never writes into a session folder itself (one holding
// session.yaml) unless it makes sessions (synth), and never into, over or inside a command's
// own inputs.
//
// The marker. Every output folder holds `.facecap-output` (JSON): {"written_by": "facecap
// select", "files": [every file, relative], "folders": [every subfolder]}. An entry is facecap's
// when the marker of its folder (or of a folder above it) lists it, when it lies in a subfolder
// with a marker of its own, or when it is facecap's bookkeeping (.facecap-output, .fingerprint,
// .facecap-run.lock, run.log, the leftovers of an interrupted write). A folder written before
// markers existed counts as its command's when its `.fingerprint` (facecap run) names that
// command's stage.
//
// Single-file outputs (facecap curvature --out c.ply) follow the same rule: an existing file is
// replaced only when it is recognisably facecap's (PLY: a "comment written by facecap" header
// line; JSON: a top-level "written_by" starting with "facecap").
#pragma once

#include <string>
#include <vector>

namespace facecap {

// The name of the marker file.
inline constexpr const char* kOutputMarker = ".facecap-output";

struct OutputFolderOptions {
  // The command, as written into the marker ("select", "export", "synth").
  std::string command;
  // Also write into an existing folder that holds files facecap did not write, beside them.
  bool force = false;
  // What the command reads (files or folders): the output may not be one of them, hold one of
  // them, or lie inside one of them.
  std::vector<std::string> inputs;
  // The output is a session folder (synth makes sessions).
  bool is_session = false;
  // The flag that sets the folder, for messages ("--out"; "" for a session's own stage folder).
  std::string flag = "--out";
};

// A command's output folder written as a whole: files go into a temporary folder beside `path`
// (".NAME.facecap-tmp-PID-N"), and Commit() publishes it. The constructor checks the policy
// above first and throws InvalidInput naming the folder when it refuses (so no work is wasted);
// IoError when the parent folder does not exist or is not writable.
//
// Commit(): writes the marker, fsyncs the tree, then either renames the temporary folder onto
// `path` (moving a previous output of the same command aside first and deleting only what
// facecap wrote of it), or, with --force into a folder that holds other files, moves each of its
// entries in beside them (refusing, before moving anything, an entry that would replace a file
// facecap did not write) and removes the files of facecap's previous output that the new one
// does not have. Without Commit() (an exception on the way) the destructor removes the temporary
// folder and `path` is left as it was.
class StagingFolder {
 public:
  StagingFolder(std::string path, OutputFolderOptions options);
  ~StagingFolder();
  StagingFolder(const StagingFolder&) = delete;
  StagingFolder& operator=(const StagingFolder&) = delete;

  // The temporary folder (created empty) and a path inside it.
  const std::string& dir() const { return tmp_; }
  std::string File(const std::string& name) const { return tmp_ + "/" + name; }
  // The final folder.
  const std::string& path() const { return path_; }
  void Commit();

 private:
  std::string path_;
  std::string tmp_;
  OutputFolderOptions options_;
  bool beside_ = false;  // --force into a folder with other files: entries are moved one by one
  bool committed_ = false;
};

// The checks StagingFolder's constructor makes, without creating anything (for a command to call
// before its long work). Returns whether the output goes beside other files (--force).
bool CheckOutputFolder(const std::string& path, const OutputFolderOptions& options);

// Checks that a single output file may be written: refuses (InvalidInput) an existing file that
// facecap did not write, anything that is not a regular file, a symbolic link, and one of the
// command's inputs. `command` is for the message.
void CheckOutputFile(const std::string& path, const std::string& command,
                     const std::vector<std::string>& inputs = {});

// Whether `path` is a file facecap wrote (see the header comment for how it is recognised).
bool IsFacecapFile(const std::string& path);

// The paths under `folder` (relative to it) that facecap did not write, in sorted order, at
// most `limit` of them; a foreign folder is listed once, not its content.
std::vector<std::string> ForeignEntries(const std::string& folder, size_t limit = 8);

// Removes from `folder` only what facecap wrote (as ForeignEntries tells), then the folder
// itself when nothing else is left. Returns true when the folder is gone. Throws IoError when a
// removal fails.
bool RemoveFacecapOutput(const std::string& folder);

// The PID in the name of an interrupted write's leftover (".NAME.facecap-tmp-PID-N",
// ".NAME.facecap-old-PID-N"), or -1 for any other name.
long FacecapLeftoverPid(const std::string& name);

// Removes what writes of processes that no longer run left in `folder` and its first-level
// subfolders (symbolic links are never followed): their temporary and moved-aside folders and
// files. Returns the removed paths, relative to `folder`.
std::vector<std::string> RemoveLeftovers(const std::string& folder);

// Whether `folder`'s marker (or, for older outputs, its .fingerprint) says `command` wrote it.
bool WrittenBy(const std::string& folder, const std::string& command);

}  // namespace facecap
