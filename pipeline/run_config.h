// The stage sections of a session config (SESSION/session.yaml) for `facecap run`:
//
//   session: / cameras: / calibration: / sync: / frames: / ground_truth:
//                the capture session itself (capture/session.h), read by every stage
//   capture:     CaptureOptions            (capture/capture_stage.h)
//   reconstruct: ReconstructOptions        (reconstruct/reconstruct_stage.h)
//   landmarks:   LandmarksStageOptions     (landmarks/landmarks_stage.h)
//   select:      SelectOptions             (select/select_stage.h)
//   evaluate:    ReconstructEvaluationOptions (reconstruct/evaluate_reconstruct.h), used when the
//                session has ground truth
//   animate:     AnimateStageOptions       (animate/animate_stage.h)
//   evaluate_animate: AnimateEvaluationOptions (animate/evaluate_animate.h), used when the
//                session has ground truth with ground_truth/heldout/
//   export:      ExportOptions             (export/export_stage.h)
//   retarget:    SessionRetargetOptions    (below; the session form of animate/retarget.h)
//
// Each key of a section is one field of its Options struct, named as in the struct, nested
// structs as nested maps (`reconstruct: {stereo: {min_depth_mm: 350}}` is
// ReconstructOptions::stereo.min_depth_mm). Every key is optional (the struct's default). The
// keys, their comments and ranges are not written here: they are each Options struct's
// Describe() table (core/option_table.h), beside its Check(), nested under the section's name
// (RunConfigTable()); RunConfigKeys() lists them and `facecap config --print-defaults` prints
// them. A range is the one Check() applies. Reading refuses an unknown key, a wrong type and a value outside
// its range with "FILE:LINE: section.key: message", before any stage runs; then each section's
// Options::Check() is called and its error carries the section's line.
//
// Lists (evaluate_animate.percents, .strategies) are YAML sequences (`percents: [2, 5]`).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "animate/animate_stage.h"
#include "animate/evaluate_animate.h"
#include "animate/retarget.h"
#include "capture/capture_stage.h"
#include "core/option_table.h"
#include "export/export_stage.h"
#include "export/gltf_export.h"
#include "landmarks/landmarks_stage.h"
#include "reconstruct/evaluate_reconstruct.h"
#include "reconstruct/reconstruct_stage.h"
#include "select/select_stage.h"

namespace facecap {



// The evaluate-animate stage's defaults in a run: the evaluation's own (AnimateEvaluationOptions:
// every strategy at N = 0.5, 1, 2 and 5 %, 0.1 mm noise, ...), the full table of `facecap evaluate
// animate` (about 2 min on the default session, docs/run.md).
AnimateEvaluationOptions RunAnimateEvaluationDefaults();

// The retarget stage on a session: its tracked sequence, landmarks and feature points carried
// over to another face, into SESSION/retarget/ (animate/retarget.h). It applies when `target` is
// set or SESSION/targets/face.ply exists (what `facecap synth` writes).
struct SessionRetargetOptions {
  // The target mesh, relative to the session folder (or absolute); "" = targets/face.ply.
  std::string target;
  // Its landmarks.json, relative to the session folder (or absolute); "" = targets/landmarks.json
  // with the default target, else the mesh-only landmark path (landmarks/mesh_landmarks.h).
  std::string target_landmarks;
  RetargetOptions options;
  GlbOptions glb;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SessionRetargetOptions>& Describe();
};

struct RunConfig {
  CaptureOptions capture;
  ReconstructOptions reconstruct;
  LandmarksStageOptions landmarks;
  SelectOptions select;
  ReconstructEvaluationOptions evaluate;
  AnimateStageOptions animate;
  AnimateEvaluationOptions evaluate_animate = RunAnimateEvaluationDefaults();
  ExportOptions export_;  // section "export:" (a C++ keyword)
  SessionRetargetOptions retarget;
};

// One key of the table: section ("reconstruct"), dotted key ("stereo.min_depth_mm"), comment,
// the accepted values, and the value in a config as YAML text.
struct RunConfigKey {
  std::string section;
  std::string key;
  std::string comment;
  std::string range;  // "1 .. 16", "fine | medium", "" for any value of the type
  std::function<std::string(const RunConfig&)> print;
};

// Every stage section's Options table nested under the section's name ("reconstruct.stereo.
// min_depth_mm"): the one description the reader, the printer and the checks share.
const OptionTable<RunConfig>& RunConfigTable();
// Calls the Check() of the section's Options (throws InvalidInput).
void CheckRunConfigSection(const RunConfig& config, const std::string& section);

// The stage sections, in order.
const std::vector<std::string>& RunConfigSections();
// Every key of every section.
const std::vector<RunConfigKey>& RunConfigKeys();

// Reads the stage sections of a session config on top of the defaults and checks them (see the
// top of this file). Keys outside the stage sections are not looked at (LoadSessionConfig reads
// them). Throws IoError when the file cannot be read, InvalidInput as described.
RunConfig LoadRunConfig(const std::string& yaml_path);
// The same from text (tests, generated configs); `path` names the file in messages.
RunConfig ParseRunConfig(const std::string& path, const std::string& text);

// One section as commented YAML (every key, with its value in `config`), e.g. for the
// fingerprint of a stage and for session.yaml.
std::string RunConfigSectionYaml(const std::string& section, const RunConfig& config,
                                 bool with_comments = true);
// Every stage section (`facecap config --print-defaults` with the defaults).
std::string RunConfigYaml(const RunConfig& config, bool with_comments = true);

// `text` (a session.yaml) with its stage sections replaced by the resolved ones of `config`
// (appended when missing); every other top-level block (the session, cameras, ... and comments)
// is kept byte for byte, so the file stays what `facecap capture` reads.
std::string ResolvedSessionYaml(const std::string& text, const RunConfig& config);

// The capture session's own blocks of `text` (everything but the stage sections), normalised
// (parsed and dumped), for fingerprints: editing a stage section does not change it.
std::string SessionBlocksCanonical(const std::string& path, const std::string& text);

}  // namespace facecap
