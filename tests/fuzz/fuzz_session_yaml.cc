// libFuzzer target: session.yaml through facecap::LoadSessionConfig (capture/session.h), which
// parses it with core/yaml_config.h's YamlConfig (nesting check, yaml-cpp, duplicate keys) and
// reads the session blocks. Built with FACECAP_FUZZ_RUN_CONFIG (CMake option
// FACECAP_FUZZ_PIPELINE, which builds facecap_pipeline and so every library), the same text also
// goes through facecap::ParseRunConfig (pipeline/run_config.h: the stage sections). See
// tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/session_yaml/.
#include <cstddef>
#include <cstdint>
#include <string>

#include "capture/session.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_input.h"
#ifdef FACECAP_FUZZ_RUN_CONFIG
#include "pipeline/run_config.h"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("session.yaml");
  const std::string& path = input.Write(data, size);
  try {
    (void)facecap::LoadSessionConfig(path);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
#ifdef FACECAP_FUZZ_RUN_CONFIG
  try {
    (void)facecap::ParseRunConfig(path, std::string(reinterpret_cast<const char*>(data), size));
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);
  }
#endif
  return 0;
}
