// Checked atomic writes (core/files.h). on a full disk facecap printed "wrote" for a
// third of a file and left 0-byte files under their final names, because writes went through
// streams whose errors nobody checked (or were checked before close()).
#include "core/files.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "core/error.h"
#include "tests/support/session_text.h"
#include "tests/support/small_disk.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::TempDir;

TEST(AtomicFile, WritesThroughTheStreamAndRenamesOnCommit) {
  TempDir dir;
  {
    AtomicFile file(dir.File("a.txt"));
    file.stream() << "hello " << 42;
    file.Write("!", 1);
    EXPECT_FALSE(fs::exists(dir.File("a.txt")));  // under a temporary name until Commit
    file.Commit();
  }
  EXPECT_EQ(ReadText(dir.File("a.txt")), "hello 42!");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"a.txt"});
}

TEST(AtomicFile, WithoutCommitNothingIsLeftAndTheOldFileStays) {
  TempDir dir;
  WriteTextAtomically(dir.File("a.txt"), "old");
  {
    AtomicFile file(dir.File("a.txt"));
    file.stream() << "new";
  }
  EXPECT_EQ(ReadText(dir.File("a.txt")), "old");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"a.txt"});
  EXPECT_THROW(
      WriteAtomically(dir.File("a.txt"), [](std::ostream& out) {
        out << "half";
        throw IoError("the writer failed");
      }),
      IoError);
  EXPECT_EQ(ReadText(dir.File("a.txt")), "old");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"a.txt"});
}

TEST(AtomicFile, LargeWritesArriveWhole) {
  TempDir dir;
  std::string big(3 << 20, 'x');
  for (size_t i = 0; i < big.size(); i += 4099) big[i] = static_cast<char>('a' + i % 26);
  WriteAtomically(dir.File("big.bin"), [&](std::ostream& out) {
    out.write(big.data(), 100);
    out.write(big.data() + 100, static_cast<std::streamsize>(big.size() - 100));
  });
  EXPECT_EQ(ReadText(dir.File("big.bin")), big);
}

// The failing write: a file-size limit (EFBIG) works anywhere; a real full tmpfs (ENOSPC) where
// this machine lets the test mount one.
TEST(AtomicFile, AFailedWriteIsAnErrorWithTheOsReasonAndLeavesNothing) {
  TempDir dir;
  WriteTextAtomically(dir.File("a.bin"), "old");
  const std::string big(1 << 20, 'x');
  {
    testing::FileSizeLimit limit(100000);
    try {
      WriteTextAtomically(dir.File("a.bin"), big);
      ADD_FAILURE() << "a write past the file-size limit was reported as done";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("File too large"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(dir.File("a.bin")), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(ReadText(dir.File("a.bin")), "old");
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"a.bin"});

  testing::SmallDisk disk(256 * 1024);
  if (!disk.ok()) GTEST_SKIP() << "this machine does not allow mounting a tmpfs";
  try {
    WriteTextAtomically(disk.path() + "/b.bin", big);
    ADD_FAILURE() << "a write to a full disk was reported as done";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(testing::FolderEntries(disk.path()).empty());
}

TEST(AtomicFile, AMissingFolderIsAnIoError) {
  TempDir dir;
  try {
    WriteTextAtomically(dir.File("no/x.txt"), "x");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  std::ofstream(dir.File("file")) << "x";
  try {
    WriteTextAtomically(dir.File("file/x.txt"), "x");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a folder"), std::string::npos) << e.what();
  }
}

TEST(AtomicFileViaPath, TheWritersFileIsSyncedAndRenamed) {
  TempDir dir;
  WriteAtomicallyViaPath(dir.File("v.avi"), [](const std::string& tmp) {
    std::ofstream(tmp) << "video";
  });
  EXPECT_EQ(ReadText(dir.File("v.avi")), "video");
  EXPECT_THROW(WriteAtomicallyViaPath(dir.File("w.avi"), [](const std::string&) {}), IoError);
  EXPECT_THROW(WriteAtomicallyViaPath(dir.File("w.avi"),
                                      [](const std::string& tmp) {
                                        std::ofstream(tmp) << "half";
                                        throw IoError("the encoder failed");
                                      }),
               IoError);
  EXPECT_EQ(testing::FolderEntries(dir.path()), std::set<std::string>{"v.avi"});
}

// "video /dev/zero does not exist", "folder X does not exist" when X is a file.
TEST(RequireRegularFile, SaysWhatThePathIsInstead) {
  TempDir dir;
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message([] { RequireRegularFile("/dev/zero", "video"); }),
            "video /dev/zero is a character device, not a regular file");
  EXPECT_EQ(message([&] { RequireRegularFile(dir.path(), "video"); }),
            "video " + dir.path() + " is a folder, not a regular file");
  ASSERT_EQ(::mkfifo(dir.File("pipe").c_str(), 0600), 0);
  EXPECT_EQ(message([&] { RequireRegularFile(dir.File("pipe"), "video"); }),
            "video " + dir.File("pipe") + " is a named pipe (FIFO), not a regular file");
  EXPECT_EQ(message([&] { RequireRegularFile(dir.File("none.avi"), "video"); }),
            "video " + dir.File("none.avi") + " does not exist");
  std::ofstream(dir.File("f")) << "x";
  EXPECT_EQ(message([&] { RequireFolder(dir.File("f"), "session folder"); }),
            "session folder " + dir.File("f") + " is a file, not a folder");
  EXPECT_EQ(message([&] { RequireFolder(dir.File("none"), "session folder"); }),
            "session folder " + dir.File("none") + " does not exist");
  EXPECT_NO_THROW(RequireRegularFile(dir.File("f"), "video"));
  EXPECT_NO_THROW(RequireFolder(dir.path(), "session folder"));
}

}  // namespace
}  // namespace facecap
