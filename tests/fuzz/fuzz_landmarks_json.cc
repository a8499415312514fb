// libFuzzer target: facecap::ReadLandmarks (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/landmarks_json/).
#include <cstddef>
#include <cstdint>

#include "core/landmarks_file.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("landmarks.json");
  const std::string& path = input.Write(data, size);
  try {
    (void)facecap::ReadLandmarks(path);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
