// HK-sign surface classification (Besl & Jain 1986), the paper's section "Curvature-based
// segmentation": the eight surface types from the signs of the mean curvature H and the Gaussian
// curvature K, each with a zero band. facecap's sign convention (convex positive) makes a peak
// K > 0, H > 0 (Besl & Jain write peaks with H < 0).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/curvature.h"
#include "core/option_table.h"

namespace facecap {

enum class HkClass : uint8_t {
  kPeak = 1,          // K > 0, H > 0 (nose tip)
  kRidge = 2,         // K = 0, H > 0
  kSaddleRidge = 3,   // K < 0, H > 0
  kFlat = 4,          // K = 0, H = 0
  kMinimal = 5,       // K < 0, H = 0
  kPit = 6,           // K > 0, H < 0 (inner eye corners)
  kValley = 7,        // K = 0, H < 0
  kSaddleValley = 8,  // K < 0, H < 0
};
constexpr int kNumHkClasses = 8;

std::string ToString(HkClass c);

struct HkOptions {
  // The zero bands follow from the patch size: a patch of edge-path radius r (the curvature
  // patch, 3 mm = 10 % of the intercanthal width by default) with mean curvature H bends away
  // from its tangent plane by about H r^2 / 2 at its rim. H counts as zero when that sagitta is
  // below `flat_sagitta_mm`: eps_H = 2 * flat_sagitta_mm / r^2 (1/mm), and eps_K = eps_H^2.
  double flat_sagitta_mm = 0.02;
  // The patch radius r in mm (normally the curvature options' patch_mm).
  double patch_mm = 3.0;
  // Explicit bands override the derivation when > 0: eps_H in 1/mm, eps_K in 1/mm^2.
  double eps_h_per_mm = 0.0;
  double eps_k_per_mm2 = 0.0;

  void Check() const;  // throws InvalidInput
  double EpsH() const;  // 1/mm
  double EpsK() const;  // 1/mm^2
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<HkOptions>& Describe();
};

// The class of one vertex from H (1/mm) and K (1/mm^2).
HkClass ClassifyHk(double h_per_mm, double k_per_mm2, double eps_h, double eps_k);

// Per-vertex classes; H and K in inverse mesh units, converted with mm_per_unit.
std::vector<uint8_t> ClassifyHk(const VertexCurvatures& curvatures, double mm_per_unit,
                                const HkOptions& options);

}  // namespace facecap
