// The options of the single-stage commands on a session (`facecap capture SESSION`, `facecap
// reconstruct SESSION`, `facecap landmarks SESSION`, `facecap select SESSION`, `facecap evaluate
// reconstruct SESSION`), in this order of precedence, the last winning:
//   1. the stage's Options struct defaults (what --help shows as a flag's default),
//   2. the stage's section of SESSION/session.yaml (`capture:`, `reconstruct:`, `landmarks:`,
//      `select:`, `evaluate:`; pipeline/run_config.h), when it has one,
//   3. the flags given on the command line.
// The session config is read and checked as `facecap run` reads it (OpenRunSession: the session
// blocks and every stage section), so a bad key or value anywhere in it is refused with the file,
// line and key before any work, and a stage run alone does what the same stage does in `facecap
// run` with the same section.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/run_config.h"
#include "select/select_stage.h"

namespace facecap {

// The sentence about the above for a command's --help, e.g. for section "capture".
std::string StageOptionsHelp(const std::string& section);

// Flags bound to fields of a stage's Options struct O, so that only the flags given on the
// command line override the session's section. The object must outlive parsing and Apply() (the
// flags write into its own copy of O); it is neither copied nor moved.
template <typename O>
class StageFlags {
 public:
  StageFlags() = default;
  StageFlags(const StageFlags&) = delete;
  StageFlags& operator=(const StageFlags&) = delete;

  // `--name` for the field access(O&) returns (a reference), with O's default shown in --help.
  template <typename Access>
  CLI::Option* Add(CLI::App& app, const std::string& name, Access access,
                   const std::string& description) {
    CLI::Option* option = app.add_option(name, access(parsed_), description)->capture_default_str();
    overrides_.push_back([this, option, access](O& o) {
      if (option->count() > 0) access(o) = access(parsed_);
    });
    return option;
  }
  // A flag or option parsed elsewhere (an enum given as text, a negated switch): `apply` runs on
  // the options when `option` was given.
  void OnGiven(CLI::Option* option, std::function<void(O&)> apply) {
    overrides_.push_back([option, apply](O& o) {
      if (option->count() > 0) apply(o);
    });
  }
  // Applies the flags given on the command line onto `options` (the section's), in the order
  // they were added.
  void Apply(O* options) const {
    for (const auto& f : overrides_) f(*options);
  }
  // O's defaults with the flags given applied (for a command run without a session).
  O Defaults() const {
    O o;
    Apply(&o);
    return o;
  }

 private:
  O parsed_;
  std::vector<std::function<void(O&)>> overrides_;
};

// The select stage on a session folder: SESSION/reconstruct/sequence.ply + .pc2 with
// SESSION/landmarks/landmarks.json into SESSION/select/, with `options`.
SelectJob SessionSelectJob(const std::string& session_folder, const SessionSelectOptions& options);
// The options' fields of a select job (selection, analysis, range of motion and its mode,
// rom-greedy, picture), the inputs and output left as they are.
void ApplySelectOptions(const SessionSelectOptions& options, SelectJob* job);

}  // namespace facecap
