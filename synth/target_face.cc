#include "synth/target_face.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/files.h"
#include "core/mesh_io.h"
#include "core/smooth.h"
#include "synth/synth_session.h"

namespace facecap {

namespace {

constexpr int kSellion = 168;
constexpr int kGnathion = 152;
constexpr int kCheilionLeft = 291;
constexpr int kCheilionRight = 61;
constexpr int kAlarLeft = 358;
constexpr int kAlarRight = 129;

void CheckRatio(const char* name, double value) {
  if (!std::isfinite(value) || value < 0.7 || value > 1.4) {
    throw InvalidInput(std::string("target face: ") + name +
                       " must be a ratio in [0.7, 1.4], got " + FormatNumber(value));
  }
}

double Bump(const TargetFaceWarp::Region& r, const Eigen::Vector3d& p) {
  const double rho = ((p - r.center).array() / r.radii.array()).matrix().norm();
  return PlateauBump(rho, 0.5, 1.0);
}

// The warp before the global scale.
Eigen::Vector3d ApplyRegions(const std::vector<TargetFaceWarp::Region>& regions,
                             const Eigen::Vector3d& p) {
  Eigen::Vector3d q = p;
  for (const TargetFaceWarp::Region& r : regions) {
    const double w = Bump(r, p);
    if (w > 0.0) q[r.axis] += w * (r.k - 1.0) * (p[r.axis] - r.fixed);
  }
  return q;
}

Eigen::Vector3d Row(const PositionsD& p, int v) { return p.row(v).transpose(); }

}  // namespace

void TargetFaceOptions::Check() const {
  if (vertices < 468 || vertices > 5000000) {
    throw InvalidInput("target face: vertices must be 468 to 5000000, got " +
                       std::to_string(vertices));
  }
  if (!(relief_mm_min >= 0.0) || !(relief_mm_max >= relief_mm_min) ||
      !std::isfinite(relief_mm_max)) {
    throw InvalidInput(
        "target face: relief_mm_min / relief_mm_max must satisfy 0 <= min <= max, got " +
        FormatNumber(relief_mm_min) + " / " + FormatNumber(relief_mm_max));
  }
  CheckRatio("intercanthal_width", intercanthal_width);
  CheckRatio("mouth_width", mouth_width);
  CheckRatio("nose_width", nose_width);
  CheckRatio("nose_length", nose_length);
  CheckRatio("face_width", face_width);
  CheckRatio("face_height", face_height);
  if (!rotation_deg.allFinite() || !translation_mm.allFinite()) {
    throw InvalidInput("target face: rotation_deg and translation_mm must be finite");
  }
}

const std::vector<std::pair<std::string, int>>& TargetFaceLandmarks() {
  static const std::vector<std::pair<std::string, int>> landmarks = [] {
    std::vector<std::pair<std::string, int>> l = SynthCanonicalLandmarks();
    l.push_back({"alar_curvature_left", kAlarLeft});
    l.push_back({"alar_curvature_right", kAlarRight});
    return l;
  }();
  return landmarks;
}

Eigen::Vector3d TargetFaceWarp::Apply(const Eigen::Vector3d& p) const {
  Eigen::Vector3d q = ApplyRegions(regions, p);
  q.x() *= face_width;
  q.y() *= face_height;
  return q;
}

FaceProportions MeasureFaceProportions(const PositionsD& p, const std::vector<int>& c) {
  if (c.size() != static_cast<size_t>(kCanonicalVertexCount)) {
    throw InvalidInput("face proportions: the canonical vertex map has " +
                       std::to_string(c.size()) + " entries, not 468");
  }
  for (int v : c) {
    if (v < 0 || v >= p.rows()) {
      throw InvalidInput("face proportions: canonical vertex map entry " + std::to_string(v) +
                         " outside the mesh");
    }
  }
  FaceProportions f;
  f.intercanthal_mm =
      (Row(p, c[kCanonicalEndocanthionLeft]) - Row(p, c[kCanonicalEndocanthionRight])).norm();
  f.mouth_width_mm = (Row(p, c[kCheilionLeft]) - Row(p, c[kCheilionRight])).norm();
  f.nose_width_mm = (Row(p, c[kAlarLeft]) - Row(p, c[kAlarRight])).norm();
  f.nose_length_mm = p(c[kSellion], 1) - p(c[kCanonicalPronasale], 1);
  f.face_height_mm = p(c[kSellion], 1) - p(c[kGnathion], 1);
  return f;
}

TargetFace MakeTargetFace(const CanonicalFace& canonical, const TargetFaceOptions& options) {
  options.Check();
  RefinedFace refined = RefineFace(canonical, options.vertices, options.seed, options.relief_mm_min,
                                   options.relief_mm_max);
  const PositionsD rest = MeshPositions(refined.mesh);
  const std::vector<int>& c = refined.canonical_to_refined;
  auto at = [&](int id) { return Row(rest, c[id]); };

  TargetFaceWarp warp;
  warp.face_width = options.face_width;
  warp.face_height = options.face_height;
  TargetFaceWarp::Region eyes, mouth, nose_width, nose_length;
  eyes.center = Eigen::Vector3d(0, 0, -5);
  eyes.radii = Eigen::Vector3d(70, 22, 40);
  eyes.axis = 0;
  mouth.center = 0.5 * (at(kCheilionLeft) + at(kCheilionRight));
  mouth.center.x() = 0.0;
  mouth.radii = Eigen::Vector3d(50, 22, 40);
  mouth.axis = 0;
  nose_width.center = (at(kAlarLeft) + at(kAlarRight) + at(kCanonicalPronasale)) / 3.0;
  nose_width.center.x() = 0.0;
  nose_width.radii = Eigen::Vector3d(28, 24, 30);
  nose_width.axis = 0;
  nose_length = nose_width;
  nose_length.axis = 1;
  nose_length.fixed = at(kSellion).y();  // the bump stays on the nose; the sellion stays put
  warp.regions = {eyes, mouth, nose_width, nose_length};

  // The regional ratios before the global scale, solved by a fixed-point iteration (the length
  // grows by about k - 1 times its share inside the plateau; the regions overlap a little).
  const double want[4] = {
      options.intercanthal_width / options.face_width, options.mouth_width / options.face_width,
      options.nose_width / options.face_width, options.nose_length / options.face_height};
  const FaceProportions base = MeasureFaceProportions(rest, c);
  const double base_value[4] = {base.intercanthal_mm, base.mouth_width_mm, base.nose_width_mm,
                                base.nose_length_mm};
  const int ids[] = {kCanonicalEndocanthionLeft,
                     kCanonicalEndocanthionRight,
                     kCheilionLeft,
                     kCheilionRight,
                     kAlarLeft,
                     kAlarRight,
                     kSellion,
                     kCanonicalPronasale,
                     kGnathion};
  for (int iteration = 0; iteration < 200; ++iteration) {
    PositionsD warped = rest;
    for (int id : ids) warped.row(c[id]) = ApplyRegions(warp.regions, at(id)).transpose();
    const FaceProportions now = MeasureFaceProportions(warped, c);
    const double value[4] = {now.intercanthal_mm, now.mouth_width_mm, now.nose_width_mm,
                             now.nose_length_mm};
    double worst = 0.0;
    for (int r = 0; r < 4; ++r) {
      const double ratio = value[r] / base_value[r];
      worst = std::max(worst, std::abs(ratio / want[r] - 1.0));
      warp.regions[r].k += want[r] - ratio;
    }
    if (worst < 1e-9) break;
  }
  for (const TargetFaceWarp::Region& r : warp.regions) {
    if (std::abs(r.k - 1.0) > 0.45) {
      throw InvalidInput("target face: the ratios ask for a regional stretch of " +
                         FormatNumber(r.k) +
                         " on top of face_width / face_height, which would fold the face "
                         "(0.55 to 1.45 is safe): bring the regional ratios closer to the "
                         "global ones");
    }
  }

  TargetFace t;
  t.steps = refined.steps;
  t.canonical_to_vertex = c;
  t.relief_mm = refined.relief_mm;
  t.canonical_proportions = base;
  PositionsD warped(rest.rows(), 3);
  for (int v = 0; v < rest.rows(); ++v) {
    warped.row(v) = warp.Apply(Row(rest, v)).transpose();
  }
  t.warp = warp;
  t.proportions = MeasureFaceProportions(warped, c);
  t.face_frame_mesh = refined.mesh;
  SetMeshPositions(t.face_frame_mesh, warped);

  const double angle = options.rotation_deg.norm() * M_PI / 180.0;
  t.world_from_face.rotation =
      angle > 0.0 ? Eigen::AngleAxisd(angle, options.rotation_deg.normalized()).toRotationMatrix()
                  : Eigen::Matrix3d::Identity();
  t.world_from_face.translation = options.translation_mm;
  PositionsD world(warped.rows(), 3);
  for (int v = 0; v < warped.rows(); ++v) {
    world.row(v) = t.world_from_face.Apply(Row(warped, v)).transpose();
  }
  t.mesh = refined.mesh;
  SetMeshPositions(t.mesh, world);

  t.landmarks.mm_per_unit = 1.0;
  for (const auto& [name, id] : TargetFaceLandmarks()) {
    Landmark l;
    l.name = name;
    l.vertex = c[id];
    l.position = Row(world, l.vertex);
    t.landmarks.landmarks.push_back(l);
  }
  return t;
}

TargetFaceOptions SessionTargetFaceOptions() {
  TargetFaceOptions o;
  o.vertices = 20000;
  o.seed = 2;
  o.intercanthal_width = 1.10;
  o.mouth_width = 1.15;
  o.nose_width = 1.08;
  o.nose_length = 0.95;
  o.face_width = 1.04;
  o.face_height = 1.08;
  return o;
}

MeshSequence PerformTargetFace(const TargetFace& target, const Timeline& timeline,
                               const ExpressionOptions& options) {
  const ExpressionModel model(target.face_frame_mesh, target.canonical_to_vertex, target.relief_mm,
                              options);
  MeshSequence face = Perform(model, timeline);
  const Eigen::Matrix3f r = target.world_from_face.rotation.cast<float>();
  const Eigen::RowVector3f t = target.world_from_face.translation.cast<float>().transpose();
  for (int f = 0; f < face.num_frames(); ++f) {
    Eigen::Map<PositionsF> x = face.MutableFrame(f);
    x = (x * r.transpose()).rowwise() + t;
  }
  Mesh topology = face.topology();
  SetMeshPositions(topology, PositionsF(face.Frame(0)));
  MeshSequence world(topology);
  world.set_sample_rate(face.sample_rate());
  for (int f = 1; f < face.num_frames(); ++f) world.AddFrame(PositionsF(face.Frame(f)));
  return world;
}

void WriteTargetFace(const TargetFace& target, const std::string& mesh_path,
                     const std::string& landmarks_path) {
  WriteMesh(mesh_path, target.mesh);
  WriteLandmarks(landmarks_path, target.landmarks);
}

}  // namespace facecap
