// The retarget stage of `facecap run` (pipeline/pipeline_stages.cc): the session's tracked
// sequence, landmarks and feature points carried over to the face its `retarget:` section names (or
// the session's targets/face.ply, what `facecap synth` writes), into SESSION/retarget/
// (animate/retarget.h). Not applicable when neither exists.
#pragma once

#include <functional>
#include <string>

#include "pipeline/pipeline.h"
#include "pipeline/run_config.h"

namespace facecap {

// The target mesh and landmarks of a session's retarget section, absolute ("" landmarks: the
// mesh-only path; "" mesh: none).
struct SessionRetargetTarget {
  std::string mesh;
  std::string landmarks;
};
SessionRetargetTarget ResolveRetargetTarget(const std::string& session,
                                            const SessionRetargetOptions& options);

// The stage entry; `options_text` gives the section's resolved YAML for the fingerprint, and
// `options` the section itself, from the context.
PipelineStage RetargetPipelineStage(
    std::function<const SessionRetargetOptions&(const PipelineContext&)> options,
    std::function<std::string(const PipelineContext&)> options_text);

}  // namespace facecap
