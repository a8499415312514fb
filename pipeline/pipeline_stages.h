// facecap's stage table for `facecap run` (pipeline/pipeline.h): the stages of the session
// layout's list (core/session_layout.h, SessionStages: capture -> reconstruct -> landmarks ->
// select -> retarget -> animate -> evaluate -> evaluate-animate -> export -> report), each on the
// session folder, with its options from the session config's section (pipeline/run_config.h). A
// new stage is one entry in SessionStages() and one in FacecapStages()
// (pipeline/pipeline_stages.cc), in the same place.
#pragma once

#include <string>
#include <vector>

#include "pipeline/pipeline.h"
#include "pipeline/run_config.h"

namespace facecap {

// A session ready to run: its folder, config and resolved options.
struct RunSession {
  std::string folder;        // absolute
  std::string config_path;   // SESSION/session.yaml
  std::string session_text;  // SessionBlocksCanonical of the config: what every stage reads
  std::string ground_truth;  // absolute, "" when none
  RunConfig config;
  PipelineContext Context() const { return {folder, config_path, this}; }
};

// Reads and checks everything before any work: the session blocks (capture/session.h
// LoadSessionConfig) and the stage sections (LoadRunConfig). `session_or_config` is the session
// folder or its session.yaml. Throws IoError / InvalidInput naming the file, key and line.
RunSession OpenRunSession(const std::string& session_or_config);

// Writes the resolved config back to SESSION/session.yaml (ResolvedSessionYaml), atomically and
// only when it changes. Returns whether it was written.
bool WriteResolvedConfig(const RunSession& session);

// The stages, in order.
std::vector<PipelineStage> FacecapStages();

}  // namespace facecap
