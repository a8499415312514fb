// The expression fields, the model that poses them and the timelines (see expressions.h).
//
// Every field is written once, for the face's left side (+x, canonical ids of the left half), as
// a recipe over a Side: its right-side twin uses the mirrored canonical ids (kMirror) and x -> -x,
// so the two are mirror images by construction wherever the rest face is symmetric.
#include "synth/expressions.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/geometry.h"
#include "core/smooth.h"
#include "core/yaml_config.h"

namespace facecap {
namespace {

constexpr double kPi = 3.14159265358979323846;
double Radians(double degrees) { return degrees * kPi / 180.0; }

// kMirror[i]: the canonical vertex at (-x, y, z) of vertex i (measured on the canonical mesh:
// every pair matches to 0.01 mm; the 28 mid-line vertices map to themselves).
constexpr int kMirror[kCanonicalVertexCount] = {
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

// Canonical landmarks the fields are placed by: MediaPipe's numbering, the face's LEFT side (+x);
// positions on the canonical mesh in mm (face frame). The right side uses kMirror of each.
// Found by position on the canonical mesh and matching MediaPipe's published landmark map.
namespace lm {
// Brows. MediaPipe's upper brow line is 336 296 334 293 300 (inner to outer), the lower one
// 285 295 282 283 276.
constexpr int kInnerBrowUpper = 336;  // (13.96, 24.27, 15.58)
constexpr int kInnerBrowLower = 285;  // (12.21, 15.57, 13.48)
constexpr int kMidBrow = 334;         // (39.87, 25.24, 7.08)
constexpr int kOuterBrowUpper = 293;  // (49.86, 22.17, -0.06)
constexpr int kOuterBrow = 300;       // (57.21, 16.69, -9.27), the brow's tail
constexpr int kGlabella = 9;          // (0, 23.01, 16.27), mid-line between the brows
constexpr int kNasion = 168;          // (0, 6.86, 14.78), the nasal root
// Eyes: the lid contour (DESIGN.md); corners shared by both lids.
constexpr int kInnerEyeCorner = 362;  // (18.56, 0, 0), endocanthion
constexpr int kOuterEyeCorner = 263;  // (44.46, 0.79, -5.84), exocanthion
constexpr int kUpperLidMid = 386;     // (31.77, 3.79, 1.19)
constexpr int kLowerLidMid = 374;     // (31.77, -2.91, 0.18)
const std::vector<int> kUpperLid = {362, 398, 384, 385, 386, 387, 388, 466, 263};
const std::vector<int> kLowerLid = {362, 382, 381, 380, 374, 373, 390, 249, 263};
const std::vector<int> kUpperBrowLine = {336, 296, 334, 293, 300};
const std::vector<int> kLowerBrowLine = {285, 295, 282, 283, 276};
// Cheek and the side of the nose.
constexpr int kInfraorbital = 449;  // (40.72, -11.08, -2.81), below the lower lid
constexpr int kUpperCheek = 347;    // (44.32, -18.63, -2.35)
constexpr int kCheek = 425;         // (38.33, -41.23, 3.80), the cheek's front, lateral to the fold
constexpr int kBuccal = 427;        // (43.87, -52.69, -1.14)
constexpr int kLowerCheek = 434;    // (45.89, -73.14, -7.75)
constexpr int kNoseSide = 437;      // (12.56, -17.83, 15.50), side of the nasal bridge
constexpr int kNoseDorsumSide = 456;  // (8.85, -19.27, 24.75)
constexpr int kAlarCrease = 358;      // (17.86, -35.64, 10.93), where the nose wing meets the cheek
// The nasolabial line from the alar crease to lateral of the mouth corner.
const std::vector<int> kNasolabial = {358, 423, 426, 436, 432};
// Mouth. The outer corner (cheilion) and the inner lip contour (DESIGN.md), corners included.
constexpr int kMouthCorner = 291;    // (24.56, -69.28, 5.26), cheilion
constexpr int kUpperLipTop = 0;      // (0, -59.92, 22.22), the upper vermilion border, mid-line
constexpr int kUpperLipInner = 13;   // (0, -65.80, 14.62)
constexpr int kLowerLipInner = 14;   // (0, -71.28, 16.47)
constexpr int kLowerLipBottom = 17;  // (0, -79.50, 17.78), the lower vermilion border
constexpr int kUpperLipSide = 269;   // (14.32, -60.86, 17.38)
constexpr int kUpperLipOuter = 270;  // (19.15, -63.88, 12.71)
constexpr int kLowerLipSide = 405;   // (13.25, -76.92, 14.47)
const std::vector<int> kUpperLipContour = {78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308};
const std::vector<int> kLowerLipContour = {78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308};
// Marionette line below the corner.
const std::vector<int> kMarionette = {273, 424, 431};
// Chin.
constexpr int kLabiomental = 18;  // (0, -87.35, 13.13), the fold below the lower lip
constexpr int kChinBoss = 200;    // (0, -95.77, 13.96)
constexpr int kPogonion = 199;    // (0, -105.27, 14.23)
constexpr int kMenton = 152;      // (0, -119.89, 5.07), the chin's lowest point
}  // namespace lm

// A smooth bump with compact support: (1 - r^2)^3 for r < 1, else 0 (C2 at r = 1, half height
// at r = 0.52).
double Bump(double r) {
  if (r >= 1.0) return 0.0;
  const double a = 1.0 - r * r;
  return a * a * a;
}
// Removes the normal component: skin that slides over the tissue below.
Eigen::Vector3d Tangential(const Eigen::Vector3d& d, const Eigen::Vector3d& n) {
  return d - d.dot(n) * n;
}

// One side of the face: recipes are written for the left (+x); s = -1 mirrors them.
struct Side {
  double s = 1.0;
  int Id(int left_id) const { return s > 0 ? left_id : kMirror[left_id]; }
  std::vector<int> Ids(const std::vector<int>& left_ids) const {
    std::vector<int> ids;
    for (int id : left_ids) ids.push_back(Id(id));
    return ids;
  }
  // A vector given for the left side.
  Eigen::Vector3d V(double x, double y, double z) const { return {s * x, y, z}; }
};
const Side kLeftSide{1.0};
const Side kRightSide{-1.0};

// An ellipsoidal bump whose semi-axes (mm) may differ on either side of its centre: medial /
// lateral in x (lateral = away from the mid-line on the side's half), down / up in y, and
// `depth` both ways in z (large: most fields act on the face seen from the front).
struct Blob {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double medial = 1, lateral = 1, down = 1, up = 1, depth = 40;
  double s = 1;
  double operator()(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - center;
    const double dx = s * d.x();
    const double qx = dx / (dx > 0 ? lateral : medial);
    const double qy = d.y() / (d.y() > 0 ? up : down);
    const double qz = d.z() / depth;
    return Bump(std::sqrt(qx * qx + qy * qy + qz * qz));
  }
};
Blob MakeBlob(const Side& side, const Eigen::Vector3d& center, double medial, double lateral,
              double down, double up, double depth = 40.0) {
  Blob blob;
  blob.center = center;
  blob.medial = medial;
  blob.lateral = lateral;
  blob.down = down;
  blob.up = up;
  blob.depth = depth;
  blob.s = side.s;
  return blob;
}

// A polyline through landmarks, for furrows that follow a line on the face.
class Stroke {
 public:
  explicit Stroke(std::vector<Eigen::Vector3d> points) : points_(std::move(points)) {
    cumulative_.push_back(0.0);
    for (size_t i = 1; i < points_.size(); ++i) {
      cumulative_.push_back(cumulative_.back() + (points_[i] - points_[i - 1]).norm());
    }
  }
  struct Hit {
    double distance = 0;  // from the point to the polyline
    double u = 0;         // arc-length parameter of the closest point, in [0, 1]
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
  };
  Hit Closest(const Eigen::Vector3d& p) const {
    Hit best;
    best.distance = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i + 1 < points_.size(); ++i) {
      const Eigen::Vector3d a = points_[i], ab = points_[i + 1] - points_[i];
      const double length2 = ab.squaredNorm();
      const double t = std::clamp((p - a).dot(ab) / length2, 0.0, 1.0);
      const Eigen::Vector3d q = a + t * ab;
      const double d = (p - q).norm();
      if (d < best.distance) {
        best.distance = d;
        best.point = q;
        best.tangent = ab.normalized();
        best.u = (cumulative_[i] + t * std::sqrt(length2)) / cumulative_.back();
      }
    }
    return best;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> cumulative_;
};

// The band between an upper and a lower contour that meet at two corners (the inner lip contour,
// a lid contour), in the front (x, y) projection. Inside the corners the band is the sheet of
// closing triangles between the contours, at least corner_half_width * (1 - Open(x)) thick about
// their middle; beyond the corners it continues as a line rising by lateral_rise * ramp(distance)
// (the mouth: towards the jaw hinge) whose half width grows by lateral_growth per mm.
class ContourBand {
 public:
  struct Shape {
    double corner_half_width_mm = 1.5;
    double lateral_growth = 0.3;
    double lateral_rise = 0.0;
    double rise_ramp_mm = 20.0;  // the rise starts quadratically over this distance
  };
  ContourBand() = default;
  // Contours as 3D points, each running from one corner to the other (both share the corners).
  ContourBand(std::vector<Eigen::Vector3d> upper, std::vector<Eigen::Vector3d> lower,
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

  double x0() const { return x0_; }
  double x1() const { return x1_; }
  double UpperY(double x) const { return Interpolate(upper_, upper_tangents_, x, 1); }
  double LowerY(double x) const { return Interpolate(lower_, lower_tangents_, x, 1); }
  double UpperZ(double x) const { return Interpolate(upper_, upper_tangents_, x, 2); }
  double LowerZ(double x) const { return Interpolate(lower_, lower_tangents_, x, 2); }
  // 1 - u^2 with u = -1 and 1 at the corners: 1 where the band is widest, 0 at and beyond them.
  double Open(double x) const {
    const double u = (2.0 * x - x0_ - x1_) / (x1_ - x0_);
    return std::abs(u) < 1.0 ? 1.0 - u * u : 0.0;
  }
  // How far beyond the nearer corner x lies (0 between them), mm.
  double BeyondCorner(double x) const { return std::max({0.0, x0_ - x, x - x1_}); }
  double Mid(double x) const {
    if (x <= x0_) return y0_ + shape_.lateral_rise * Ramp(x0_ - x);
    if (x >= x1_) return y1_ + shape_.lateral_rise * Ramp(x - x1_);
    return 0.5 * (UpperY(x) + LowerY(x));
  }
  double HalfWidth(double x) const {
    const double beyond = BeyondCorner(x);
    if (beyond > 0) return shape_.corner_half_width_mm + shape_.lateral_growth * beyond;
    return std::max(0.5 * (UpperY(x) - LowerY(x)), shape_.corner_half_width_mm * (1.0 - Open(x)));
  }
  double Top(double x) const { return Mid(x) + HalfWidth(x); }
  double Bottom(double x) const { return Mid(x) - HalfWidth(x); }
  // The share of the upper side: 1 at and above the top of the band, 0 at and below its bottom,
  // linear across (so that fields interpolate linearly across the closing sheet).
  double UpperShare(const Eigen::Vector3d& p) const {
    const double mid = Mid(p.x()), half = HalfWidth(p.x());
    return std::clamp(0.5 + 0.5 * (p.y() - mid) / half, 0.0, 1.0);
  }

 private:
  static std::vector<Eigen::Vector3d> SortedByX(std::vector<Eigen::Vector3d> points) {
    std::sort(points.begin(), points.end(),
              [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.x() < b.x(); });
    return points;
  }
  // Shape-preserving piecewise cubic (PCHIP, Fritsch & Carlson) tangents of y and z over x: the
  // contours are C1, so that fields built on them shear smoothly (a kink of a piecewise-linear
  // contour can fold small triangles where a field compresses the band strongly, as the closing
  // lids do).
  static std::vector<Eigen::Vector2d> Tangents(const std::vector<Eigen::Vector3d>& c) {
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
  static double Interpolate(const std::vector<Eigen::Vector3d>& c,
                            const std::vector<Eigen::Vector2d>& tangents, double x, int axis) {
    if (x <= c.front().x()) return c.front()[axis];
    if (x >= c.back().x()) return c.back()[axis];
    const auto it =
        std::upper_bound(c.begin(), c.end(), x,
                         [](double value, const Eigen::Vector3d& p) { return value < p.x(); });
    const size_t i = static_cast<size_t>(it - c.begin()) - 1;
    const double h = c[i + 1].x() - c[i].x();
    if (h <= 0) return c[i][axis];
    const double t = (x - c[i].x()) / h, t2 = t * t, t3 = t2 * t;
    return (2 * t3 - 3 * t2 + 1) * c[i][axis] + (t3 - 2 * t2 + t) * h * tangents[i][axis - 1] +
           (-2 * t3 + 3 * t2) * c[i + 1][axis] + (t3 - t2) * h * tangents[i + 1][axis - 1];
  }
  double Ramp(double d) const {
    const double l = shape_.rise_ramp_mm;
    return d < l ? d * d / (2.0 * l) : d - 0.5 * l;
  }

  std::vector<Eigen::Vector3d> upper_, lower_;
  std::vector<Eigen::Vector2d> upper_tangents_, lower_tangents_;
  Shape shape_;
  double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 0;
};

// What the fields are placed on: the smooth rest surface and bands derived from its landmarks.
struct FaceGeometry {
  const PositionsD* positions = nullptr;  // smooth rest positions, mm
  const std::vector<int>* canonical = nullptr;
  ContourBand mouth;
  std::array<ContourBand, 2> eyes;                   // [0] right (-x), [1] left (+x)
  std::array<ContourBand, 2> brows;                  // between the upper and lower brow lines
  std::array<Eigen::Vector3d, 2> eye_centers;        // eyeball centres, the lids' rotation centres
  std::array<double, 2> eye_gap_angle_deg = {0, 0};  // the lids' opening about the centre, widest

  Eigen::Vector3d A(int canonical_id) const {
    return positions->row((*canonical)[canonical_id]).transpose();
  }
  std::vector<Eigen::Vector3d> Points(const std::vector<int>& ids) const {
    std::vector<Eigen::Vector3d> points;
    for (int id : ids) points.push_back(A(id));
    return points;
  }
  const ContourBand& Eye(const Side& side) const { return eyes[side.s > 0 ? 1 : 0]; }
  const ContourBand& Brow(const Side& side) const { return brows[side.s > 0 ? 1 : 0]; }
  const Eigen::Vector3d& EyeCenter(const Side& side) const {
    return eye_centers[side.s > 0 ? 1 : 0];
  }
  // How much of a lid's rotation a point takes: the upper lid's share (1 on and above the upper
  // contour, fading over 9 mm of the lid's skin up to below the brow) and the lower lid's (1 on
  // and below the lower contour, fading over 6 mm); inside the opening the two shares go linearly
  // in the angle about the eyeball centre, so that the opening follows its contours as a uniform
  // angular stretch. Both 0 beyond the eye corners.
  std::pair<double, double> LidShares(const Side& side, const Eigen::Vector3d& p) const {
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
  // The lids' opening angle about the eyeball centre at x (degrees), from the contours.
  double EyeGapAngleDeg(const Side& side, double x) const {
    const ContourBand& eye = Eye(side);
    const Eigen::Vector3d& c = EyeCenter(side);
    const double upper = std::atan2(eye.UpperY(x) - c.y(), eye.UpperZ(x) - c.z());
    const double lower = std::atan2(eye.LowerY(x) - c.y(), eye.LowerZ(x) - c.z());
    return std::max(0.0, (upper - lower) * 180.0 / kPi);
  }
};

// What a recipe says about one vertex: displacement at weight 1, wrinkle offset along the normal,
// and the weights of the field's (up to two) rotations.
struct VertexEffect {
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
  double wrinkle = 0.0;
  std::array<double, 2> rotation = {0.0, 0.0};
};
using EffectFunction =
    std::function<void(const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e)>;

struct Recipe {
  std::vector<int> anchors;
  std::vector<FieldRotation> rotations;  // weights are filled from the effects
  double jaw_pitch_deg = 0.0, jaw_yaw_deg = 0.0, jaw_protrusion_mm = 0.0;
  double upper_lid_deg = 0.0, lower_lid_deg = 0.0;  // see ExpressionField
  bool lid_follows_opening = false;
  double upper_lip_roll_deg = 0.0, lower_lip_roll_deg = 0.0;
  EffectFunction effect;  // empty: the field only moves the jaw or the lids
};

FieldRotation Rotation(const Eigen::Vector3d& point, const Eigen::Vector3d& axis,
                       double angle_deg) {
  FieldRotation rotation;
  rotation.axis_point_mm = point;
  rotation.axis = axis.normalized();
  rotation.angle_deg = angle_deg;
  return rotation;
}

// Skin slides over the skull: brows and forehead rotate about a horizontal axis 75 mm behind
// the face near eye level, so that they move along the forehead's sagittal curve (up and back
// by about 15 degrees at the brows; negative angles raise).
FieldRotation BrowSlide(double angle_deg) {
  return Rotation(Eigen::Vector3d(0.0, 5.0, -75.0), Eigen::Vector3d::UnitX(), angle_deg);
}

// Forehead lines: horizontal sinusoidal furrows 9 mm apart (valleys at y = 31, 40, 49 mm on
// the mid-line, curving down by 0.003 x^2 towards the temples), windowed over the forehead
// above the brows. Returns the furrow pattern in [-1, 1] (1 = the bottom of a furrow).
double ForeheadLines(const Eigen::Vector3d& p) {
  const double window = Smoothstep((p.y() - 26.0) / 5.0) * (1.0 - Smoothstep((p.y() - 49.0) / 7.0));
  if (window == 0.0) return 0.0;
  return window * std::cos(2.0 * kPi * (p.y() - 31.0 + 0.003 * p.x() * p.x()) / 9.0);
}

// Crow's feet: furrows radiating from the outer eye corner, 18 degrees apart (3-4 mm at 10-12 mm
// from the corner), in a fan of +-60 degrees about a direction 8 degrees below lateral, 3-22 mm
// from the corner. Returns the pattern in [-1, 1].
double CrowsFeet(const Eigen::Vector3d& corner, const Side& side, const Eigen::Vector3d& p) {
  const Eigen::Vector3d lateral = side.V(0.82, 0.0, -0.57).normalized();
  const Eigen::Vector3d d = p - corner;
  const double a = d.dot(lateral), b = d.y();
  const double rho = std::hypot(a, b);
  const double radial = Smoothstep((rho - 3.0) / 4.0) * (1.0 - Smoothstep((rho - 13.0) / 9.0));
  if (radial == 0.0 || std::abs(d.dot(lateral.cross(Eigen::Vector3d::UnitY()))) > 12.0) {
    return 0.0;
  }
  const double angle = std::atan2(b, a) * 180.0 / kPi + 8.0;
  const double fan = Bump(std::abs(angle) / 60.0);
  return radial * fan * std::cos(2.0 * kPi * angle / 18.0);
}

// The nasolabial fold: a furrow 3.5 mm half-wide along the nasolabial line with a bulge of the
// cheek beside it (on the lateral side), faded in and out along the line. Returns the offset
// profile (-1 at the bottom of the furrow, up to +0.45 on the bulge).
double NasolabialFold(const Stroke& line, const Side& side, const Eigen::Vector3d& p) {
  const Stroke::Hit hit = line.Closest(p);
  if (hit.distance > 11.0) return 0.0;
  const double along = Smoothstep(hit.u / 0.2) * Smoothstep((1.0 - hit.u) / 0.2);
  if (along == 0.0) return 0.0;
  Eigen::Vector3d lateral = side.V(1.0, 0.0, 0.0);
  lateral = (lateral - lateral.dot(hit.tangent) * hit.tangent).normalized();
  const double offset = (p - hit.point).dot(lateral) >= 0 ? hit.distance : -hit.distance;
  return along * (-Bump(std::abs(offset) / 3.5) + 0.45 * Bump(std::abs(offset - 5.5) / 4.5));
}

// A furrow along a stroke (marionette line): -1 on the line, half-width `half_width_mm`.
double StrokeFurrow(const Stroke& line, const Eigen::Vector3d& p, double half_width_mm) {
  const Stroke::Hit hit = line.Closest(p);
  if (hit.distance >= half_width_mm) return 0.0;
  return -Smoothstep(hit.u / 0.25) * Smoothstep((1.0 - hit.u) / 0.25) *
         Bump(hit.distance / half_width_mm);
}

// The mouth region as an ellipse about the middle of the mouth: rho = 1 at 30 mm to the side
// and 14 mm up or down (the lips lie within rho < 0.8, the nose base at rho > 1.5).
struct MouthEllipse {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double Rho(const Eigen::Vector3d& p) const {
    return std::hypot(p.x() / 30.0, (p.y() - center.y()) / 14.0);
  }
  // 1 on the lips, falling to 0 at rho = 1.65: what moves with an orbicularis oris contraction.
  double Lips(const Eigen::Vector3d& p) const { return 1.0 - Smoothstep((Rho(p) - 0.75) / 0.9); }
};
MouthEllipse Ellipse(const FaceGeometry& g) {
  MouthEllipse e;
  e.center = Eigen::Vector3d(0.0, g.mouth.Mid(0.0), g.A(lm::kUpperLipInner).z());
  return e;
}

// Lip rolls: the upper lip rotates about an axis along it (parallel to x) through its body,
// 2 mm below the vermilion border and 7 mm behind the inner contour; the lower likewise.
// Positive angles roll the lips out (funneler), negative ones in (pressor, suck).
Eigen::Vector3d UpperLipRollAxisPoint(const FaceGeometry& g) {
  return Eigen::Vector3d(0.0, g.A(lm::kUpperLipTop).y() - 2.0, g.A(lm::kUpperLipInner).z() - 7.0);
}
Eigen::Vector3d LowerLipRollAxisPoint(const FaceGeometry& g) {
  return Eigen::Vector3d(0.0, g.A(lm::kLowerLipBottom).y() + 2.0,
                         g.A(lm::kLowerLipInner).z() - 7.0);
}
// Weights of the rolls: the lip (its share of the mouth band) and 12 mm of skin beyond it,
// fully in the middle, 0.3 at the corners, nothing beyond 36 mm from the mid-line.
double UpperLipRollWeight(const FaceGeometry& g, const Eigen::Vector3d& p) {
  const double x = p.x();
  const double skin = 1.0 - Smoothstep((p.y() - g.mouth.Top(x)) / 12.0);
  return g.mouth.UpperShare(p) * skin * (0.3 + 0.7 * g.mouth.Open(x)) * Bump(std::abs(x) / 36.0);
}
double LowerLipRollWeight(const FaceGeometry& g, const Eigen::Vector3d& p) {
  const double x = p.x();
  const double skin = 1.0 - Smoothstep((g.mouth.Bottom(x) - p.y()) / 12.0);
  return (1.0 - g.mouth.UpperShare(p)) * skin * (0.3 + 0.7 * g.mouth.Open(x)) *
         Bump(std::abs(x) / 36.0);
}
// ---------------------------------------------------------------------------------------------
// The recipes. Magnitudes are at weight 1; the comments give what the tests measure.

// The brows' weight: a profile across x about x_center (s x, with medial and lateral radii) times
// a profile about the brow's middle line (between MediaPipe's upper and lower brow lines):
// `down` mm below it (towards the lid) and `up` mm above it (the forehead, to the hairline).
struct BrowWeight {
  const ContourBand* brow = nullptr;
  double s = 1, x_center = 0, medial = 1, lateral = 1, down = 1, up = 1;
  double operator()(const Eigen::Vector3d& p) const {
    const double dx = s * p.x() - x_center;
    const double dy = p.y() - brow->Mid(p.x());
    return Bump(dx / (dx > 0 ? lateral : -medial)) * Bump(dy / (dy > 0 ? up : -down));
  }
};
BrowWeight MakeBrowWeight(const FaceGeometry& g, const Side& side, double x_center, double medial,
                          double lateral, double down, double up) {
  return BrowWeight{&g.Brow(side), side.s, x_center, medial, lateral, down, up};
}

// AU1: the medial frontalis lifts the inner brow 7-8 mm (the brow slides up over the skull),
// fading towards the hairline and to nothing 13 mm below the brow, with forehead lines medially.
Recipe InnerBrowRaiser(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kInnerBrowUpper), s.Id(lm::kInnerBrowLower)};
  const double x = 0.5 * s.s * (g.A(r.anchors[0]).x() + g.A(r.anchors[1]).x());
  const BrowWeight lift = MakeBrowWeight(g, s, x, 18, 20, 13, 40);
  r.rotations = {BrowSlide(-5.0)};
  r.effect = [=](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->rotation[0] = lift(p);
    e->wrinkle = -0.4 * Bump(std::abs(s.s * p.x() - x) / 26.0) * ForeheadLines(p);
  };
  return r;
}

// AU2: the lateral frontalis lifts the outer brow 6-7 mm (its tail 4 mm), with forehead lines
// laterally.
Recipe OuterBrowRaiser(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kMidBrow), s.Id(lm::kOuterBrowUpper), s.Id(lm::kOuterBrow)};
  const double x = 0.5 * s.s * (g.A(r.anchors[0]).x() + g.A(r.anchors[1]).x()) - 1.0;
  const BrowWeight lift = MakeBrowWeight(g, s, x, 22, 30, 13, 36);
  r.rotations = {BrowSlide(-5.5)};
  r.effect = [=](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->rotation[0] = lift(p);
    e->wrinkle = -0.3 * Bump(std::abs(s.s * p.x() - x) / 26.0) * ForeheadLines(p);
  };
  return r;
}

// AU4: corrugator and procerus pull the brow down 5 mm and towards the mid-line 2.5 mm; the
// glabella bunches forward and shows vertical lines (5 and 9.5 mm from the mid-line) and a
// horizontal line at the nasal root.
Recipe BrowLowerer(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kInnerBrowUpper), s.Id(lm::kInnerBrowLower), lm::kGlabella, lm::kNasion};
  const double x = 0.5 * s.s * (g.A(r.anchors[0]).x() + g.A(r.anchors[1]).x());
  const BrowWeight lower = MakeBrowWeight(g, s, x, 14, 30, 13, 28);
  const BrowWeight medial = MakeBrowWeight(g, s, x, 12, 24, 11, 20);
  const Blob bunch = MakeBlob(s, g.A(lm::kGlabella) + s.V(4.5, -6.0, 0.0), 7, 9, 9, 10);
  const double root_y = g.A(lm::kNasion).y() + 2.0;
  r.rotations = {BrowSlide(3.5)};
  r.effect = [=](const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e) {
    e->rotation[0] = lower(p);
    e->displacement = medial(p) * Tangential(s.V(-2.8, 0.0, 0.0), n) + 0.9 * bunch(p) * n;
    const double x = s.s * p.x();
    const double band = Smoothstep((p.y() - 7.0) / 5.0) * (1.0 - Smoothstep((p.y() - 23.0) / 7.0));
    e->wrinkle =
        -band * (0.5 * Bump(std::abs(x - 5.0) / 2.6) + 0.25 * Bump(std::abs(x - 9.5) / 2.6)) -
        0.15 * Bump(std::abs(p.y() - root_y) / 2.5) * Bump(std::abs(p.x()) / 10.0);
  };
  return r;
}

// AU5: levator palpebrae lifts the upper lid 2 mm: 10 degrees about the eyeball centre in the
// middle, nothing at the corners.
Recipe UpperLidRaiser(const FaceGeometry&, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kUpperLidMid), s.Id(lm::kInnerEyeCorner), s.Id(lm::kOuterEyeCorner)};
  r.upper_lid_deg = -10.0;
  return r;
}

// AU6: orbicularis oculi (orbital part) lifts the cheek 4 mm towards the eye, pushes the lower
// lid up 1 mm (5 degrees), draws the skin at the outer corner medially and shows crow's feet.
Recipe CheekRaiser(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kInfraorbital), s.Id(lm::kUpperCheek), s.Id(lm::kOuterEyeCorner)};
  const Blob cheek = MakeBlob(s, 0.5 * (g.A(r.anchors[0]) + g.A(r.anchors[1])), 18, 20, 22, 10);
  const Eigen::Vector3d corner = g.A(s.Id(lm::kOuterEyeCorner));
  const Blob canthus = MakeBlob(s, corner + s.V(8.0, -1.0, -4.0), 9, 9, 9, 9);
  r.lower_lid_deg = 5.0;
  r.effect = [s, cheek, canthus, corner](const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                         VertexEffect* e) {
    e->displacement = cheek(p) * Tangential(s.V(-0.8, 4.0, 1.0), n) +
                      canthus(p) * Tangential(s.V(-1.0, 0.6, 0.0), n);
    e->wrinkle = -0.4 * CrowsFeet(corner, s, p);
  };
  return r;
}

// AU7: the lids tighten: the lower lid up 7 degrees (1.3 mm) and 0.6 mm medially, the upper lid
// down 3 degrees.
Recipe LidTightener(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kLowerLidMid), s.Id(lm::kUpperLidMid), s.Id(lm::kInnerEyeCorner),
               s.Id(lm::kOuterEyeCorner)};
  r.lower_lid_deg = 7.0;
  r.upper_lid_deg = 3.0;
  r.effect = [&g, s](const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e) {
    const double lower = g.LidShares(s, p).second * g.Eye(s).Open(p.x());
    e->displacement = lower * Tangential(s.V(-0.6, 0.2, 0.0), n);
  };
  return r;
}

// AU43: the eye closes: the upper contour rotates down about the eyeball centre through 90 % of
// the opening's angle at its x, the opening shrinks uniformly and the lid's skin follows; the
// lower lid stays. How much of the opening closes saturates smoothly (see ExpressionModel), so
// alone it closes 85 % (about 24 degrees, 4.6 mm in the middle) and with other lid motions never
// more than 88 %: no triangle of the opening degenerates or folds. A hint of crow's feet.
Recipe EyeClosure(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kUpperLidMid), s.Id(lm::kLowerLidMid), s.Id(lm::kInnerEyeCorner),
               s.Id(lm::kOuterEyeCorner)};
  r.upper_lid_deg = 0.9 * g.eye_gap_angle_deg[s.s > 0 ? 1 : 0];
  r.lid_follows_opening = true;
  const Eigen::Vector3d corner = g.A(s.Id(lm::kOuterEyeCorner));
  r.effect = [s, corner](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->wrinkle = -0.15 * CrowsFeet(corner, s, p);
  };
  return r;
}

// AU9: levator labii superioris alaeque nasi wrinkles the nose: the skin beside the nasal bridge
// moves up 3 mm, the nose wing 2 mm, the upper lip beside it 1.5 mm, the inner brow down 1.5 mm;
// oblique "bunny lines" 4.2 mm apart on the side of the bridge.
Recipe NoseWrinkler(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kNoseSide), s.Id(lm::kNoseDorsumSide), s.Id(lm::kAlarCrease),
               s.Id(lm::kInnerBrowLower)};
  const Blob bridge = MakeBlob(s, 0.5 * (g.A(r.anchors[0]) + g.A(r.anchors[1])), 9, 12, 14, 12);
  const Blob wing = MakeBlob(s, g.A(s.Id(lm::kAlarCrease)), 8, 8, 8, 8);
  const Blob lip = MakeBlob(s,
                            Eigen::Vector3d(s.s * 12.0, g.A(lm::kUpperLipTop).y() - 1.0,
                                            g.A(s.Id(lm::kUpperLipSide)).z()),
                            8, 10, 8, 12);
  const Blob brow = MakeBlob(s, g.A(s.Id(lm::kInnerBrowLower)), 8, 10, 8, 10);
  const Blob lines = MakeBlob(s, g.A(s.Id(lm::kNoseSide)) + s.V(-5.5, 8.0, 0.0), 6, 8, 7, 7);
  r.effect = [&g, s, bridge, wing, lip, brow, lines](const Eigen::Vector3d& p,
                                                     const Eigen::Vector3d& n, VertexEffect* e) {
    e->displacement = bridge(p) * Tangential(s.V(-0.6, 3.0, 0.0), n) +
                      wing(p) * s.V(0.3, 2.0, 0.5) +
                      lip(p) * g.mouth.UpperShare(p) * Eigen::Vector3d(0.0, 1.5, 0.5) +
                      brow(p) * Tangential(Eigen::Vector3d(0.0, -1.5, 0.0), n);
    const double window = lines(p);
    if (window > 0) {
      e->wrinkle = -0.3 * window * std::cos(2.0 * kPi * (p.y() + 10.0 - 0.35 * s.s * p.x()) / 4.2);
    }
  };
  return r;
}

// AU10: levator labii superioris raises the upper lip beside the mid-line 3.5 mm (and everts it
// 1.2 mm) while the lower lip stays: the mouth opens there; the nasolabial fold deepens a little.
Recipe UpperLipRaiser(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kUpperLipSide), s.Id(lm::kUpperLipOuter), s.Id(lm::kAlarCrease)};
  const Eigen::Vector3d c = 0.5 * (g.A(r.anchors[0]) + g.A(r.anchors[1])) + s.V(-2.0, 1.0, 0.0);
  const Blob lift = MakeBlob(s, c, 13, 14, 8, 18);
  const Stroke fold(g.Points(s.Ids(lm::kNasolabial)));
  r.effect = [&g, s, lift, fold](const Eigen::Vector3d& p, const Eigen::Vector3d&,
                                 VertexEffect* e) {
    e->displacement = lift(p) * g.mouth.UpperShare(p) * s.V(0.3, 3.5, 1.2);
    e->wrinkle = 0.35 * NasolabialFold(fold, s, p);
  };
  return r;
}

// AU11: zygomaticus minor deepens the nasolabial fold (a 1.2 mm furrow with the cheek bulging
// beside it) and draws the skin lateral to it up 1.8 mm.
Recipe NasolabialDeepener(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = s.Ids(lm::kNasolabial);
  const Blob cheek = MakeBlob(s, g.A(s.Id(426)) + s.V(3.0, -2.0, 0.0), 8, 14, 14, 12);
  const Stroke fold(g.Points(r.anchors));
  r.effect = [s, cheek, fold](const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e) {
    e->displacement = cheek(p) * Tangential(s.V(-0.4, 1.8, 0.3), n);
    e->wrinkle = 1.2 * NasolabialFold(fold, s, p);
  };
  return r;
}

// AU12: zygomaticus major pulls the mouth corner up, out and back (5.5, 5, -2.5 mm: 8 mm), the
// cheek bunches up and forward, the nasolabial fold deepens (0.9 mm).
Recipe LipCornerPuller(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kMouthCorner), s.Id(lm::kCheek)};
  for (int id : s.Ids(lm::kNasolabial)) r.anchors.push_back(id);
  const Blob corner = MakeBlob(s, g.A(s.Id(lm::kMouthCorner)), 24, 26, 16, 20);
  const Blob cheek = MakeBlob(s, g.A(s.Id(lm::kCheek)), 14, 16, 14, 16);
  const Stroke fold(g.Points(s.Ids(lm::kNasolabial)));
  r.effect = [s, corner, cheek, fold](const Eigen::Vector3d& p, const Eigen::Vector3d&,
                                      VertexEffect* e) {
    e->displacement = corner(p) * s.V(5.5, 5.0, -2.5) + cheek(p) * s.V(0.8, 2.0, 1.8);
    e->wrinkle = 0.9 * NasolabialFold(fold, s, p);
  };
  return r;
}

// AU14: buccinator pulls the corner back and out (1.5, 0.2, -3 mm) and a dimple (a 1.2 mm pit,
// 4.5 mm wide) forms 8 mm lateral of the corner.
Recipe Dimpler(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kMouthCorner), s.Id(432)};
  const Eigen::Vector3d corner_point = g.A(s.Id(lm::kMouthCorner));
  const Blob corner = MakeBlob(s, corner_point, 14, 16, 10, 10);
  const Blob dimple = MakeBlob(s, corner_point + s.V(8.0, -1.5, 0.0), 4.5, 4.5, 4.5, 4.5, 15.0);
  r.effect = [s, corner, dimple](const Eigen::Vector3d& p, const Eigen::Vector3d&,
                                 VertexEffect* e) {
    e->displacement = corner(p) * s.V(1.5, 0.2, -3.0);
    e->wrinkle = -1.2 * dimple(p);
  };
  return r;
}

// AU15: depressor anguli oris pulls the corner down 4.5 mm (and a little out and back); a
// marionette line forms below it.
Recipe LipCornerDepressor(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kMouthCorner)};
  for (int id : s.Ids(lm::kMarionette)) r.anchors.push_back(id);
  const Blob corner = MakeBlob(s, g.A(s.Id(lm::kMouthCorner)), 16, 18, 24, 12);
  const Stroke line(g.Points(s.Ids(lm::kMarionette)));
  r.effect = [s, corner, line](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->displacement = corner(p) * s.V(0.8, -4.5, -1.0);
    e->wrinkle = 0.5 * StrokeFurrow(line, p, 2.5);
  };
  return r;
}

// AU16: depressor labii inferioris pulls the lower lip beside the mid-line down 4 mm and everts
// it 1.5 mm; the upper lip stays.
Recipe LowerLipDepressor(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kLowerLipSide), s.Id(321), s.Id(314)};
  const Blob lip = MakeBlob(s, g.A(s.Id(lm::kLowerLipSide)), 14, 14, 16, 10);
  r.effect = [&g, s, lip](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->displacement = lip(p) * (1.0 - g.mouth.UpperShare(p)) * s.V(0.8, -4.0, 1.5);
  };
  return r;
}

// AU17: mentalis pushes the chin boss up 3 mm and forward, the lower lip up and out; the chin
// dimples (0.2 mm bumps 5.5 mm apart) and the labiomental fold deepens (0.6 mm).
Recipe ChinRaiser(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {lm::kChinBoss, lm::kPogonion, lm::kLabiomental, lm::kLowerLipBottom};
  const Blob boss = MakeBlob(s, g.A(lm::kChinBoss), 22, 22, 22, 12);
  const Eigen::Vector3d lip_point = g.A(lm::kLowerLipBottom) + Eigen::Vector3d(0, 3, 0);
  const Blob lip = MakeBlob(s, lip_point, 22, 22, 10, 8);
  const Blob dimpling = MakeBlob(s, g.A(lm::kPogonion) + Eigen::Vector3d(0, 3, 0), 14, 14, 10, 10);
  const double fold_y = g.A(lm::kLabiomental).y();
  r.effect = [&g, boss, lip, dimpling, fold_y](const Eigen::Vector3d& p, const Eigen::Vector3d&,
                                               VertexEffect* e) {
    e->displacement = boss(p) * Eigen::Vector3d(0.0, 3.0, 1.5) +
                      lip(p) * (1.0 - g.mouth.UpperShare(p)) * Eigen::Vector3d(0.0, 1.5, 2.0);
    const double k = 2.0 * kPi / 5.5;
    const double bumps = std::cos(k * p.x()) * std::cos(k * p.y()) +
                         0.6 * std::cos(1.37 * k * p.x()) * std::cos(1.37 * k * p.y() + 1.0);
    e->wrinkle = 0.13 * dimpling(p) * bumps -
                 0.6 * Bump(std::abs(p.y() - fold_y) / 2.5) * Bump(std::abs(p.x()) / 16.0);
  };
  return r;
}

// AU18: orbicularis oris (incisivus) purses the lips: 7 mm forward and drawn towards the
// mid-line (the corners 6 mm); radial perioral lines 13 degrees apart form in the skin around.
Recipe LipPucker(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipInner, lm::kLowerLipInner, kMirror[lm::kMouthCorner],
               lm::kMouthCorner,   lm::kUpperLipTop,   lm::kLowerLipBottom};
  const MouthEllipse mouth = Ellipse(g);
  r.effect = [mouth](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    const double lips = mouth.Lips(p);
    e->displacement =
        lips * Eigen::Vector3d(-0.24 * p.x(), -0.05 * (p.y() - mouth.center.y()), 7.0);
    const double rho = mouth.Rho(p);
    const double ring = Smoothstep((rho - 0.68) / 0.12) * (1.0 - Smoothstep((rho - 1.0) / 0.4));
    if (ring > 0) {
      const double angle = std::atan2(p.y() - mouth.center.y(), std::abs(p.x()) * 14.0 / 30.0);
      e->wrinkle = -0.12 * ring * std::cos(28.0 * angle);
    }
  };
  return r;
}

// AU20: risorius / platysma stretch the lips sideways: the corner moves 5 mm out, 1.2 mm down
// and 2 mm back.
Recipe LipStretcher(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kMouthCorner), s.Id(432)};
  const Blob corner = MakeBlob(s, g.A(s.Id(lm::kMouthCorner)), 24, 22, 18, 14);
  r.effect = [s, corner](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->displacement = corner(p) * s.V(5.0, -1.2, -2.0);
  };
  return r;
}

// AU22: the lips funnel: both roll out by 22 degrees about their own axes (the inner contours
// part, up and down, and move forward) and the mouth protrudes 3 mm.
Recipe LipFunneler(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipTop, lm::kUpperLipInner, lm::kLowerLipInner, lm::kLowerLipBottom};
  r.upper_lip_roll_deg = r.lower_lip_roll_deg = 22.0;
  const MouthEllipse mouth = Ellipse(g);
  r.effect = [&g, mouth](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->displacement = mouth.Lips(p) * Eigen::Vector3d(-0.1 * p.x(), 0.0, 3.0);
  };
  return r;
}

// AU23: the lips tighten: the red lips narrow (the vermilion borders move 1.3 mm towards the
// contour), roll in 6 degrees and the corners move 1.5 mm towards the mid-line.
Recipe LipTightener(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipTop,    lm::kUpperLipInner,        lm::kLowerLipInner,
               lm::kLowerLipBottom, kMirror[lm::kMouthCorner], lm::kMouthCorner};
  r.upper_lip_roll_deg = r.lower_lip_roll_deg = -6.0;
  const MouthEllipse mouth = Ellipse(g);
  r.effect = [&g, mouth](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    const double x = p.x();
    const double across = (0.4 + 0.6 * g.mouth.Open(x)) * Bump(std::abs(x) / 34.0);
    const double above = p.y() - g.mouth.Top(x), below = g.mouth.Bottom(x) - p.y();
    const double upper = Smoothstep(above / 4.0) * (1.0 - Smoothstep((above - 5.0) / 7.0));
    const double lower = Smoothstep(below / 4.0) * (1.0 - Smoothstep((below - 6.0) / 7.0));
    e->displacement = across * (upper * Eigen::Vector3d(0.0, -1.3, -0.4) +
                                lower * Eigen::Vector3d(0.0, 1.3, -0.4)) +
                      mouth.Lips(p) * Eigen::Vector3d(-0.06 * x, 0.0, 0.0);
  };
  return r;
}

// AU24: the lips press together: each lip 0.6 mm towards the other and rolled in 8 degrees (the
// gap between the inner contours closes from 4.6 to 1.4 mm), the skin around bulges 0.5 mm.
Recipe LipPressor(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipInner, lm::kLowerLipInner, lm::kUpperLipTop, lm::kLowerLipBottom};
  r.upper_lip_roll_deg = r.lower_lip_roll_deg = -8.0;
  const MouthEllipse mouth = Ellipse(g);
  r.effect = [&g, mouth](const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e) {
    const double x = p.x(), open = g.mouth.Open(x);
    const double upper = g.mouth.UpperShare(p);
    const double fu = 1.0 - Smoothstep((p.y() - g.mouth.Top(x)) / 10.0);
    const double fl = 1.0 - Smoothstep((g.mouth.Bottom(x) - p.y()) / 10.0);
    const double rho = mouth.Rho(p);
    const double ring = Smoothstep((rho - 0.7) / 0.2) * (1.0 - Smoothstep((rho - 1.0) / 0.4));
    e->displacement = open * (upper * fu * Eigen::Vector3d(0.0, -0.6, -0.3) +
                              (1.0 - upper) * fl * Eigen::Vector3d(0.0, 0.6, -0.3)) +
                      0.5 * ring * n;
  };
  return r;
}

// AU25: the lips part without the jaw: the upper inner contour 1.8 mm up, the lower 3.2 mm
// down (5 mm more opening in the middle, none at the corners); the closing sheet stretches.
Recipe LipsPart(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipInner, lm::kLowerLipInner};
  r.effect = [&g](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    const double x = p.x(), open = g.mouth.Open(x);
    if (open == 0) return;
    const double upper = g.mouth.UpperShare(p);
    const double fu = 1.0 - Smoothstep((p.y() - g.mouth.Top(x)) / 8.0);
    const double fl = 1.0 - Smoothstep((g.mouth.Bottom(x) - p.y()) / 10.0);
    e->displacement = open * (upper * fu * Eigen::Vector3d(0.0, 1.8, 0.3) +
                              (1.0 - upper) * fl * Eigen::Vector3d(0.0, -3.2, 0.4));
  };
  return r;
}

// AU26: the jaw drops: 11.5 degrees about the hinge (the chin moves 25 mm, down and back).
Recipe JawDrop(const FaceGeometry&, const Side&) {
  Recipe r;
  r.anchors = {lm::kMenton, lm::kLowerLipInner};
  r.jaw_pitch_deg = 11.5;
  return r;
}

// AU27: the mouth stretches open: 6 more degrees of jaw (with jaw drop, 17.5 degrees and 38 mm
// at the chin), the corners drawn 1.5 mm towards the mid-line and 1 mm down, the upper lip up.
Recipe MouthStretch(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kMenton, kMirror[lm::kMouthCorner], lm::kMouthCorner};
  r.jaw_pitch_deg = 6.0;
  const Blob left = MakeBlob(kLeftSide, g.A(lm::kMouthCorner), 14, 14, 12, 12);
  const Blob right = MakeBlob(kRightSide, g.A(kMirror[lm::kMouthCorner]), 14, 14, 12, 12);
  r.effect = [&g, left, right](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    const double x = p.x();
    const double fu = 1.0 - Smoothstep((p.y() - g.mouth.Top(x)) / 8.0);
    e->displacement = left(p) * Eigen::Vector3d(-1.5, -1.0, 0.0) +
                      right(p) * Eigen::Vector3d(1.5, -1.0, 0.0) +
                      g.mouth.Open(x) * g.mouth.UpperShare(p) * fu * Eigen::Vector3d(0, 1.2, 0.2);
  };
  return r;
}

// AU28: the lips are sucked in: both roll in 14 degrees and move back 1.5 mm.
Recipe LipSuck(const FaceGeometry& g, const Side&) {
  Recipe r;
  r.anchors = {lm::kUpperLipTop, lm::kUpperLipInner, lm::kLowerLipInner, lm::kLowerLipBottom};
  r.upper_lip_roll_deg = r.lower_lip_roll_deg = -14.0;
  const MouthEllipse mouth = Ellipse(g);
  r.effect = [&g, mouth](const Eigen::Vector3d& p, const Eigen::Vector3d&, VertexEffect* e) {
    e->displacement = mouth.Lips(p) * Eigen::Vector3d(0.0, 0.0, -1.5);
  };
  return r;
}

// AU29: the jaw thrusts forward 4 mm.
Recipe JawThrust(const FaceGeometry&, const Side&) {
  Recipe r;
  r.anchors = {lm::kMenton};
  r.jaw_protrusion_mm = 4.0;
  return r;
}

// AU30: the jaw moves sideways: 5.5 degrees about the vertical axis through the condyle on the
// side the chin moves to (the chin moves 8 mm).
Recipe JawSideways(const FaceGeometry&, const Side& s) {
  Recipe r;
  r.anchors = {lm::kMenton};
  r.jaw_yaw_deg = 5.5 * s.s;
  return r;
}

// AU34: the cheek puffs out 5 mm along its normal over the buccal region, from beside the mouth
// corner to the masseter.
Recipe CheekPuff(const FaceGeometry& g, const Side& s) {
  Recipe r;
  r.anchors = {s.Id(lm::kBuccal), s.Id(lm::kLowerCheek)};
  const Blob cheek = MakeBlob(s, 0.5 * (g.A(r.anchors[0]) + g.A(r.anchors[1])), 20, 30, 24, 22);
  r.effect = [cheek](const Eigen::Vector3d& p, const Eigen::Vector3d& n, VertexEffect* e) {
    e->displacement = 5.0 * cheek(p) * n;
  };
  return r;
}

// AU38 / AU39: the nose wings flare out 1.5 mm / are drawn in 1 mm.
Recipe Nostrils(const FaceGeometry& g, double outwards_mm, double up_mm) {
  Recipe r;
  r.anchors = {kMirror[lm::kAlarCrease], lm::kAlarCrease};
  const Blob left = MakeBlob(kLeftSide, g.A(lm::kAlarCrease), 7, 8, 7, 7);
  const Blob right = MakeBlob(kRightSide, g.A(kMirror[lm::kAlarCrease]), 7, 8, 7, 7);
  r.effect = [left, right, outwards_mm, up_mm](const Eigen::Vector3d& p, const Eigen::Vector3d&,
                                               VertexEffect* e) {
    e->displacement = left(p) * Eigen::Vector3d(outwards_mm, up_mm, 0.0) +
                      right(p) * Eigen::Vector3d(-outwards_mm, up_mm, 0.0);
  };
  return r;
}
Recipe NostrilDilator(const FaceGeometry& g, const Side&) { return Nostrils(g, 1.5, 0.3); }
Recipe NostrilCompressor(const FaceGeometry& g, const Side&) { return Nostrils(g, -1.0, 0.0); }

// The catalogue, in the order of ExpressionNames(): upper face first, then mouth, then jaw.
struct Unit {
  const char* name;
  const char* facs;
  bool sided;
  const char* region;
  const char* description;
  Recipe (*recipe)(const FaceGeometry&, const Side&);
};
const std::vector<Unit>& Units() {
  static const std::vector<Unit> units = {
      {"inner_brow_raiser", "AU1", true, "brow", "inner brow up 7-8 mm, forehead lines",
       InnerBrowRaiser},
      {"outer_brow_raiser", "AU2", true, "brow", "outer brow up 7 mm, forehead lines",
       OuterBrowRaiser},
      {"brow_lowerer", "AU4", true, "brow", "brow down 5 mm and in, glabella lines", BrowLowerer},
      {"upper_lid_raiser", "AU5", true, "eye", "upper lid up 2 mm", UpperLidRaiser},
      {"cheek_raiser", "AU6", true, "eye", "cheek up 4 mm, lower lid up, crow's feet", CheekRaiser},
      {"lid_tightener", "AU7", true, "eye", "lower lid up 1.3 mm, upper lid down", LidTightener},
      {"eye_closure", "AU43", true, "eye", "upper lid closes 85 % of the opening", EyeClosure},
      {"nose_wrinkler", "AU9", true, "nose", "nose side up 3 mm, bunny lines", NoseWrinkler},
      {"nostril_dilator", "AU38", false, "nose", "nose wings out 1.5 mm", NostrilDilator},
      {"nostril_compressor", "AU39", false, "nose", "nose wings in 1 mm", NostrilCompressor},
      {"nasolabial_deepener", "AU11", true, "cheek", "nasolabial fold 1.2 mm deeper",
       NasolabialDeepener},
      {"cheek_puff", "AU34", true, "cheek", "cheek out 5 mm", CheekPuff},
      {"upper_lip_raiser", "AU10", true, "mouth", "upper lip up 3.5 mm beside the mid-line",
       UpperLipRaiser},
      {"lip_corner_puller", "AU12", true, "mouth", "corner up, out, back 8 mm; fold deepens",
       LipCornerPuller},
      {"dimpler", "AU14", true, "mouth", "corner back 3 mm, dimple", Dimpler},
      {"lip_corner_depressor", "AU15", true, "mouth", "corner down 4.5 mm, marionette line",
       LipCornerDepressor},
      {"lower_lip_depressor", "AU16", true, "mouth", "lower lip down 4 mm beside the mid-line",
       LowerLipDepressor},
      {"lip_stretcher", "AU20", true, "mouth", "corner out 5 mm", LipStretcher},
      {"chin_raiser", "AU17", false, "mouth", "chin boss up 3 mm, chin dimpling", ChinRaiser},
      {"lip_pucker", "AU18", false, "mouth", "lips 7 mm forward and together, perioral lines",
       LipPucker},
      {"lip_funneler", "AU22", false, "mouth", "lips roll out 22 degrees", LipFunneler},
      {"lip_tightener", "AU23", false, "mouth", "red lips narrow, corners in", LipTightener},
      {"lip_pressor", "AU24", false, "mouth", "lips pressed together, rolled in", LipPressor},
      {"lips_part", "AU25", false, "mouth", "lips 5 mm apart", LipsPart},
      {"lip_suck", "AU28", false, "mouth", "lips roll in 14 degrees", LipSuck},
      {"jaw_drop", "AU26", false, "jaw", "jaw opens 11.5 degrees, chin 25 mm", JawDrop},
      {"mouth_stretch", "AU27", false, "jaw", "jaw opens 6 degrees more, corners in", MouthStretch},
      {"jaw_thrust", "AU29", false, "jaw", "jaw 4 mm forward", JawThrust},
      {"jaw_sideways", "AU30", true, "jaw", "chin 8 mm to the side", JawSideways},
  };
  return units;
}

// The jaw weight at a smooth rest position (see ExpressionModel): from the mouth band, 1 on the
// lower lip and chin, 0.05 on the upper lip in the middle, 0.5 at the corners; above the band it
// falls to 0 over 12 mm, below it rises to 1 over 10 mm (both wider beyond the corners, where the
// band rises towards the hinge: at the side of the face the weight is 0 above eye level).
double JawWeight(const ContourBand& mouth, const Eigen::Vector3d& p) {
  const double x = p.x(), y = p.y();
  const double beyond = mouth.BeyondCorner(x);
  // 0 in the middle of the mouth, 1 at the corners, back towards 0 far beyond them (where the
  // band is wide, the weight then ramps across it instead of sitting on a plateau of 0.5).
  const double corner = (1.0 - mouth.Open(x)) * std::exp(-beyond / 20.0);
  const double upper_edge = 0.05 + 0.45 * corner;
  const double lower_edge = 1.0 - 0.5 * corner;
  const double above = upper_edge * (1.0 - Smoothstep((y - mouth.Top(x)) / (12.0 + 0.3 * beyond)));
  const double below =
      1.0 - (1.0 - lower_edge) * (1.0 - Smoothstep((mouth.Bottom(x) - y) / (10.0 + 0.3 * beyond)));
  // Across the band: linear between the lip contours (the closing sheet stretches uniformly),
  // smoothstep beyond the corners (no crease along the band's edges on the cheeks).
  const double linear = mouth.UpperShare(p), open = mouth.Open(x);
  const double share = open * linear + (1.0 - open) * Smoothstep(linear);
  return share * above + (1.0 - share) * below;
}

// Rotates q (relative to a point on the axis) about the unit axis k by `angle` radians.
Eigen::Vector3d Rotate(const Eigen::Vector3d& q, const Eigen::Vector3d& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return q * c + k.cross(q) * s + k * (k.dot(q) * (1.0 - c));
}

}  // namespace

std::string ToString(FaceSide side) {
  switch (side) {
    case FaceSide::kLeft:
      return "left";
    case FaceSide::kRight:
      return "right";
    case FaceSide::kCentre:
      break;
  }
  return "centre";
}

void ExpressionOptions::Check() const {
  auto require = [](bool ok, const std::string& field, double value, const std::string& rule) {
    if (!ok) {
      throw InvalidInput("ExpressionOptions." + field + " = " + std::to_string(value) + ": " +
                         rule);
    }
  };
  require(std::isfinite(motion_scale) && motion_scale >= 0 && motion_scale <= 3, "motion_scale",
          motion_scale, "must be in [0, 3]");
  require(std::isfinite(wrinkle_scale) && wrinkle_scale >= 0 && wrinkle_scale <= 10,
          "wrinkle_scale", wrinkle_scale, "must be in [0, 10]");
  require(std::isfinite(hinge_y_mm) && std::abs(hinge_y_mm) < 500, "hinge_y_mm", hinge_y_mm,
          "must be finite, within 500 mm of the eyes");
  require(std::isfinite(hinge_z_mm) && hinge_z_mm < -10 && hinge_z_mm > -500, "hinge_z_mm",
          hinge_z_mm, "must be behind the face, in (-500, -10)");
  require(std::isfinite(condyle_half_width_mm) && condyle_half_width_mm > 0 &&
              condyle_half_width_mm < 500,
          "condyle_half_width_mm", condyle_half_width_mm, "must be in (0, 500)");
}

const std::vector<std::string>& ExpressionNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> list;
    for (const Unit& unit : Units()) {
      if (unit.sided) {
        list.push_back(std::string(unit.name) + "_left");
        list.push_back(std::string(unit.name) + "_right");
      } else {
        list.push_back(unit.name);
      }
    }
    return list;
  }();
  return names;
}

int ExpressionIndex(const std::string& name) {
  static const std::map<std::string, int> index = [] {
    std::map<std::string, int> map;
    const auto& names = ExpressionNames();
    for (size_t i = 0; i < names.size(); ++i) map[names[i]] = static_cast<int>(i);
    return map;
  }();
  const auto it = index.find(name);
  if (it == index.end()) {
    throw InvalidInput("unknown expression field '" + name + "' (facecap knows: " + [] {
      std::string all;
      for (const auto& n : ExpressionNames()) all += (all.empty() ? "" : ", ") + n;
      return all;
    }() + ")");
  }
  return it->second;
}

int CanonicalMirror(int canonical_id) {
  if (canonical_id < 0 || canonical_id >= kCanonicalVertexCount) {
    throw InvalidInput("canonical vertex id " + std::to_string(canonical_id) +
                       " is outside [0, 468)");
  }
  return kMirror[canonical_id];
}

ExpressionModel::ExpressionModel(const RefinedFace& face, const ExpressionOptions& options)
    : ExpressionModel(face.mesh, face.canonical_to_refined, face.relief_mm, options) {}

ExpressionModel::ExpressionModel(const Mesh& rest_mm, const std::vector<int>& canonical_to_vertex,
                                 const Eigen::VectorXd& relief_mm, const ExpressionOptions& options)
    : options_(options), rest_mesh_(rest_mm), canonical_to_vertex_(canonical_to_vertex) {
  options_.Check();
  const int num_vertices = static_cast<int>(rest_mesh_.n_vertices());
  if (static_cast<int>(canonical_to_vertex_.size()) != kCanonicalVertexCount) {
    throw InvalidInput("the canonical landmark map has " +
                       std::to_string(canonical_to_vertex_.size()) + " entries, expected " +
                       std::to_string(kCanonicalVertexCount));
  }
  for (int i = 0; i < kCanonicalVertexCount; ++i) {
    if (canonical_to_vertex_[i] < 0 || canonical_to_vertex_[i] >= num_vertices) {
      throw InvalidInput("canonical vertex " + std::to_string(i) + " maps to vertex " +
                         std::to_string(canonical_to_vertex_[i]) + ", outside the mesh of " +
                         std::to_string(num_vertices) + " vertices");
    }
  }
  if (relief_mm.size() != 0 && relief_mm.size() != num_vertices) {
    throw InvalidInput("relief has " + std::to_string(relief_mm.size()) +
                       " entries, the mesh has " + std::to_string(num_vertices) + " vertices");
  }
  Build(relief_mm);
}

int ExpressionModel::CanonicalVertex(int canonical_id) const {
  CanonicalMirror(canonical_id);  // throws InvalidInput outside [0, 468)
  return canonical_to_vertex_[canonical_id];
}

const ExpressionField& ExpressionModel::field(const std::string& name) const {
  return fields_[ExpressionIndex(name)];
}

void ExpressionModel::Build(const Eigen::VectorXd& relief_mm) {
  const Triangles triangles = MeshTriangles(rest_mesh_);
  rest_positions_ = MeshPositions(rest_mesh_);
  const int num_vertices = static_cast<int>(rest_positions_.rows());

  // The smooth surface: remove the relief along the normal; the normals of the relief surface
  // wobble (its waves are short), so iterate with the normals of the smoothed surface.
  PositionsD smooth = rest_positions_;
  PositionsD normals = VertexNormals(triangles, smooth);
  if (relief_mm.size() != 0 && relief_mm.cwiseAbs().maxCoeff() > 0) {
    for (int iteration = 0; iteration < 3; ++iteration) {
      smooth = rest_positions_ - (normals.array().colwise() * relief_mm.array()).matrix();
      normals = VertexNormals(triangles, smooth);
    }
  }
  for (int v = 0; v < num_vertices; ++v) {
    if (normals.row(v).squaredNorm() == 0) normals.row(v) = Eigen::RowVector3d(0, 0, 1);
  }
  rest_normals_ = normals;

  FaceGeometry g;
  g.positions = &smooth;
  g.canonical = &canonical_to_vertex_;
  ContourBand::Shape mouth_shape;
  mouth_shape.corner_half_width_mm = 1.5;
  mouth_shape.lateral_growth = 0.3;
  mouth_shape.lateral_rise = 0.6;  // the line from the corners back towards the hinge
  g.mouth =
      ContourBand(g.Points(lm::kUpperLipContour), g.Points(lm::kLowerLipContour), mouth_shape);
  ContourBand::Shape narrow_shape;  // lids and brows: thin bands, nothing rises beyond them
  narrow_shape.corner_half_width_mm = 0.3;
  narrow_shape.lateral_growth = 0.2;
  for (const Side& side : {kRightSide, kLeftSide}) {
    const int k = side.s > 0 ? 1 : 0;
    g.brows[k] = ContourBand(g.Points(side.Ids(lm::kUpperBrowLine)),
                             g.Points(side.Ids(lm::kLowerBrowLine)), narrow_shape);
    g.eyes[k] = ContourBand(g.Points(side.Ids(lm::kUpperLid)), g.Points(side.Ids(lm::kLowerLid)),
                            narrow_shape);
    // The eyeball centre: 11 mm behind the middle of the lid opening (an eyeball of 12 mm
    // radius whose cornea bulges 1 mm in front of the lid plane).
    const Eigen::Vector3d upper = g.A(side.Id(lm::kUpperLidMid));
    const Eigen::Vector3d lower = g.A(side.Id(lm::kLowerLidMid));
    g.eye_centers[k] = 0.5 * (upper + lower) - Eigen::Vector3d(0.0, 0.0, 11.0);
    double widest = 0.0;
    for (int i = 1; i < 200; ++i) {
      const double x = g.eyes[k].x0() + (g.eyes[k].x1() - g.eyes[k].x0()) * i / 200.0;
      widest = std::max(widest, g.EyeGapAngleDeg(side, x));
    }
    if (!(widest > 0.5)) {
      throw InvalidInput("the " + std::string(side.s > 0 ? "left" : "right") +
                         " eye of the rest face is closed (its lid contours open by " +
                         std::to_string(widest) +
                         " degrees): the canonical landmarks do not "
                         "lie on an open canonical face");
    }
    g.eye_gap_angle_deg[k] = widest;
  }

  const double motion = options_.motion_scale, wrinkles = options_.wrinkle_scale;
  fields_.clear();
  for (const Unit& unit : Units()) {
    std::vector<std::pair<Side, FaceSide>> sides;
    if (unit.sided) {
      sides = {{kLeftSide, FaceSide::kLeft}, {kRightSide, FaceSide::kRight}};
    } else {
      sides = {{kLeftSide, FaceSide::kCentre}};
    }
    for (const auto& [side, face_side] : sides) {
      Recipe recipe = unit.recipe(g, side);
      ExpressionField field;
      field.name = unit.sided ? std::string(unit.name) + "_" + ToString(face_side) : unit.name;
      field.facs = unit.facs;
      field.side = face_side;
      field.region = unit.region;
      field.description = unit.description;
      field.anchors = recipe.anchors;
      field.jaw_pitch_deg = motion * recipe.jaw_pitch_deg;
      field.jaw_yaw_deg = motion * recipe.jaw_yaw_deg;
      field.jaw_protrusion_mm = motion * recipe.jaw_protrusion_mm;
      field.upper_lid_deg = motion * recipe.upper_lid_deg;
      field.lower_lid_deg = motion * recipe.lower_lid_deg;
      field.lid_follows_opening = recipe.lid_follows_opening;
      field.upper_lip_roll_deg = motion * recipe.upper_lip_roll_deg;
      field.lower_lip_roll_deg = motion * recipe.lower_lip_roll_deg;
      field.rotations = recipe.rotations;
      for (FieldRotation& rotation : field.rotations) rotation.angle_deg *= motion;
      if (recipe.effect) {
        std::vector<VertexEffect> effects(num_vertices);
        tbb::parallel_for(tbb::blocked_range<int>(0, num_vertices, 2048),
                          [&](const tbb::blocked_range<int>& range) {
                            for (int v = range.begin(); v < range.end(); ++v) {
                              recipe.effect(smooth.row(v).transpose(), normals.row(v).transpose(),
                                            &effects[v]);
                            }
                          });
        constexpr double kNegligible = 1e-7;
        bool any_wrinkle = false;
        for (int v = 0; v < num_vertices; ++v) {
          const VertexEffect& e = effects[v];
          bool moves = e.displacement.cwiseAbs().maxCoeff() > kNegligible ||
                       std::abs(e.wrinkle) > kNegligible;
          for (size_t k = 0; k < field.rotations.size(); ++k) {
            moves = moves || std::abs(e.rotation[k]) > kNegligible;
          }
          if (moves) field.vertices.push_back(v);
          any_wrinkle = any_wrinkle || std::abs(e.wrinkle) > kNegligible;
        }
        const int n = static_cast<int>(field.vertices.size());
        field.displacement_mm.resize(n, 3);
        if (any_wrinkle && wrinkles > 0) field.wrinkle_mm.resize(n);
        for (FieldRotation& rotation : field.rotations) rotation.weight.resize(n);
        for (int i = 0; i < n; ++i) {
          const VertexEffect& e = effects[field.vertices[i]];
          field.displacement_mm.row(i) = (motion * e.displacement).cast<float>().transpose();
          if (field.wrinkle_mm.size() != 0) {
            field.wrinkle_mm[i] = static_cast<float>(wrinkles * e.wrinkle);
          }
          for (size_t k = 0; k < field.rotations.size(); ++k) {
            field.rotations[k].weight[i] = static_cast<float>(e.rotation[k]);
          }
        }
      }
      fields_.push_back(std::move(field));
    }
  }

  for (const Side& side : {kRightSide, kLeftSide}) {
    const int k = side.s > 0 ? 1 : 0;
    Eyelids& lids = eyelids_[k];
    lids.center_mm = g.eye_centers[k];
    std::vector<float> upper, lower, opening, lens, share;
    for (int v = 0; v < num_vertices; ++v) {
      const Eigen::Vector3d p = smooth.row(v).transpose();
      const double x = p.x();
      const double open = g.eyes[k].Open(x);
      if (open <= 0.0) continue;
      const auto [up, low] = g.LidShares(side, p);
      if (up <= 0.0 && low <= 0.0) continue;
      lids.vertices.push_back(v);
      upper.push_back(static_cast<float>(up));
      lower.push_back(static_cast<float>(low));
      const double opening_deg = g.EyeGapAngleDeg(side, x);
      opening.push_back(static_cast<float>(opening_deg));
      lens.push_back(static_cast<float>(open));
      share.push_back(static_cast<float>(opening_deg / g.eye_gap_angle_deg[k]));
    }
    auto to_vector = [](const std::vector<float>& values) {
      return Eigen::VectorXf(Eigen::Map<const Eigen::VectorXf>(
          values.data(), static_cast<Eigen::Index>(values.size())));
    };
    lids.upper_share = to_vector(upper);
    lids.lower_share = to_vector(lower);
    lids.opening_deg = to_vector(opening);
    lids.lens = to_vector(lens);
    lids.opening_share = to_vector(share);
  }

  lip_rolls_ = LipRolls();
  lip_rolls_.upper_axis_point_mm = UpperLipRollAxisPoint(g);
  lip_rolls_.lower_axis_point_mm = LowerLipRollAxisPoint(g);
  {
    std::vector<float> upper, lower;
    for (int v = 0; v < num_vertices; ++v) {
      const Eigen::Vector3d p = smooth.row(v).transpose();
      const double up = UpperLipRollWeight(g, p), low = LowerLipRollWeight(g, p);
      if (up <= 1e-7 && low <= 1e-7) continue;
      lip_rolls_.vertices.push_back(v);
      upper.push_back(static_cast<float>(up));
      lower.push_back(static_cast<float>(low));
    }
    lip_rolls_.upper = Eigen::Map<const Eigen::VectorXf>(upper.data(), upper.size());
    lip_rolls_.lower = Eigen::Map<const Eigen::VectorXf>(lower.data(), lower.size());
  }

  jaw_vertices_.clear();
  std::vector<float> jaw;
  for (int v = 0; v < num_vertices; ++v) {
    const double s = JawWeight(g.mouth, smooth.row(v).transpose());
    if (s > 1e-7) {
      jaw_vertices_.push_back(v);
      jaw.push_back(static_cast<float>(s));
    }
  }
  jaw_weight_ =
      Eigen::Map<const Eigen::VectorXf>(jaw.data(), static_cast<Eigen::Index>(jaw.size()));

  // Each field's region, measured by posing it alone.
  PositionsF posed;
  PositionsD displacement;
  std::vector<double> weights(fields_.size(), 0.0);
  for (size_t f = 0; f < fields_.size(); ++f) {
    weights.assign(fields_.size(), 0.0);
    weights[f] = 1.0;
    Pose(weights, &posed, &displacement);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0;
    double largest = 0.0;
    for (int v = 0; v < num_vertices; ++v) {
      const double d = displacement.row(v).norm();
      largest = std::max(largest, d);
      if (d > 0.01) {
        sum += rest_positions_.row(v).transpose();
        ++count;
      }
    }
    ExpressionField& field = fields_[f];
    field.max_displacement_mm = largest;
    field.region_center_mm = count > 0 ? Eigen::Vector3d(sum / count) : Eigen::Vector3d::Zero();
    double radius = 0.0;
    for (int v = 0; v < num_vertices; ++v) {
      if (displacement.row(v).norm() > 0.01) {
        radius =
            std::max(radius, (rest_positions_.row(v).transpose() - field.region_center_mm).norm());
      }
    }
    field.region_radius_mm = radius;
  }
}

void ExpressionModel::CheckWeights(const std::vector<double>& weights,
                                   const std::string& what) const {
  if (weights.size() != fields_.size()) {
    throw InvalidInput(what + " has " + std::to_string(weights.size()) +
                       " entries, the model has " + std::to_string(fields_.size()) + " fields");
  }
  for (size_t f = 0; f < weights.size(); ++f) {
    if (!std::isfinite(weights[f]) || weights[f] < 0.0 || weights[f] > 1.0) {
      throw InvalidInput(what + ": the weight of " + fields_[f].name + " is " +
                         std::to_string(weights[f]) + ", must be in [0, 1]");
    }
  }
}

JawPose ExpressionModel::JawPoseOf(const std::vector<double>& weights) const {
  CheckWeights(weights);
  JawPose pose;
  for (size_t f = 0; f < fields_.size(); ++f) {
    pose.pitch_deg += weights[f] * fields_[f].jaw_pitch_deg;
    pose.yaw_deg += weights[f] * fields_[f].jaw_yaw_deg;
    pose.protrusion_mm += weights[f] * fields_[f].jaw_protrusion_mm;
  }
  return pose;
}

PositionsF ExpressionModel::Pose(const std::vector<double>& weights) const {
  PositionsF out;
  PositionsD displacement;
  Pose(weights, &out, &displacement);
  return out;
}

PositionsF ExpressionModel::PoseField(const std::string& name, double weight) const {
  std::vector<double> weights(fields_.size(), 0.0);
  weights[ExpressionIndex(name)] = weight;
  return Pose(weights);
}

void ExpressionModel::Pose(const std::vector<double>& weights, PositionsF* out,
                           PositionsD* displacement) const {
  const JawPose jaw = JawPoseOf(weights);  // checks the weights
  const int num_vertices = static_cast<int>(rest_positions_.rows());
  displacement->setZero(num_vertices, 3);
  double* d = displacement->data();
  const double* rest = rest_positions_.data();
  const double* normal = rest_normals_.data();

  // 1. Every field's displacement, wrinkles and rotations (of the rest positions), summed.
  for (size_t f = 0; f < fields_.size(); ++f) {
    const double w = weights[f];
    if (w == 0.0) continue;
    const ExpressionField& field = fields_[f];
    const int n = static_cast<int>(field.vertices.size());
    const float* linear = field.displacement_mm.data();
    for (int i = 0; i < n; ++i) {
      double* dv = d + 3 * static_cast<size_t>(field.vertices[i]);
      dv[0] += w * linear[3 * i];
      dv[1] += w * linear[3 * i + 1];
      dv[2] += w * linear[3 * i + 2];
    }
    if (field.wrinkle_mm.size() != 0) {
      const double w2 = w * w;
      for (int i = 0; i < n; ++i) {
        const size_t v = field.vertices[i];
        const double h = w2 * field.wrinkle_mm[i];
        for (int c = 0; c < 3; ++c) d[3 * v + c] += h * normal[3 * v + c];
      }
    }
    for (const FieldRotation& rotation : field.rotations) {
      const double angle = w * Radians(rotation.angle_deg);
      for (int i = 0; i < n; ++i) {
        const double a = angle * rotation.weight[i];
        if (a == 0.0) continue;
        const size_t v = field.vertices[i];
        const Eigen::Vector3d q =
            Eigen::Vector3d(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]) - rotation.axis_point_mm;
        const Eigen::Vector3d moved = Rotate(q, rotation.axis, a) - q;
        for (int c = 0; c < 3; ++c) d[3 * v + c] += moved[c];
      }
    }
  }

  // 1b. The eyelids: closing angles per eye summed over the fields, saturated, then one rotation
  //     per vertex about the eyeball centre.
  for (int k = 0; k < 2; ++k) {
    const Eyelids& lids = eyelids_[k];
    const FaceSide side = k == 1 ? FaceSide::kLeft : FaceSide::kRight;
    const int n = static_cast<int>(lids.vertices.size());
    std::vector<std::pair<const ExpressionField*, double>> active;
    for (size_t f = 0; f < fields_.size(); ++f) {
      const ExpressionField& field = fields_[f];
      if (weights[f] != 0.0 && field.side == side &&
          (field.upper_lid_deg != 0.0 || field.lower_lid_deg != 0.0)) {
        active.push_back({&field, weights[f]});
      }
    }
    if (active.empty()) continue;
    for (int i = 0; i < n; ++i) {
      double upper = 0.0, lower = 0.0;  // closing angles of the contours at this x, degrees
      for (const auto& [field, w] : active) {
        const double profile = field->lid_follows_opening ? lids.opening_share[i] : lids.lens[i];
        upper += w * field->upper_lid_deg * profile;
        lower += w * field->lower_lid_deg * profile;
      }
      const double opening = lids.opening_deg[i];
      const double closing = opening > 0.0 ? (upper + lower) / opening : 0.0;
      constexpr double kKnee = 0.72, kRange = 0.16;  // saturates towards 88 % closed
      if (closing > kKnee) {
        const double scale = (kKnee + kRange * std::tanh((closing - kKnee) / kRange)) / closing;
        upper *= scale;
        lower *= scale;
      }
      const double angle = Radians(upper * lids.upper_share[i] - lower * lids.lower_share[i]);
      if (angle == 0.0) continue;
      const size_t v = lids.vertices[i];
      const Eigen::Vector3d q =
          Eigen::Vector3d(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]) - lids.center_mm;
      const Eigen::Vector3d moved = Rotate(q, Eigen::Vector3d::UnitX(), angle) - q;
      for (int c = 0; c < 3; ++c) d[3 * v + c] += moved[c];
    }
  }

  // 1c. The lip rolls: angles summed over the fields; rolling in saturates (6 degrees, then
  //     smoothly towards 12), so that lips pressed and sucked in at once never cross.
  double upper_roll = 0.0, lower_roll = 0.0;
  for (size_t f = 0; f < fields_.size(); ++f) {
    upper_roll += weights[f] * fields_[f].upper_lip_roll_deg;
    lower_roll += weights[f] * fields_[f].lower_lip_roll_deg;
  }
  if (upper_roll != 0.0 || lower_roll != 0.0) {
    auto saturate = [](double roll) {
      constexpr double kKnee = 6.0;
      return roll >= -kKnee ? roll : -kKnee - kKnee * std::tanh((-roll - kKnee) / kKnee);
    };
    // The upper lip's axis points along -x so that a positive roll moves its edge out (forward).
    const double up = -Radians(saturate(upper_roll)), low = Radians(saturate(lower_roll));
    for (size_t i = 0; i < lip_rolls_.vertices.size(); ++i) {
      const size_t v = lip_rolls_.vertices[i];
      const Eigen::Vector3d p(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
      Eigen::Vector3d moved = Eigen::Vector3d::Zero();
      if (up != 0.0 && lip_rolls_.upper[i] != 0.0) {
        const Eigen::Vector3d q = p - lip_rolls_.upper_axis_point_mm;
        moved += Rotate(q, Eigen::Vector3d::UnitX(), up * lip_rolls_.upper[i]) - q;
      }
      if (low != 0.0 && lip_rolls_.lower[i] != 0.0) {
        const Eigen::Vector3d q = p - lip_rolls_.lower_axis_point_mm;
        moved += Rotate(q, Eigen::Vector3d::UnitX(), low * lip_rolls_.lower[i]) - q;
      }
      for (int c = 0; c < 3; ++c) d[3 * v + c] += moved[c];
    }
  }

  // 2. The jaw, carrying what step 1 did to the region it moves.
  if (jaw.pitch_deg != 0.0 || jaw.yaw_deg != 0.0 || jaw.protrusion_mm != 0.0) {
    const Eigen::Vector3d hinge(0.0, options_.hinge_y_mm, options_.hinge_z_mm);
    const Eigen::Vector3d pivot(
        jaw.yaw_deg >= 0 ? options_.condyle_half_width_mm : -options_.condyle_half_width_mm,
        options_.hinge_y_mm, options_.hinge_z_mm);
    const double glide = jaw.pitch_deg / 20.0;
    const Eigen::Vector3d translation =
        Eigen::Vector3d(0.0, 0.0, jaw.protrusion_mm) + glide * glide * Eigen::Vector3d(0, -1, 2.5);
    const double pitch = Radians(jaw.pitch_deg), yaw = Radians(jaw.yaw_deg);
    for (size_t j = 0; j < jaw_vertices_.size(); ++j) {
      const size_t v = jaw_vertices_[j];
      const double s = jaw_weight_[j];
      Eigen::Vector3d p(rest[3 * v] + d[3 * v], rest[3 * v + 1] + d[3 * v + 1],
                        rest[3 * v + 2] + d[3 * v + 2]);
      if (pitch != 0.0) p = hinge + Rotate(p - hinge, Eigen::Vector3d::UnitX(), s * pitch);
      if (yaw != 0.0) p = pivot + Rotate(p - pivot, Eigen::Vector3d::UnitY(), s * yaw);
      p += s * translation;
      for (int c = 0; c < 3; ++c) d[3 * v + c] = p[c] - rest[3 * v + c];
    }
  }

  out->resize(num_vertices, 3);
  *out = (rest_positions_ + *displacement).cast<float>();
}

// ---------------------------------------------------------------------------------------------
// Timelines.

void CheckTimeline(const Timeline& timeline) {
  const size_t num_fields = ExpressionNames().size();
  if (!std::isfinite(timeline.frames_per_second) || timeline.frames_per_second <= 0) {
    throw InvalidInput("timeline '" + timeline.performance + "': frames_per_second is " +
                       std::to_string(timeline.frames_per_second) + ", must be positive");
  }
  for (size_t f = 0; f < timeline.weights.size(); ++f) {
    const auto& row = timeline.weights[f];
    if (row.size() != num_fields) {
      throw InvalidInput("timeline '" + timeline.performance + "': frame " + std::to_string(f) +
                         " has " + std::to_string(row.size()) +
                         " weights, expected one per field (" + std::to_string(num_fields) + ")");
    }
    for (size_t i = 0; i < row.size(); ++i) {
      if (!std::isfinite(row[i]) || row[i] < 0.0 || row[i] > 1.0) {
        throw InvalidInput("timeline '" + timeline.performance + "': frame " + std::to_string(f) +
                           ", field " + ExpressionNames()[i] + " has weight " +
                           std::to_string(row[i]) + ", must be in [0, 1]");
      }
    }
  }
}

namespace {

using SparsePose = std::vector<std::pair<std::string, double>>;

// Both sides of a sided unit at one weight.
void AddBoth(SparsePose* pose, const std::string& unit, double weight) {
  pose->push_back({unit + "_left", weight});
  pose->push_back({unit + "_right", weight});
}

std::vector<double> Dense(const SparsePose& pose) {
  std::vector<double> weights(ExpressionNames().size(), 0.0);
  for (const auto& [name, weight] : pose) {
    double& w = weights[ExpressionIndex(name)];
    w = std::clamp(w + weight, 0.0, 1.0);
  }
  return weights;
}

}  // namespace

const std::vector<TimelinePose>& RangeOfMotionPoses() {
  static const std::vector<TimelinePose> poses = [] {
    std::vector<TimelinePose> list;
    for (const std::string& name : ExpressionNames()) list.push_back({name, {{name, 1.0}}});
    auto add = [&list](const std::string& name,
                       const std::vector<std::pair<std::string, double>>& both,
                       const SparsePose& single) {
      TimelinePose pose{name, single};
      for (const auto& [unit, weight] : both) AddBoth(&pose.weights, unit, weight);
      list.push_back(pose);
    };
    add("smile + jaw", {{"lip_corner_puller", 1.0}, {"cheek_raiser", 0.6}},
        {{"jaw_drop", 0.5}, {"lips_part", 0.6}});
    add("brows up + eyes closed",
        {{"inner_brow_raiser", 1.0}, {"outer_brow_raiser", 1.0}, {"eye_closure", 1.0}}, {});
    add("pucker + cheek puff", {{"cheek_puff", 1.0}}, {{"lip_pucker", 1.0}});
    add("surprise",
        {{"inner_brow_raiser", 1.0}, {"outer_brow_raiser", 1.0}, {"upper_lid_raiser", 1.0}},
        {{"jaw_drop", 0.7}, {"lips_part", 0.8}});
    add("anger", {{"brow_lowerer", 1.0}, {"upper_lid_raiser", 0.6}, {"lid_tightener", 0.8}},
        {{"lip_tightener", 0.7}, {"lip_pressor", 0.6}});
    add("disgust",
        {{"nose_wrinkler", 1.0}, {"upper_lip_raiser", 0.8}, {"lip_corner_depressor", 0.4}},
        {{"chin_raiser", 0.5}});
    add("sadness",
        {{"inner_brow_raiser", 1.0}, {"brow_lowerer", 0.5}, {"lip_corner_depressor", 0.8}},
        {{"chin_raiser", 0.6}});
    add("fear",
        {{"inner_brow_raiser", 0.8},
         {"outer_brow_raiser", 0.8},
         {"brow_lowerer", 0.5},
         {"upper_lid_raiser", 1.0},
         {"lip_stretcher", 0.8}},
        {{"jaw_drop", 0.4}, {"lips_part", 0.7}});
    add("smirk (left)", {},
        {{"lip_corner_puller_left", 0.8}, {"dimpler_left", 0.7}, {"cheek_raiser_left", 0.4}});
    add("shout",
        {{"brow_lowerer", 0.8},
         {"lid_tightener", 0.7},
         {"upper_lip_raiser", 0.6},
         {"lip_stretcher", 0.6}},
        {{"jaw_drop", 1.0}, {"mouth_stretch", 0.8}, {"lips_part", 1.0}});
    add("jaw sideways + pucker", {}, {{"jaw_sideways_left", 1.0}, {"lip_pucker", 0.6}});
    add("wink (right) + smile", {{"lip_corner_puller", 0.7}},
        {{"eye_closure_right", 1.0}, {"cheek_raiser_right", 0.8}});
    return list;
  }();
  return poses;
}

const std::vector<std::string>& CompactRangeOfMotionPoses() {
  static const std::vector<std::string> poses = [] {
    std::vector<std::string> list;
    const size_t fields = ExpressionNames().size();
    const auto& all = RangeOfMotionPoses();
    for (size_t i = fields; i < all.size(); ++i) list.push_back(all[i].name);
    for (const char* field : {"lip_funneler", "lip_suck", "jaw_thrust", "jaw_sideways_right"}) {
      list.push_back(field);
    }
    return list;
  }();
  return poses;
}

Timeline RangeOfMotionTimeline(int frames, const std::vector<std::string>& names) {
  std::vector<TimelinePose> poses;
  if (names.empty()) {
    poses = RangeOfMotionPoses();
  } else {
    for (const std::string& name : names) {
      const auto& all = RangeOfMotionPoses();
      const auto it = std::find_if(all.begin(), all.end(),
                                   [&](const TimelinePose& p) { return p.name == name; });
      if (it == all.end()) {
        std::string known;
        for (const TimelinePose& p : all) known += (known.empty() ? "" : ", ") + p.name;
        throw InvalidInput("range of motion: there is no pose '" + name + "' (poses: " + known +
                           ")");
      }
      poses.push_back(*it);
    }
  }
  const int num_poses = static_cast<int>(poses.size());
  if (frames < num_poses) {
    throw InvalidInput("a range-of-motion timeline of " + std::to_string(num_poses) +
                       " poses needs at least " + std::to_string(num_poses) +
                       " frames (one per pose), got " + std::to_string(frames));
  }
  Timeline timeline;
  timeline.performance = "range_of_motion";
  timeline.weights.reserve(frames);
  for (int i = 0; i < num_poses; ++i) {
    const int begin = static_cast<int>(int64_t(i) * frames / num_poses);
    const int end = static_cast<int>(int64_t(i + 1) * frames / num_poses);
    const std::vector<double> peak = Dense(poses[i].weights);
    const int length = end - begin;
    for (int k = 0; k < length; ++k) {
      const double ramp = std::sin(kPi * (k + 1) / (length + 1));
      std::vector<double> row(peak.size());
      for (size_t f = 0; f < peak.size(); ++f) row[f] = peak[f] * ramp;
      timeline.weights.push_back(std::move(row));
    }
  }
  return timeline;
}

namespace {

// Visemes of the speech-like performance: a consonant or vowel as a sparse pose; entries whose
// name has no side suffix but names a sided unit are applied to both sides.
struct Viseme {
  const char* name;
  std::vector<std::pair<std::string, double>> weights;
};
// Consonants keep the jaw nearly closed and vowels open it, so the jaw moves at the syllable
// rate (as in speech, where the jaw cycle carries the syllable).
const std::vector<Viseme>& Consonants() {
  static const std::vector<Viseme> visemes = {
      {"m/b/p", {{"lip_pressor", 0.6}, {"chin_raiser", 0.2}, {"jaw_drop", 0.02}}},
      {"f/v",
       {{"jaw_drop", 0.06}, {"lips_part", 0.3}, {"lip_suck", 0.35}, {"upper_lip_raiser", 0.3}}},
      {"t/d/n/l", {{"jaw_drop", 0.1}, {"lips_part", 0.5}}},
      {"s/z", {{"jaw_drop", 0.05}, {"lips_part", 0.4}, {"lip_stretcher", 0.3}}},
      {"ch/sh",
       {{"jaw_drop", 0.08}, {"lips_part", 0.5}, {"lip_funneler", 0.6}, {"lip_pucker", 0.4}}},
      {"w/r", {{"jaw_drop", 0.06}, {"lips_part", 0.3}, {"lip_pucker", 0.7}}},
      {"k/g", {{"jaw_drop", 0.12}, {"lips_part", 0.5}}},
  };
  return visemes;
}
const std::vector<Viseme>& Vowels() {
  static const std::vector<Viseme> visemes = {
      {"aa", {{"jaw_drop", 0.6}, {"lips_part", 0.8}, {"mouth_stretch", 0.1}}},
      {"eh", {{"jaw_drop", 0.4}, {"lips_part", 0.7}, {"lip_stretcher", 0.3}}},
      {"ee",
       {{"jaw_drop", 0.22},
        {"lips_part", 0.6},
        {"lip_stretcher", 0.5},
        {"lip_corner_puller", 0.25}}},
      {"oh", {{"jaw_drop", 0.45}, {"lips_part", 0.7}, {"lip_funneler", 0.6}, {"lip_pucker", 0.3}}},
      {"oo", {{"jaw_drop", 0.2}, {"lips_part", 0.4}, {"lip_pucker", 0.85}, {"lip_funneler", 0.4}}},
      {"er", {{"jaw_drop", 0.28}, {"lips_part", 0.5}, {"lip_funneler", 0.3}, {"lip_pucker", 0.2}}},
  };
  return visemes;
}

// A viseme as dense weights at `stress`, its sided units `asymmetry` stronger on the left.
std::vector<double> VisemeWeights(const Viseme& viseme, double stress, double asymmetry) {
  SparsePose pose;
  for (const auto& [name, weight] : viseme.weights) {
    const double w = std::clamp(weight * stress, 0.0, 1.0);
    bool plain = true;
    for (const std::string& field : ExpressionNames()) plain = plain && field != name + "_left";
    if (plain) {
      pose.push_back({name, w});
    } else {
      pose.push_back({name + "_left", std::clamp(w * (1.0 + asymmetry), 0.0, 1.0)});
      pose.push_back({name + "_right", std::clamp(w * (1.0 - asymmetry), 0.0, 1.0)});
    }
  }
  return Dense(pose);
}

// Adds `amplitude` * sin^2 bump of `duration` frames starting at `start` to the named fields.
void AddBump(std::vector<std::vector<double>>* weights, double start, double duration,
             const std::vector<std::pair<int, double>>& fields) {
  const int frames = static_cast<int>(weights->size());
  const int first = std::max(0, static_cast<int>(std::ceil(start)));
  const int last = std::min(frames - 1, static_cast<int>(std::floor(start + duration)));
  for (int f = first; f <= last; ++f) {
    const double s = std::sin(kPi * (f - start) / duration);
    for (const auto& [index, amplitude] : fields) (*weights)[f][index] += amplitude * s * s;
  }
}

}  // namespace

Timeline SpeechLikeTimeline(int frames, uint32_t seed) {
  if (frames < 1) {
    throw InvalidInput("a speech-like timeline needs at least 1 frame, got " +
                       std::to_string(frames));
  }
  const size_t num_fields = ExpressionNames().size();
  constexpr double kFps = 30.0;
  std::mt19937 rng(seed);
  auto uniform = [&rng](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng);
  };
  auto pick = [&rng](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  const std::vector<double> neutral(num_fields, 0.0);

  // Mouth: keyframes (frame time, weights), interpolated with smoothstep between neighbours.
  std::vector<std::pair<double, std::vector<double>>> keys = {{0.0, neutral}};
  double t = uniform(0.2, 0.5) * kFps;
  keys.push_back({t, neutral});
  while (t < frames) {
    const int syllables = 4 + pick(7);
    for (int i = 0; i < syllables; ++i) {
      const double duration = kFps / uniform(3.0, 6.0);  // 3-6 syllables per second
      const double asymmetry = uniform(-0.12, 0.12);
      const Viseme& consonant = Consonants()[pick(static_cast<int>(Consonants().size()))];
      const Viseme& vowel = Vowels()[pick(static_cast<int>(Vowels().size()))];
      keys.push_back({t + 0.25 * duration, VisemeWeights(consonant, uniform(0.7, 1.0), asymmetry)});
      keys.push_back({t + 0.7 * duration, VisemeWeights(vowel, uniform(0.6, 1.1), asymmetry)});
      t += duration;
    }
    std::vector<double> relaxed = neutral;
    relaxed[ExpressionIndex("lips_part")] = uniform(0.0, 0.2);
    keys.push_back({t + 0.15 * kFps, relaxed});
    t += uniform(0.2, 0.6) * kFps;
    keys.push_back({t, relaxed});
  }
  Timeline timeline;
  timeline.performance = "speech";
  timeline.frames_per_second = kFps;
  timeline.weights.assign(frames, neutral);
  size_t k = 0;
  for (int f = 0; f < frames; ++f) {
    while (k + 2 < keys.size() && keys[k + 1].first <= f) ++k;
    const auto& [t0, a] = keys[k];
    const auto& [t1, b] = keys[k + 1];
    const double u = Smoothstep((f - t0) / std::max(t1 - t0, 1e-9));
    for (size_t i = 0; i < num_fields; ++i) timeline.weights[f][i] = a[i] + u * (b[i] - a[i]);
  }

  // Brows: raises (both sides, or one) and frowns every 1.5-4 s.
  const int inner_l = ExpressionIndex("inner_brow_raiser_left");
  const int inner_r = ExpressionIndex("inner_brow_raiser_right");
  const int outer_l = ExpressionIndex("outer_brow_raiser_left");
  const int outer_r = ExpressionIndex("outer_brow_raiser_right");
  for (t = uniform(0.5, 2.0) * kFps; t < frames;) {
    const double duration = uniform(0.4, 1.0) * kFps;
    const double kind = uniform(0.0, 1.0), a = uniform(0.4, 0.9);
    if (kind < 0.6) {
      AddBump(&timeline.weights, t, duration,
              {{inner_l, a}, {inner_r, a}, {outer_l, a}, {outer_r, a}});
    } else if (kind < 0.8) {
      const bool left = uniform(0.0, 1.0) < 0.5;
      AddBump(&timeline.weights, t, duration,
              {{left ? inner_l : inner_r, a}, {left ? outer_l : outer_r, a}});
    } else {
      AddBump(&timeline.weights, t, duration,
              {{ExpressionIndex("brow_lowerer_left"), 0.6 * a},
               {ExpressionIndex("brow_lowerer_right"), 0.6 * a}});
    }
    t += duration + uniform(1.5, 4.0) * kFps;
  }
  // Blinks every 2-5 s: closing in two frames, opening in four; sometimes a double blink.
  const int blink_l = ExpressionIndex("eye_closure_left");
  const int blink_r = ExpressionIndex("eye_closure_right");
  const double blink[] = {0.45, 1.0, 0.85, 0.55, 0.3, 0.12};
  for (t = uniform(0.5, 3.0) * kFps; t < frames;) {
    const int repeats = uniform(0.0, 1.0) < 0.15 ? 2 : 1;
    int start = static_cast<int>(t);
    for (int r = 0; r < repeats; ++r, start += 6) {
      for (int i = 0; i < 6 && start + i < frames; ++i) {
        timeline.weights[start + i][blink_l] += blink[i];
        timeline.weights[start + i][blink_r] += blink[i];
      }
    }
    t += uniform(2.0, 5.0) * kFps;
  }
  // An occasional smile of 1-2 s.
  for (t = uniform(2.0, 6.0) * kFps; t < frames;) {
    const double duration = uniform(1.0, 2.0) * kFps, a = uniform(0.2, 0.5);
    AddBump(&timeline.weights, t, duration,
            {{ExpressionIndex("lip_corner_puller_left"), a},
             {ExpressionIndex("lip_corner_puller_right"), a},
             {ExpressionIndex("cheek_raiser_left"), 0.5 * a},
             {ExpressionIndex("cheek_raiser_right"), 0.5 * a}});
    t += duration + uniform(4.0, 8.0) * kFps;
  }
  for (auto& row : timeline.weights) {
    for (double& w : row) w = std::clamp(w, 0.0, 1.0);
  }
  return timeline;
}

Timeline KeyframeTimeline(const std::vector<ExpressionKeyframe>& keyframes, int frames,
                          const std::string& performance) {
  if (frames < 1) {
    throw InvalidInput("a keyframe timeline needs at least 1 frame, got " + std::to_string(frames));
  }
  std::map<int, std::map<int, double>> by_field;  // field -> frame -> weight
  for (const ExpressionKeyframe& key : keyframes) {
    const int field = ExpressionIndex(key.field);
    if (key.frame < 0 || key.frame >= frames) {
      throw InvalidInput("keyframe of " + key.field + " at frame " + std::to_string(key.frame) +
                         " is outside the timeline's frames [0, " + std::to_string(frames) + ")");
    }
    if (!std::isfinite(key.weight) || key.weight < 0.0 || key.weight > 1.0) {
      throw InvalidInput("keyframe of " + key.field + " at frame " + std::to_string(key.frame) +
                         " has weight " + std::to_string(key.weight) + ", must be in [0, 1]");
    }
    if (!by_field[field].emplace(key.frame, key.weight).second) {
      throw InvalidInput("two keyframes of " + key.field + " at frame " +
                         std::to_string(key.frame));
    }
  }
  Timeline timeline;
  timeline.performance = performance;
  timeline.weights.assign(frames, std::vector<double>(ExpressionNames().size(), 0.0));
  for (const auto& [field, keys] : by_field) {
    for (int f = 0; f < frames; ++f) {
      const auto next = keys.lower_bound(f);
      double w;
      if (next == keys.end()) {
        w = std::prev(next)->second;
      } else if (next->first == f || next == keys.begin()) {
        w = next->second;
      } else {
        const auto previous = std::prev(next);
        const double u = double(f - previous->first) / (next->first - previous->first);
        w = previous->second + u * (next->second - previous->second);
      }
      timeline.weights[f][field] = w;
    }
  }
  return timeline;
}

namespace {

template <typename T>
T Scalar(const YAML::Node& node, const std::string& key) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InvalidInput("timeline: '" + key + "' has an invalid value '" +
                       (node.IsScalar() ? node.Scalar() : std::string("(not a scalar)")) + "'");
  }
}

}  // namespace

Timeline ParseTimeline(const std::string& yaml_text) {
  const YAML::Node root = LoadYamlStrict("timeline", yaml_text);
  if (!root.IsMap()) throw InvalidInput("timeline: expected a map of keys at the top level");
  const std::set<std::string> known = {
      "performance", "frames", "frames_per_second", "builtin", "seed", "keyframes", "poses"};
  for (const auto& entry : root) {
    const std::string key = entry.first.as<std::string>();
    if (!known.count(key)) {
      throw InvalidInput("timeline: unknown key '" + key +
                         "' (expected performance, frames, frames_per_second, builtin, seed, "
                         "keyframes, poses)");
    }
  }
  if (!root["frames"]) throw InvalidInput("timeline: 'frames' is required");
  const int frames = Scalar<int>(root["frames"], "frames");
  if (frames < 1)
    throw InvalidInput("timeline: frames = " + std::to_string(frames) + ", must be >= 1");
  const std::string builtin =
      root["builtin"] ? Scalar<std::string>(root["builtin"], "builtin") : std::string("none");
  const uint32_t seed = root["seed"] ? Scalar<uint32_t>(root["seed"], "seed") : 1u;
  if (root["seed"] && builtin != "speech") {
    throw InvalidInput("timeline: 'seed' applies only to builtin: speech");
  }
  Timeline timeline;
  if (root["poses"] && builtin != "range_of_motion") {
    throw InvalidInput("timeline: 'poses' applies only to builtin: range_of_motion");
  }
  if (builtin == "range_of_motion") {
    std::vector<std::string> poses;
    if (const YAML::Node list = root["poses"]) {
      const bool named = list.IsScalar();
      if (named && list.as<std::string>() == "compact") {
        poses = CompactRangeOfMotionPoses();
      } else if (named && list.as<std::string>() == "all") {
        poses.clear();
      } else if (!list.IsSequence() || list.size() == 0) {
        throw InvalidInput(
            "timeline: 'poses' must be all, compact or a non-empty list of pose names");
      }
      if (list.IsSequence()) {
        for (size_t i = 0; i < list.size(); ++i) {
          poses.push_back(Scalar<std::string>(list[i], "poses[" + std::to_string(i) + "]"));
        }
      }
    }
    timeline = RangeOfMotionTimeline(frames, poses);
  } else if (builtin == "speech") {
    timeline = SpeechLikeTimeline(frames, seed);
  } else if (builtin == "none") {
    timeline = KeyframeTimeline({}, frames);
  } else {
    throw InvalidInput("timeline: builtin '" + builtin +
                       "' is unknown (expected range_of_motion, speech or none)");
  }
  if (const YAML::Node list = root["keyframes"]) {
    if (!list.IsSequence()) throw InvalidInput("timeline: 'keyframes' must be a list");
    std::vector<ExpressionKeyframe> keys;
    for (size_t i = 0; i < list.size(); ++i) {
      const YAML::Node item = list[i];
      const std::string where = "keyframes[" + std::to_string(i) + "]";
      if (!item.IsMap())
        throw InvalidInput("timeline: " + where + " must be {frame, field, weight}");
      for (const auto& entry : item) {
        const std::string key = entry.first.as<std::string>();
        if (key != "frame" && key != "field" && key != "weight") {
          throw InvalidInput("timeline: " + where + " has unknown key '" + key +
                             "' (expected frame, field, weight)");
        }
      }
      for (const char* key : {"frame", "field", "weight"}) {
        if (!item[key]) throw InvalidInput("timeline: " + where + " lacks '" + key + "'");
      }
      ExpressionKeyframe keyframe;
      keyframe.frame = Scalar<int>(item["frame"], where + ".frame");
      keyframe.field = Scalar<std::string>(item["field"], where + ".field");
      keyframe.weight = Scalar<double>(item["weight"], where + ".weight");
      keys.push_back(keyframe);
    }
    const Timeline keyed = KeyframeTimeline(keys, frames);
    std::set<int> named;
    for (const auto& key : keys) named.insert(ExpressionIndex(key.field));
    for (int f = 0; f < frames; ++f) {
      for (int field : named) timeline.weights[f][field] = keyed.weights[f][field];
    }
    if (builtin == "none") timeline.performance = "keyframes";
  }
  if (root["performance"]) {
    timeline.performance = Scalar<std::string>(root["performance"], "performance");
  }
  if (root["frames_per_second"]) {
    timeline.frames_per_second = Scalar<double>(root["frames_per_second"], "frames_per_second");
  }
  CheckTimeline(timeline);
  return timeline;
}

Timeline LoadTimeline(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read the timeline " + path);
  std::stringstream text;
  text << in.rdbuf();
  try {
    return ParseTimeline(text.str());
  } catch (const InvalidInput& e) {
    throw InvalidInput(path + ": " + e.what());
  }
}

MeshSequence Perform(const ExpressionModel& model, const Timeline& timeline) {
  CheckTimeline(timeline);
  if (timeline.weights.empty()) {
    throw InvalidInput("timeline '" + timeline.performance + "' has no frames");
  }
  const int frames = timeline.num_frames();
  std::vector<PositionsF> posed(frames);
  tbb::parallel_for(tbb::blocked_range<int>(0, frames), [&](const tbb::blocked_range<int>& range) {
    PositionsD displacement;
    for (int f = range.begin(); f < range.end(); ++f) {
      model.Pose(timeline.weights[f], &posed[f], &displacement);
    }
  });
  Mesh topology = model.rest_mesh();
  SetMeshPositions(topology, posed[0]);
  MeshSequence sequence(std::move(topology));
  for (int f = 1; f < frames; ++f) {
    sequence.AddFrame(posed[f]);
    PositionsF().swap(posed[f]);
  }
  sequence.set_sample_rate(static_cast<float>(timeline.frames_per_second));
  return sequence;
}

}  // namespace facecap
