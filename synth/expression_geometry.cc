// The face geometry of expression_geometry.h: the canonical mirror table (and CanonicalMirror of
// synth/expressions.h), the contour bands' interpolation and the lids' shares and opening angle.
#include "synth/expression_geometry.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/smooth.h"
#include "synth/expressions.h"
#include "synth/expressions_internal.h"

namespace facecap {
namespace expressions_internal {

// kMirror[i]: the canonical vertex at (-x, y, z) of vertex i (measured on the canonical mesh:
// every pair matches to 0.01 mm; the 28 mid-line vertices map to themselves).
const int kMirror[kCanonicalVertexCount] = {
    0,   1,   2,   248, 4,   5,   6,   249, 8,   9,   10,  11,  12,  13,  14,  15,  16,  17,  18,
    19,  250, 251, 252, 253, 254, 255, 256, 257, 258, 259, 260, 261, 262, 263, 264, 265, 266, 267,
    268, 269, 270, 271, 272, 273, 274, 275, 276, 277, 278, 279, 280, 281, 282, 283, 284, 285, 286,
    287, 288, 289, 290, 291, 292, 293, 294, 295, 296, 297, 298, 299, 300, 301, 302, 303, 304, 305,
    306, 307, 308, 309, 310, 311, 312, 313, 314, 315, 316, 317, 318, 319, 320, 321, 322, 323, 94,
    324, 325, 326, 327, 328, 329, 330, 331, 332, 333, 334, 335, 336, 337, 338, 339, 340, 341, 342,
    343, 344, 345, 346, 347, 348, 349, 350, 351, 352, 353, 354, 355, 356, 357, 358, 359, 360, 361,
    362, 363, 364, 365, 366, 367, 368, 369, 370, 371, 372, 373, 374, 375, 376, 377, 378, 379, 151,
    152, 380, 381, 382, 383, 384, 385, 386, 387, 388, 389, 390, 164, 391, 392, 393, 168, 394, 395,
    396, 397, 398, 399, 175, 400, 401, 402, 403, 404, 405, 406, 407, 408, 409, 410, 411, 412, 413,
    414, 415, 416, 417, 418, 195, 419, 197, 420, 199, 200, 421, 422, 423, 424, 425, 426, 427, 428,
    429, 430, 431, 432, 433, 434, 435, 436, 437, 438, 439, 440, 441, 442, 443, 444, 445, 446, 447,
    448, 449, 450, 451, 452, 453, 454, 455, 456, 457, 458, 459, 460, 461, 462, 463, 464, 465, 466,
    467, 3,   7,   20,  21,  22,  23,  24,  25,  26,  27,  28,  29,  30,  31,  32,  33,  34,  35,
    36,  37,  38,  39,  40,  41,  42,  43,  44,  45,  46,  47,  48,  49,  50,  51,  52,  53,  54,
    55,  56,  57,  58,  59,  60,  61,  62,  63,  64,  65,  66,  67,  68,  69,  70,  71,  72,  73,
    74,  75,  76,  77,  78,  79,  80,  81,  82,  83,  84,  85,  86,  87,  88,  89,  90,  91,  92,
    93,  95,  96,  97,  98,  99,  100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112,
    113, 114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131,
    132, 133, 134, 135, 136, 137, 138, 139, 140, 141, 142, 143, 144, 145, 146, 147, 148, 149, 150,
    153, 154, 155, 156, 157, 158, 159, 160, 161, 162, 163, 165, 166, 167, 169, 170, 171, 172, 173,
    174, 176, 177, 178, 179, 180, 181, 182, 183, 184, 185, 186, 187, 188, 189, 190, 191, 192, 193,
    194, 196, 198, 201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216,
    217, 218, 219, 220, 221, 222, 223, 224, 225, 226, 227, 228, 229, 230, 231, 232, 233, 234, 235,
    236, 237, 238, 239, 240, 241, 242, 243, 244, 245, 246, 247};

ContourBand::ContourBand(std::vector<Eigen::Vector3d> upper, std::vector<Eigen::Vector3d> lower,
                         const Shape& shape)
    : upper_(SortedByX(std::move(upper))),
      lower_(SortedByX(std::move(lower))),
      upper_tangents_(Tangents(upper_)),
      lower_tangents_(Tangents(lower_)),
      shape_(shape) {
  x0_ = 0.5 * (upper_.front().x() + lower_.front().x());
  x1_ = 0.5 * (upper_.back().x() + lower_.back().x());
  y0_ = 0.5 * (UpperY(x0_) + LowerY(x0_));
  y1_ = 0.5 * (UpperY(x1_) + LowerY(x1_));
}

std::vector<Eigen::Vector3d> ContourBand::SortedByX(std::vector<Eigen::Vector3d> points) {
  std::sort(points.begin(), points.end(),
            [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.x() < b.x(); });
  return points;
}

std::vector<Eigen::Vector2d> ContourBand::Tangents(const std::vector<Eigen::Vector3d>& c) {
  const size_t n = c.size();
  std::vector<Eigen::Vector2d> m(n, Eigen::Vector2d::Zero());
  if (n < 2) return m;
  for (int axis = 1; axis <= 2; ++axis) {
    std::vector<double> h(n - 1), d(n - 1);
    for (size_t i = 0; i + 1 < n; ++i) {
      h[i] = std::max(c[i + 1].x() - c[i].x(), 1e-9);
      d[i] = (c[i + 1][axis] - c[i][axis]) / h[i];
    }
    m[0][axis - 1] = d[0];
    m[n - 1][axis - 1] = d[n - 2];
    for (size_t i = 1; i + 1 < n; ++i) {
      if (d[i - 1] * d[i] <= 0) continue;
      const double w1 = 2 * h[i] + h[i - 1], w2 = h[i] + 2 * h[i - 1];
      m[i][axis - 1] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i]);
    }
  }
  return m;
}

double ContourBand::Interpolate(const std::vector<Eigen::Vector3d>& c,
                                const std::vector<Eigen::Vector2d>& tangents, double x, int axis) {
  if (x <= c.front().x()) return c.front()[axis];
  if (x >= c.back().x()) return c.back()[axis];
  const auto it = std::upper_bound(
      c.begin(), c.end(), x, [](double value, const Eigen::Vector3d& p) { return value < p.x(); });
  const size_t i = static_cast<size_t>(it - c.begin()) - 1;
  const double h = c[i + 1].x() - c[i].x();
  if (h <= 0) return c[i][axis];
  const double t = (x - c[i].x()) / h, t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * c[i][axis] + (t3 - 2 * t2 + t) * h * tangents[i][axis - 1] +
         (-2 * t3 + 3 * t2) * c[i + 1][axis] + (t3 - t2) * h * tangents[i + 1][axis - 1];
}

std::pair<double, double> FaceGeometry::LidShares(const Side& side,
                                                  const Eigen::Vector3d& p) const {
  const ContourBand& eye = Eye(side);
  const double x = p.x();
  if (x <= eye.x0() || x >= eye.x1()) return {0.0, 0.0};
  const Eigen::Vector3d& c = EyeCenter(side);
  const double angle = std::atan2(p.y() - c.y(), p.z() - c.z());
  const double upper = std::atan2(eye.UpperY(x) - c.y(), eye.UpperZ(x) - c.z());
  const double lower = std::atan2(eye.LowerY(x) - c.y(), eye.LowerZ(x) - c.z());
  if (angle >= upper) return {1.0 - Smoothstep((p.y() - eye.UpperY(x)) / 9.0), 0.0};
  if (angle <= lower || upper <= lower) {
    return {0.0, 1.0 - Smoothstep((eye.LowerY(x) - p.y()) / 6.0)};
  }
  const double t = (angle - lower) / (upper - lower);
  return {t, 1.0 - t};
}

double FaceGeometry::EyeGapAngleDeg(const Side& side, double x) const {
  const ContourBand& eye = Eye(side);
  const Eigen::Vector3d& c = EyeCenter(side);
  const double upper = std::atan2(eye.UpperY(x) - c.y(), eye.UpperZ(x) - c.z());
  const double lower = std::atan2(eye.LowerY(x) - c.y(), eye.LowerZ(x) - c.z());
  return std::max(0.0, (upper - lower) * 180.0 / kPi);
}

}  // namespace expressions_internal

int CanonicalMirror(int canonical_id) {
  if (canonical_id < 0 || canonical_id >= kCanonicalVertexCount) {
    throw InvalidInput("canonical vertex id " + std::to_string(canonical_id) +
                       " is outside [0, 468)");
  }
  return expressions_internal::kMirror[canonical_id];
}

}  // namespace facecap
