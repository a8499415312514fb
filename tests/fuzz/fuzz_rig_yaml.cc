// libFuzzer target: facecap::ReadRigYaml (OpenCV FileStorage) (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/rig_yaml/).
#include <cstddef>
#include <cstdint>

#include "capture/camera_rig.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("rig.yaml");
  const std::string& path = input.Write(data, size);
  try {
    (void)facecap::ReadRigYaml(path);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
