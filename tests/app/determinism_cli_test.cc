// The same inputs and options give byte-identical outputs (capture/rig.yaml
// changed in its last digits from run to run, reconstruct's tracked RMS between 1.75 and 1.90
// mm on one capture), so that a resumed run can be checked against an uninterrupted one.
//
// A small synthetic session with a ChArUco calibration take (capture calibrates) and the
// rig check on (COLMAP features, matching, triangulation), run end to end:
//  1. twice, the second time on one core (taskset): every output file identical;
//  2. killed with SIGKILL at several points (inside COLMAP's stereo fusion or Poisson, inside
//     select, inside export), then resumed: every output identical to the uninterrupted run,
//     no COLMAP process left behind, and the next run not refused.
// What is compared: every file under the session but the run's own records, whose content is
// the run and not its result: .fingerprint (when it finished), run.log, *.timings.json,
// report/ (a page that shows those times) and COLMAP's logs/. The runs use one session path,
// moved aside in between, since some outputs name their inputs by absolute path.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <thread>

#include "tests/support/session_text.h"
#include "tests/support/small_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::RunFacecap;

bool IsRunRecord(const fs::path& relative) {
  const std::string name = relative.filename().string();
  if (name == ".fingerprint" || name == "run.log" || name == ".facecap-run.lock") return true;
  if (name.size() > 13 && name.compare(name.size() - 13, 13, ".timings.json") == 0) return true;
  for (const auto& part : relative) {
    if (part == "report" || part == "logs") return true;
  }
  return false;
}

uint64_t Fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Every compared file of the session with a hash of its content.
std::map<std::string, uint64_t> Outputs(const std::string& session) {
  std::map<std::string, uint64_t> files;
  for (const auto& e : fs::recursive_directory_iterator(session)) {
    if (!e.is_regular_file()) continue;
    const fs::path relative = fs::relative(e.path(), session);
    if (IsRunRecord(relative)) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    files[relative.string()] = Fnv1a(bytes.str());
  }
  return files;
}

// The files that differ between two output sets (missing ones included), for the failure message.
std::string Differences(const std::map<std::string, uint64_t>& a,
                        const std::map<std::string, uint64_t>& b) {
  std::string text;
  for (const auto& [name, hash] : a) {
    const auto it = b.find(name);
    if (it == b.end())
      text += "  only in the first: " + name + "\n";
    else if (it->second != hash)
      text += "  differs: " + name + "\n";
  }
  for (const auto& [name, hash] : b) {
    if (!a.count(name)) text += "  only in the second: " + name + "\n";
  }
  return text;
}

void Copy(const std::string& from, const std::string& to) {
  fs::remove_all(to);
  fs::copy(from, to, fs::copy_options::recursive);
}

// The COLMAP processes that still work on `session` (their command line names it).
std::vector<pid_t> ColmapProcessesOn(const std::string& session) {
  std::vector<pid_t> found;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = ReadText(e.path().string() + "/cmdline");
    for (char& c : cmdline) {
      if (c == '\0') c = ' ';
    }
    if (cmdline.find("colmap") != std::string::npos && cmdline.find(session) != std::string::npos) {
      const std::string stat = ReadText(e.path().string() + "/stat");
      const size_t close = stat.rfind(')');
      if (close != std::string::npos && close + 2 < stat.size() && stat[close + 2] == 'Z') continue;
      found.push_back(std::stoi(name));
    }
  }
  return found;
}

// Starts `facecap run SESSION -q` and kills it (SIGKILL) as soon as run.log shows `marker`;
// returns whether it was killed (false: the run ended first).
bool RunAndKillAt(const std::string& session, const std::string& marker) {
  const std::string binary = testing::FacecapBinary();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execl(binary.c_str(), binary.c_str(), "run", session.c_str(), "-q", nullptr);
    ::_exit(127);
  }
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < std::chrono::minutes(5)) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;
    if (ReadText(session + "/run.log").find(marker) != std::string::npos) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
  return false;
}

TEST(Determinism, TwoRunsAndResumedRunsGiveIdenticalOutputs) {
  testing::TempDir dir;
  const std::string pristine = dir.File("pristine");
  SynthOptions options = testing::SmallSessionOptions();
  options.calibration_frames = 20;  // capture calibrates from a ChArUco take
  RunSynthSession(options, pristine);
  testing::AppendSmallStageOptions(pristine, /*check_rig=*/true);
  const std::string s = dir.File("s");
  std::string out;

  Copy(pristine, s);
  ASSERT_EQ(RunFacecap("run " + s + " -q", &out), 0) << out;
  const std::map<std::string, uint64_t> first = Outputs(s);
  ASSERT_TRUE(first.count("capture/rig.yaml"));
  ASSERT_TRUE(first.count("reconstruct/sequence.pc2"));
  ASSERT_TRUE(first.count("reconstruct/colmap/database.db"));  // the rig check ran
  ASSERT_TRUE(first.count("export/feature_points.c3d"));
  EXPECT_GT(first.size(), 80u);
  fs::rename(s, dir.File("first"));

  {
    SCOPED_TRACE("a second run, on one core");
    Copy(pristine, s);
    const bool taskset = std::system("command -v taskset >/dev/null 2>&1") == 0;
    ASSERT_EQ(testing::RunFacecapAfter(taskset ? "taskset -c 0 " : "", "run " + s + " -q", &out), 0)
        << out;
    const std::map<std::string, uint64_t> second = Outputs(s);
    EXPECT_EQ(second, first) << Differences(first, second);
  }

  // Killed inside COLMAP (stereo fusion or Poisson meshing: a child process holding files of
  // the session), inside select, and inside export; then resumed.
  for (const std::string marker :
       {std::string("colmap stereo_fusion"), std::string("colmap poisson_mesher"),
        std::string("select: running"), std::string("export: running")}) {
    SCOPED_TRACE("killed at '" + marker + "', then resumed");
    Copy(pristine, s);
    const bool killed = RunAndKillAt(s, marker);
    EXPECT_TRUE(killed) << "the run ended before '" << marker << "'";
    if (marker.rfind("colmap", 0) == 0) {
      std::vector<pid_t> left;
      for (int i = 0; i < 200 && !(left = ColmapProcessesOn(s)).empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      EXPECT_TRUE(left.empty()) << left.size() << " COLMAP processes outlived facecap";
      for (const pid_t p : left) ::kill(p, SIGKILL);
    }
    ASSERT_EQ(RunFacecap("run " + s, &out), 0) << out;  // not refused: the lock is free
    // It resumed: what finished before the kill is not redone.
    EXPECT_NE(out.find("capture: up to date, skipped"), std::string::npos) << out;
    const std::map<std::string, uint64_t> resumed = Outputs(s);
    EXPECT_EQ(resumed, first) << Differences(first, resumed);
  }
}

}  // namespace
}  // namespace facecap
