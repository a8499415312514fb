// `facecap capture SESSION`: check the videos, synchronize the cameras and calibrate the rig
// (capture/capture_stage.h).
#include <cstdio>
#include <string>

#include "app/cli_common.h"
#include "app/commands.h"
#include "capture/capture_stage.h"
#include "pipeline/pipeline_stages.h"
#include "pipeline/stage_options.h"

namespace facecap {

int RunCaptureCommand(int argc, char** argv) {
  CLI::App app("Check a session's videos, synchronize the cameras (flash or brightness) and "
               "calibrate the rig from the ChArUco calibration take (or take the given rig.yaml); "
               "writes SESSION/capture/ (rig.yaml, sync.json, calibration.json, calibration.png). " +
                   StageOptionsHelp("capture"),
               "capture");
  std::string session;
  StageFlags<CaptureOptions> flags;
  bool quiet = false, verbose = false;
  app.add_option("SESSION", session, "Session folder or its session.yaml")->required();
  flags.Add(app, "--stride", "calibration_stride");
  flags.Add(app, "--max-rms-px", "calibration.max_rms_px");
  flags.Add(app, "--min-views", "calibration.min_views_per_camera");
  AddLogFlags(app, &quiet, &verbose);
  if (const int code = ParseCommand(app, argc, argv); code >= 0) return code;
  const SessionLock lock(SessionFolderArg(session), SessionAccess::kWrite, "capture");
  ApplyLogFlags(quiet, verbose);
  // session.yaml's capture: section (checked as facecap run checks it), then the flags.
  CaptureOptions options = OpenRunSession(session).config.capture;
  flags.Apply(&options);
  const CaptureResult result = RunCaptureStage(session, options);
  if (!quiet) std::printf("%s", result.ToText().c_str());
  std::printf("wrote %s/capture/ (rig.yaml, sync.json%s)\n", result.session.folder.c_str(),
              result.rig_given ? "" : ", calibration.json, calibration.png");
  return 0;
}

}  // namespace facecap
