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
#include <cctype>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/option_table.h"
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

  // `--name` for the field `key` of O's table (O::Describe(), core/option_table.h): the help
  // and the accepted values are the table's, the default shown is O's. Numbers, text, choices and
  // switches given as true/false (a bare flag is added by the command and given to OnGiven).
  CLI::Option* Add(CLI::App& app, const std::string& name, const std::string& key) {
    const OptionField& f = O::Describe().Find(key);
    void* p = f.address(&parsed_);
    std::string help = f.help;
    // "Sequence frames used", but "glb: ..." and "rom-greedy: ..." keep their tag as it is.
    const std::string first_word = help.substr(0, help.find(' '));
    if (!help.empty() && first_word.back() != ':') {
      help[0] = static_cast<char>(std::toupper(help[0]));
    }
    if (f.type != OptionType::kChoice && !f.RangeText().empty()) {
      help += " [" + f.RangeText() + "]";
    }
    CLI::Option* option = nullptr;
    switch (f.type) {
      case OptionType::kBool:
        option = app.add_option(name, *static_cast<bool*>(p), help);
        break;
      case OptionType::kInt:
        option = app.add_option(name, *static_cast<int*>(p), help);
        break;
      case OptionType::kUInt32:
        option = app.add_option(name, *static_cast<uint32_t*>(p), help);
        break;
      case OptionType::kDouble:
        option = app.add_option(name, *static_cast<double*>(p), help);
        break;
      case OptionType::kString:
        option = app.add_option(name, *static_cast<std::string*>(p), help);
        break;
      case OptionType::kChoice: {
        choice_text_.push_back(std::make_unique<std::string>(OptionValueText(f, &parsed_)));
        std::string* text = choice_text_.back().get();
        option = app.add_option(name, *text, help)->check(CLI::IsMember(f.choices));
        overrides_.push_back([option, text, &f](O& o) {
          if (option->count() == 0) return;
          for (size_t i = 0; i < f.choices.size(); ++i) {
            if (f.choices[i] == *text) f.set_choice(f.address(&o), static_cast<int>(i));
          }
        });
        return option->capture_default_str();
      }
      default:
        throw std::logic_error(key + ": a list is not a flag");
    }
    if (f.type != OptionType::kString && f.type != OptionType::kBool) {
      option->check(CLI::Validator(
          [&f](std::string& text) -> std::string {
            try {
              if (f.range.Contains(std::stod(text))) return "";
            } catch (const std::exception&) {
              return "";  // not a number: CLI11's conversion says so
            }
            return "must be " + f.range.Text() + ", got " + text;
          },
          "", ""));
    }
    overrides_.push_back([this, option, &f](O& o) {
      if (option->count() > 0) CopyOptionValue(f, &parsed_, &o);
    });
    return option->capture_default_str();
  }
  // `--name` for the field access(O&) returns (a reference), with O's default shown in --help
  // (a field that is not in O's table).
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
  std::vector<std::unique_ptr<std::string>> choice_text_;  // the text of choice flags
  std::vector<std::function<void(O&)>> overrides_;
};

// The select stage's inputs on a session folder: SESSION/reconstruct/sequence.ply + .pc2 with
// SESSION/landmarks/landmarks.json, into SESSION/select/.
SelectInputs SessionSelectInputs(const std::string& session_folder);

}  // namespace facecap
