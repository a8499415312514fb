// libFuzzer target: facecap::ReadFeaturePoints (see tests/fuzz/fuzz_input.h; corpus in tests/fuzz/corpus/feature_points_json/).
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "select/feature_points_file.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static facecap::fuzz::InputFile input("feature_points.json");
  const std::string& path = input.Write(data, size);
  try {
    const facecap::FeaturePointsFile points = facecap::ReadFeaturePoints(path);
    (void)facecap::FeaturePointLabels(points);
  } catch (const facecap::Error& e) {
    facecap::fuzz::Rejected(e);  // the expected outcome for bad input
  }
  return 0;
}
