// The session folder's layout: every folder and file that facecap reads or writes in a session,
// named once. docs/formats.md describes each file.
//
//   session.yaml
//   videos/CAMERA.avi, videos/calibration/CAMERA.avi   the footage (facecap synth writes it)
//   ground_truth/                                      the synthetic rig's truth
//   targets/       face.ply landmarks.json              a face to retarget onto (facecap synth)
//   capture/       rig.yaml sync.json calibration.json calibration.png
//   reconstruct/   reference.ply sequence.ply sequence.pc2 reconstruct.json overlay.png
//   landmarks/     landmarks.json report.json landmarks.png
//   select/        feature_points.json report.json selection.png (and the curvature, segments)
//   retarget/      retarget.json target.ply target.pc2 ...
//   animate/       animate.json sequence.ply sequence.pc2
//   evaluation/reconstruct/, evaluation/animate/              evaluation.json and pictures
//   export/        feature_points.c3d sequence.pc2 sequence.glb ...
//   report/        index.html and its pictures
//   STAGE/.fingerprint   what `facecap run` stored of a stage's inputs and options (resume)
//
// A stage writes the files of its own folder by their names (FileName), wherever its output goes
// (the session's folder or a user's --out); the stages that read a session find them with
// SessionPath; messages and fingerprints name them with RelativePath ("capture/rig.yaml").
#pragma once

#include <string>
#include <vector>

namespace facecap {

// The folders of a session, each written by one stage.
enum class SessionFolder {
  kSession,  // the session folder itself (RelativePath "")
  kVideos,
  kCalibrationVideos,
  kGroundTruth,
  kTargets,  // a face to retarget onto (facecap synth writes one)
  kCapture,
  kReconstruct,
  kLandmarks,
  kSelect,
  kRetarget,
  kAnimate,
  kEvaluateReconstruct,
  kEvaluateAnimate,
  kExport,
  kReport,
};

// The files of a session that more than their writer read (or that messages name).
enum class SessionFile {
  kSessionYaml,
  // ground_truth/ (the synthetic rig's truth; session.yaml's ground_truth may put it elsewhere)
  kTruthRig,
  kTruthSync,
  kTruthSequence,
  kTruthSequenceCache,
  kTruthHeldoutCache,  // heldout/sequence.pc2: the held-out take
  kTruthLandmarks,
  kTruthCameras,
  // targets/ (the retarget stage's default target)
  kTargetFace,
  kTargetFaceLandmarks,
  // capture/
  kRig,
  kSync,
  kCalibration,
  kCalibrationPicture,
  // reconstruct/
  kReference,
  kSequence,
  kSequenceCache,
  kReconstructReport,
  kOverlay,
  // landmarks/
  kLandmarks,
  kLandmarksReport,
  kLandmarksPicture,
  // select/
  kFeaturePoints,
  kSelectReport,
  kSelectionPicture,
  // retarget/
  kRetargetReport,
  kTargetMesh,
  kTargetCache,
  // animate/
  kAnimateReport,
  kAnimatedSequence,
  kAnimatedCache,
  // evaluation/reconstruct/
  kEvaluateReconstructReport,
  kVertexErrors,
  kGeometryErrorPicture,
  // evaluation/animate/
  kEvaluateAnimateReport,
  kErrorVsPointsPicture,
  // report/
  kReportPage,
};

// The folder relative to the session: "capture", "evaluation/reconstruct".
const char* RelativePath(SessionFolder folder);
// The file relative to the session: "capture/rig.yaml".
std::string RelativePath(SessionFile file);
// The file's name inside its folder: "rig.yaml".
const char* FileName(SessionFile file);
// The folder holding the file.
SessionFolder FolderOf(SessionFile file);

// The name of the file in a stage's folder in which `facecap run` keeps the stage's fingerprint
// (pipeline/pipeline.h).
inline constexpr const char* kFingerprintFileName = ".fingerprint";

// A stage of `facecap run` and the folder it writes.
struct SessionStage {
  const char* name;  // as --from / --only take it: "evaluate-animate"
  SessionFolder folder;
};
// Every stage of `facecap run`, in the order it runs them (pipeline/pipeline_stages.h builds
// its table from this list; the report lists the stages from it).
const std::vector<SessionStage>& SessionStages();

// `session` + "/" + the relative path.
std::string SessionPath(const std::string& session, SessionFolder folder);
std::string SessionPath(const std::string& session, SessionFile file);

}  // namespace facecap
