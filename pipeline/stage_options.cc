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

SelectJob SessionSelectJob(const std::string& session_folder, const SessionSelectOptions& o) {
  SelectJob job;
  job.sequence = SessionPath(session_folder, SessionFile::kSequence);
  job.cache = SessionPath(session_folder, SessionFile::kSequenceCache);
  job.landmarks = SessionPath(session_folder, SessionFile::kLandmarks);
  job.out_dir = SessionPath(session_folder, SessionFolder::kSelect);
  job.out_flag = "";
  ApplySelectOptions(o, &job);
  return job;
}

void ApplySelectOptions(const SessionSelectOptions& o, SelectJob* job) {
  job->selection = o.selection;
  job->analysis = o.analysis;
  job->range_of_motion = o.range_of_motion;
  job->range_of_motion_mode = o.range_of_motion_mode;
  job->greedy = o.greedy;
  job->write_picture = o.write_picture;
}

}  // namespace facecap
