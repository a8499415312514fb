// libFuzzer target: facecap::ReadMesh (OBJ) (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/obj/).
#include <cstddef>
#include <cstdint>

#include "core/mesh_io.h"
#include "core/error.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("x.obj");
  const std::string& path = input.Write(data, size);
  try {
    facecap::MeshReadReport report;
    (void)facecap::ReadMesh(path, {}, &report);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
