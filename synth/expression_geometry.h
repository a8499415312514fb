// Where the expression fields are placed on a rest face: the canonical landmarks they are anchored
// by (MediaPipe ids of the face's left half, their mirror images for the right), the side a recipe
// is written for, and the face geometry derived from the smooth rest surface: the contour bands of
// the mouth, the lids and the brows, the eyeball centres and the lids' shares of a rotation. Used
// by the recipes (expression_fields.cc) and by the model's construction (expressions.cc).
// Internal to synth/: only synth/*.cc and the internal headers beside it include it, never a
// public header.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "synth/canonical_face.h"

namespace facecap::expressions_internal {

// kMirror[i]: the canonical vertex at (-x, y, z) of vertex i (the table and how it was measured
// are in expression_geometry.cc).
extern const int kMirror[kCanonicalVertexCount];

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
// Eyes: the lid contour (14 triangles close the eye on it); corners shared by both lids.
constexpr int kInnerEyeCorner = 362;  // (18.56, 0, 0), endocanthion
constexpr int kOuterEyeCorner = 263;  // (44.46, 0.79, -5.84), exocanthion
constexpr int kUpperLidMid = 386;     // (31.77, 3.79, 1.19)
constexpr int kLowerLidMid = 374;     // (31.77, -2.91, 0.18)
inline const std::vector<int> kUpperLid = {362, 398, 384, 385, 386, 387, 388, 466, 263};
inline const std::vector<int> kLowerLid = {362, 382, 381, 380, 374, 373, 390, 249, 263};
inline const std::vector<int> kUpperBrowLine = {336, 296, 334, 293, 300};
inline const std::vector<int> kLowerBrowLine = {285, 295, 282, 283, 276};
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
inline const std::vector<int> kNasolabial = {358, 423, 426, 436, 432};
// Mouth. The outer corner (cheilion) and the inner lip contour (18 triangles close the mouth on
// it), corners included.
constexpr int kMouthCorner = 291;    // (24.56, -69.28, 5.26), cheilion
constexpr int kUpperLipTop = 0;      // (0, -59.92, 22.22), the upper vermilion border, mid-line
constexpr int kUpperLipInner = 13;   // (0, -65.80, 14.62)
constexpr int kLowerLipInner = 14;   // (0, -71.28, 16.47)
constexpr int kLowerLipBottom = 17;  // (0, -79.50, 17.78), the lower vermilion border
constexpr int kUpperLipSide = 269;   // (14.32, -60.86, 17.38)
constexpr int kUpperLipOuter = 270;  // (19.15, -63.88, 12.71)
constexpr int kLowerLipSide = 405;   // (13.25, -76.92, 14.47)
inline const std::vector<int> kUpperLipContour = {78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308};
inline const std::vector<int> kLowerLipContour = {78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308};
// Marionette line below the corner.
inline const std::vector<int> kMarionette = {273, 424, 431};
// Chin.
constexpr int kLabiomental = 18;  // (0, -87.35, 13.13), the fold below the lower lip
constexpr int kChinBoss = 200;    // (0, -95.77, 13.96)
constexpr int kPogonion = 199;    // (0, -105.27, 14.23)
constexpr int kMenton = 152;      // (0, -119.89, 5.07), the chin's lowest point
}  // namespace lm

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
inline const Side kLeftSide{1.0};
inline const Side kRightSide{-1.0};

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
              const Shape& shape);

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
  static std::vector<Eigen::Vector3d> SortedByX(std::vector<Eigen::Vector3d> points);
  // Shape-preserving piecewise cubic (PCHIP, Fritsch & Carlson) tangents of y and z over x: the
  // contours are C1, so that fields built on them shear smoothly (a kink of a piecewise-linear
  // contour can fold small triangles where a field compresses the band strongly, as the closing
  // lids do).
  static std::vector<Eigen::Vector2d> Tangents(const std::vector<Eigen::Vector3d>& c);
  static double Interpolate(const std::vector<Eigen::Vector3d>& c,
                            const std::vector<Eigen::Vector2d>& tangents, double x, int axis);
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
  std::pair<double, double> LidShares(const Side& side, const Eigen::Vector3d& p) const;
  // The lids' opening angle about the eyeball centre at x (degrees), from the contours.
  double EyeGapAngleDeg(const Side& side, double x) const;
};

}  // namespace facecap::expressions_internal
