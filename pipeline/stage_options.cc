#include "pipeline/stage_options.h"

#include "core/files.h"
#include "core/session_layout.h"

namespace facecap {

std::string StageOptionsHelp(const std::string& section) {
  return "Options: the defaults shown here, overridden by the `" + section +
         ":` section of SESSION/session.yaml when it has one (the keys of `facecap config "
         "--print-defaults`; the file is checked as `facecap run` checks it), overridden by the "
         "flags given here.";
}

SelectInputs SessionSelectInputs(const std::string& session_folder) {
  SelectInputs inputs;
  inputs.sequence = SessionPath(session_folder, SessionFile::kSequence);
  inputs.cache = SessionPath(session_folder, SessionFile::kSequenceCache);
  inputs.landmarks = SessionPath(session_folder, SessionFile::kLandmarks);
  inputs.out_dir = SessionPath(session_folder, SessionFolder::kSelect);
  inputs.out_flag = "";
  return inputs;
}

}  // namespace facecap
