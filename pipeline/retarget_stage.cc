#include "pipeline/retarget_stage.h"

#include <filesystem>

#include "animate/retarget.h"
#include "core/session_layout.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {

std::string InSession(const std::string& session, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return session + "/" + path;
}

}  // namespace

SessionRetargetTarget ResolveRetargetTarget(const std::string& session,
                                            const SessionRetargetOptions& options) {
  SessionRetargetTarget t;
  if (!options.target.empty()) {
    t.mesh = InSession(session, options.target);
    t.landmarks = InSession(session, options.target_landmarks);
    return t;
  }
  const std::string mesh = SessionPath(session, SessionFile::kTargetFace);
  if (!fs::exists(mesh)) return t;
  t.mesh = mesh;
  t.landmarks = options.target_landmarks.empty()
                    ? SessionPath(session, SessionFile::kTargetFaceLandmarks)
                    : InSession(session, options.target_landmarks);
  if (options.target_landmarks.empty() && !fs::exists(t.landmarks)) t.landmarks.clear();
  return t;
}

PipelineStage RetargetPipelineStage(
    std::function<const SessionRetargetOptions&(const PipelineContext&)> options,
    std::function<std::string(const PipelineContext&)> options_text) {
  PipelineStage stage;
  stage.name = "retarget";
  stage.output = RelativePath(SessionFolder::kRetarget);
  stage.applies = [options](const PipelineContext& c, std::string* why_not) {
    if (ResolveRetargetTarget(c.session, options(c)).mesh.empty()) {
      *why_not = "no target: the retarget section names none and there is no targets/face.ply";
    }
    return why_not->empty();
  };
  stage.inputs = [options](const PipelineContext& c) {
    const SessionRetargetTarget t = ResolveRetargetTarget(c.session, options(c));
    std::vector<std::string> inputs = {SessionPath(c.session, SessionFile::kSequence),
                                       SessionPath(c.session, SessionFile::kSequenceCache),
                                       SessionPath(c.session, SessionFile::kLandmarks),
                                       SessionPath(c.session, SessionFile::kFeaturePoints), t.mesh};
    if (!t.landmarks.empty()) inputs.push_back(t.landmarks);
    return inputs;
  };
  stage.options = options_text;
  stage.run = [options](const PipelineContext& c) {
    const SessionRetargetOptions& o = options(c);
    const SessionRetargetTarget t = ResolveRetargetTarget(c.session, o);
    RetargetJob job;
    job.source = c.session;
    job.target = t.mesh;
    job.target_landmarks = t.landmarks;
    job.out_dir = SessionPath(c.session, SessionFolder::kRetarget);
    job.options = o.options;
    job.glb = o.glb;
    return RunRetarget(job).ToText();
  };
  return stage;
}

}  // namespace facecap
