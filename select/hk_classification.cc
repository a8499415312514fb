#include "select/hk_classification.h"

#include <cmath>

#include "core/error.h"

namespace facecap {

std::string ToString(HkClass c) {
  switch (c) {
    case HkClass::kPeak: return "peak";
    case HkClass::kRidge: return "ridge";
    case HkClass::kSaddleRidge: return "saddle ridge";
    case HkClass::kFlat: return "flat";
    case HkClass::kMinimal: return "minimal";
    case HkClass::kPit: return "pit";
    case HkClass::kValley: return "valley";
    case HkClass::kSaddleValley: return "saddle valley";
  }
  return "unknown";
}

const OptionTable<HkOptions>& HkOptions::Describe() {
  using O = HkOptions;
  static const OptionTable<O> table = OptionTable<O>().Add(
      "flat_sagitta_mm", &O::flat_sagitta_mm, Above(0, 100),
      "HK zero bands: curvature whose sagitta over the patch is below this is zero");
  return table;
}

void HkOptions::Check() const {
  Describe().CheckRanges(*this, "hk");
  if (!(patch_mm > 0) || !std::isfinite(patch_mm)) {
    throw InvalidInput("hk patch_mm must be positive, got " + std::to_string(patch_mm));
  }
  if (!(eps_h_per_mm >= 0) || !(eps_k_per_mm2 >= 0)) {
    throw InvalidInput("hk eps_h_per_mm and eps_k_per_mm2 must be >= 0 (0 = derived)");
  }
}

double HkOptions::EpsH() const {
  return eps_h_per_mm > 0 ? eps_h_per_mm : 2.0 * flat_sagitta_mm / (patch_mm * patch_mm);
}

double HkOptions::EpsK() const {
  if (eps_k_per_mm2 > 0) return eps_k_per_mm2;
  const double h = EpsH();
  return h * h;
}

HkClass ClassifyHk(double h, double k, double eps_h, double eps_k) {
  const int hs = h > eps_h ? 1 : (h < -eps_h ? -1 : 0);
  const int ks = k > eps_k ? 1 : (k < -eps_k ? -1 : 0);
  if (ks > 0) {
    // K > 0 needs |H| >= sqrt(K) > 0; inside the H band the sign of H still decides.
    return (hs > 0 || (hs == 0 && h >= 0)) ? HkClass::kPeak : HkClass::kPit;
  }
  if (ks == 0) {
    if (hs > 0) return HkClass::kRidge;
    if (hs < 0) return HkClass::kValley;
    return HkClass::kFlat;
  }
  if (hs > 0) return HkClass::kSaddleRidge;
  if (hs < 0) return HkClass::kSaddleValley;
  return HkClass::kMinimal;
}

std::vector<uint8_t> ClassifyHk(const VertexCurvatures& curvatures, double mm_per_unit,
                                const HkOptions& options) {
  options.Check();
  const double eps_h = options.EpsH(), eps_k = options.EpsK();
  std::vector<uint8_t> classes(curvatures.H.size());
  for (Eigen::Index v = 0; v < curvatures.H.size(); ++v) {
    classes[v] = static_cast<uint8_t>(ClassifyHk(curvatures.H[v] / mm_per_unit,
                                                 curvatures.K[v] / (mm_per_unit * mm_per_unit),
                                                 eps_h, eps_k));
  }
  return classes;
}

}  // namespace facecap
