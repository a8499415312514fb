// Logging and progress reporting. A progress bar on a terminal, plain lines otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace facecap {

enum class LogLevel { kQuiet = 0, kInfo = 1, kVerbose = 2 };

// Process-wide verbosity, set once by the CLI from --quiet / --verbose.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

// Messages go to stderr so that stdout carries only a command's results.
void LogInfo(const std::string& message);
void LogVerbose(const std::string& message);
void LogWarning(const std::string& message);

// Also appends every message (verbose ones too, whatever the level) and each progress bar's final
// line to `path` (e.g. SESSION/run.log, by `facecap run`); "" stops. Throws IoError when the file
// cannot be opened for appending.
void SetLogFile(const std::string& path);
// Appends one line to the log file only (nothing when none is set).
void LogToFile(const std::string& message);

// Progress of one long piece of work (frames, vertices). Thread-safe Advance(). Draws a bar
// when stderr is a terminal, otherwise prints a plain line at every 10 %. Silent when quiet.
class Progress {
 public:
  Progress(std::string label, int64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Advance(int64_t amount = 1);
  // Ends the bar (also done by the destructor).
  void Finish();

 private:
  void Draw(int64_t done, bool final);

  std::string label_;
  int64_t total_;
  struct State;
  State* state_;
};

// `value` with `digits` digits after the point ("0.281"), for reports and tables.
std::string FormatFixed(double value, int digits);

// CPU seconds (user + system, all threads) this process has used; with include_children, also
// those of the child processes it has waited for (COLMAP).
double ProcessCpuSeconds(bool include_children = false);

// Wall time since construction, in seconds.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

}  // namespace facecap
