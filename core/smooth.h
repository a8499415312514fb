// Smooth transitions shared by the synthetic face, its surfaces and retargeting's blends.
#pragma once

#include <algorithm>

namespace facecap {

// 0 at or below edge0, 1 at or above edge1, the cubic 3 t^2 - 2 t^3 between (C1 at both ends).
inline double Smoothstep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Smoothstep(0, 1, t).
inline double Smoothstep(double t) { return Smoothstep(0.0, 1.0, t); }

// 1 within `inner`, 0 beyond `outer`, Smoothstep between: a plateau with a smooth rim.
inline double PlateauBump(double distance, double inner, double outer) {
  return 1.0 - Smoothstep(inner, outer, distance);
}

}  // namespace facecap
