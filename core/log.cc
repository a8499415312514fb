#include "core/log.h"

#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <mutex>
#include <sstream>

#include "core/error.h"

namespace facecap {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
std::mutex g_output_mutex;
std::FILE* g_log_file = nullptr;  // guarded by g_output_mutex

// Callers hold g_output_mutex.
void AppendToLogFile(const char* prefix, const std::string& message) {
  if (!g_log_file) return;
  std::fprintf(g_log_file, "%s%s\n", prefix, message.c_str());
  std::fflush(g_log_file);
}
}  // namespace

void SetLogFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  if (g_log_file) std::fclose(g_log_file);
  g_log_file = nullptr;
  if (path.empty()) return;
  g_log_file = std::fopen(path.c_str(), "a");
  if (!g_log_file) throw IoError("cannot open the log file " + path + " for appending");
}

void LogToFile(const std::string& message) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  AppendToLogFile("", message);
}

void SetLogLevel(LogLevel level) { g_level = static_cast<int>(level); }
LogLevel GetLogLevel() { return static_cast<LogLevel>(g_level.load()); }

void LogInfo(const std::string& message) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  AppendToLogFile("", message);
  if (GetLogLevel() < LogLevel::kInfo) return;
  std::fprintf(stderr, "%s\n", message.c_str());
}

void LogVerbose(const std::string& message) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  AppendToLogFile("", message);
  if (GetLogLevel() < LogLevel::kVerbose) return;
  std::fprintf(stderr, "%s\n", message.c_str());
}

void LogWarning(const std::string& message) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  AppendToLogFile("warning: ", message);
  std::fprintf(stderr, "warning: %s\n", message.c_str());
}

struct Progress::State {
  std::atomic<int64_t> done{0};
  std::atomic<int> last_step{-1};  // last drawn permille (terminal) or decile (plain)
  bool terminal = false;
  bool finished = false;
  Stopwatch watch;
};

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), state_(new State) {
  state_->terminal = isatty(fileno(stderr)) != 0;
}

Progress::~Progress() {
  Finish();
  delete state_;
}

void Progress::Advance(int64_t amount) {
  if (GetLogLevel() < LogLevel::kInfo) return;
  const int64_t done = state_->done.fetch_add(amount) + amount;
  const int step = state_->terminal ? static_cast<int>(1000 * done / total_)
                                    : static_cast<int>(10 * done / total_);
  int last = state_->last_step.load();
  while (step > last) {
    if (state_->last_step.compare_exchange_weak(last, step)) {
      Draw(done, false);
      break;
    }
  }
}

void Progress::Finish() {
  if (state_->finished) return;
  state_->finished = true;
  {
    std::lock_guard<std::mutex> lock(g_output_mutex);
    AppendToLogFile("", label_ + ": " + std::to_string(state_->done.load()) + "/" +
                            std::to_string(total_) + " in " +
                            FormatFixed(state_->watch.Seconds(), 1) + " s");
  }
  if (GetLogLevel() < LogLevel::kInfo) return;
  // Plain lines: the 100 % line was already printed by Advance.
  if (!state_->terminal && state_->last_step.load() >= 10) return;
  Draw(state_->done.load(), true);
}

void Progress::Draw(int64_t done, bool final) {
  std::lock_guard<std::mutex> lock(g_output_mutex);
  const double fraction = std::min(1.0, static_cast<double>(done) / total_);
  if (state_->terminal) {
    const int width = 30;
    const int filled = static_cast<int>(fraction * width);
    std::string bar(filled, '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %5.1f%% %lld/%lld %.1fs%s", label_.c_str(), bar.c_str(),
                 100.0 * fraction, static_cast<long long>(done), static_cast<long long>(total_),
                 state_->watch.Seconds(), final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s: %3.0f%% (%lld/%lld, %.1fs)\n", label_.c_str(), 100.0 * fraction,
                 static_cast<long long>(done), static_cast<long long>(total_),
                 state_->watch.Seconds());
  }
  std::fflush(stderr);
}

std::string FormatFixed(double value, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << value;
  return s.str();
}

double ProcessCpuSeconds(bool include_children) {
  double seconds = 0.0;
  for (const int who : {RUSAGE_SELF, RUSAGE_CHILDREN}) {
    if (who == RUSAGE_CHILDREN && !include_children) continue;
    rusage usage{};
    getrusage(who, &usage);
    seconds += usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
               1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  }
  return seconds;
}

}  // namespace facecap
