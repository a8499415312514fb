#include "tests/support/session_text.h"

#include <fstream>
#include <regex>
#include <sstream>

namespace facecap::testing {

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string WithTrueRig(const std::string& session_yaml) {
  std::stringstream in(session_yaml), out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("  board:", 0) == 0) line = "  rig: ground_truth/rig.yaml";
    if (line.find("calibration_video:") != std::string::npos) continue;
    out << line << "\n";
  }
  return out.str();
}

void UseTrueRig(const std::string& session) {
  const std::string path = session + "/session.yaml";
  const std::string text = WithTrueRig(ReadText(path));
  std::ofstream(path) << text;
}

std::string StageStatus(const std::string& run_output, const std::string& stage) {
  const std::regex re("\\n  " + stage + " +(ran|up to date|not applicable|not requested)");
  std::smatch m;
  return std::regex_search(run_output, m, re) ? m[1].str() : "?";
}

}  // namespace facecap::testing
