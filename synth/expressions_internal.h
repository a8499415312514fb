// What the sources of the expression rig (expression_geometry.cc, expression_fields.cc,
// expressions.cc, timelines.cc) have in common: pi and the compact bump the fields, the lip rolls
// and the wrinkles are shaped with. Internal to synth/: only synth/*.cc include it, never a
// header.
#pragma once

namespace facecap::expressions_internal {

inline constexpr double kPi = 3.14159265358979323846;

// A smooth bump with compact support: (1 - r^2)^3 for r < 1, else 0 (C2 at r = 1, half height
// at r = 0.52).
inline double Bump(double r) {
  if (r >= 1.0) return 0.0;
  const double a = 1.0 - r * r;
  return a * a * a;
}

}  // namespace facecap::expressions_internal
