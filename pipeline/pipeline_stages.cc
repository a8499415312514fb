#include "pipeline/pipeline_stages.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "animate/animate_stage.h"
#include "animate/evaluate_animate.h"
#include "capture/session.h"
#include "core/error.h"
#include "core/files.h"
#include "core/session_layout.h"
#include "export/export_stage.h"
#include "pipeline/retarget_stage.h"
#include "pipeline/stage_options.h"
#include "report/report.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {

const RunSession& Session(const PipelineContext& c) {
  return *static_cast<const RunSession*>(c.data);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The face videos (and the calibration videos or the given rig) of the session.
std::vector<std::string> SessionInputs(const PipelineContext& c, bool calibration) {
  const SessionConfig s = LoadSessionConfig(c.config_path);
  std::vector<std::string> inputs;
  for (const SessionCamera& cam : s.cameras) {
    inputs.push_back(cam.video);
    if (calibration && !cam.calibration_video.empty()) inputs.push_back(cam.calibration_video);
  }
  if (calibration && !s.rig_path.empty()) inputs.push_back(s.rig_path);
  return inputs;
}

std::vector<std::string> In(const PipelineContext& c, const std::vector<SessionFile>& files,
                            const std::vector<std::string>& more = {}) {
  std::vector<std::string> paths;
  for (const SessionFile f : files) paths.push_back(SessionPath(c.session, f));
  paths.insert(paths.end(), more.begin(), more.end());
  return paths;
}

std::string Options(const PipelineContext& c, const std::string& section) {
  return Session(c).session_text + "\n" + RunConfigSectionYaml(section, Session(c).config, false);
}

}  // namespace

RunSession OpenRunSession(const std::string& session_or_config) {
  const SessionConfig s = LoadSessionConfig(session_or_config);  // the session blocks
  RunSession r;
  r.folder = s.folder;
  r.config_path = s.path;
  r.ground_truth = s.ground_truth;
  const std::string text = ReadText(s.path);
  r.config = ParseRunConfig(s.path, text);  // the stage sections
  r.session_text = SessionBlocksCanonical(s.path, text);
  return r;
}

bool WriteResolvedConfig(const RunSession& session) {
  const std::string text = ReadText(session.config_path);
  const std::string resolved = ResolvedSessionYaml(text, session.config);
  if (resolved == text) return false;
  WriteTextAtomically(session.config_path, resolved);
  return true;
}

std::vector<PipelineStage> FacecapStages() {
  std::vector<PipelineStage> stages;

  stages.push_back({"capture", RelativePath(SessionFolder::kCapture), nullptr,
                    [](const PipelineContext& c) { return SessionInputs(c, true); },
                    [](const PipelineContext& c) { return Options(c, "capture"); },
                    [](const PipelineContext& c) {
                      return RunCaptureStage(c.config_path, Session(c).config.capture).ToText();
                    }});

  stages.push_back({"reconstruct", RelativePath(SessionFolder::kReconstruct), nullptr,
                    [](const PipelineContext& c) {
                      return In(c,
                                {SessionFile::kRig, SessionFile::kSync},
                                SessionInputs(c, false));
                    },
                    [](const PipelineContext& c) { return Options(c, "reconstruct"); },
                    [](const PipelineContext& c) {
                      ReconstructOptions o = Session(c).config.reconstruct;
                      // One COLMAP program for every step (as `facecap reconstruct --colmap`).
                      o.fusion.run.executable = o.rig_check.run.executable;
                      o.poisson.run.executable = o.rig_check.run.executable;
                      return RunReconstructStage(c.config_path, o).ToText();
                    }});

  stages.push_back({"landmarks", RelativePath(SessionFolder::kLandmarks), nullptr,
                    [](const PipelineContext& c) {
                      return In(c,
                                {SessionFile::kRig, SessionFile::kSync,
                                 SessionFile::kSequence,
                                 SessionFile::kSequenceCache,
                                 SessionFile::kReconstructReport},
                                SessionInputs(c, false));
                    },
                    [](const PipelineContext& c) { return Options(c, "landmarks"); },
                    [](const PipelineContext& c) {
                      return RunLandmarksStage(c.session, Session(c).config.landmarks).ToText();
                    }});

  stages.push_back(
      {"select", RelativePath(SessionFolder::kSelect), nullptr,
       [](const PipelineContext& c) {
         return In(c,
                   {SessionFile::kSequence, SessionFile::kSequenceCache,
                    SessionFile::kLandmarks});
       },
       [](const PipelineContext& c) { return Options(c, "select"); },
       [](const PipelineContext& c) {
         // As `facecap select SESSION` (pipeline/stage_options.h): select/ is whole or absent.
         return RunSelect(SessionSelectInputs(c.session), Session(c).config.select).ToText();
       }});

  // Onto another face, when the session has one (pipeline/retarget_stage.h); it needs only
  // select/ and landmarks/, so it comes right after select.
  stages.push_back(RetargetPipelineStage(
      [](const PipelineContext& c) -> const SessionRetargetOptions& {
        return Session(c).config.retarget;
      },
      [](const PipelineContext& c) { return Options(c, "retarget"); }));

  stages.push_back({"animate", RelativePath(SessionFolder::kAnimate), nullptr,
                    [](const PipelineContext& c) {
                      return In(c, {SessionFile::kSequence,
                                    SessionFile::kSequenceCache,
                                    SessionFile::kFeaturePoints});
                    },
                    [](const PipelineContext& c) { return Options(c, "animate"); },
                    [](const PipelineContext& c) {
                      AnimateJob job;
                      job.session = c.session;
                      job.options = Session(c).config.animate;
                      return RunAnimate(job).ToText();
                    }});

  stages.push_back(
      {"evaluate", RelativePath(SessionFolder::kEvaluateReconstruct),
       [](const PipelineContext& c, std::string* why_not) {
         const std::string& truth = Session(c).ground_truth;
         if (truth.empty())
           *why_not = "the session names no ground_truth";
         else if (!fs::is_directory(truth))
           *why_not = "no ground truth folder " + truth;
         return why_not->empty();
       },
       [](const PipelineContext& c) {
         const std::string gt = Session(c).ground_truth;
         return In(c,
                   {SessionFile::kRig, SessionFile::kSync,
                    SessionFile::kReference, SessionFile::kSequence,
                    SessionFile::kSequenceCache,
                    SessionFile::kReconstructReport},
                   {gt + "/" + FileName(SessionFile::kTruthRig),
                    gt + "/" + FileName(SessionFile::kTruthSync),
                    gt + "/" + FileName(SessionFile::kTruthSequence),
                    gt + "/" + FileName(SessionFile::kTruthSequenceCache)});
       },
       [](const PipelineContext& c) {
         // The version changes with what the evaluation writes (2: vertex_errors.json for the
         // report's renders), so that sessions evaluated before are evaluated again.
         return "evaluation outputs 2\n" + Options(c, "evaluate");
       },
       [](const PipelineContext& c) {
         std::error_code ec;
         fs::create_directories(
             fs::path(SessionPath(c.session, SessionFolder::kEvaluateReconstruct)).parent_path(),
             ec);
         return RunReconstructEvaluation(c.session, Session(c).config.evaluate).ToText();
       }});

  // Trains on the true range of motion, tests on the held-out speech take (ground truth only:
  // it measures animate's method, not this session's reconstruction).
  stages.push_back(
      {"evaluate-animate", RelativePath(SessionFolder::kEvaluateAnimate),
       [](const PipelineContext& c, std::string* why_not) {
         const std::string& truth = Session(c).ground_truth;
         if (truth.empty())
           *why_not = "the session names no ground_truth";
         else if (!fs::is_regular_file(truth + "/" + FileName(SessionFile::kTruthHeldoutCache)))
           *why_not =
               "no held-out performance " + truth + "/" + FileName(SessionFile::kTruthHeldoutCache);
         return why_not->empty();
       },
       [](const PipelineContext& c) {
         const std::string gt = Session(c).ground_truth;
         return std::vector<std::string>{gt + "/" + FileName(SessionFile::kTruthSequence),
                                         gt + "/" + FileName(SessionFile::kTruthSequenceCache),
                                         gt + "/" + FileName(SessionFile::kTruthHeldoutCache),
                                         gt + "/" + FileName(SessionFile::kTruthLandmarks)};
       },
       [](const PipelineContext& c) { return Options(c, "evaluate_animate"); },
       [](const PipelineContext& c) {
         return RunAnimateEvaluation(c.session, Session(c).config.evaluate_animate).ToText();
       }});

  stages.push_back({"export", RelativePath(SessionFolder::kExport), nullptr,
                    [](const PipelineContext& c) {
                      const std::string from = Session(c).config.export_.sequence;
                      const bool animated = from == RelativePath(SessionFolder::kAnimate);
                      return In(c, {animated ? SessionFile::kAnimatedSequence : SessionFile::kSequence,
                                    animated ? SessionFile::kAnimatedCache : SessionFile::kSequenceCache,
                                    SessionFile::kFeaturePoints});
                    },
                    [](const PipelineContext& c) { return Options(c, "export"); },
                    [](const PipelineContext& c) {
                      ExportInputs inputs;
                      inputs.session = c.session;
                      return RunExport(inputs, Session(c).config.export_).ToText();
                    }});

  stages.push_back({"report", RelativePath(SessionFolder::kReport), nullptr,
                    [](const PipelineContext& c) {
                      std::vector<std::string> inputs = ReportInputs(c.session);
                      inputs.push_back(c.config_path);
                      return inputs;
                    },
                    [](const PipelineContext&) { return std::string(kReportVersion); },
                    [](const PipelineContext& c) {
                      const ReportSummary r = WriteSessionReport(c.session);
                      return "report: " + r.index_html + " (" + std::to_string(r.images) +
                             " pictures, " + std::to_string(r.tables) + " tables)\n";
                    }});

  return stages;
}

}  // namespace facecap
