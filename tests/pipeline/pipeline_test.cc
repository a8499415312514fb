// The runner of `facecap run` (pipeline/pipeline.h) on a table of small fake stages that write
// files the way the real ones do (a StagingFolder committed when complete): a second run skips
// everything, a changed input or option reruns that stage and those after it, --from and --only
// force, and a run killed mid-stage (simulated: a stage that throws, a temporary folder a dead
// process left) resumes with that stage without redoing the finished ones.
#include "pipeline/pipeline.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "core/error.h"
#include "core/files.h"
#include "core/output_folder.h"
#include "core/session_layout.h"
#include "pipeline/pipeline_stages.h"
#include "tests/support/session_text.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

struct Fake {
  std::map<std::string, int> runs;          // times each stage ran
  std::map<std::string, std::string> opts;  // each stage's options text
  std::string fail;                         // a stage that throws (once)
};

// a reads input.txt -> a/out.txt; b reads a/out.txt -> b/out.txt; c reads b/out.txt.
std::vector<PipelineStage> Table(Fake* fake) {
  std::vector<PipelineStage> stages;
  const std::vector<std::pair<std::string, std::string>> chain = {
      {"a", "input.txt"}, {"b", "a/out.txt"}, {"c", "b/out.txt"}};
  for (const auto& [name, input] : chain) {
    PipelineStage s;
    s.name = name;
    s.output = name;
    const std::string in = input, n = name;
    s.inputs = [in](const PipelineContext& c) {
      return std::vector<std::string>{c.session + "/" + in};
    };
    s.options = [fake, n](const PipelineContext&) { return fake->opts[n]; };
    s.run = [fake, in, n](const PipelineContext& c) {
      std::ifstream f(c.session + "/" + in);
      std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      StagingFolder out(c.session + "/" + n, OutputFolderOptions{n, false, {}, false, ""});
      std::ofstream(out.File("out.txt")) << text << n;
      if (fake->fail == n) {
        fake->fail.clear();
        throw IoError("stage " + n + " failed half-way");
      }
      out.Commit();
      ++fake->runs[n];
      return std::string();
    };
    stages.push_back(s);
  }
  return stages;
}

std::vector<StageOutcome::Status> RunTable(const std::vector<PipelineStage>& table,
                                           const std::string& session,
                                           const PipelineRunOptions& options = {}) {
  PipelineContext context{session, session + "/session.yaml", nullptr};
  std::vector<StageOutcome::Status> statuses;
  for (const StageOutcome& s : RunPipeline(table, context, options).stages) {
    statuses.push_back(s.status);
  }
  return statuses;
}

using S = StageOutcome::Status;

// File modification times have a coarse granularity on some file systems: make a rewrite show.
void Rewrite(const std::string& path, const std::string& text) {
  const auto before = fs::exists(path) ? fs::last_write_time(path) : fs::file_time_type{};
  std::ofstream(path) << text;
  if (fs::last_write_time(path) == before) {
    fs::last_write_time(path, before + std::chrono::seconds(1));
  }
}

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override { std::ofstream(dir.File("input.txt")) << "x"; }
  testing::TempDir dir;
  Fake fake;
};

// facecap run's stage table is the session layout's list of stages: the same names, in the
// same order, each writing the folder the layout gives it (the report lists them from there).
TEST(FacecapStages, AreTheSessionLayoutsStagesInOrder) {
  const std::vector<PipelineStage> stages = FacecapStages();
  const std::vector<SessionStage>& layout = SessionStages();
  ASSERT_EQ(stages.size(), layout.size());
  for (size_t i = 0; i < stages.size(); ++i) {
    EXPECT_EQ(stages[i].name, layout[i].name);
    EXPECT_EQ(stages[i].output, RelativePath(layout[i].folder)) << stages[i].name;
  }
}

TEST_F(PipelineTest, SecondRunSkipsEveryStage) {
  const auto table = Table(&fake);
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kRan, S::kRan, S::kRan}));
  EXPECT_TRUE(fs::exists(dir.File("a/.fingerprint")));
  EXPECT_EQ(RunTable(table, dir.path()),
            (std::vector<S>{S::kUpToDate, S::kUpToDate, S::kUpToDate}));
  EXPECT_EQ(fake.runs["a"], 1);
  EXPECT_EQ(fake.runs["c"], 1);
}

TEST_F(PipelineTest, ChangedInputRerunsThatStageAndTheLaterOnes) {
  const auto table = Table(&fake);
  RunTable(table, dir.path());
  Rewrite(dir.File("input.txt"), "y");
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kRan, S::kRan, S::kRan}));
  std::ifstream f(dir.File("c/out.txt"));
  std::string text;
  f >> text;
  EXPECT_EQ(text, "yabc");
}

// a damaged reconstruct/sequence.ply made every later run fail at landmarks,
// because the fingerprint covered only reconstruct's inputs. A stage whose own output changed
// since it wrote it runs again.
TEST_F(PipelineTest, AChangedOutputRerunsItsStage) {
  const auto table = Table(&fake);
  RunTable(table, dir.path());
  Rewrite(dir.File("b/out.txt"), "damaged");
  PipelineContext context{dir.path(), dir.path() + "/session.yaml", nullptr};
  const PipelineReport report = RunPipeline(table, context, {});
  ASSERT_EQ(report.stages.size(), 3u);
  EXPECT_EQ(report.stages[0].status, S::kUpToDate);
  EXPECT_EQ(report.stages[1].status, S::kRan);
  EXPECT_EQ(report.stages[1].reason, "its output changed since it was written: b/out.txt changed");
  EXPECT_EQ(report.stages[2].status, S::kRan);  // it reads b/out.txt, now rewritten
  EXPECT_EQ(testing::ReadText(dir.File("b/out.txt")), "xab");
  EXPECT_EQ(RunTable(table, dir.path()),
            (std::vector<S>{S::kUpToDate, S::kUpToDate, S::kUpToDate}));
}

TEST_F(PipelineTest, ChangedOptionRerunsThatStageAndTheLaterOnes) {
  const auto table = Table(&fake);
  RunTable(table, dir.path());
  fake.opts["b"] = "threshold: 2";
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kUpToDate, S::kRan, S::kRan}));
  EXPECT_EQ(RunTable(table, dir.path()),
            (std::vector<S>{S::kUpToDate, S::kUpToDate, S::kUpToDate}));
}

TEST_F(PipelineTest, FromAndOnlyForce) {
  const auto table = Table(&fake);
  RunTable(table, dir.path());
  PipelineRunOptions from;
  from.from = "b";
  EXPECT_EQ(RunTable(table, dir.path(), from),
            (std::vector<S>{S::kNotRequested, S::kRan, S::kRan}));
  PipelineRunOptions only;
  only.only = "a";
  // Only a runs; b and c are kept although their input changed (a warning says so).
  EXPECT_EQ(RunTable(table, dir.path(), only),
            (std::vector<S>{S::kRan, S::kNotRequested, S::kNotRequested}));
  EXPECT_EQ(fake.runs["a"], 2);
  EXPECT_EQ(fake.runs["b"], 2);
  // ... and the next plain run catches up.
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kUpToDate, S::kRan, S::kRan}));
}

TEST_F(PipelineTest, OnlyDoesNotNeedTheLaterOutputs) {
  const auto table = Table(&fake);
  PipelineRunOptions first;
  first.only = "b";
  // b needs a's output ...
  try {
    RunTable(table, dir.path(), first);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("stage a has not run"), std::string::npos) << e.what();
  }
  // ... but not c's, which has never run.
  PipelineRunOptions only_a;
  only_a.only = "a";
  EXPECT_EQ(RunTable(table, dir.path(), only_a),
            (std::vector<S>{S::kRan, S::kNotRequested, S::kNotRequested}));
  EXPECT_EQ(RunTable(table, dir.path(), first),
            (std::vector<S>{S::kNotRequested, S::kRan, S::kNotRequested}));
  EXPECT_EQ(fake.runs["c"], 0);
}

TEST_F(PipelineTest, FromNeedsTheEarlierOutputsAndKnownNames) {
  const auto table = Table(&fake);
  PipelineRunOptions from;
  from.from = "c";
  try {
    RunTable(table, dir.path(), from);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("stage a has not run"), std::string::npos) << e.what();
  }
  PipelineRunOptions bad;
  bad.only = "reconstrut";
  try {
    RunTable(table, dir.path(), bad);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("no such stage (stages: a, b, c)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(fake.runs.size(), 0u);
}

TEST_F(PipelineTest, AFailedStageLeavesNothingAndTheNextRunResumesThere) {
  const auto table = Table(&fake);
  fake.fail = "b";
  EXPECT_THROW(RunTable(table, dir.path()), IoError);
  EXPECT_TRUE(fs::exists(dir.File("a/.fingerprint")));
  EXPECT_FALSE(fs::exists(dir.File("b")));
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kUpToDate, S::kRan, S::kRan}));
  EXPECT_EQ(fake.runs["a"], 1);
}

TEST_F(PipelineTest, AKilledRunsLeftoversAreRemovedAndItsStageRunsAgain) {
  const auto table = Table(&fake);
  RunTable(table, dir.path());
  // A process killed inside stage b: b's previous output without its new fingerprint (the old
  // one removed as StagingFolder::Commit would have replaced the folder), a temporary folder
  // and a moved-aside folder of a PID that no longer runs.
  fs::remove(dir.File("b/.fingerprint"));
  const long dead = 999999999;  // above Linux's pid_max
  fs::create_directories(dir.File(".b.facecap-tmp-" + std::to_string(dead)));
  fs::create_directories(dir.File(".c.facecap-old-" + std::to_string(dead)));
  std::ofstream(dir.File("a/.out.facecap-tmp-" + std::to_string(dead) + ".txt")) << "half";
  // A temporary folder of a live process (this one) is left alone.
  const std::string live = dir.File(".x.facecap-tmp-" + std::to_string(getpid()));
  fs::create_directories(live);
  EXPECT_EQ(RunTable(table, dir.path()), (std::vector<S>{S::kUpToDate, S::kRan, S::kRan}));
  for (const auto& e : fs::recursive_directory_iterator(dir.path())) {
    const std::string name = e.path().filename().string();
    if (e.path() == live) continue;
    EXPECT_EQ(name.find(std::to_string(dead)), std::string::npos) << e.path();
  }
  EXPECT_TRUE(fs::exists(live));
}

TEST_F(PipelineTest, ASecondRunOnTheSameSessionIsRefused) {
  // Another process holds the session's lock (its own open file description, as a second
  // facecap would): the run is refused before any stage, naming the holder.
  const std::string lock_path = dir.File(".facecap-run.lock");
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string holder = "facecap select (pid 4242)\n";
  ASSERT_EQ(::write(fd, holder.data(), holder.size()), static_cast<ssize_t>(holder.size()));
  try {
    RunTable(Table(&fake), dir.path());
    ADD_FAILURE() << "a second run on a locked session was not refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("facecap select (pid 4242) is writing to it"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.File("a")));
  ::close(fd);
  // Released: the same run goes ahead, and a stage that runs a nested pipeline in this process
  // (facecap run calling a stage that takes the lock again) is not refused by itself.
  auto table = Table(&fake);
  bool nested_ran = false;
  table[0].run = [&](const PipelineContext& c) {
    RunPipeline(Table(&fake), c, {});
    nested_ran = true;
    return std::string();
  };
  EXPECT_NO_THROW(RunTable(table, dir.path()));
  EXPECT_TRUE(nested_ran);
}

TEST(Fingerprint, CoversContentOptionsAndFolders) {
  testing::TempDir dir;
  fs::create_directories(dir.File("f"));
  std::ofstream(dir.File("f/one")) << "1";
  const std::string a = ComputeFingerprint(dir.path(), {dir.File("f")}, "o");
  EXPECT_EQ(a.size(), 16u);
  EXPECT_EQ(ComputeFingerprint(dir.path(), {dir.File("f")}, "o"), a);
  EXPECT_NE(ComputeFingerprint(dir.path(), {dir.File("f")}, "p"), a);
  std::ofstream(dir.File("f/two")) << "2";
  const std::string b = ComputeFingerprint(dir.path(), {dir.File("f")}, "o");
  EXPECT_NE(b, a);
  Rewrite(dir.File("f/two"), "22");
  EXPECT_NE(ComputeFingerprint(dir.path(), {dir.File("f")}, "o"), b);
  // A missing input is part of the fingerprint too (it changes when the file appears).
  std::string listing;
  ComputeFingerprint(dir.path(), {dir.File("nothing")}, "", &listing);
  EXPECT_EQ(listing, "nothing missing\n");
}

}  // namespace
}  // namespace facecap
