// Who may write where (core/output_folder.h). `--out DIR` deleted the contents of any
// existing folder (a decoy home lost .ssh/ and Documents/), `--out SESSION` replaced a session
// with one file, `facecap animate s --out s/reconstruct` overwrote its own input, and the
// leftover cleanup followed a symbolic link out of the session. Each case is pinned here.
#include "core/output_folder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "core/error.h"
#include "core/files.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::TempDir;

void Write(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

// Writes `files` (name -> text) as command `command`'s output into `folder`.
void Publish(const std::string& folder, const OutputFolderOptions& options,
             const std::map<std::string, std::string>& files) {
  StagingFolder out(folder, options);
  for (const auto& [name, text] : files) {
    fs::create_directories(fs::path(out.File(name)).parent_path());
    WriteTextAtomically(out.File(name), text);
  }
  out.Commit();
}

OutputFolderOptions Export(bool force = false) {
  OutputFolderOptions o;
  o.command = "export";
  o.force = force;
  return o;
}

std::string Error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(OutputFolder, ANewFolderIsCreatedAndMarked) {
  TempDir dir;
  Publish(dir.File("out"), Export(), {{"a.txt", "a"}, {"frames/0.txt", "0"}});
  EXPECT_EQ(ReadText(dir.File("out/a.txt")), "a");
  EXPECT_EQ(ReadText(dir.File("out/frames/0.txt")), "0");
  EXPECT_TRUE(WrittenBy(dir.File("out"), "export"));
  EXPECT_TRUE(ForeignEntries(dir.File("out")).empty());
  // Nothing but the output beside it: no temporary or moved-aside folder.
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"out"});
}

TEST(OutputFolder, ItsOwnEarlierOutputIsReplacedWhole) {
  TempDir dir;
  Publish(dir.File("out"), Export(), {{"a.txt", "1"}, {"old.txt", "x"}, {"frames/0.txt", "0"}});
  Publish(dir.File("out"), Export(), {{"a.txt", "2"}});
  EXPECT_EQ(testing::FolderEntries(dir.File("out")),
            (std::set<std::string>{".facecap-output", "a.txt"}));
  EXPECT_EQ(ReadText(dir.File("out/a.txt")), "2");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"out"});
}

TEST(OutputFolder, AnEmptyFolderIsAccepted) {
  TempDir dir;
  fs::create_directories(dir.File("out"));
  Publish(dir.File("out"), Export(), {{"a.txt", "a"}});
  EXPECT_EQ(ReadText(dir.File("out/a.txt")), "a");
}

// `facecap export s --format c3d --out decoy` left only the .c3d in decoy.
TEST(OutputFolder, AFolderWithOtherFilesIsRefusedAndKept) {
  TempDir dir;
  Write(dir.File("decoy/keep.txt"), "mine");
  Write(dir.File("decoy/.ssh/id_ed25519"), "key");
  Write(dir.File("decoy/Documents/notes.txt"), "notes");
  const std::string message = Error([&] { StagingFolder out(dir.File("decoy"), Export()); });
  EXPECT_NE(message.find("--out " + dir.File("decoy")), std::string::npos) << message;
  EXPECT_NE(message.find("--force"), std::string::npos) << message;
  EXPECT_NE(message.find(".ssh/"), std::string::npos) << message;
  EXPECT_EQ(ReadText(dir.File("decoy/keep.txt")), "mine");
  EXPECT_EQ(ReadText(dir.File("decoy/.ssh/id_ed25519")), "key");
  EXPECT_EQ(ReadText(dir.File("decoy/Documents/notes.txt")), "notes");
  EXPECT_EQ(testing::FolderEntries(dir.path()),
            std::set<std::string>{"decoy"});  // no temporary folder either
}

TEST(OutputFolder, ForceWritesBesideOtherFilesAndNeverDeletesThem) {
  TempDir dir;
  Write(dir.File("decoy/keep.txt"), "mine");
  Write(dir.File("decoy/Documents/notes.txt"), "notes");
  Publish(dir.File("decoy"), Export(true), {{"feature_points.c3d", "c3d"}, {"frames/0.obj", "0"}});
  EXPECT_EQ(ReadText(dir.File("decoy/keep.txt")), "mine");
  EXPECT_EQ(ReadText(dir.File("decoy/Documents/notes.txt")), "notes");
  EXPECT_EQ(ReadText(dir.File("decoy/feature_points.c3d")), "c3d");
  // Again with fewer outputs: facecap's old ones go, the user's stay.
  Publish(dir.File("decoy"), Export(true), {{"sequence.pc2", "pc2"}});
  EXPECT_EQ(testing::FolderEntries(dir.File("decoy")),
            (std::set<std::string>{".facecap-output", "Documents", "keep.txt", "sequence.pc2"}));
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"decoy"});
}

TEST(OutputFolder, ForceNeverReplacesAFileItDidNotWrite) {
  TempDir dir;
  Write(dir.File("decoy/feature_points.c3d"), "the user's own c3d");
  const std::string message = Error([&] {
    Publish(dir.File("decoy"), Export(true), {{"feature_points.c3d", "c3d"}, {"x.pc2", "x"}});
  });
  EXPECT_NE(message.find("feature_points.c3d"), std::string::npos) << message;
  EXPECT_EQ(ReadText(dir.File("decoy/feature_points.c3d")), "the user's own c3d");
  EXPECT_FALSE(fs::exists(dir.File("decoy/x.pc2")));  // refused before anything moved
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"decoy"});
}

// `--out s` replaced a whole session with one .c3d.
TEST(OutputFolder, ASessionFolderIsRefusedEvenWithForce) {
  TempDir dir;
  Write(dir.File("s/session.yaml"), "cameras: []\n");
  for (const bool force : {false, true}) {
    const std::string message = Error([&] { StagingFolder out(dir.File("s"), Export(force)); });
    EXPECT_NE(message.find("is a session folder"), std::string::npos) << message;
  }
  EXPECT_EQ(testing::FolderEntries(dir.File("s")), std::set<std::string>{"session.yaml"});
}

// `facecap animate s --out s/reconstruct` overwrote its own input.
TEST(OutputFolder, AnotherCommandsOutputIsRefused) {
  TempDir dir;
  OutputFolderOptions reconstruct;
  reconstruct.command = "reconstruct";
  reconstruct.flag = "";
  fs::create_directories(dir.File("s"));
  Publish(dir.File("s/reconstruct"), reconstruct, {{"sequence.ply", "ply"}});
  OutputFolderOptions animate;
  animate.command = "animate";
  for (const bool force : {false, true}) {
    animate.force = force;
    const std::string message =
        Error([&] { StagingFolder out(dir.File("s/reconstruct"), animate); });
    EXPECT_NE(message.find("holds the output of facecap reconstruct"), std::string::npos)
        << message;
  }
  EXPECT_EQ(ReadText(dir.File("s/reconstruct/sequence.ply")), "ply");
}

TEST(OutputFolder, TheCommandsInputsAreRefused) {
  TempDir dir;
  Write(dir.File("in/sequence.ply"), "ply");
  OutputFolderOptions o = Export();
  o.inputs = {dir.File("in/sequence.ply")};
  // The folder that holds an input, the input itself (a file: not a folder), one inside it.
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("in"), o); }).find("holds an input"),
            std::string::npos);
  o.inputs = {dir.File("in")};
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("in/sub"), o); }).find("inside an input"),
            std::string::npos);
  o.force = true;
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("in"), o); }).find("is an input"),
            std::string::npos);
  // Through a symbolic link too.
  fs::create_directory_symlink(dir.File("in"), dir.File("link"));
  o.inputs = {dir.File("link/sequence.ply")};
  o.force = false;
  fs::create_directories(dir.File("other"));
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("in"), o); }).find("holds an input"),
            std::string::npos);
  EXPECT_EQ(ReadText(dir.File("in/sequence.ply")), "ply");
}

TEST(OutputFolder, ASymbolicLinkOrAFileIsRefused) {
  TempDir dir;
  Write(dir.File("target/keep.txt"), "mine");
  fs::create_directory_symlink(dir.File("target"), dir.File("out"));
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("out"), Export(true)); }).find("symbolic link"),
            std::string::npos);
  Write(dir.File("file"), "x");
  EXPECT_NE(Error([&] { StagingFolder out(dir.File("file"), Export(true)); }).find("not a folder"),
            std::string::npos);
  EXPECT_EQ(ReadText(dir.File("target/keep.txt")), "mine");
}

TEST(OutputFolder, AMissingParentIsAnIoError) {
  TempDir dir;
  EXPECT_THROW(StagingFolder(dir.File("no/such/out"), Export()), IoError);
}

TEST(OutputFolder, WithoutCommitNothingIsLeft) {
  TempDir dir;
  Publish(dir.File("out"), Export(), {{"a.txt", "1"}});
  {
    StagingFolder out(dir.File("out"), Export());
    WriteTextAtomically(out.File("a.txt"), "2");
  }  // an exception on the way
  EXPECT_EQ(ReadText(dir.File("out/a.txt")), "1");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"out"});
}

TEST(OutputFolder, AFileAddedWhileTheCommandRanStopsTheReplacement) {
  TempDir dir;
  Publish(dir.File("out"), Export(), {{"a.txt", "1"}});
  StagingFolder out(dir.File("out"), Export());
  WriteTextAtomically(out.File("a.txt"), "2");
  Write(dir.File("out/notes.txt"), "written meanwhile");
  EXPECT_THROW(out.Commit(), InvalidInput);
  EXPECT_EQ(ReadText(dir.File("out/notes.txt")), "written meanwhile");
  EXPECT_EQ(ReadText(dir.File("out/a.txt")), "1");
}

TEST(OutputFolder, NestedOutputsAndBookkeepingCountAsFacecaps) {
  TempDir dir;
  OutputFolderOptions synth;
  synth.command = "synth";
  synth.is_session = true;
  Publish(dir.File("s"), synth, {{"session.yaml", "x"}, {"videos/cam00.avi", "v"}});
  OutputFolderOptions stage;
  stage.command = "reconstruct";
  stage.flag = "";
  fs::create_directories(dir.File("s/evaluation"));
  Publish(dir.File("s/reconstruct"), stage, {{"sequence.ply", "ply"}});
  stage.command = "evaluate";
  Publish(dir.File("s/evaluation/reconstruct"), stage, {{"evaluation.json", "{}"}});
  Write(dir.File("s/run.log"), "log");
  Write(dir.File("s/.facecap-run.lock"), "");
  Write(dir.File("s/reconstruct/.fingerprint"), "{}");
  EXPECT_TRUE(ForeignEntries(dir.File("s")).empty());
  // A user's file anywhere in it is foreign, named with its path.
  Write(dir.File("s/videos/extra.avi"), "mine");
  EXPECT_EQ(ForeignEntries(dir.File("s")), std::vector<std::string>{"videos/extra.avi"});
  EXPECT_FALSE(RemoveFacecapOutput(dir.File("s")));
  EXPECT_EQ(testing::FolderEntries(dir.File("s")), (std::set<std::string>{"videos"}));
  EXPECT_EQ(testing::FolderEntries(dir.File("s/videos")), (std::set<std::string>{"extra.avi"}));
}

TEST(OutputFolder, AnOutputFromBeforeMarkersIsRecognisedByItsFingerprint) {
  TempDir dir;
  Write(dir.File("s/select/feature_points.json"), "{}");
  Write(dir.File("s/select/.fingerprint"), "{\"stage\": \"select\", \"fingerprint\": \"ab\"}");
  OutputFolderOptions select;
  select.command = "select";
  select.flag = "";
  Publish(dir.File("s/select"), select, {{"feature_points.json", "{\"new\": 1}"}});
  EXPECT_EQ(ReadText(dir.File("s/select/feature_points.json")), "{\"new\": 1}");
  EXPECT_TRUE(WrittenBy(dir.File("s/select"), "select"));
}

// the leftover cleanup followed a symlinked videos/ and deleted files outside
// the session.
TEST(Leftovers, DeadProcessesTemporariesGoSymbolicLinksAreNotFollowed) {
  TempDir dir;
  const std::string dead = "999999999";  // above Linux's pid_max
  Write(dir.File("elsewhere/.cam00.facecap-tmp-" + dead + "-0.avi"), "outside the session");
  fs::create_directories(dir.File("s"));
  fs::create_directory_symlink(dir.File("elsewhere"), dir.File("s/videos"));
  Write(dir.File("s/.select.facecap-tmp-" + dead + "-3/a.txt"), "half");
  Write(dir.File("s/reconstruct/.sequence.facecap-tmp-" + dead + "-1.pc2"), "half");
  const std::string live = ".x.facecap-tmp-" + std::to_string(::getpid()) + "-0";
  fs::create_directories(dir.File("s/" + live));
  const std::vector<std::string> removed = RemoveLeftovers(dir.File("s"));
  EXPECT_EQ(removed.size(), 2u);
  EXPECT_FALSE(fs::exists(dir.File("s/.select.facecap-tmp-" + dead + "-3")));
  EXPECT_FALSE(fs::exists(dir.File("s/reconstruct/.sequence.facecap-tmp-" + dead + "-1.pc2")));
  EXPECT_TRUE(fs::exists(dir.File("s/" + live)));
  EXPECT_EQ(ReadText(dir.File("elsewhere/.cam00.facecap-tmp-" + dead + "-0.avi")),
            "outside the session");
}

TEST(OutputFile, OnlyFilesFacecapSignedAreReplaced) {
  TempDir dir;
  Write(dir.File("user.ply"), "ply\nformat ascii 1.0\nend_header\n");
  EXPECT_NE(Error([&] { CheckOutputFile(dir.File("user.ply"), "curvature"); })
                .find("was not written by facecap"),
            std::string::npos);
  Write(dir.File("ours.ply"), "ply\nformat ascii 1.0\ncomment written by facecap\nend_header\n");
  EXPECT_NO_THROW(CheckOutputFile(dir.File("ours.ply"), "curvature"));
  Write(dir.File("ours.json"), "{\"written_by\": \"facecap\", \"landmarks\": []}");
  Write(dir.File("user.json"), "{\"landmarks\": []}");
  EXPECT_NO_THROW(CheckOutputFile(dir.File("ours.json"), "landmarks"));
  EXPECT_THROW(CheckOutputFile(dir.File("user.json"), "landmarks"), InvalidInput);
  // A point cache is facecap's when the topology beside it is.
  Write(dir.File("ours.pc2"), "POINTCACHE2");
  Write(dir.File("user.pc2"), "POINTCACHE2");
  EXPECT_NO_THROW(CheckOutputFile(dir.File("ours.pc2"), "register"));
  EXPECT_THROW(CheckOutputFile(dir.File("user.pc2"), "register"), InvalidInput);
  EXPECT_NO_THROW(CheckOutputFile(dir.File("new.ply"), "curvature"));
  EXPECT_NE(Error([&] {
              CheckOutputFile(dir.File("ours.ply"), "curvature", {dir.File("ours.ply")});
            }).find("is an input"),
            std::string::npos);
  fs::create_symlink(dir.File("ours.ply"), dir.File("link.ply"));
  EXPECT_THROW(CheckOutputFile(dir.File("link.ply"), "curvature"), InvalidInput);
  EXPECT_EQ(ReadText(dir.File("user.ply")), "ply\nformat ascii 1.0\nend_header\n");
}

}  // namespace
}  // namespace facecap
