// Text helpers for the tests that edit a synthetic session's files.
#pragma once

#include <string>

namespace facecap::testing {

// The whole file as text ("" when it cannot be read).
std::string ReadText(const std::string& path);

// A synthetic session.yaml with the true rig given (calibration.rig: ground_truth/rig.yaml)
// instead of the board, and without the cameras' calibration videos.
std::string WithTrueRig(const std::string& session_yaml);

// Rewrites SESSION/session.yaml as WithTrueRig does.
void UseTrueRig(const std::string& session);

// The status word of a stage in `facecap run`'s final table ("ran", "up to date", "not
// applicable", "not requested"), "?" when the table has no such row.
std::string StageStatus(const std::string& run_output, const std::string& stage);

}  // namespace facecap::testing
