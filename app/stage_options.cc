#include "app/stage_options.h"

#include "core/files.h"

namespace facecap {

std::string StageOptionsHelp(const std::string& section) {
  return "Options: the defaults shown here, overridden by the `" + section +
         ":` section of SESSION/session.yaml when it has one (the keys of `facecap config "
         "--print-defaults`; the file is checked as `facecap run` checks it), overridden by the "
         "flags given here.";
}

SelectJob SessionSelectJob(const std::string& session_folder, const SessionSelectOptions& o) {
  SelectJob job;
  job.sequence = session_folder + "/reconstruct/sequence.ply";
  job.cache = session_folder + "/reconstruct/sequence.pc2";
  job.landmarks = session_folder + "/landmarks/landmarks.json";
  job.out_dir = session_folder + "/select";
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
