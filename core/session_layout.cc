#include "core/session_layout.h"

#include <string>
#include <vector>

namespace facecap {
namespace {

struct FileEntry {
  SessionFile file;
  SessionFolder folder;
  const char* name;
};

// The one table of the session's file names (in the order of SessionFile).
constexpr FileEntry kFiles[] = {
    {SessionFile::kSessionYaml, SessionFolder::kSession, "session.yaml"},
    {SessionFile::kTruthRig, SessionFolder::kGroundTruth, "rig.yaml"},
    {SessionFile::kTruthSync, SessionFolder::kGroundTruth, "sync.json"},
    {SessionFile::kTruthSequence, SessionFolder::kGroundTruth, "sequence.ply"},
    {SessionFile::kTruthSequenceCache, SessionFolder::kGroundTruth, "sequence.pc2"},
    {SessionFile::kTruthHeldoutCache, SessionFolder::kGroundTruth, "heldout/sequence.pc2"},
    {SessionFile::kTruthLandmarks, SessionFolder::kGroundTruth, "landmarks.json"},
    {SessionFile::kTruthCameras, SessionFolder::kGroundTruth, "cameras.png"},
    {SessionFile::kTargetFace, SessionFolder::kTargets, "face.ply"},
    {SessionFile::kTargetFaceLandmarks, SessionFolder::kTargets, "landmarks.json"},
    {SessionFile::kRig, SessionFolder::kCapture, "rig.yaml"},
    {SessionFile::kSync, SessionFolder::kCapture, "sync.json"},
    {SessionFile::kCalibration, SessionFolder::kCapture, "calibration.json"},
    {SessionFile::kCalibrationPicture, SessionFolder::kCapture, "calibration.png"},
    {SessionFile::kReference, SessionFolder::kReconstruct, "reference.ply"},
    {SessionFile::kSequence, SessionFolder::kReconstruct, "sequence.ply"},
    {SessionFile::kSequenceCache, SessionFolder::kReconstruct, "sequence.pc2"},
    {SessionFile::kReconstructReport, SessionFolder::kReconstruct, "reconstruct.json"},
    {SessionFile::kOverlay, SessionFolder::kReconstruct, "overlay.png"},
    {SessionFile::kLandmarks, SessionFolder::kLandmarks, "landmarks.json"},
    {SessionFile::kLandmarksReport, SessionFolder::kLandmarks, "report.json"},
    {SessionFile::kLandmarksPicture, SessionFolder::kLandmarks, "landmarks.png"},
    {SessionFile::kFeaturePoints, SessionFolder::kSelect, "feature_points.json"},
    {SessionFile::kSelectReport, SessionFolder::kSelect, "report.json"},
    {SessionFile::kSelectionPicture, SessionFolder::kSelect, "selection.png"},
    {SessionFile::kRetargetReport, SessionFolder::kRetarget, "retarget.json"},
    {SessionFile::kTargetMesh, SessionFolder::kRetarget, "target.ply"},
    {SessionFile::kTargetCache, SessionFolder::kRetarget, "target.pc2"},
    {SessionFile::kAnimateReport, SessionFolder::kAnimate, "animate.json"},
    {SessionFile::kAnimatedSequence, SessionFolder::kAnimate, "sequence.ply"},
    {SessionFile::kAnimatedCache, SessionFolder::kAnimate, "sequence.pc2"},
    {SessionFile::kEvaluateReconstructReport, SessionFolder::kEvaluateReconstruct,
     "evaluation.json"},
    {SessionFile::kVertexErrors, SessionFolder::kEvaluateReconstruct, "vertex_errors.json"},
    {SessionFile::kGeometryErrorPicture, SessionFolder::kEvaluateReconstruct, "geometry_error.png"},
    {SessionFile::kEvaluateAnimateReport, SessionFolder::kEvaluateAnimate, "evaluation.json"},
    {SessionFile::kErrorVsPointsPicture, SessionFolder::kEvaluateAnimate, "error_vs_n.png"},
    {SessionFile::kReportPage, SessionFolder::kReport, "index.html"},
};

constexpr bool TableInEnumOrder() {
  int i = 0;
  for (const FileEntry& e : kFiles) {
    if (static_cast<int>(e.file) != i++) return false;
  }
  return i == static_cast<int>(SessionFile::kReportPage) + 1;
}
static_assert(TableInEnumOrder(), "kFiles must list every SessionFile in the enum's order");

const FileEntry& Entry(SessionFile file) { return kFiles[static_cast<int>(file)]; }

}  // namespace

const char* RelativePath(SessionFolder folder) {
  switch (folder) {
    case SessionFolder::kSession:
      return "";
    case SessionFolder::kVideos:
      return "videos";
    case SessionFolder::kCalibrationVideos:
      return "videos/calibration";
    case SessionFolder::kGroundTruth:
      return "ground_truth";
    case SessionFolder::kTargets:
      return "targets";
    case SessionFolder::kCapture:
      return "capture";
    case SessionFolder::kReconstruct:
      return "reconstruct";
    case SessionFolder::kLandmarks:
      return "landmarks";
    case SessionFolder::kSelect:
      return "select";
    case SessionFolder::kRetarget:
      return "retarget";
    case SessionFolder::kAnimate:
      return "animate";
    case SessionFolder::kEvaluateReconstruct:
      return "evaluation/reconstruct";
    case SessionFolder::kEvaluateAnimate:
      return "evaluation/animate";
    case SessionFolder::kExport:
      return "export";
    case SessionFolder::kReport:
      return "report";
  }
  return "";
}

std::string RelativePath(SessionFile file) {
  const std::string folder = RelativePath(Entry(file).folder);
  return folder.empty() ? std::string(Entry(file).name) : folder + "/" + Entry(file).name;
}

const char* FileName(SessionFile file) { return Entry(file).name; }

SessionFolder FolderOf(SessionFile file) { return Entry(file).folder; }

const std::vector<SessionStage>& SessionStages() {
  static const std::vector<SessionStage> stages = {
      {"capture", SessionFolder::kCapture},
      {"reconstruct", SessionFolder::kReconstruct},
      {"landmarks", SessionFolder::kLandmarks},
      {"select", SessionFolder::kSelect},
      {"retarget", SessionFolder::kRetarget},
      {"animate", SessionFolder::kAnimate},
      {"evaluate", SessionFolder::kEvaluateReconstruct},
      {"evaluate-animate", SessionFolder::kEvaluateAnimate},
      {"export", SessionFolder::kExport},
      {"report", SessionFolder::kReport},
  };
  return stages;
}

std::string SessionPath(const std::string& session, SessionFolder folder) {
  const std::string relative = RelativePath(folder);
  return relative.empty() ? session : session + "/" + relative;
}

std::string SessionPath(const std::string& session, SessionFile file) {
  return session + "/" + RelativePath(file);
}

}  // namespace facecap
