// The runner behind `facecap run`: a table of stages run in order on one session folder, each
// reading what the earlier ones wrote there (never anything held in memory from the run), each
// skipped when its inputs and options are unchanged since it last completed.
//
// Resume. When a stage completes, the runner writes SESSION/<output>/.fingerprint (JSON): a hash
// over the stage's options text and the size and modification time of every input file (a
// folder counts with every file under it), with the list of inputs so that --verbose can say
// what changed. A stage is up to date when that file exists, its hash equals the current one,
// and the stage's output folder is there; it is then skipped with a line saying so. The stages
// write their outputs as a whole (core/files.h StagingFolder), and the fingerprint is written
// only after that, so a stage killed mid-way has no fingerprint and runs again; what a killed
// process left (".NAME.facecap-tmp-PID", ".NAME.facecap-old-PID" of a PID no longer running) is
// removed at the start of the next run. Two runs on one session are refused (a lock file,
// SESSION/.facecap-run.lock).
//
// Forcing. `from`: the named stage and every later one run whatever their fingerprints; earlier
// stages are not run (their outputs must exist: an error naming the first missing one; a stale
// one is a warning). `only`: only the named stage, forced; the earlier stages' outputs must exist
// as with `from`, the later stages are not looked at.
//
// Adding a stage (animate, export, ...) is one PipelineStage entry in the table
// (pipeline/pipeline_stages.cc): its name, output folder, inputs, options text and a run function.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace facecap {

// What every stage of a run sees: the session folder and its config.
struct PipelineContext {
  std::string session;      // the session folder, absolute
  std::string config_path;  // SESSION/session.yaml
  // Opaque to the runner: the stage table's own data (pipeline/pipeline_stages.h: the RunConfig).
  const void* data = nullptr;
};

struct PipelineStage {
  std::string name;    // "reconstruct": what --from / --only take
  std::string output;  // output folder relative to the session ("evaluation/reconstruct")
  // Whether the stage applies to this session (false: listed as not applicable, never run);
  // empty = always. `why_not` receives the reason.
  std::function<bool(const PipelineContext&, std::string* why_not)> applies;
  // Files and folders (absolute paths) whose sizes and modification times the fingerprint covers.
  std::function<std::vector<std::string>(const PipelineContext&)> inputs;
  // The stage's resolved options (and any session content it reads) as text.
  std::function<std::string(const PipelineContext&)> options;
  // Runs the stage, writing SESSION/<output> as a whole; returns its summary for the terminal.
  // Throws the stage's errors.
  std::function<std::string(const PipelineContext&)> run;
};

struct PipelineRunOptions {
  std::string from;  // "" or a stage name
  std::string only;  // "" or a stage name
  bool quiet = false;
};

struct StageOutcome {
  enum class Status { kRan, kUpToDate, kNotApplicable, kNotRequested };
  std::string name;
  Status status = Status::kNotRequested;
  std::string reason;  // why it ran (options changed, first run, forced, ...) or was skipped
  std::string fingerprint;
  double seconds = 0.0;
};

struct PipelineReport {
  std::vector<StageOutcome> stages;
  double seconds = 0.0;
  // One line per stage.
  std::string ToText() const;
};

// A stage's fingerprint: 16 hex digits over `options` and the inputs' relative paths, sizes and
// modification times (folders recursively; a missing input counts as missing). `listing`, when
// given, receives one "path size mtime" line per file.
std::string ComputeFingerprint(const std::string& session, const std::vector<std::string>& inputs,
                               const std::string& options, std::string* listing = nullptr);

// Removes what killed runs left in `session` (and its first-level folders): temporary and
// moved-aside folders and files of PIDs that no longer run. Returns the removed names.
std::vector<std::string> RemoveInterruptedLeftovers(const std::string& session);

// Runs the table as described above. Throws InvalidInput for an unknown --from/--only stage or a
// missing earlier output with --from, and whatever a stage throws (the stages after it are not
// run; the finished ones keep their fingerprints, so the next run resumes there).
PipelineReport RunPipeline(const std::vector<PipelineStage>& stages, const PipelineContext& context,
                           const PipelineRunOptions& options);

}  // namespace facecap
