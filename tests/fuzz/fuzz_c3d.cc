// libFuzzer target: facecap::ReadC3d (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/c3d/).
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "export/c3d.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("x.c3d");
  const std::string& path = input.Write(data, size);
  try {
    const facecap::C3dFile c3d = facecap::ReadC3d(path);
    // What the readers of C3dFile do with the parameters (animate --trajectories).
    for (const auto& [name, parameter] : c3d.parameters) {
      (void)name;
      (void)parameter.Strings();
      (void)parameter.String();
      (void)parameter.Ints();
      (void)parameter.Floats();
    }
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
