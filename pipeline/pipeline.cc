#include "pipeline/pipeline.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/log.h"
#include "core/output_folder.h"
#include "core/session_layout.h"
#include "core/session_lock.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {


uint64_t Fnv1a(const std::string& text, uint64_t hash = 1469598103934665603ull) {
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

std::string Hex(uint64_t v) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

std::string Relative(const std::string& session, const fs::path& p) {
  std::error_code ec;
  const fs::path rel = fs::relative(p, session, ec);
  if (ec || rel.empty() || rel.string().rfind("..", 0) == 0) return p.string();
  return rel.string();
}

void StampFile(const std::string& session, const fs::path& p, std::ostringstream* out) {
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  const auto time = fs::last_write_time(p, ec);
  const long long ns =
      ec ? 0
         : std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count();
  *out << Relative(session, p) << " " << (ec ? -1 : static_cast<long long>(size)) << " " << ns
       << "\n";
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&now));
  return buffer;
}

struct Stored {
  bool present = false;
  std::string fingerprint, listing, options, finished;
  bool has_outputs = false;
  std::string outputs;  // the listing of the stage's own output folder when it finished
};

Stored ReadStored(const std::string& folder) {
  Stored s;
  std::ifstream in(folder + "/" + kFingerprintFileName);
  if (!in) return s;
  try {
    nlohmann::json j;
    in >> j;
    s.fingerprint = j.value("fingerprint", "");
    s.listing = j.value("inputs", "");
    s.options = j.value("options", "");
    s.finished = j.value("finished", "");
    s.has_outputs = j.contains("outputs");
    s.outputs = j.value("outputs", "");
    s.present = !s.fingerprint.empty();
  } catch (const std::exception&) {
    s.present = false;  // unreadable: as if absent, the stage runs again
  }
  return s;
}

// What differs between two listings ("a changed (and 2 more)"), or "" when nothing does.
std::string ListingChange(const std::string& stored_listing, const std::string& listing) {
  auto parse = [](const std::string& text) {
    std::map<std::string, std::string> m;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
      const size_t space = line.find(' ');
      m[line.substr(0, space)] = space == std::string::npos ? "" : line.substr(space + 1);
    }
    return m;
  };
  const auto before = parse(stored_listing), now = parse(listing);
  std::vector<std::string> changed;
  for (const auto& [path, stamp] : now) {
    const auto it = before.find(path);
    if (it == before.end())
      changed.push_back(path + " is new");
    else if (it->second != stamp)
      changed.push_back(path + " changed");
  }
  for (const auto& [path, stamp] : before) {
    if (!now.count(path)) changed.push_back(path + " is gone");
  }
  if (changed.empty()) return "";
  std::string text = changed[0];
  if (changed.size() > 1) text += " (and " + std::to_string(changed.size() - 1) + " more)";
  return text;
}

// The listing of a stage's output folder (every file but its fingerprint).
std::string OutputListing(const std::string& session, const std::string& folder) {
  std::string listing;
  ComputeFingerprint(session, {folder}, "", &listing);
  return listing;
}

// What differs since the stage last finished, for the "why it runs" line: its options, an
// input, or its own output (damaged or edited since: a corrupt sequence.ply was never
// rewritten because the fingerprint covered only reconstruct's inputs).
std::string DescribeChange(const Stored& stored, const std::string& listing,
                           const std::string& options, const std::string& outputs) {
  if (stored.options != options) return "options changed";
  const std::string inputs = ListingChange(stored.listing, listing);
  if (!inputs.empty()) return inputs;
  if (stored.has_outputs) {
    const std::string own = ListingChange(stored.outputs, outputs);
    if (!own.empty()) return "its output changed since it was written: " + own;
  }
  return "inputs changed";
}

const char* StatusWord(StageOutcome::Status s) {
  switch (s) {
    case StageOutcome::Status::kRan:
      return "ran";
    case StageOutcome::Status::kUpToDate:
      return "up to date";
    case StageOutcome::Status::kNotApplicable:
      return "not applicable";
    case StageOutcome::Status::kNotRequested:
      return "not requested";
  }
  return "?";
}

}  // namespace

std::string PipelineReport::ToText() const {
  std::ostringstream out;
  for (const StageOutcome& s : stages) {
    char line[256];
    std::snprintf(
        line, sizeof line, "  %-16s %-15s %8s  %s\n", s.name.c_str(), StatusWord(s.status),
        s.status == StageOutcome::Status::kRan ? (FormatFixed(s.seconds, 1) + " s").c_str() : "",
        s.reason.c_str());
    out << line;
  }
  out << "  total " << FormatFixed(seconds, 1) << " s\n";
  return out.str();
}

std::string ComputeFingerprint(const std::string& session, const std::vector<std::string>& inputs,
                               const std::string& options, std::string* listing) {
  std::ostringstream stamps;
  for (const std::string& input : inputs) {
    std::error_code ec;
    const fs::path p(input);
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::recursive_directory_iterator(p, ec)) {
        if (e.is_regular_file(ec) && e.path().filename() != kFingerprintFileName) {
          files.push_back(e.path());
        }
      }
      std::sort(files.begin(), files.end());
      for (const fs::path& f : files) StampFile(session, f, &stamps);
    } else if (fs::exists(p, ec)) {
      StampFile(session, p, &stamps);
    } else {
      stamps << Relative(session, p) << " missing\n";
    }
  }
  if (listing) *listing = stamps.str();
  return Hex(Fnv1a(stamps.str(), Fnv1a(options)));
}

std::vector<std::string> RemoveInterruptedLeftovers(const std::string& session) {
  return RemoveLeftovers(session);
}

PipelineReport RunPipeline(const std::vector<PipelineStage>& stages, const PipelineContext& context,
                           const PipelineRunOptions& options) {
  const Stopwatch total;
  auto index_of = [&](const std::string& name, const char* flag) {
    for (size_t i = 0; i < stages.size(); ++i) {
      if (stages[i].name == name) return static_cast<int>(i);
    }
    std::string list;
    for (const auto& s : stages) list += (list.empty() ? "" : ", ") + s.name;
    throw InvalidInput(std::string(flag) + " " + name + ": no such stage (stages: " + list + ")");
  };
  if (!options.from.empty() && !options.only.empty()) {
    throw InvalidInput("give --from or --only, not both");
  }
  const int from = options.from.empty() ? -1 : index_of(options.from, "--from");
  const int only = options.only.empty() ? -1 : index_of(options.only, "--only");

  const SessionLock lock(context.session, SessionAccess::kWrite, "run");
  for (const std::string& name : RemoveInterruptedLeftovers(context.session)) {
    LogInfo("removed " + name + ", left by an interrupted run");
  }

  PipelineReport report;
  const int n = static_cast<int>(stages.size());
  for (int i = 0; i < n; ++i) {
    const PipelineStage& stage = stages[i];
    StageOutcome outcome;
    outcome.name = stage.name;
    const std::string tag =
        "[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + stage.name + ": ";
    std::string why_not;
    if (stage.applies && !stage.applies(context, &why_not)) {
      outcome.status = StageOutcome::Status::kNotApplicable;
      outcome.reason = why_not;
      LogInfo(tag + "not applicable (" + why_not + ")");
      report.stages.push_back(outcome);
      continue;
    }
    const std::string folder = context.session + "/" + stage.output;
    const std::string opts = stage.options ? stage.options(context) : "";
    std::string listing;
    const std::string fingerprint = ComputeFingerprint(
        context.session, stage.inputs ? stage.inputs(context) : std::vector<std::string>{}, opts,
        &listing);
    outcome.fingerprint = fingerprint;
    const Stored stored = ReadStored(folder);
    const bool output_present = fs::is_directory(folder);
    const std::string outputs = output_present ? OutputListing(context.session, folder) : "";
    const bool up_to_date = output_present && stored.present && stored.fingerprint == fingerprint &&
                            (!stored.has_outputs || stored.outputs == outputs);

    const bool requested = only >= 0 ? i == only : from < 0 || i >= from;
    if (!requested) {
      if (!output_present && only >= 0 && i > only) {
        // After the --only stage, which may be running on a session for the first time.
        outcome.status = StageOutcome::Status::kNotRequested;
        outcome.reason = "not run";
        LogVerbose(tag + "not requested, not run");
        report.stages.push_back(outcome);
        continue;
      }
      if (!output_present) {
        throw InvalidInput("stage " + stage.name + " has not run on " + context.session + " (no " +
                           stage.output + "/): run without " + (only >= 0 ? "--only" : "--from") +
                           " first");
      }
      if (!up_to_date) {
        LogWarning(
            stage.name + "'s output is out of date (" +
            (stored.present ? DescribeChange(stored, listing, opts, outputs) : "no fingerprint") +
            "); not rerun, as " + (only >= 0 ? "--only" : "--from") + " asks");
      }
      outcome.status = StageOutcome::Status::kNotRequested;
      outcome.reason = up_to_date ? "kept" : "kept, out of date";
      LogVerbose(tag + "not requested, " + outcome.reason);
      report.stages.push_back(outcome);
      continue;
    }
    const bool forced = i == only || i == from || (from >= 0 && i > from);
    if (up_to_date && !forced) {
      outcome.status = StageOutcome::Status::kUpToDate;
      outcome.reason = "inputs and options unchanged since " + stored.finished + " (fingerprint " +
                       fingerprint + ")";
      LogInfo(tag + "up to date, skipped: " + outcome.reason);
      report.stages.push_back(outcome);
      continue;
    }
    outcome.reason = forced ? std::string("forced by ") + (only >= 0 ? "--only" : "--from")
                     : !output_present ? "no output yet"
                     : !stored.present ? "no fingerprint (an earlier run did not finish it)"
                                       : DescribeChange(stored, listing, opts, outputs);
    LogInfo(tag + "running (" + outcome.reason + ")");
    const Stopwatch watch;
    const std::string summary = stage.run(context);
    outcome.seconds = watch.Seconds();
    outcome.status = StageOutcome::Status::kRan;
    if (!summary.empty()) {
      LogToFile(summary);
      if (!options.quiet) std::printf("%s", summary.c_str());
      std::fflush(stdout);
    }
    if (!fs::is_directory(folder)) {
      throw IoError("stage " + stage.name + " finished without writing " + folder);
    }
    // The inputs again: a stage may read an input that an earlier stage of this run rewrote,
    // never its own outputs, so the listing taken before it ran is the right one.
    nlohmann::json j = {{"stage", stage.name},
                        {"fingerprint", fingerprint},
                        {"finished", UtcNow()},
                        {"seconds", outcome.seconds},
                        {"options", opts},
                        {"inputs", listing},
                        {"outputs", OutputListing(context.session, folder)}};
    WriteTextAtomically(folder + "/" + kFingerprintFileName, j.dump(2) + "\n");
    LogInfo(tag + "done in " + FormatFixed(outcome.seconds, 1) + " s");
    report.stages.push_back(outcome);
  }
  report.seconds = total.Seconds();
  return report;
}

}  // namespace facecap
