// The facecap binary as a hostile (or careless) user drives it:
// --out naming a folder of the user's, a home folder, the session itself or a command's own
// input; synth --overwrite on a folder that is not a session; a full disk under curvature,
// landmarks --mesh, export and select; a second command on a session that another one holds.
// Every case must end in one error line and a non-zero exit with nothing lost or half-written.
//
// FACECAP_TEST_BINARY=/path/to/an/older/facecap runs the same checks against another build.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "core/mesh_io.h"
#include "synth/canonical_face.h"
#include "tests/export/export_fixture.h"
#include "tests/support/session_text.h"
#include "tests/support/small_disk.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::RunFacecap;
using testing::TempDir;

void Write(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

// Every file under `folder` with its content, to prove that nothing changed.
std::map<std::string, std::string> Snapshot(const std::string& folder) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(folder)) {
    if (e.is_regular_file() && e.path().filename() != ".facecap-run.lock") {
      files[fs::relative(e.path(), folder).string()] = ReadText(e.path().string());
    }
  }
  return files;
}

// Lines of output that are errors (progress lines may come before).
int Lines(const std::string& text) {
  int errors = 0;
  size_t at = 0;
  while ((at = text.find("error: ", at)) != std::string::npos) {
    ++errors;
    at += 7;
  }
  return errors;
}

class OutputSafetyCli : public ::testing::Test {
 protected:
  void SetUp() override {
    session_ = dir_.File("s");
    testing::WriteTinySession(session_);
    Write(dir_.File("decoy/keep.txt"), "mine\n");
    Write(dir_.File("home/.ssh/id_ed25519"), "secret\n");
    Write(dir_.File("home/Documents/thesis.tex"), "chapter 1\n");
  }
  TempDir dir_;
  std::string session_;
  std::string out_;
};

// `--out decoy` left only feature_points.c3d in decoy; `--out ~` deleted the
// home folder's .ssh/ and Documents/.
TEST_F(OutputSafetyCli, OutIntoAFolderOfTheUsersIsRefusedAndNothingIsLost) {
  for (const std::string folder : {"decoy", "home"}) {
    SCOPED_TRACE(folder);
    const auto before = Snapshot(dir_.File(folder));
    EXPECT_EQ(RunFacecap("export " + session_ + " --format c3d --out " + dir_.File(folder), &out_),
              1)
        << out_;
    EXPECT_EQ(Lines(out_), 1) << out_;
    EXPECT_NE(out_.find("did not write"), std::string::npos) << out_;
    EXPECT_NE(out_.find("--force"), std::string::npos) << out_;
    EXPECT_EQ(Snapshot(dir_.File(folder)), before);
  }
  // --force writes beside the user's files and keeps them.
  ASSERT_EQ(RunFacecap("export " + session_ + " --format c3d,pc2 --force -q --out " +
                           dir_.File("home"),
                       &out_),
            0)
      << out_;
  EXPECT_EQ(ReadText(dir_.File("home/.ssh/id_ed25519")), "secret\n");
  EXPECT_EQ(ReadText(dir_.File("home/Documents/thesis.tex")), "chapter 1\n");
  EXPECT_TRUE(fs::exists(dir_.File("home/feature_points.c3d")));
  EXPECT_TRUE(fs::exists(dir_.File("home/sequence.pc2")));
  // Exported again into its own folder, no --force is needed.
  ASSERT_EQ(RunFacecap("export " + session_ + " --format c3d -q --out " + dir_.File("mine"), &out_),
            0)
      << out_;
  ASSERT_EQ(RunFacecap("export " + session_ + " --format pc2 -q --out " + dir_.File("mine"), &out_),
            0)
      << out_;
  EXPECT_EQ(testing::FolderEntries(dir_.File("mine")),
            (std::set<std::string>{".facecap-output", "sequence.pc2", "sequence.ply"}));
}

// `--out s` replaced a whole session with one .c3d; `facecap animate s --out
// s/reconstruct` overwrote its own input.
TEST_F(OutputSafetyCli, OutOverTheSessionOrAnInputIsRefused) {
  const auto before = Snapshot(session_);
  EXPECT_EQ(RunFacecap("export " + session_ + " --format c3d --force --out " + session_, &out_), 1)
      << out_;
  EXPECT_NE(out_.find("holds an input of facecap export"), std::string::npos) << out_;
  EXPECT_EQ(RunFacecap("export " + session_ + " --format c3d --out " + session_ + "/reconstruct",
                       &out_),
            1)
      << out_;
  EXPECT_EQ(Lines(out_), 1) << out_;
  EXPECT_EQ(RunFacecap("animate " + session_ + " --force --out " + session_ + "/reconstruct", &out_),
            1)
      << out_;
  EXPECT_EQ(Lines(out_), 1) << out_;
  EXPECT_NE(out_.find("input"), std::string::npos) << out_;
  EXPECT_EQ(Snapshot(session_), before);
}

// `facecap synth --overwrite` deleted a folder that was not a session.
TEST_F(OutputSafetyCli, SynthOverwriteRefusesAFolderItDidNotMake) {
  // A tiny session that synth renders in under a second.
  Write(dir_.File("tiny.yaml"),
        "seed: 5\nface: {vertices: 2000}\nperformance:\n  frames: 4\n  heldout_frames: 0\n"
        "  keyframes:\n    - {frame: 0, field: jaw_drop, weight: 0}\n"
        "    - {frame: 3, field: jaw_drop, weight: 0.3}\n"
        "rig: {cameras: 2, width: 320, height: 240}\nrender: {supersample: 1}\n"
        "appearance: {texture_size: 512}\ncalibration: {frames: 0}\n"
        "sync: {lead_in_frames: 5, flash_frame: 3, max_offset_frames: 2}\n");
  const std::string synth = "synth --config " + dir_.File("tiny.yaml") + " -q --out ";
  const auto before = Snapshot(dir_.File("home"));
  EXPECT_EQ(RunFacecap(synth + dir_.File("home") + " --overwrite", &out_), 1) << out_;
  EXPECT_EQ(Lines(out_), 1) << out_;
  EXPECT_EQ(Snapshot(dir_.File("home")), before);
  // A session it made is replaced.
  ASSERT_EQ(RunFacecap(synth + dir_.File("made"), &out_), 0) << out_;
  ASSERT_EQ(RunFacecap(synth + dir_.File("made") + " --overwrite", &out_), 0) << out_;
  EXPECT_TRUE(fs::exists(dir_.File("made/session.yaml")));
  EXPECT_EQ(testing::FolderEntries(dir_.path()),
            (std::set<std::string>{"decoy", "home", "made", "s", "tiny.yaml"}));
}

// on a full disk curvature printed "wrote" for a third of the file, landmarks
// --mesh left a 0-byte landmarks.json, export --format ply reported success with empty frames,
// and select left a truncated curvature.ply beside a complete feature_points.json. The disk is
// a 5 MB tmpfs filled up (or, where mounting is not allowed, a file-size limit of 0).
class FullDiskCli : public OutputSafetyCli {
 protected:
  void SetUp() override {
    OutputSafetyCli::SetUp();
    disk_ = std::make_unique<testing::SmallDisk>(5 << 20);
    if (disk_->ok()) {
      // Fill it: what is left is less than any output needs.
      std::ofstream fill(disk_->path() + "/filler", std::ios::binary);
      const std::string block(1 << 16, 'x');
      while (fill.write(block.data(), block.size())) {
      }
      folder_ = disk_->path();
    } else {
      prefix_ = testing::ShellFileSizeLimit(0);
      folder_ = dir_.File("small");
      fs::create_directories(folder_);
    }
    face_ = dir_.File("face.ply");
    const RefinedFace face = RefineFace(LoadCanonicalFace(), 4000);
    WriteMesh(face_, face.mesh);
  }
  // Runs facecap with the full disk; expects exit 1 and one line that gives the OS's reason.
  void ExpectDiskError(const std::string& arguments) {
    SCOPED_TRACE(arguments);
    EXPECT_EQ(testing::RunFacecapAfter(prefix_, arguments, &out_), 1) << out_;
    EXPECT_EQ(Lines(out_), 1) << out_;
    const bool reason = out_.find("No space left on device") != std::string::npos ||
                        out_.find("File too large") != std::string::npos;
    EXPECT_TRUE(reason) << out_;
    EXPECT_EQ(out_.find("wrote"), std::string::npos) << out_;
  }
  std::unique_ptr<testing::SmallDisk> disk_;
  std::string prefix_, folder_, face_;
};

TEST_F(FullDiskCli, EveryWriteFailsWithTheReasonAndLeavesNothing) {
  const std::set<std::string> before = testing::FolderEntries(folder_);
  ExpectDiskError("curvature " + face_ + " --mm-per-unit 1 --out " + folder_ + "/c.ply");
  ExpectDiskError("landmarks --mesh " + face_ + " --out " + folder_ + "/lm.json");
  ExpectDiskError("export " + session_ + " --format ply,pc2,c3d --out " + folder_ + "/e");
  ExpectDiskError("select --sequence " + face_ + " --mm-per-unit 1 --points 40 --out " + folder_ +
                  "/sel");
  EXPECT_EQ(testing::FolderEntries(folder_), before);  // no partial output under any name
}

// `facecap select s --points 300` during `facecap run s` swapped select's
// output mid-run. A command that writes a session is refused while another holds it.
TEST_F(OutputSafetyCli, ASecondCommandOnALockedSessionIsRefused) {
  const std::string lock = session_ + "/.facecap-run.lock";
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string holder = "facecap run (pid 4242)\n";
  ASSERT_EQ(::write(fd, holder.data(), holder.size()), static_cast<ssize_t>(holder.size()));
  const auto before = Snapshot(session_);
  for (const std::string command :
       {"export " + session_ + " --format c3d", "export " + session_ + " --format c3d --out " +
                                                    dir_.File("elsewhere"),
        "select " + session_ + " --points 3", "animate " + session_, "capture " + session_,
        "reconstruct " + session_, "landmarks " + session_, "run " + session_}) {
    SCOPED_TRACE(command);
    EXPECT_EQ(RunFacecap(command, &out_), 1) << out_;
    EXPECT_EQ(Lines(out_), 1) << out_;
    EXPECT_NE(out_.find("facecap run (pid 4242)"), std::string::npos) << out_;
  }
  EXPECT_EQ(Snapshot(session_), before);
  EXPECT_FALSE(fs::exists(dir_.File("elsewhere")));
  ::close(fd);
  EXPECT_EQ(RunFacecap("export " + session_ + " --format c3d -q", &out_), 0) << out_;
}

}  // namespace
}  // namespace facecap
