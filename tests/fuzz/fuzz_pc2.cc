// libFuzzer target: facecap::ReadPc2 (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/pc2/).
#include <cstddef>
#include <cstdint>

#include "core/sequence.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("x.pc2");
  const std::string& path = input.Write(data, size);
  try {
    (void)facecap::ReadPc2(path);
    (void)facecap::ReadPc2StartFrame(path);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
