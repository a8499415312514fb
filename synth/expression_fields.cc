// The expression fields: one recipe per action unit (the displacement, wrinkles, rotations and
// jaw, lid and lip roll shares of a field at weight 1, as a function of the smooth rest position
// and normal), the small shapes they are built from (blobs, strokes, skin sliding over the skull,
// forehead lines, crow's feet, the nasolabial fold, the mouth's ellipse), the catalogue that
// names them (ExpressionNames, ExpressionIndex) and PlaceFields, which evaluates the catalogue on a
// rest face.
//
// Every field is written once, for the face's left side (+x, canonical ids of the left half), as
// a recipe over a Side: its right-side twin uses the mirrored canonical ids (kMirror) and x -> -x,
// so the two are mirror images by construction wherever the rest face is symmetric.
#include "synth/expression_fields.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/smooth.h"
#include "synth/expression_geometry.h"
#include "synth/expressions.h"
#include "synth/expressions_internal.h"

namespace facecap {

using expressions_internal::Bump;
using expressions_internal::ContourBand;
using expressions_internal::FaceGeometry;
using expressions_internal::kLeftSide;
using expressions_internal::kMirror;
using expressions_internal::kPi;
using expressions_internal::kRightSide;
using expressions_internal::Side;
namespace lm = expressions_internal::lm;

namespace {

// Removes the normal component: skin that slides over the tissue below.
Eigen::Vector3d Tangential(const Eigen::Vector3d& d, const Eigen::Vector3d& n) {
  return d - d.dot(n) * n;
}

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

namespace expressions_internal {

std::vector<ExpressionField> PlaceFields(const FaceGeometry& g, const PositionsD& smooth,
                                         const PositionsD& normals,
                                         const ExpressionOptions& options) {
  const int num_vertices = static_cast<int>(smooth.rows());
  const double motion = options.motion_scale, wrinkles = options.wrinkle_scale;
  std::vector<ExpressionField> fields;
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
      fields.push_back(std::move(field));
    }
  }
  return fields;
}

}  // namespace expressions_internal
}  // namespace facecap
