#include "synth/appearance.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "capture/shading.h"
#include "core/error.h"
#include "core/seeded_random.h"
#include "core/smooth.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Uniform(std::mt19937& random, double lo, double hi) {
  return lo + (hi - lo) * Uniform01(random);
}
// A Poisson-distributed count with mean `mean` (Knuth's method; means here are below ~500).
int Poisson(std::mt19937& random, double mean) {
  if (mean <= 0.0) return 0;
  if (mean > 500.0) return static_cast<int>(std::lround(mean));
  const double limit = std::exp(-mean);
  int k = 0;
  double p = Uniform01(random);
  while (p > limit) {
    ++k;
    p *= Uniform01(random);
  }
  return k;
}

Eigen::Vector3d SrgbColour(const Rgb& c) {
  return Eigen::Vector3d(SrgbToLinear(c[0] / 255.0), SrgbToLinear(c[1] / 255.0),
                         SrgbToLinear(c[2] / 255.0));
}

// The texture being painted, in linear light.
struct Canvas {
  int size = 0;
  std::vector<float> rgb;  // size * size * 3

  float* At(int x, int y) { return &rgb[(static_cast<size_t>(y) * size + x) * 3]; }
  Eigen::Vector2d TexelUv(int x, int y) const {
    return Eigen::Vector2d((x + 0.5) / size, (y + 0.5) / size);
  }
  // Mixes `colour` in with weight alpha.
  void Mix(int x, int y, const Eigen::Vector3d& colour, double alpha) {
    float* p = At(x, y);
    for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(p[c] + alpha * (colour[c] - p[c]));
  }
  void Scale(int x, int y, double factor) {
    float* p = At(x, y);
    for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(p[c] * factor);
  }
  // Darkens by `darkness` weighted per channel (1 - darkness * tint[c]).
  void ScaleRgb(int x, int y, double darkness, const Eigen::Vector3d& tint) {
    float* p = At(x, y);
    for (int c = 0; c < 3; ++c) {
      p[c] = static_cast<float>(p[c] * std::max(0.0, 1.0 - darkness * tint[c]));
    }
  }
};

// A patch of the face with an affine map between surface millimetres (coordinates in the patch's
// tangent plane) and UV, fitted to canonical vertices by least squares: uv = uv0 + A q.
struct Patch {
  Eigen::Vector2d uv0 = Eigen::Vector2d::Zero();
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d A_inv = Eigen::Matrix2d::Identity();

  Eigen::Vector2d ToMm(const Eigen::Vector2d& uv) const { return A_inv * (uv - uv0); }
  Eigen::Vector2d ToUv(const Eigen::Vector2d& mm) const { return uv0 + A * mm; }
  // UV per millimetre (geometric mean of the axes).
  double UvPerMm() const { return std::sqrt(std::abs(A.determinant())); }
};

Patch FitPatch(const PositionsD& positions, const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv,
               const std::vector<int>& ids, const Eigen::Vector2d& uv0) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int id : ids) centroid += positions.row(id).transpose();
  centroid /= static_cast<double>(ids.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int id : ids) {
    const Eigen::Vector3d d = positions.row(id).transpose() - centroid;
    scatter += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  // Axes of the tangent plane: the two largest principal directions, oriented like the face's
  // x (the texture's u) and y (the texture's -v).
  Eigen::Vector3d e1 = solver.eigenvectors().col(2);
  Eigen::Vector3d e2 = solver.eigenvectors().col(1);
  if (std::abs(e1.y()) > std::abs(e1.x())) std::swap(e1, e2);
  if (e1.x() < 0) e1 = -e1;
  if (e2.y() < 0) e2 = -e2;
  // Least squares: [q 1] -> uv.
  Eigen::MatrixXd design(ids.size(), 3);
  Eigen::MatrixXd target(ids.size(), 2);
  for (size_t i = 0; i < ids.size(); ++i) {
    const Eigen::Vector3d d = positions.row(ids[i]).transpose() - centroid;
    design.row(i) << d.dot(e1), d.dot(e2), 1.0;
    target.row(i) = uv.row(ids[i]).cast<double>();
  }
  const Eigen::MatrixXd solution = design.colPivHouseholderQr().solve(target);  // 3 x 2
  Patch patch;
  patch.A = solution.topRows(2).transpose();
  // Re-centre on uv0: q = A^-1 (uv - uv0).
  patch.uv0 = uv0;
  patch.A_inv = patch.A.inverse();
  return patch;
}

// Signed distance (negative inside) from a point to a closed polygon, both in the same 2D units.
double SignedDistance(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  bool inside = false;
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[j];
    const Eigen::Vector2d& b = polygon[i];
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * ab - p).norm());
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x())) {
      inside = !inside;
    }
  }
  return inside ? -best : best;
}

// Distance from p to the polyline (open).
double PolylineDistance(const std::vector<Eigen::Vector2d>& line, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector2d ab = line[i + 1] - line[i];
    const double t =
        std::clamp((p - line[i]).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (line[i] + t * ab - p).norm());
  }
  return best;
}

// A region of the face given by a canonical vertex contour, with its patch and its outline in
// millimetres.
struct Region {
  Patch patch;
  std::vector<Eigen::Vector2d> outline_mm;
  // Texel bounding box, inclusive.
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;

  // Coverage in [0, 1] of the point at `mm`, with a linear ramp `feather_mm` wide on the outline.
  double Coverage(const Eigen::Vector2d& mm, double feather_mm) const {
    return std::clamp(0.5 - SignedDistance(outline_mm, mm) / feather_mm, 0.0, 1.0);
  }
};

Region MakeRegion(const PositionsD& positions, const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv,
                  const std::vector<int>& contour, const Eigen::Vector2d& uv0, double margin_mm,
                  int size) {
  Region region;
  region.patch = FitPatch(positions, uv, contour, uv0);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = -lo;
  for (int id : contour) {
    const Eigen::Vector2d t = uv.row(id).cast<double>();
    region.outline_mm.push_back(region.patch.ToMm(t));
    lo = lo.cwiseMin(t);
    hi = hi.cwiseMax(t);
  }
  const double margin_uv = margin_mm * region.patch.A.norm();
  region.x0 = std::max(0, static_cast<int>(std::floor((lo.x() - margin_uv) * size)));
  region.y0 = std::max(0, static_cast<int>(std::floor((lo.y() - margin_uv) * size)));
  region.x1 = std::min(size - 1, static_cast<int>(std::ceil((hi.x() + margin_uv) * size)));
  region.y1 = std::min(size - 1, static_cast<int>(std::ceil((hi.y() + margin_uv) * size)));
  return region;
}

std::vector<int> Concat(std::vector<int> a, const std::vector<int>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
std::vector<int> Reversed(std::vector<int> a) {
  std::reverse(a.begin(), a.end());
  return a;
}

// Canonical contours (MediaPipe's FACEMESH_* connections). "Right" is the face's right (-x).
// Eye lids, corner to corner: upper from the outer corner, lower from the outer corner.
const std::vector<int> kRightEyeUpper = {33, 246, 161, 160, 159, 158, 157, 173, 133};
const std::vector<int> kRightEyeLower = {33, 7, 163, 144, 145, 153, 154, 155, 133};
const std::vector<int> kLeftEyeUpper = {263, 466, 388, 387, 386, 385, 384, 398, 362};
const std::vector<int> kLeftEyeLower = {263, 249, 390, 373, 374, 380, 381, 382, 362};
constexpr int kRightEyeUpperMid = 159, kRightEyeLowerMid = 145;
constexpr int kLeftEyeUpperMid = 386, kLeftEyeLowerMid = 374;
// Brows: lower edge lateral to medial, upper edge lateral to medial.
const std::vector<int> kRightBrowLower = {46, 53, 52, 65, 55};
const std::vector<int> kRightBrowUpper = {70, 63, 105, 66, 107};
const std::vector<int> kLeftBrowLower = {276, 283, 282, 295, 285};
const std::vector<int> kLeftBrowUpper = {300, 293, 334, 296, 336};
// Lips, corner to corner (right corner first).
const std::vector<int> kOuterUpperLip = {61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291};
const std::vector<int> kOuterLowerLip = {61, 146, 91, 181, 84, 17, 314, 405, 321, 375, 291};
const std::vector<int> kInnerUpperLip = {78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308};
const std::vector<int> kInnerLowerLip = {78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308};
// Cheek and nose centres for the redder skin.
const std::vector<int> kRedderSkin = {50, 280, 4};

// A closed loop: the upper contour, then the lower one back.
std::vector<int> Loop(const std::vector<int>& upper, const std::vector<int>& lower) {
  std::vector<int> loop = upper;
  for (size_t i = lower.size() - 1; i-- > 1;) loop.push_back(lower[i]);
  return loop;
}

// Smooth noise over UV: a sum of plane waves with random directions and wavelengths, in [-1, 1].
class UvWaves {
 public:
  UvWaves(int count, double shortest, double longest, std::mt19937& random) {
    for (int k = 0; k < count; ++k) {
      const double angle = Uniform(random, 0.0, 2.0 * kPi);
      const double wavelength = shortest * std::pow(longest / shortest, Uniform01(random));
      waves_.push_back({std::cos(angle) * 2.0 * kPi / wavelength,
                        std::sin(angle) * 2.0 * kPi / wavelength, Uniform(random, 0.0, 2 * kPi)});
    }
  }
  double operator()(const Eigen::Vector2d& uv) const {
    double sum = 0.0;
    for (const auto& w : waves_) sum += std::sin(w[0] * uv.x() + w[1] * uv.y() + w[2]);
    return sum / std::sqrt(0.5 * static_cast<double>(waves_.size())) / 2.5;
  }

 private:
  std::vector<std::array<double, 3>> waves_;
};

void PaintSkin(Canvas& canvas, const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv,
               const FaceTextureOptions& o, std::mt19937& random) {
  const Eigen::Vector3d skin = SrgbColour(o.skin);
  // Wavelengths 15 to 60 mm, about 0.07 to 0.28 in UV (~216 mm per UV unit).
  const UvWaves tone(24, 0.07, 0.28, random);
  const UvWaves redness(16, 0.05, 0.2, random);
  std::vector<Eigen::Vector2d> red_centres;
  for (int id : kRedderSkin) red_centres.push_back(uv.row(id).cast<double>());
  // The variation is smooth (wavelengths of 0.05 UV and more): evaluate it on a coarse grid of
  // 1/256 UV and interpolate bilinearly.
  constexpr int kGrid = 257;
  std::vector<Eigen::Vector3f> factor(kGrid * kGrid);
  tbb::parallel_for(0, kGrid, [&](int gy) {
    for (int gx = 0; gx < kGrid; ++gx) {
      const Eigen::Vector2d t(gx / double(kGrid - 1), gy / double(kGrid - 1));
      double red = 0.0;
      for (const Eigen::Vector2d& c : red_centres) {
        red += std::exp(-(t - c).squaredNorm() / (2.0 * 0.045 * 0.045));
      }
      red = std::min(1.0, red) * (0.7 + 0.3 * redness(t));
      const double v = o.tone_variation * tone(t);
      factor[gy * kGrid + gx] =
          Eigen::Vector3f(static_cast<float>((1.0 + v) * (1.0 + 0.04 * red)),
                          static_cast<float>((1.0 + 1.2 * v) * (1.0 - 0.16 * red)),
                          static_cast<float>((1.0 + 1.3 * v) * (1.0 - 0.14 * red)));
    }
  });
  tbb::parallel_for(0, canvas.size, [&](int y) {
    const double fy = canvas.TexelUv(0, y).y() * (kGrid - 1);
    const int y0 = std::min(kGrid - 2, static_cast<int>(fy));
    const float b = static_cast<float>(fy - y0);
    for (int x = 0; x < canvas.size; ++x) {
      const double fx = canvas.TexelUv(x, y).x() * (kGrid - 1);
      const int x0 = std::min(kGrid - 2, static_cast<int>(fx));
      const float a = static_cast<float>(fx - x0);
      const Eigen::Vector3f f =
          (1 - a) * (1 - b) * factor[y0 * kGrid + x0] + a * (1 - b) * factor[y0 * kGrid + x0 + 1] +
          (1 - a) * b * factor[(y0 + 1) * kGrid + x0] + a * b * factor[(y0 + 1) * kGrid + x0 + 1];
      float* p = canvas.At(x, y);
      for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(skin[c]) * f[c];
    }
  });
}

void PaintBrow(Canvas& canvas, const PositionsD& positions,
               const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv, const std::vector<int>& lower,
               const std::vector<int>& upper, std::mt19937& random) {
  const std::vector<int> outline = Concat(lower, Reversed(upper));
  Eigen::Vector2d uv0 = Eigen::Vector2d::Zero();
  for (int id : outline) uv0 += uv.row(id).cast<double>();
  uv0 /= static_cast<double>(outline.size());
  const Region region = MakeRegion(positions, uv, outline, uv0, 3.0, canvas.size);
  const Eigen::Vector3d brow = SrgbColour({88, 62, 46});
  const Eigen::Vector3d hair = SrgbColour({48, 34, 26});
  // The soft base tone of the brow.
  for (int y = region.y0; y <= region.y1; ++y) {
    for (int x = region.x0; x <= region.x1; ++x) {
      const double a = region.Coverage(region.patch.ToMm(canvas.TexelUv(x, y)), 2.5);
      if (a > 0.0) canvas.Mix(x, y, brow, 0.55 * a);
    }
  }
  // Hairs: short strokes from the medial end outwards, rising near the nose, flatter laterally.
  const Eigen::Vector2d lateral = region.outline_mm.front();
  const Eigen::Vector2d medial = region.outline_mm[lower.size() - 1];
  const Eigen::Vector2d along = (lateral - medial).normalized();
  const Eigen::Vector2d upward(0.0, 1.0);  // the patch's second axis is the face's +y
  Eigen::Vector2d lo = region.outline_mm[0], hi = lo;
  for (const auto& p : region.outline_mm) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const int hairs = 700;
  const double width_mm = 0.12;
  for (int h = 0; h < hairs; ++h) {
    Eigen::Vector2d start;
    int tries = 0;
    do {
      start = Eigen::Vector2d(Uniform(random, lo.x(), hi.x()), Uniform(random, lo.y(), hi.y()));
    } while (SignedDistance(region.outline_mm, start) > 0.3 && ++tries < 50);
    const double s = std::clamp((start - medial).dot(along) / (lateral - medial).norm(), 0.0, 1.0);
    const double rise = (1.0 - s) * 1.2 + 0.15 + Uniform(random, -0.2, 0.2);
    const Eigen::Vector2d direction = (along + rise * upward).normalized();
    const double length = Uniform(random, 3.0, 6.0);
    const Eigen::Vector2d end = start + length * direction;
    const double strength = Uniform(random, 0.35, 0.8);
    // Bounding box in texels.
    const Eigen::Vector2d a_uv = region.patch.ToUv(start), b_uv = region.patch.ToUv(end);
    const double pad = 0.5 * region.patch.A.norm();
    const int x0 =
        std::max(0, static_cast<int>((std::min(a_uv.x(), b_uv.x()) - pad) * canvas.size));
    const int x1 = std::min(canvas.size - 1,
                            static_cast<int>((std::max(a_uv.x(), b_uv.x()) + pad) * canvas.size));
    const int y0 =
        std::max(0, static_cast<int>((std::min(a_uv.y(), b_uv.y()) - pad) * canvas.size));
    const int y1 = std::min(canvas.size - 1,
                            static_cast<int>((std::max(a_uv.y(), b_uv.y()) + pad) * canvas.size));
    const std::vector<Eigen::Vector2d> stroke = {start, end};
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d q = region.patch.ToMm(canvas.TexelUv(x, y));
        const double d = PolylineDistance(stroke, q);
        const double a = std::clamp(1.0 - (d - width_mm) / 0.12, 0.0, 1.0);
        // Fade hairs out beyond the brow's outline.
        const double inside = region.Coverage(q, 2.0);
        if (a > 0.0 && inside > 0.0) canvas.Mix(x, y, hair, strength * a * inside);
      }
    }
  }
}

Region LipRegion(const PositionsD& positions, const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv,
                 int size) {
  const std::vector<int> outline = Loop(kOuterUpperLip, kOuterLowerLip);
  const Eigen::Vector2d uv0 = 0.5 * (uv.row(kCanonicalUpperLipInner).cast<double>() +
                                     uv.row(kCanonicalLowerLipInner).cast<double>());
  return MakeRegion(positions, uv, outline, uv0, 2.0, size);
}

void PaintLips(Canvas& canvas, const PositionsD& positions,
               const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv) {
  const Region lips = LipRegion(positions, uv, canvas.size);
  std::vector<Eigen::Vector2d> inner;
  for (int id : Loop(kInnerUpperLip, kInnerLowerLip)) {
    inner.push_back(lips.patch.ToMm(uv.row(id).cast<double>()));
  }
  const Eigen::Vector3d lip = SrgbColour({176, 92, 90});
  const Eigen::Vector3d mouth = SrgbColour({62, 26, 28});
  for (int y = lips.y0; y <= lips.y1; ++y) {
    for (int x = lips.x0; x <= lips.x1; ++x) {
      const Eigen::Vector2d q = lips.patch.ToMm(canvas.TexelUv(x, y));
      const double a = lips.Coverage(q, 1.0);
      if (a <= 0.0) continue;
      // Fine vertical lip lines.
      const double lines = 1.0 - 0.07 * (0.5 + 0.5 * std::sin(q.x() * 2.0 * kPi / 1.1));
      canvas.Mix(x, y, lip * lines, 0.85 * a);
      const double m = std::clamp(0.5 - SignedDistance(inner, q) / 0.4, 0.0, 1.0);
      if (m > 0.0) canvas.Mix(x, y, mouth, m);
    }
  }
}

struct ExcludedTriangle {
  bool eye = false;
  bool mouth = false;
};

// Speckle and pores: dots on the surface, placed per canonical triangle by area and drawn as
// round on the surface through the triangle's own affine map to UV.
struct DotStyle {
  double diameter_min = 0.0, diameter_max = 0.0;  // mm on the surface
  double density = 0.0;                           // dots per mm^2
  double darkness_min = 0.0, darkness_max = 0.0;  // the skin is scaled by 1 - darkness
  double softness_mm = 0.1;                       // width of the dot's edge
  // Per-channel weight of the darkness (R, G, B): 1, 1, 1 = grey; freckles darken blue most.
  Eigen::Vector3d tint = Eigen::Vector3d::Ones();
  // The dot's darkness on the lips, relative (0.5 = half strength, 0 = none).
  double on_lips = 0.5;
  // Per canonical triangle, a density factor in [0, 1] (empty = 1 everywhere).
  std::vector<double> triangle_weight;
};

void PaintDots(Canvas& canvas, const CanonicalFace& face, const PositionsD& positions,
               const Triangles& triangles, const std::vector<ExcludedTriangle>& excluded,
               const Region& lips, const DotStyle& style, std::mt19937& random) {
  const auto& uv = face.uv;
  const double diameter_min = style.diameter_min, diameter_max = style.diameter_max;
  const double softness_mm = style.softness_mm;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    if (excluded[f].eye || excluded[f].mouth) continue;
    const double weight = style.triangle_weight.empty() ? 1.0 : style.triangle_weight[f];
    if (!(weight > 0.0)) continue;
    const Eigen::Vector3d p0 = positions.row(triangles(f, 0)).transpose();
    const Eigen::Vector3d p1 = positions.row(triangles(f, 1)).transpose();
    const Eigen::Vector3d p2 = positions.row(triangles(f, 2)).transpose();
    const Eigen::Vector2d t0 = uv.row(triangles(f, 0)).cast<double>();
    const Eigen::Vector2d t1 = uv.row(triangles(f, 1)).cast<double>();
    const Eigen::Vector2d t2 = uv.row(triangles(f, 2)).cast<double>();
    const Eigen::Vector3d e1 = (p1 - p0).normalized();
    const Eigen::Vector3d normal = (p1 - p0).cross(p2 - p0);
    const double area = 0.5 * normal.norm();
    if (!(area > 1e-9)) continue;
    const Eigen::Vector3d e2 = normal.normalized().cross(e1);
    Eigen::Matrix2d Q, T;
    Q.col(0) << (p1 - p0).dot(e1), (p1 - p0).dot(e2);
    Q.col(1) << (p2 - p0).dot(e1), (p2 - p0).dot(e2);
    T.col(0) = t1 - t0;
    T.col(1) = t2 - t0;
    if (std::abs(T.determinant()) < 1e-12) continue;  // degenerate in UV
    const Eigen::Matrix2d A = T * Q.inverse();        // mm -> uv
    const Eigen::Matrix2d A_inv = A.inverse();
    const int count = Poisson(random, area * style.density * weight);
    for (int k = 0; k < count; ++k) {
      double a = Uniform01(random), b = Uniform01(random);
      if (a + b > 1.0) {
        a = 1.0 - a;
        b = 1.0 - b;
      }
      const Eigen::Vector2d centre = t0 + a * T.col(0) + b * T.col(1);
      const double radius = 0.5 * Uniform(random, diameter_min, diameter_max);
      double darkness = Uniform(random, style.darkness_min, style.darkness_max);
      // Weaker (by default half strength) on the lips.
      if (centre.x() * canvas.size >= lips.x0 && centre.x() * canvas.size <= lips.x1 &&
          centre.y() * canvas.size >= lips.y0 && centre.y() * canvas.size <= lips.y1) {
        darkness *= 1.0 - (1.0 - style.on_lips) * lips.Coverage(lips.patch.ToMm(centre), 1.0);
      }
      if (!(darkness > 0.0)) continue;
      const double reach = (radius + softness_mm) * A.norm();
      const int x0 = std::max(0, static_cast<int>(std::floor((centre.x() - reach) * canvas.size)));
      const int x1 = std::min(canvas.size - 1,
                              static_cast<int>(std::ceil((centre.x() + reach) * canvas.size)));
      const int y0 = std::max(0, static_cast<int>(std::floor((centre.y() - reach) * canvas.size)));
      const int y1 = std::min(canvas.size - 1,
                              static_cast<int>(std::ceil((centre.y() + reach) * canvas.size)));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const double d = (A_inv * (canvas.TexelUv(x, y) - centre)).norm();
          const double alpha = std::clamp((radius - d) / softness_mm + 0.5, 0.0, 1.0);
          if (alpha > 0.0) canvas.ScaleRgb(x, y, darkness * alpha, style.tint);
        }
      }
    }
  }
}

// About 216 mm of the canonical face per unit of UV (the texture spans the face's width).
constexpr double kMmPerUv = 216.0;

// Smooth 2D value noise in [-1, 1]: hashed lattice values, bilinear with smoothstep.
double ValueNoise2(double x, double y, uint32_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3.0 - 2.0 * tx), sy = ty * ty * (3.0 - 2.0 * ty);
  const auto ix = static_cast<uint32_t>(static_cast<int64_t>(fx));
  const auto iy = static_cast<uint32_t>(static_cast<int64_t>(fy));
  auto lattice = [&](uint32_t a, uint32_t b) {
    const uint64_t h = SplitMix64((static_cast<uint64_t>(a) << 32 | b) ^ SplitMix64(seed));
    return static_cast<double>(h >> 11) / static_cast<double>(uint64_t{1} << 52) - 1.0;
  };
  const double v00 = lattice(ix, iy), v10 = lattice(ix + 1, iy);
  const double v01 = lattice(ix, iy + 1), v11 = lattice(ix + 1, iy + 1);
  return (1 - sy) * ((1 - sx) * v00 + sx * v10) + sy * ((1 - sx) * v01 + sx * v11);
}

// Mottling: the albedo times 1 + amplitude * n, n a sum of three octaves of value noise with
// lattice spacings of 5, 2 and 0.8 mm on the face (n within about +-1), a little stronger in
// red and green (pigment and blood) than in blue.
void Mottle(Canvas& canvas, double amplitude, uint32_t seed) {
  const double texels_per_mm = canvas.size / kMmPerUv;
  const double spacings_mm[3] = {5.0, 2.0, 0.8};
  const double weights[3] = {0.5, 0.3, 0.2};
  tbb::parallel_for(0, canvas.size, [&](int y) {
    for (int x = 0; x < canvas.size; ++x) {
      double n = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double scale = 1.0 / (spacings_mm[k] * texels_per_mm);
        n += weights[k] * ValueNoise2(x * scale, y * scale, seed * 7919u + 101u * (k + 1));
      }
      const double f = amplitude * std::clamp(1.6 * n, -1.0, 1.0);
      float* p = canvas.At(x, y);
      p[0] = static_cast<float>(p[0] * std::max(0.0, 1.0 + f));
      p[1] = static_cast<float>(p[1] * std::max(0.0, 1.0 + 0.9 * f));
      p[2] = static_cast<float>(p[2] * std::max(0.0, 1.0 + 0.6 * f));
    }
  });
}

// The beard area per canonical triangle, a density factor in [0, 1]: below the nose (from 4 mm
// under the subnasale, full at 8 mm), fading out towards the ears beyond 55 mm from the
// mid-line.
std::vector<double> BeardWeights(const PositionsD& positions, const Triangles& triangles) {
  constexpr int kSubnasale = 2;
  const double top = positions(kSubnasale, 1) - 4.0;
  std::vector<double> weights(triangles.rows(), 0.0);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d c = (positions.row(triangles(f, 0)) + positions.row(triangles(f, 1)) +
                               positions.row(triangles(f, 2)))
                                  .transpose() /
                              3.0;
    const double below = Smoothstep(0.0, 4.0, top - c.y());
    const double inward = 1.0 - Smoothstep(55.0, 70.0, std::abs(c.x()));
    weights[f] = below * inward;
  }
  return weights;
}

// Mixes every texel with its Gaussian blur of `sigma_texels` by `mix` (separable, clamp-to-edge).
void SoftenCanvas(Canvas& canvas, double sigma_texels, double mix) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma_texels)));
  std::vector<float> kernel(2 * radius + 1);
  double sum = 0.0;
  for (int k = -radius; k <= radius; ++k) {
    kernel[k + radius] = static_cast<float>(std::exp(-0.5 * k * k / (sigma_texels * sigma_texels)));
    sum += kernel[k + radius];
  }
  for (float& k : kernel) k = static_cast<float>(k / sum);
  const int n = canvas.size;
  std::vector<float> rows(canvas.rgb.size());
  tbb::parallel_for(0, n, [&](int y) {
    for (int x = 0; x < n; ++x) {
      float acc[3] = {0, 0, 0};
      for (int k = -radius; k <= radius; ++k) {
        const float* p = canvas.At(std::clamp(x + k, 0, n - 1), y);
        for (int c = 0; c < 3; ++c) acc[c] += kernel[k + radius] * p[c];
      }
      for (int c = 0; c < 3; ++c) rows[(static_cast<size_t>(y) * n + x) * 3 + c] = acc[c];
    }
  });
  const float m = static_cast<float>(mix);
  tbb::parallel_for(0, n, [&](int y) {
    for (int x = 0; x < n; ++x) {
      float acc[3] = {0, 0, 0};
      for (int k = -radius; k <= radius; ++k) {
        const float* p = &rows[(static_cast<size_t>(std::clamp(y + k, 0, n - 1)) * n + x) * 3];
        for (int c = 0; c < 3; ++c) acc[c] += kernel[k + radius] * p[c];
      }
      float* out = canvas.At(x, y);
      for (int c = 0; c < 3; ++c) out[c] += m * (acc[c] - out[c]);
    }
  });
}

void PaintEye(Canvas& canvas, const PositionsD& positions,
              const Eigen::Matrix<float, Eigen::Dynamic, 2>& uv, const std::vector<int>& upper,
              const std::vector<int>& lower, int upper_mid, int lower_mid, bool left,
              std::mt19937& random) {
  const std::vector<int> outline = Loop(upper, lower);
  const Eigen::Vector2d uv0 =
      0.5 * (uv.row(upper_mid).cast<double>() + uv.row(lower_mid).cast<double>());
  const Region eye = MakeRegion(positions, uv, outline, uv0, 2.0, canvas.size);
  std::vector<Eigen::Vector2d> upper_mm, lower_mm;
  for (int id : upper) upper_mm.push_back(eye.patch.ToMm(uv.row(id).cast<double>()));
  for (int id : lower) lower_mm.push_back(eye.patch.ToMm(uv.row(id).cast<double>()));
  const double half_width = 0.5 * (upper_mm.front() - upper_mm.back()).norm();
  // The iris sits a little below the middle of the opening and towards the nose, as eyes at
  // rest look.
  const Eigen::Vector2d iris_centre(left ? -0.4 : 0.4, -0.3);
  const double iris_radius = 5.8, pupil_radius = 2.0;
  const Eigen::Vector3d sclera = SrgbColour({228, 222, 212});
  const Eigen::Vector3d corner = SrgbColour({205, 150, 140});
  const Eigen::Vector3d iris_dark = SrgbColour({62, 44, 30});
  const Eigen::Vector3d iris_light = SrgbColour({128, 100, 62});
  const Eigen::Vector3d pupil = SrgbColour({10, 8, 8});
  const Eigen::Vector3d lash = SrgbColour({28, 20, 18});
  const double phase = Uniform(random, 0.0, 2 * kPi);
  for (int y = eye.y0; y <= eye.y1; ++y) {
    for (int x = eye.x0; x <= eye.x1; ++x) {
      const Eigen::Vector2d q = eye.patch.ToMm(canvas.TexelUv(x, y));
      const double d_upper = PolylineDistance(upper_mm, q);
      const double d_lower = PolylineDistance(lower_mm, q);
      const double inside = eye.Coverage(q, 0.35);
      if (inside > 0.0) {
        // Sclera, pinker towards the corners.
        const double towards_corner = std::pow(std::min(1.0, std::abs(q.x()) / half_width), 4.0);
        Eigen::Vector3d colour = sclera + towards_corner * (corner - sclera);
        const Eigen::Vector2d from_iris = q - iris_centre;
        const double r = from_iris.norm();
        if (r < iris_radius + 0.3) {
          const double angle = std::atan2(from_iris.y(), from_iris.x());
          const double streaks = 0.5 + 0.25 * std::sin(37.0 * angle + phase) +
                                 0.25 * std::sin(23.0 * angle + 2.0 * phase + 3.0 * r);
          Eigen::Vector3d iris = iris_dark + streaks * (iris_light - iris_dark);
          iris *= 1.0 - 0.55 * Smoothstep(iris_radius - 1.0, iris_radius, r);  // limbal ring
          const double in_iris = std::clamp((iris_radius - r) / 0.3 + 0.5, 0.0, 1.0);
          colour += in_iris * (iris - colour);
          const double in_pupil = std::clamp((pupil_radius - r) / 0.25 + 0.5, 0.0, 1.0);
          colour += in_pupil * (pupil - colour);
        }
        // Catchlight of the key light (upper right in the picture).
        const double glint = (q - iris_centre - Eigen::Vector2d(1.4, 1.5)).norm();
        colour += std::clamp((0.6 - glint) / 0.25 + 0.5, 0.0, 1.0) *
                  (Eigen::Vector3d(0.95, 0.95, 0.95) - colour);
        // Shadow of the upper lid.
        colour *= 1.0 - 0.5 * std::exp(-d_upper / 1.3);
        canvas.Mix(x, y, colour, inside);
      }
      // Lash lines on the lid margins.
      const double upper_lash = std::exp(-std::pow(d_upper / 0.55, 2.0));
      const double lower_lash = 0.5 * std::exp(-std::pow(d_lower / 0.3, 2.0));
      const double a = std::max(upper_lash, lower_lash);
      if (a > 0.01) canvas.Mix(x, y, lash, 0.9 * a);
    }
  }
}

}  // namespace

void FaceTextureOptions::Check() const {
  auto fail = [](const std::string& what) { throw InvalidInput("face texture option " + what); };
  if (size < 64 || size > 16384) fail("size must be in 64..16384, got " + std::to_string(size));
  auto in_range = [&](const char* field, double value, double lo, double hi) {
    if (!(value >= lo && value <= hi)) {
      fail(std::string(field) + " must be in [" + FormatNumber(lo) + ", " + FormatNumber(hi) +
           "], got " + FormatNumber(value));
    }
  };
  in_range("tone_variation", tone_variation, 0.0, 0.5);
  in_range("speckle_diameter_min_mm", speckle_diameter_min_mm, 0.01, 20.0);
  in_range("speckle_diameter_max_mm", speckle_diameter_max_mm, speckle_diameter_min_mm, 20.0);
  in_range("speckle_coverage", speckle_coverage, 0.0, 3.0);
  in_range("speckle_darkness_min", speckle_darkness_min, 0.0, 1.0);
  in_range("speckle_darkness_max", speckle_darkness_max, speckle_darkness_min, 1.0);
  in_range("pore_diameter_mm", pore_diameter_mm, 0.01, 5.0);
  in_range("pores_per_mm2", pores_per_mm2, 0.0, 50.0);
  in_range("pore_darkness", pore_darkness, 0.0, 1.0);
  in_range("mottle", mottle, 0.0, 0.5);
  in_range("freckles_per_cm2", freckles_per_cm2, 0.0, 50.0);
  in_range("freckle_darkness", freckle_darkness, 0.0, 1.0);
  in_range("stubble_per_mm2", stubble_per_mm2, 0.0, 20.0);
  in_range("subsurface_mm", subsurface_mm, 0.0, 2.0);
  in_range("subsurface_mix", subsurface_mix, 0.0, 1.0);
}

Image MakeFaceTexture(const CanonicalFace& face, const FaceTextureOptions& options) {
  options.Check();
  if (static_cast<int>(face.mesh.n_vertices()) != kCanonicalVertexCount ||
      face.uv.rows() != kCanonicalVertexCount) {
    throw InvalidInput("MakeFaceTexture needs the canonical face (" +
                       std::to_string(kCanonicalVertexCount) + " vertices with UVs), got " +
                       std::to_string(face.mesh.n_vertices()) + " vertices and " +
                       std::to_string(face.uv.rows()) + " UVs");
  }
  if (!face.uv.allFinite()) throw InvalidInput("MakeFaceTexture: the UVs are not finite");
  const PositionsD positions = MeshPositions(face.mesh);
  const Triangles triangles = MeshTriangles(face.mesh);
  std::mt19937 random(options.seed);

  Canvas canvas;
  canvas.size = options.size;
  canvas.rgb.assign(static_cast<size_t>(canvas.size) * canvas.size * 3, 0.0f);

  PaintSkin(canvas, face.uv, options, random);
  if (options.mottle > 0.0) Mottle(canvas, options.mottle, options.seed);
  PaintBrow(canvas, positions, face.uv, kRightBrowLower, kRightBrowUpper, random);
  PaintBrow(canvas, positions, face.uv, kLeftBrowLower, kLeftBrowUpper, random);
  PaintLips(canvas, positions, face.uv);

  // Triangles spanning the eyes and the mouth (all three vertices on one contour) get no dots.
  std::vector<char> on_eye(kCanonicalVertexCount, 0), on_mouth(kCanonicalVertexCount, 0);
  for (const auto* contour : {&kRightEyeUpper, &kRightEyeLower, &kLeftEyeUpper, &kLeftEyeLower}) {
    for (int id : *contour) on_eye[id] = 1;
  }
  for (const auto* contour : {&kInnerUpperLip, &kInnerLowerLip}) {
    for (int id : *contour) on_mouth[id] = 1;
  }
  std::vector<ExcludedTriangle> excluded(triangles.rows());
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    excluded[f].eye = on_eye[triangles(f, 0)] && on_eye[triangles(f, 1)] && on_eye[triangles(f, 2)];
    excluded[f].mouth =
        on_mouth[triangles(f, 0)] && on_mouth[triangles(f, 1)] && on_mouth[triangles(f, 2)];
  }
  const Region lips = LipRegion(positions, face.uv, canvas.size);
  const double d0 = options.speckle_diameter_min_mm, d1 = options.speckle_diameter_max_mm;
  // Mean dot area for diameters uniform in [d0, d1]: pi / 4 * E[d^2], E[d^2] = d0^2 + d0 (d1 - d0)
  // + (d1 - d0)^2 / 3 (which is also right for d0 == d1).
  const double mean_area = kPi / 4.0 * (d0 * d0 + d0 * (d1 - d0) + (d1 - d0) * (d1 - d0) / 3.0);
  DotStyle speckle;
  speckle.diameter_min = d0;
  speckle.diameter_max = d1;
  speckle.density = options.speckle_coverage / mean_area;
  speckle.darkness_min = options.speckle_darkness_min;
  speckle.darkness_max = options.speckle_darkness_max;
  speckle.softness_mm = 0.12;
  PaintDots(canvas, face, positions, triangles, excluded, lips, speckle, random);
  if (options.pores_per_mm2 > 0.0 && options.pore_darkness > 0.0) {
    DotStyle pores;
    pores.diameter_min = 0.6 * options.pore_diameter_mm;
    pores.diameter_max = 1.4 * options.pore_diameter_mm;
    pores.density = options.pores_per_mm2;
    pores.darkness_min = 0.5 * options.pore_darkness;
    pores.darkness_max = options.pore_darkness;
    // Edges no softer than a third of the dot (the smallest pores stay dots, not haze).
    pores.softness_mm = std::min(0.05, 0.2 * options.pore_diameter_mm);
    PaintDots(canvas, face, positions, triangles, excluded, lips, pores, random);
  }
  // The natural-skin detail draws from generators of its own, so that the speckled texture
  // stays the same whatever these options are.
  if (options.freckles_per_cm2 > 0.0 && options.freckle_darkness > 0.0) {
    std::mt19937 freckle_random(options.seed * 2654435761u + 17u);
    DotStyle freckles;
    freckles.diameter_min = 1.0;
    freckles.diameter_max = 3.0;
    freckles.density = options.freckles_per_cm2 / 100.0;
    freckles.darkness_min = 0.3 * options.freckle_darkness;
    freckles.darkness_max = options.freckle_darkness;
    freckles.softness_mm = 0.4;
    freckles.tint = Eigen::Vector3d(0.55, 0.85, 1.0);
    freckles.on_lips = 0.0;
    PaintDots(canvas, face, positions, triangles, excluded, lips, freckles, freckle_random);
  }
  if (options.stubble_per_mm2 > 0.0) {
    std::mt19937 stubble_random(options.seed * 2654435761u + 29u);
    DotStyle stubble;
    stubble.diameter_min = 0.08;
    stubble.diameter_max = 0.16;
    stubble.density = options.stubble_per_mm2;
    stubble.darkness_min = 0.45;
    stubble.darkness_max = 0.8;
    stubble.softness_mm = 0.03;
    stubble.tint = Eigen::Vector3d(0.95, 1.0, 1.0);
    stubble.on_lips = 0.0;
    stubble.triangle_weight = BeardWeights(positions, triangles);
    PaintDots(canvas, face, positions, triangles, excluded, lips, stubble, stubble_random);
  }
  if (options.subsurface_mm > 0.0 && options.subsurface_mix > 0.0) {
    SoftenCanvas(canvas, options.subsurface_mm * canvas.size / kMmPerUv, options.subsurface_mix);
  }
  PaintEye(canvas, positions, face.uv, kRightEyeUpper, kRightEyeLower, kRightEyeUpperMid,
           kRightEyeLowerMid, false, random);
  PaintEye(canvas, positions, face.uv, kLeftEyeUpper, kLeftEyeLower, kLeftEyeUpperMid,
           kLeftEyeLowerMid, true, random);

  Image image(canvas.size, canvas.size);
  tbb::parallel_for(0, canvas.size, [&](int y) {
    for (int x = 0; x < canvas.size; ++x) {
      const float* p = canvas.At(x, y);
      Rgb c;
      for (int k = 0; k < 3; ++k) {
        c[k] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(std::clamp(p[k], 0.f, 1.f))));
      }
      image.Set(x, y, c);
    }
  });
  return image;
}

uint64_t NoiseSeed(uint32_t session_seed, int camera, int frame) {
  return SplitMix64(SplitMix64(SplitMix64(session_seed) ^ static_cast<uint64_t>(camera)) ^
                    static_cast<uint64_t>(static_cast<uint32_t>(frame)));
}

std::vector<Eigen::Vector3d> MakeWhiteBalanceGains(int camera_count, double max_stops,
                                                   uint32_t seed) {
  if (camera_count < 0) {
    throw InvalidInput("camera count must not be negative, got " + std::to_string(camera_count));
  }
  if (!(max_stops >= 0.0 && max_stops <= 1.0)) {
    throw InvalidInput("white balance max_stops must be in [0, 1], got " + FormatNumber(max_stops));
  }
  std::mt19937 random(seed * 2246822519u + 3u);
  std::vector<Eigen::Vector3d> gains;
  for (int i = 0; i < camera_count; ++i) {
    const double red = Uniform(random, -max_stops, max_stops);
    const double blue = Uniform(random, -max_stops, max_stops);
    gains.emplace_back(std::pow(2.0, red), 1.0, std::pow(2.0, blue));
  }
  return gains;
}

std::vector<double> MakeExposureGains(int camera_count, double max_stops, uint32_t seed) {
  if (camera_count < 0) {
    throw InvalidInput("camera count must not be negative, got " + std::to_string(camera_count));
  }
  if (!(max_stops >= 0.0 && max_stops <= 3.0)) {
    throw InvalidInput("exposure max_stops must be in [0, 3], got " + FormatNumber(max_stops));
  }
  std::mt19937 random(seed);
  std::vector<double> gains;
  for (int i = 0; i < camera_count; ++i) {
    gains.push_back(std::pow(2.0, Uniform(random, -max_stops, max_stops)));
  }
  return gains;
}

}  // namespace facecap
