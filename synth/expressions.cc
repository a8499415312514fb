// The expression model (see expressions.h for how it composes a pose): its options, its
// construction on a rest face (the smooth surface, the face geometry, the fields of
// expression_fields.cc, the eyelids, the lip rolls, the jaw weight and each field's measured
// region) and posing.
#include "synth/expressions.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/smooth.h"
#include "synth/expression_fields.h"
#include "synth/expression_geometry.h"
#include "synth/expressions_internal.h"

namespace facecap {

using expressions_internal::Bump;
using expressions_internal::ContourBand;
using expressions_internal::FaceGeometry;
using expressions_internal::kLeftSide;
using expressions_internal::kPi;
using expressions_internal::kRightSide;
using expressions_internal::Side;
namespace lm = expressions_internal::lm;

namespace {

double Radians(double degrees) { return degrees * kPi / 180.0; }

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

  fields_ = expressions_internal::PlaceFields(g, smooth, normals, options_);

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

}  // namespace facecap
