#include "animate/retarget.h"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/json_file.h"
#include "core/log.h"
#include "core/mesh_io.h"
#include "core/output_folder.h"
#include "core/rigid.h"
#include "core/session_layout.h"
#include "core/smooth.h"
#include "interpolate/influence.h"
#include "landmarks/mesh_landmarks.h"
#include "reconstruct/register.h"

namespace facecap {

namespace fs = std::filesystem;

namespace {

const char* const kRequired[] = {"endocanthion_left", "endocanthion_right", "pronasale"};

// The measures of the performance: pairs of target landmarks.
struct MeasureSpec {
  const char* name;
  const char* first;
  const char* second;
};
const MeasureSpec kMeasures[] = {
    {"mouth_opening", "labiale_superius", "labiale_inferius"},
    {"eye_closure_left", "palpebrale_superius_left", "palpebrale_inferius_left"},
    {"eye_closure_right", "palpebrale_superius_right", "palpebrale_inferius_right"},
};

Eigen::Vector3d Row(const PositionsD& p, int v) { return p.row(v).transpose(); }

void CheckPositive(const char* name, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw InvalidInput(std::string("retarget: ") + name + " must be positive, got " +
                       FormatNumber(value));
  }
}

// Thin-plate spline in 3D (phi(r) = r) with an affine part, fitted to map a_j onto b_j.
struct ThinPlate {
  PositionsD centres;  // n by 3
  PositionsD weights;  // n by 3
  Eigen::Matrix<double, 4, 3> affine = Eigen::Matrix<double, 4, 3>::Zero();
  bool active = false;

  void Fit(const PositionsD& a, const PositionsD& b, double regularization) {
    const int n = static_cast<int>(a.rows());
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 4, n + 4);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) m(i, j) = (a.row(i) - a.row(j)).norm();
      m(i, i) += regularization;
      m(i, n) = m(n, i) = 1.0;
      for (int k = 0; k < 3; ++k) m(i, n + 1 + k) = m(n + 1 + k, i) = a(i, k);
    }
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 4, 3);
    rhs.topRows(n) = b;
    const Eigen::MatrixXd x = m.fullPivLu().solve(rhs);
    if (!x.allFinite() || (m * x - rhs).norm() > 1e-6 * (1.0 + rhs.norm())) {
      throw InvalidInput(
          "retarget: the landmarks do not span the face (the thin-plate system is singular): "
          "they must not all lie in one plane");
    }
    centres = a;
    weights = x.topRows(n);
    affine = x.bottomRows(4);
    active = true;
  }
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const {
    if (!active) return p;
    Eigen::Vector3d q = affine.row(0).transpose() + affine.bottomRows(3).transpose() * p;
    for (int j = 0; j < centres.rows(); ++j) {
      q += (p - Row(centres, j)).norm() * weights.row(j).transpose();
    }
    return q;
  }
};

struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const {
    return scale * (rotation * p) + translation;
  }
  Eigen::Vector3d Inverse(const Eigen::Vector3d& q) const {
    return rotation.transpose() * (q - translation) / scale;
  }
};

Similarity FitSimilarity(const PositionsD& from, const PositionsD& to) {
  const Eigen::Matrix4d m = Eigen::umeyama(from.transpose(), to.transpose(), true);
  Similarity s;
  const Eigen::Matrix3d sr = m.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sr.determinant());
  s.rotation = sr / s.scale;
  s.translation = m.topRightCorner<3, 1>();
  return s;
}

std::string Names(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

// Per-point region scale on the target's neutral.
struct Regions {
  struct Bumped {
    Eigen::Vector3d centre;
    double inner, outer, ratio;
    const char* region;  // "eyes", "mouth", "nose"
  };
  std::vector<Bumped> bumps;
  double face = 1.0;
  double At(const Eigen::Vector3d& p) const {
    double sum = 0.0, weighted = 0.0;
    for (const Bumped& b : bumps) {
      const double g = PlateauBump((p - b.centre).norm(), b.inner, b.outer);
      sum += g;
      weighted += g * (b.ratio - face);
    }
    return face + weighted / std::max(1.0, sum);
  }
};

}  // namespace

const OptionTable<RetargetOptions>& RetargetOptions::Describe() {
  using O = RetargetOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("nonrigid_icp", &O::nonrigid_icp,
               "refine the landmark warp onto the target surface by non-rigid ICP")
          .Add("align_normals", &O::align_normals,
               "turn displacements by the source-to-target vertex normal rotation")
          .Add("align_lids", &O::align_lids,
               "turn the eyes' displacements by the source-to-target lid axis rotation")
          .Add("cut", &O::cut,
               "cut the target's graph along the lips and lids for its dense motion")
          .Add("max_projection", &O::max_projection, Above(0, 100),
               "a feature point farther than this from the target surface (x en-en) is dropped")
          .Nest("rbf", &O::rbf, RbfOptions::Describe(), {"support"});
  return table;
}

void RetargetOptions::Check() const {
  Describe().CheckRanges(*this, "retarget");
  CheckPositive("eye_inner", eye_inner);
  CheckPositive("mouth_inner", mouth_inner);
  CheckPositive("nose_inner", nose_inner);
  if (!(eye_outer > eye_inner)) {
    throw InvalidInput("retarget: eye_outer must exceed eye_inner, got " + FormatNumber(eye_outer));
  }
  if (!(mouth_outer > mouth_inner)) {
    throw InvalidInput("retarget: mouth_outer must exceed mouth_inner, got " +
                       FormatNumber(mouth_outer));
  }
  if (!(nose_outer > nose_inner)) {
    throw InvalidInput("retarget: nose_outer must exceed nose_inner, got " +
                       FormatNumber(nose_outer));
  }
  if (!std::isfinite(tps_regularization) || tps_regularization < 0.0) {
    throw InvalidInput("retarget: tps_regularization must be >= 0, got " +
                       FormatNumber(tps_regularization));
  }
  rbf.Check();
  cut_options.Check();
}

namespace {

// The two neutrals, the landmarks each face names (name -> vertex) and the ones both name.
struct Faces {
  PositionsD source_rest;  // source frame 0
  PositionsD target_rest;  // the target mesh
  std::map<std::string, int> source_lm, target_lm;
  std::vector<std::string> common;  // named by both faces, in name order
  PositionsD lm_source, lm_target;  // the common landmarks on either neutral, one a row
  double target_en = 0;             // the target's intercanthal width
  Eigen::Vector3d SourceAt(const std::string& n) const {
    return Row(source_rest, source_lm.at(n));
  }
  Eigen::Vector3d TargetAt(const std::string& n) const {
    return Row(target_rest, target_lm.at(n));
  }
};

// Checks both faces' landmarks (in the topology, the required ones named) and pairs the common.
Faces MatchLandmarks(const RetargetSource& source, const RetargetTarget& target) {
  const MeshSequence& seq = source.sequence;
  Faces faces;
  faces.source_rest = seq.Frame(0).cast<double>();
  faces.target_rest = MeshPositions(target.mesh);
  const int nv_source = seq.num_vertices();
  const int nv_target = static_cast<int>(faces.target_rest.rows());

  // Landmarks: what both name, with the required ones on both sides.
  std::map<std::string, int>& source_lm = faces.source_lm;
  std::map<std::string, int>& target_lm = faces.target_lm;
  for (const Landmark& l : source.landmarks.landmarks) {
    if (l.vertex < 0 || l.vertex >= nv_source) {
      throw InvalidInput("retarget: source landmark " + l.name + " has vertex " +
                         std::to_string(l.vertex) + " outside the source topology (" +
                         std::to_string(nv_source) + " vertices)");
    }
    source_lm[l.name] = l.vertex;
  }
  for (const Landmark& l : target.landmarks.landmarks) {
    if (l.vertex < 0 || l.vertex >= nv_target) {
      throw InvalidInput("retarget: target landmark " + l.name + " has vertex " +
                         std::to_string(l.vertex) + " outside the target mesh (" +
                         std::to_string(nv_target) + " vertices)");
    }
    target_lm[l.name] = l.vertex;
  }
  for (const auto& [side, lm] : {std::pair<const char*, const std::map<std::string, int>*>{
                                     "source", &source_lm},
                                 {"target", &target_lm}}) {
    std::vector<std::string> missing;
    for (const char* name : kRequired) {
      if (!lm->count(name)) missing.push_back(name);
    }
    if (!missing.empty()) {
      throw InvalidInput(std::string("retarget: the ") + side + " landmarks lack " +
                         Names(missing) + " (retargeting needs " + kRequired[0] + ", " +
                         kRequired[1] + " and " + kRequired[2] + " on both faces)");
    }
  }
  for (const auto& [name, v] : source_lm) {
    if (target_lm.count(name)) faces.common.push_back(name);
  }
  const int nl = static_cast<int>(faces.common.size());
  faces.lm_source.resize(nl, 3);
  faces.lm_target.resize(nl, 3);
  for (int i = 0; i < nl; ++i) {
    faces.lm_source.row(i) = faces.source_rest.row(source_lm[faces.common[i]]);
    faces.lm_target.row(i) = faces.target_rest.row(target_lm[faces.common[i]]);
  }
  faces.target_en =
      (faces.TargetAt("endocanthion_left") - faces.TargetAt("endocanthion_right")).norm();
  return faces;
}

// The landmark warp of the source neutral onto the target.
struct Warp {
  Similarity similarity;
  PositionsD warped;  // every source vertex, target units
};

// Fits the similarity (and with 5 or more common landmarks the thin-plate spline) and warps.
Warp WarpSource(const Faces& faces, int nv_source, const RetargetOptions& options,
                RetargetResult* result) {
  const int nl = static_cast<int>(faces.common.size());
  const Similarity similarity = FitSimilarity(faces.lm_source, faces.lm_target);
  result->face_scale = similarity.scale;
  PositionsD lm_similar(nl, 3);
  double ss = 0.0;
  for (int i = 0; i < nl; ++i) {
    lm_similar.row(i) = similarity.Apply(Row(faces.lm_source, i)).transpose();
    ss += (lm_similar.row(i) - faces.lm_target.row(i)).squaredNorm();
  }
  result->similarity_rms = std::sqrt(ss / nl);
  ThinPlate tps;
  if (nl >= 5) tps.Fit(lm_similar, faces.lm_target, options.tps_regularization);
  PositionsD warped(nv_source, 3);
  tbb::parallel_for(0, nv_source, [&](int v) {
    warped.row(v) = tps.Apply(similarity.Apply(Row(faces.source_rest, v))).transpose();
  });
  LogInfo("retarget: " + std::to_string(nl) + " common landmarks (" + Names(faces.common) +
          "), face scale " + FormatFixed(similarity.scale, 3) + ", similarity residual " +
          FormatFixed(result->similarity_rms, 2) +
          (tps.active ? ", thin-plate spline on top" : ", no thin-plate spline (fewer than 5)"));
  return {similarity, std::move(warped)};
}

// Refines the warped source onto the target surface by non-rigid ICP, the common landmarks pinned.
void RefineWarp(const MeshSequence& seq, const RetargetTarget& target, const Faces& faces,
                const RetargetOptions& options, PositionsD* warped, RetargetResult* result) {
  NonrigidIcpOptions icp;
  icp.rigid_iterations = 0;
  const double mm_per_unit = target.landmarks.mm_per_unit.value_or(1.0);
  icp.mm_per_unit = mm_per_unit;
  icp.max_distance_mm = options.max_projection * faces.target_en * mm_per_unit;
  std::vector<RegistrationLandmark> pins;
  const int nl = static_cast<int>(faces.common.size());
  for (int i = 0; i < nl; ++i) {
    pins.push_back({faces.source_lm.at(faces.common[i]), Row(faces.lm_target, i)});
  }
  Mesh topology = seq.topology();
  const NonrigidIcpResult r = RegisterNonrigid(topology, *warped, target.mesh, icp, pins);
  *warped = r.positions;
  result->icp_rms = r.rms_distance_mm / mm_per_unit;
}

// Lands each feature point on a target vertex (into result), or drops it; throws under 4 left.
void ProjectFeaturePoints(const RetargetSource& source, const Faces& faces,
                          const Triangles& target_triangles, const PositionsD& warped,
                          double max_projection, RetargetResult* result) {
  const int nv_source = source.sequence.num_vertices();
  const SurfaceLocator locator(target_triangles, faces.target_rest);
  std::set<int> taken;
  double proj_ss = 0.0, snap_ss = 0.0;
  for (const FeaturePointEntry& e : source.feature_points.points) {
    if (e.vertex < 0 || e.vertex >= nv_source) {
      throw InvalidInput("retarget: feature point vertex " + std::to_string(e.vertex) +
                         " outside the source topology (" + std::to_string(nv_source) +
                         " vertices)");
    }
    const Eigen::Vector3d p = Row(warped, e.vertex);
    const SurfaceLocator::Hit hit = locator.Closest(p);
    if (hit.distance > max_projection) {
      ++result->dropped_features;
      continue;
    }
    int corner = 0;
    hit.barycentric.maxCoeff(&corner);
    const int t = target_triangles(hit.triangle, corner);
    if (!taken.insert(t).second) {
      ++result->dropped_features;
      continue;
    }
    result->source_feature_vertices.push_back(e.vertex);
    result->target_feature_vertices.push_back(t);
    result->feature_names.push_back(e.role == "landmark" ? e.name : "");
    proj_ss += hit.distance * hit.distance;
    result->projection_max = std::max(result->projection_max, hit.distance);
    snap_ss += (Row(faces.target_rest, t) - hit.point).squaredNorm();
  }
  const int nf = static_cast<int>(result->target_feature_vertices.size());
  if (nf < 4) {
    throw InvalidInput("retarget: only " + std::to_string(nf) + " of " +
                       std::to_string(source.feature_points.points.size()) +
                       " feature points have a counterpart on the target (the warped source "
                       "lies farther than max_projection from its surface): the landmarks do not "
                       "describe the same face");
  }
  result->projection_rms = std::sqrt(proj_ss / nf);
  result->snap_rms = std::sqrt(snap_ss / nf);
}

// The regions' anthropometric ratios, target / source.
struct Ratios {
  RetargetRatio eyes, mouth, nose, face;
};

// Measures each region on both faces (the face's ratio where a face lacks its landmarks).
Ratios FindRatios(const Faces& faces, const Similarity& similarity) {
  const std::map<std::string, int>& source_lm = faces.source_lm;
  const std::map<std::string, int>& target_lm = faces.target_lm;
  auto ratio_of = [&](const std::string& region, const std::string& a, const std::string& b,
                      bool midpoint_of_corners) -> RetargetRatio {
    RetargetRatio r;
    r.region = region;
    if (midpoint_of_corners) {
      r.measure = a + "-midpoint(endocanthia)";
      const Eigen::Vector3d ms =
          0.5 * (faces.SourceAt("endocanthion_left") + faces.SourceAt("endocanthion_right"));
      const Eigen::Vector3d mt =
          0.5 * (faces.TargetAt("endocanthion_left") + faces.TargetAt("endocanthion_right"));
      r.source = (faces.SourceAt(a) - ms).norm();
      r.target = (faces.TargetAt(a) - mt).norm();
    } else {
      r.measure = a + "-" + b;
      if (!source_lm.count(a) || !source_lm.count(b) || !target_lm.count(a) ||
          !target_lm.count(b)) {
        r.measure += " (missing: the face's ratio)";
        r.ratio = similarity.scale;
        return r;
      }
      r.source = (faces.SourceAt(a) - faces.SourceAt(b)).norm();
      r.target = (faces.TargetAt(a) - faces.TargetAt(b)).norm();
    }
    r.ratio = r.target / r.source;
    return r;
  };
  const RetargetRatio eyes = ratio_of("eyes", "endocanthion_left", "endocanthion_right", false);
  const RetargetRatio mouth = ratio_of("mouth", "cheilion_left", "cheilion_right", false);
  RetargetRatio nose = ratio_of("nose", "pronasale", "", true);
  const RetargetRatio nose_width =
      ratio_of("nose_width", "alar_curvature_left", "alar_curvature_right", false);
  if (nose_width.source > 0) {
    nose.measure += " x " + nose_width.measure;
    nose.ratio = std::sqrt(nose.ratio * nose_width.ratio);
  }
  RetargetRatio face;
  face.region = "face";
  face.measure = "similarity scale over the common landmarks";
  face.ratio = similarity.scale;
  return {eyes, mouth, nose, face};
}

// The regions' bumps on the target's neutral, each with its ratio.
Regions FindRegions(const Faces& faces, const Ratios& ratios, const RetargetOptions& options) {
  const std::map<std::string, int>& target_lm = faces.target_lm;
  const double target_en = faces.target_en;
  Regions regions;
  regions.face = ratios.face.ratio;
  for (const char* side : {"left", "right"}) {
    const Eigen::Vector3d en = faces.TargetAt(std::string("endocanthion_") + side);
    const std::string ex = std::string("exocanthion_") + side;
    const Eigen::Vector3d mid =
        0.5 * (faces.TargetAt("endocanthion_left") + faces.TargetAt("endocanthion_right"));
    const Eigen::Vector3d centre =
        target_lm.count(ex) ? Eigen::Vector3d(0.5 * (en + faces.TargetAt(ex)))
                            : Eigen::Vector3d(en + 0.7 * (en - mid));
    regions.bumps.push_back({centre, options.eye_inner * target_en, options.eye_outer * target_en,
                             ratios.eyes.ratio, "eyes"});
  }
  if (target_lm.count("cheilion_left") && target_lm.count("cheilion_right")) {
    const double width =
        (faces.TargetAt("cheilion_left") - faces.TargetAt("cheilion_right")).norm();
    regions.bumps.push_back(
        {0.5 * (faces.TargetAt("cheilion_left") + faces.TargetAt("cheilion_right")),
         options.mouth_inner * width, options.mouth_outer * width, ratios.mouth.ratio, "mouth"});
  }
  regions.bumps.push_back({faces.TargetAt("pronasale"), options.nose_inner * target_en,
                           options.nose_outer * target_en, ratios.nose.ratio, "nose"});
  return regions;
}

// The lids' axes: per eye, the rotation taking the source's palpebrale inferius -> superius
// direction (after the landmark rotation) onto the target's, faded out with the eye's bump.
struct LidTurn {
  Eigen::Vector3d centre;
  double inner, outer;
  Eigen::Quaterniond turn;
};

// The lid turn of each eye whose lid landmarks both faces name (with align_lids; into result).
std::vector<LidTurn> FindLidTurns(const Faces& faces, const Similarity& similarity,
                                  const Regions& regions, const RetargetOptions& options,
                                  RetargetResult* result) {
  const std::map<std::string, int>& source_lm = faces.source_lm;
  const std::map<std::string, int>& target_lm = faces.target_lm;
  std::vector<LidTurn> lid_turns;
  if (options.align_lids) {
    for (const char* side : {"left", "right"}) {
      const std::string sup = std::string("palpebrale_superius_") + side;
      const std::string inf = std::string("palpebrale_inferius_") + side;
      if (!source_lm.count(sup) || !source_lm.count(inf) || !target_lm.count(sup) ||
          !target_lm.count(inf)) {
        continue;
      }
      const Eigen::Vector3d us =
          similarity.rotation * (faces.SourceAt(sup) - faces.SourceAt(inf));
      const Eigen::Vector3d ut = faces.TargetAt(sup) - faces.TargetAt(inf);
      if (us.norm() <= 0.0 || ut.norm() <= 0.0) continue;
      const Regions::Bumped& eye = regions.bumps[side == std::string("left") ? 0 : 1];
      lid_turns.push_back({eye.centre, eye.inner, eye.outer,
                           Eigen::Quaterniond::FromTwoVectors(us, ut)});
      result->lid_turn_degrees.push_back(
          Eigen::AngleAxisd(lid_turns.back().turn).angle() * 180.0 / M_PI);
    }
  }
  return lid_turns;
}

// How a displacement at a target point is carried over from the source.
struct Transfer {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // the landmark rotation
  Regions regions;
  std::vector<LidTurn> lid_turns;
  // Region scale times the lids' turn times the landmark rotation, at a target point.
  Eigen::Matrix3d At(const Eigen::Vector3d& p) const {
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    for (const LidTurn& l : lid_turns) {
      const double g = PlateauBump((p - l.centre).norm(), l.inner, l.outer);
      if (g > 0.0) q = Eigen::Quaterniond::Identity().slerp(g, l.turn) * q;
    }
    return regions.At(p) * q.toRotationMatrix() * rotation;
  }
};

// The transfer of the faces: the landmark rotation, the region ratios and bumps, the lids' turns.
Transfer FindTransfer(const Faces& faces, const Similarity& similarity,
                      const RetargetOptions& options, RetargetResult* result) {
  Transfer transfer;
  transfer.rotation = similarity.rotation;
  const Ratios ratios = FindRatios(faces, similarity);
  result->ratios = {ratios.eyes, ratios.mouth, ratios.nose, ratios.face};
  transfer.regions = FindRegions(faces, ratios, options);
  transfer.lid_turns = FindLidTurns(faces, similarity, transfer.regions, options, result);
  return transfer;
}

// The feature points' neutrals on both faces and the matrix turning each one's displacement.
struct FeatureFrames {
  PositionsD source_rest, target_rest;  // one feature point a row
  std::vector<Eigen::Matrix3d> frame_of;
};

// Per feature point: its neutrals, its transfer matrix and its region scale (into result).
FeatureFrames FindFeatureFrames(const MeshSequence& seq, const Faces& faces,
                                const Triangles& target_triangles, const Transfer& transfer,
                                const RetargetOptions& options, RetargetResult* result) {
  const PositionsD& source_rest = faces.source_rest;
  const PositionsD& target_rest = faces.target_rest;
  const int nf = static_cast<int>(result->target_feature_vertices.size());
  const PositionsD target_normals = VertexNormals(target_triangles, target_rest);
  const PositionsD source_normals = VertexNormals(MeshTriangles(seq.topology()), source_rest);
  std::vector<Eigen::Matrix3d> frame_of(nf);
  result->feature_scale.resize(nf);
  PositionsD source_features_rest(nf, 3), target_features_rest(nf, 3);
  double scale_sum = 0.0;
  result->scale_min = 1e300;
  result->scale_max = -1e300;
  for (int i = 0; i < nf; ++i) {
    const int s = result->source_feature_vertices[i];
    const int t = result->target_feature_vertices[i];
    source_features_rest.row(i) = source_rest.row(s);
    target_features_rest.row(i) = target_rest.row(t);
    const Eigen::Vector3d ns = transfer.rotation * Row(source_normals, s);
    const Eigen::Vector3d nt = Row(target_normals, t);
    Eigen::Matrix3d align = Eigen::Matrix3d::Identity();
    if (options.align_normals && ns.norm() > 0.5 && nt.norm() > 0.5) {
      align = Eigen::Quaterniond::FromTwoVectors(ns, nt).toRotationMatrix();
    }
    const double scale = transfer.regions.At(Row(target_rest, t));
    result->feature_scale[i] = scale;
    frame_of[i] = align * transfer.At(Row(target_rest, t));
    scale_sum += scale;
    result->scale_min = std::min(result->scale_min, scale);
    result->scale_max = std::max(result->scale_max, scale);
  }
  result->scale_mean = scale_sum / nf;
  return {std::move(source_features_rest), std::move(target_features_rest), std::move(frame_of)};
}

// Per source frame: the head motion taken off (to_rest) and restored on the target.
struct Motion {
  FeatureTrajectories trajectories;  // the target's feature points
  std::vector<RigidTransform> to_rest_of, target_head_of;
};

// Carries every source frame's feature point motion over to the target's feature points.
Motion TransferFrames(const MeshSequence& seq, const Similarity& similarity,
                      const FeatureFrames& features, const RetargetResult& result) {
  const int nf = static_cast<int>(result.target_feature_vertices.size());
  const PositionsD& source_features_rest = features.source_rest;
  const PositionsD& target_features_rest = features.target_rest;
  const std::vector<Eigen::Matrix3d>& frame_of = features.frame_of;
  FeatureTrajectories trajectories;
  trajectories.vertices = result.target_feature_vertices;
  trajectories.sample_rate = seq.sample_rate();
  trajectories.frames.resize(seq.num_frames());
  std::vector<RigidTransform> to_rest_of(seq.num_frames()), target_head_of(seq.num_frames());
  {
    Progress progress("retarget: transferring frames", seq.num_frames());
    tbb::parallel_for(0, seq.num_frames(), [&](int f) {
      const auto frame = seq.Frame(f);
      PositionsD x(nf, 3);
      for (int i = 0; i < nf; ++i) {
        x.row(i) = frame.row(result.source_feature_vertices[i]).cast<double>();
      }
      // Source frame f -> its neutral head pose, and back (H = pose^-1).
      const RigidTransform to_rest =
          f == 0 ? RigidTransform() : FitRigidRobust(x, source_features_rest, 2);
      const RigidTransform head = to_rest.Inverse();
      // The head motion on the target: S H S^-1 (rotation conjugated, translation scaled).
      RigidTransform target_head;
      target_head.rotation = similarity.rotation * head.rotation * similarity.rotation.transpose();
      target_head.translation =
          similarity.Apply(head.Apply(similarity.Inverse(Eigen::Vector3d::Zero())));
      PositionsD y(nf, 3);
      for (int i = 0; i < nf; ++i) {
        const Eigen::Vector3d d = to_rest.Apply(Row(x, i)) - Row(source_features_rest, i);
        y.row(i) = target_head.Apply(Row(target_features_rest, i) + frame_of[i] * d).transpose();
      }
      trajectories.frames[f] = y;
      to_rest_of[f] = to_rest;
      target_head_of[f] = target_head;
      progress.Advance();
    });
  }
  return {std::move(trajectories), std::move(to_rest_of), std::move(target_head_of)};
}

// The target's edges for the RBF, cut along the lip and lid lines when asked and possible.
VertexAdjacency CutGraph(const RetargetTarget& target, const Faces& faces,
                         const RetargetOptions& options, RetargetResult* result) {
  VertexAdjacency graph = BuildAdjacency(target.mesh);
  if (options.cut) {
    GeodesicCutOptions o = options.cut_options;
    const std::vector<std::string> mouth = {"cheilion_left", "cheilion_right", "labiale_superius",
                                            "labiale_inferius"};
    const std::vector<std::string> eyes = {"endocanthion_left", "endocanthion_right",
                                           "exocanthion_left", "exocanthion_right"};
    auto has = [&](const std::vector<std::string>& names, std::string* missing) {
      for (const std::string& n : names) {
        if (!faces.target_lm.count(n)) *missing += (missing->empty() ? "" : ", ") + n;
      }
      return missing->empty();
    };
    std::string mouth_missing, eyes_missing;
    o.mouth = o.mouth && has(mouth, &mouth_missing);
    o.eyes = o.eyes && has(eyes, &eyes_missing);
    if (!mouth_missing.empty()) result->cut_note += "mouth not cut (no " + mouth_missing + ") ";
    if (!eyes_missing.empty()) result->cut_note += "eyes not cut (no " + eyes_missing + ")";
    if (o.mouth || o.eyes) {
      const GeodesicCut cut =
          FindMouthAndEyeCut(target.mesh, faces.target_rest, target.landmarks, o);
      graph = CutAdjacency(graph, cut);
      result->cut_mouth_edges = cut.mouth_edges;
      result->cut_eye_edges = cut.eye_edges;
    }
  } else {
    result->cut_note = "off";
  }
  return graph;
}

// Interpolates the target's every vertex from its feature points' trajectories (into result).
void InterpolateDense(const RetargetTarget& target, const Faces& faces,
                      const FeatureTrajectories& trajectories, const RetargetOptions& options,
                      RetargetResult* result) {
  const int nv_target = static_cast<int>(faces.target_rest.rows());
  const int nf = static_cast<int>(result->target_feature_vertices.size());
  LogInfo("retarget: dense motion of " + std::to_string(nv_target) + " target vertices from " +
          std::to_string(nf) + " feature points (RBF on the target's geometry)");
  const VertexAdjacency graph = CutGraph(target, faces, options, result);
  const RbfInterpolator rbf(target.mesh, faces.target_rest, result->target_feature_vertices,
                            options.rbf, graph);
  result->sequence = rbf.Reconstruct(trajectories);
}

// A target vertex covered by the warped source, with what its expected motion needs.
struct Covered {
  int vertex;
  int corners[3];
  Eigen::Vector3d barycentric;
  Eigen::Matrix3d transfer;  // region scale times the landmark rotation
  int region;                // 0 eyes, 1 mouth, -1 neither
};

// The target vertices whose closest point on the warped source is near and not on its border.
std::vector<Covered> CoveredVertices(const MeshSequence& seq, const Faces& faces,
                                     const PositionsD& warped, double max_projection,
                                     const Transfer& transfer) {
  const int nv_target = static_cast<int>(faces.target_rest.rows());
  const Triangles source_triangles = MeshTriangles(seq.topology());
  const SurfaceLocator warped_locator(source_triangles, warped);
  std::vector<Covered> covered;
  for (int t = 0; t < nv_target; ++t) {
    const Eigen::Vector3d p = Row(faces.target_rest, t);
    const SurfaceLocator::Hit hit = warped_locator.Closest(p);
    if (hit.distance > max_projection || hit.on_boundary) continue;
    Covered c;
    c.vertex = t;
    for (int k = 0; k < 3; ++k) c.corners[k] = source_triangles(hit.triangle, k);
    c.barycentric = hit.barycentric;
    c.transfer = transfer.At(p);
    c.region = -1;
    for (const Regions::Bumped& b : transfer.regions.bumps) {
      const std::string name = b.region;
      if ((p - b.centre).norm() <= b.inner && (name == "eyes" || name == "mouth")) {
        c.region = name == "eyes" ? 0 : 1;
      }
    }
    covered.push_back(c);
  }
  return covered;
}

// The covered vertices' motion in `retargeted` against the source's there, per region.
std::vector<RetargetDenseCheck> CheckDenseMotion(const MeshSequence& seq, const Faces& faces,
                                                 const std::vector<Covered>& covered,
                                                 const Motion& motion,
                                                 const MeshSequence& retargeted) {
  const PositionsD& source_rest = faces.source_rest;
  const PositionsD& target_rest = faces.target_rest;
  const std::vector<RigidTransform>& to_rest_of = motion.to_rest_of;
  const std::vector<RigidTransform>& target_head_of = motion.target_head_of;
  // Per frame: squared error and squared expected motion, by region (eyes, mouth, face).
  std::vector<std::array<double, 6>> sums(seq.num_frames());
  tbb::parallel_for(0, seq.num_frames(), [&](int f) {
    const auto frame = seq.Frame(f);
    const auto out = retargeted.Frame(f);
    std::array<double, 6> s{};
    for (const Covered& c : covered) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        const int v = c.corners[k];
        d += c.barycentric[k] *
             (to_rest_of[f].Apply(frame.row(v).cast<double>().transpose()) - Row(source_rest, v));
      }
      const Eigen::Vector3d moved = c.transfer * d;
      const Eigen::Vector3d expected = target_head_of[f].Apply(Row(target_rest, c.vertex) + moved);
      const double e2 = (out.row(c.vertex).cast<double>().transpose() - expected).squaredNorm();
      const double m2 = moved.squaredNorm();
      s[4] += e2;
      s[5] += m2;
      if (c.region >= 0) {
        s[2 * c.region] += e2;
        s[2 * c.region + 1] += m2;
      }
    }
    sums[f] = s;
  });
  std::array<double, 6> total_sums{};
  for (const auto& s : sums) {
    for (int k = 0; k < 6; ++k) total_sums[k] += s[k];
  }
  std::vector<RetargetDenseCheck> checks;
  const char* names[3] = {"eyes", "mouth", "face"};
  for (int r = 0; r < 3; ++r) {
    RetargetDenseCheck check;
    check.region = names[r];
    for (const Covered& c : covered) check.vertices += (r == 2 || c.region == r) ? 1 : 0;
    if (check.vertices == 0) continue;
    const double n = static_cast<double>(check.vertices) * seq.num_frames();
    check.rms_error = std::sqrt(total_sums[2 * r] / n);
    check.rms_motion = std::sqrt(total_sums[2 * r + 1] / n);
    check.relative = check.rms_motion > 0 ? check.rms_error / check.rms_motion : 0.0;
    checks.push_back(check);
  }
  return checks;
}

// The frame of d's largest |d(f) - d(0)| and that change d(f) - d(0) (the first frame on a tie).
void Peak(const std::vector<double>& d, int* frame, double* change) {
  *frame = 0;
  *change = 0.0;
  for (size_t f = 0; f < d.size(); ++f) {
    if (std::abs(d[f] - d[0]) > std::abs(*change)) {
      *change = d[f] - d[0];
      *frame = static_cast<int>(f);
    }
  }
}

// Each of kMeasures the target names, through the source and the retargeted performance.
std::vector<RetargetMeasure> MeasurePerformance(const MeshSequence& seq, const Faces& faces,
                                                const PositionsD& warped, const Regions& regions,
                                                const MeshSequence& retargeted) {
  const std::map<std::string, int>& source_lm = faces.source_lm;
  const std::map<std::string, int>& target_lm = faces.target_lm;
  const PositionsD& target_rest = faces.target_rest;
  std::vector<RetargetMeasure> measures;
  for (const MeasureSpec& m : kMeasures) {
    if (!target_lm.count(m.first) || !target_lm.count(m.second)) continue;
    RetargetMeasure r;
    r.name = m.name;
    r.first = m.first;
    r.second = m.second;
    const std::string names[2] = {m.first, m.second};
    for (int k = 0; k < 2; ++k) {
      r.target_vertices[k] = target_lm.at(names[k]);
      if (source_lm.count(names[k])) {
        r.source_vertices[k] = source_lm.at(names[k]);
      } else {  // the source vertex the correspondence puts nearest
        const Eigen::RowVector3d q = target_rest.row(r.target_vertices[k]);
        Eigen::Index nearest = 0;
        (warped.rowwise() - q).rowwise().squaredNorm().minCoeff(&nearest);
        r.source_vertices[k] = static_cast<int>(nearest);
      }
    }
    for (int f = 0; f < seq.num_frames(); ++f) {
      const auto a = seq.Frame(f);
      const auto b = retargeted.Frame(f);
      r.source_distance.push_back(
          (a.row(r.source_vertices[0]) - a.row(r.source_vertices[1])).cast<double>().norm());
      r.target_distance.push_back(
          (b.row(r.target_vertices[0]) - b.row(r.target_vertices[1])).cast<double>().norm());
    }
    Peak(r.source_distance, &r.source_peak_frame, &r.source_change);
    Peak(r.target_distance, &r.target_peak_frame, &r.target_change);
    {
      const auto& s = r.source_distance;
      const auto& t = r.target_distance;
      const bool plateau =
          std::abs(t[r.source_peak_frame] - t[0]) >= 0.99 * std::abs(r.target_change) &&
          std::abs(s[r.target_peak_frame] - s[0]) >= 0.99 * std::abs(r.source_change);
      r.peaks_agree = r.source_peak_frame == r.target_peak_frame || plateau;
    }
    r.expected_ratio = 0.5 * (regions.At(Row(target_rest, r.target_vertices[0])) +
                              regions.At(Row(target_rest, r.target_vertices[1])));
    r.agreement = r.source_change != 0.0
                      ? r.target_change / r.source_change / r.expected_ratio
                      : 0.0;
    measures.push_back(r);
  }
  return measures;
}

}  // namespace

RetargetResult Retarget(const RetargetSource& source, const RetargetTarget& target,
                        const RetargetOptions& options) {
  options.Check();
  const Stopwatch total;
  Stopwatch watch;
  RetargetResult result;
  result.landmarks_origin = target.landmarks_origin;
  result.nonrigid_icp = options.nonrigid_icp;
  const MeshSequence& seq = source.sequence;
  if (seq.num_frames() < 1) throw InvalidInput("retarget: the source sequence has no frames");
  const Faces faces = MatchLandmarks(source, target);
  result.common_landmarks = faces.common;

  // 1. Correspondence: similarity, then the thin-plate spline on what is left.
  Warp warp = WarpSource(faces, seq.num_vertices(), options, &result);
  if (options.nonrigid_icp) RefineWarp(seq, target, faces, options, &warp.warped, &result);
  const Triangles target_triangles = MeshTriangles(target.mesh);
  const double max_projection = options.max_projection * faces.target_en;
  ProjectFeaturePoints(source, faces, target_triangles, warp.warped, max_projection, &result);
  result.seconds_correspondence = watch.Seconds();

  // Ratios.
  watch = Stopwatch();
  const Transfer transfer = FindTransfer(faces, warp.similarity, options, &result);

  // 2-4. Transfer of the feature points' motion.
  const FeatureFrames features =
      FindFeatureFrames(seq, faces, target_triangles, transfer, options, &result);
  const Motion motion = TransferFrames(seq, warp.similarity, features, result);
  result.seconds_transfer = watch.Seconds();

  // 5. Dense motion of the target.
  watch = Stopwatch();
  InterpolateDense(target, faces, motion.trajectories, options, &result);
  result.seconds_dense = watch.Seconds();

  // The dense check: every covered target vertex against the source's motion at its counterpart.
  const std::vector<Covered> covered =
      CoveredVertices(seq, faces, warp.warped, max_projection, transfer);
  result.dense_checks = CheckDenseMotion(seq, faces, covered, motion, result.sequence);

  // The performance measures.
  result.measures = MeasurePerformance(seq, faces, warp.warped, transfer.regions, result.sequence);
  result.seconds_total = total.Seconds();
  return result;
}

std::string RetargetResult::ToText() const {
  std::ostringstream out;
  out << "retarget: " << sequence.num_vertices() << " target vertices, " << sequence.num_frames()
      << " frames, " << target_feature_vertices.size() << " feature points transferred";
  if (dropped_features > 0) out << " (" << dropped_features << " without a counterpart)";
  out << "\n";
  out << "  landmarks (" << landmarks_origin << "): " << common_landmarks.size() << " in common";
  out << "; similarity residual " << FormatFixed(similarity_rms, 2)
      << ", feature points to the target surface " << FormatFixed(projection_rms, 2) << " RMS ("
      << FormatFixed(projection_max, 2) << " max)";
  if (nonrigid_icp) out << ", non-rigid ICP " << FormatFixed(icp_rms, 2) << " RMS";
  out << "\n  ratios (target / source):";
  for (const RetargetRatio& r : ratios) out << " " << r.region << " " << FormatFixed(r.ratio, 3);
  out << "; per-point scale " << FormatFixed(scale_min, 3) << " .. " << FormatFixed(scale_max, 3);
  if (!lid_turn_degrees.empty()) {
    out << "; lid axes turned";
    for (double d : lid_turn_degrees) out << " " << FormatFixed(d, 1);
    out << " degrees";
  }
  out << "\n";
  for (const RetargetMeasure& m : measures) {
    out << "  " << m.name << ": peak frame " << m.source_peak_frame << " -> "
        << m.target_peak_frame << ", distance " << FormatFixed(m.source_distance.front(), 2)
        << " -> " << FormatFixed(m.source_distance[m.source_peak_frame], 2) << " on the source, "
        << FormatFixed(m.target_distance.front(), 2) << " -> "
        << FormatFixed(m.target_distance[m.target_peak_frame], 2) << " on the target, change "
        << FormatFixed(m.source_change, 2) << " -> " << FormatFixed(m.target_change, 2)
        << " (expected ratio " << FormatFixed(m.expected_ratio, 3)
        << ", agreement " << FormatFixed(m.agreement, 3) << ")"
        << (m.peaks_agree ? (m.source_peak_frame == m.target_peak_frame ? "" : ", peaks on a plateau")
                          : ", PEAKS DIFFER")
        << "\n";
  }
  if (!dense_checks.empty()) {
    out << "  dense motion against the source's, transferred vertex by vertex (RMS error / RMS "
           "motion):";
    for (const RetargetDenseCheck& d : dense_checks) {
      out << " " << d.region << " " << FormatFixed(d.rms_error, 3) << " / "
          << FormatFixed(d.rms_motion, 3) << " (" << FormatFixed(100.0 * d.relative, 1) << " %)";
    }
    out << "\n";
  }
  out << "  time: correspondence " << FormatFixed(seconds_correspondence, 1) << " s, transfer "
      << FormatFixed(seconds_transfer, 1) << " s, dense " << FormatFixed(seconds_dense, 1)
      << " s, total " << FormatFixed(seconds_total, 1) << " s\n";
  return out.str();
}

namespace {

std::string Default(const std::string& value, const std::string& fallback) {
  return value.empty() ? fallback : value;
}

nlohmann::json Vec(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }

}  // namespace

RetargetResult RunRetarget(const RetargetJob& job) {
  job.options.Check();
  job.glb.Check();
  const Stopwatch total;
  if (job.out_dir.empty()) throw InvalidInput("retarget: no output folder (--out)");
  if (job.target.empty()) throw InvalidInput("retarget: no target mesh (--target)");
  const std::string session = job.source;
  const bool default_sequence = job.sequence.empty();
  const std::string sequence_path =
      Default(job.sequence, SessionPath(session, SessionFile::kSequence));
  const std::string cache_path =
      default_sequence ? Default(job.cache, SessionPath(session, SessionFile::kSequenceCache))
                       : job.cache;
  const std::string landmarks_path =
      Default(job.source_landmarks, SessionPath(session, SessionFile::kLandmarks));
  const std::string points_path =
      Default(job.feature_points, SessionPath(session, SessionFile::kFeaturePoints));
  auto need = [&](const std::string& path, const std::string& what, const std::string& how) {
    if (!fs::exists(path)) {
      throw IoError("retarget: the source has no " + what + " (" + path + "): " + how);
    }
  };
  need(sequence_path, "tracked sequence", "run facecap reconstruct, or give --sequence");
  if (!cache_path.empty()) need(cache_path, "point cache", "run facecap reconstruct, or give --pc2");
  need(landmarks_path, "landmarks", "run facecap landmarks, or give --source-landmarks");
  need(points_path, "feature points", "run facecap select, or give --feature-points");
  need(job.target, "target mesh", "check --target");
  const OutputFolderOptions out_options{
      "retarget",
      job.force,
      {sequence_path, cache_path, landmarks_path, points_path, job.target, job.target_landmarks},
      false,
      job.out_flag};
  CheckOutputFolder(job.out_dir, out_options);

  LogInfo("retarget: reading the source " + sequence_path);
  RetargetSource source;
  source.sequence = LoadSequence(sequence_path, cache_path);
  source.landmarks = ReadLandmarks(landmarks_path);
  ResolveLandmarks(&source.landmarks, source.sequence.topology(), landmarks_path);
  source.feature_points = ReadFeaturePoints(points_path);
  // 1 mm, as `facecap export`: the selection ran on this sequence.
  CheckFeaturePointsFit(source.feature_points, source.sequence,
                        1.0 / source.feature_points.mm_per_unit, points_path, sequence_path);

  RetargetTarget target;
  target.mesh = ReadMesh(job.target);
  if (!job.target_landmarks.empty()) {
    target.landmarks = ReadLandmarks(job.target_landmarks);
    ResolveLandmarks(&target.landmarks, target.mesh, job.target_landmarks);
    target.landmarks_origin = "given";
  } else {
    MeshLandmarkOptions o;
    o.mm_per_unit = job.target_mm_per_unit;
    try {
      target.landmarks = FindMeshLandmarks(target.mesh, o).ToLandmarkSet();
    } catch (const InvalidInput& e) {
      throw InvalidInput("retarget: the target mesh " + job.target +
                         " has no usable landmarks (the mesh-only finder: " + e.what() +
                         "); give them with --target-landmarks");
    } catch (const TopologyError& e) {
      throw InvalidInput("retarget: the target mesh " + job.target +
                         " has no usable landmarks (" + e.what() +
                         "); give them with --target-landmarks");
    }
    target.landmarks_origin = "mesh-only";
  }
  for (const char* name : kRequired) {
    if (!target.landmarks.Find(name)) {
      std::vector<std::string> missing;
      for (const char* n : kRequired) {
        if (!target.landmarks.Find(n)) missing.push_back(n);
      }
      throw InvalidInput("retarget: the target landmarks " +
                         Default(job.target_landmarks, "(mesh-only)") + " lack " +
                         Names(missing) + " (retargeting needs endocanthion_left, "
                         "endocanthion_right and pronasale)");
    }
  }

  RetargetResult result = Retarget(source, target, job.options);
  const double mm_per_unit = target.landmarks.mm_per_unit.value_or(
      source.feature_points.mm_per_unit / result.face_scale);
  const double fps = job.frames_per_second > 0 ? job.frames_per_second
                                               : static_cast<double>(source.sequence.sample_rate());

  StagingFolder out(job.out_dir, out_options);
  WriteMesh(out.File(FileName(SessionFile::kTargetMesh)), result.sequence.FrameMesh(0));
  WriteSequencePc2(out.File(FileName(SessionFile::kTargetCache)), result.sequence);
  const GlbStats glb = WriteGlb(out.File("target.glb"), result.sequence, mm_per_unit, fps, job.glb);
  {
    FeaturePointsFile file;
    file.requested = static_cast<int>(result.target_feature_vertices.size());
    file.strategy = "retarget";
    file.source_strategy = source.feature_points.strategy;
    file.mm_per_unit = mm_per_unit;
    const PositionsD rest = MeshPositions(target.mesh);
    std::map<int, const FeaturePointEntry*> by_vertex;
    for (const FeaturePointEntry& e : source.feature_points.points) by_vertex[e.vertex] = &e;
    for (size_t i = 0; i < result.target_feature_vertices.size(); ++i) {
      const int t = result.target_feature_vertices[i];
      const FeaturePointEntry& e = *by_vertex.at(result.source_feature_vertices[i]);
      FeaturePointEntry p;
      p.vertex = t;
      p.role = e.role;
      p.segment = e.segment;
      p.source_vertex = e.vertex;
      p.scale = result.feature_scale[i];
      p.name = e.name;
      p.position = Row(rest, t);
      file.points.push_back(p);
    }
    WriteFeaturePoints(out.File(FileName(SessionFile::kFeaturePoints)), file);
  }
  {
    nlohmann::json j;
    j["source"] = {{"session", session},
                   {"sequence", sequence_path},
                   {"cache", cache_path},
                   {"landmarks", landmarks_path},
                   {"feature_points", points_path},
                   {"vertices", source.sequence.num_vertices()},
                   {"frames", source.sequence.num_frames()},
                   {"feature_point_count", source.feature_points.points.size()}};
    j["target"] = {{"mesh", job.target},
                   {"landmarks", job.target_landmarks.empty() ? "mesh-only" : job.target_landmarks},
                   {"vertices", result.sequence.num_vertices()},
                   {"mm_per_unit", mm_per_unit}};
    nlohmann::json correspondences = nlohmann::json::array();
    const PositionsD source_rest = source.sequence.Frame(0).cast<double>();
    const PositionsD target_rest = MeshPositions(target.mesh);
    for (const std::string& name : result.common_landmarks) {
      const int s = source.landmarks.Find(name)->vertex;
      const int t = target.landmarks.Find(name)->vertex;
      correspondences.push_back({{"name", name},
                                 {"source_vertex", s},
                                 {"source_position", Vec(Row(source_rest, s))},
                                 {"target_vertex", t},
                                 {"target_position", Vec(Row(target_rest, t))}});
    }
    j["landmark_correspondences"] = correspondences;
    j["landmarks_origin"] = result.landmarks_origin;
    nlohmann::json ratios = nlohmann::json::array();
    for (const RetargetRatio& r : result.ratios) {
      ratios.push_back({{"region", r.region},
                        {"measure", r.measure},
                        {"source", r.source},
                        {"target", r.target},
                        {"ratio", r.ratio}});
    }
    j["ratios"] = ratios;
    j["per_point_scale"] = {
        {"min", result.scale_min}, {"mean", result.scale_mean}, {"max", result.scale_max}};
    j["fit"] = {{"similarity_scale", result.face_scale},
                {"similarity_rms", result.similarity_rms},
                {"thin_plate_spline", result.common_landmarks.size() >= 5},
                {"nonrigid_icp", result.nonrigid_icp},
                {"icp_rms", result.icp_rms},
                {"projection_rms", result.projection_rms},
                {"projection_max", result.projection_max},
                {"snap_rms", result.snap_rms},
                {"feature_points", result.target_feature_vertices.size()},
                {"dropped_feature_points", result.dropped_features},
                {"cut_mouth_edges", result.cut_mouth_edges},
                {"cut_eye_edges", result.cut_eye_edges},
                {"cut_note", result.cut_note},
                {"units", "target units"}};
    nlohmann::json measures = nlohmann::json::array();
    for (const RetargetMeasure& m : result.measures) {
      measures.push_back({{"name", m.name},
                          {"landmarks", {m.first, m.second}},
                          {"source_vertices", {m.source_vertices[0], m.source_vertices[1]}},
                          {"target_vertices", {m.target_vertices[0], m.target_vertices[1]}},
                          {"source_peak_frame", m.source_peak_frame},
                          {"target_peak_frame", m.target_peak_frame},
                          {"peaks_agree", m.peaks_agree},
                          {"source_change", m.source_change},
                          {"target_change", m.target_change},
                          {"expected_ratio", m.expected_ratio},
                          {"agreement", m.agreement},
                          {"source_distance", m.source_distance},
                          {"target_distance", m.target_distance}});
    }
    j["measures"] = measures;
    nlohmann::json dense = nlohmann::json::array();
    for (const RetargetDenseCheck& d : result.dense_checks) {
      dense.push_back({{"region", d.region},
                       {"vertices", d.vertices},
                       {"rms_error", d.rms_error},
                       {"rms_motion", d.rms_motion},
                       {"relative", d.relative}});
    }
    j["dense_check"] = dense;
    j["lid_turn_degrees"] = result.lid_turn_degrees;
    j["options"] = {{"nonrigid_icp", job.options.nonrigid_icp},
                    {"align_normals", job.options.align_normals},
                    {"align_lids", job.options.align_lids},
                    {"eye_inner", job.options.eye_inner},
                    {"eye_outer", job.options.eye_outer},
                    {"mouth_inner", job.options.mouth_inner},
                    {"mouth_outer", job.options.mouth_outer},
                    {"nose_inner", job.options.nose_inner},
                    {"nose_outer", job.options.nose_outer},
                    {"tps_regularization", job.options.tps_regularization},
                    {"max_projection", job.options.max_projection},
                    {"rbf_kernel", RbfKernelName(job.options.rbf.kernel)},
                    {"cut", job.options.cut},
                    {"rbf_support", job.options.rbf.support},
                    {"rbf_regularization", job.options.rbf.regularization}};
    j["glb"] = {{"keys", glb.num_keys}, {"bytes", glb.file_bytes}, {"frames_per_second", fps}};
    result.seconds_total = total.Seconds();
    j["seconds"] = {{"correspondence", result.seconds_correspondence},
                    {"transfer", result.seconds_transfer},
                    {"dense", result.seconds_dense},
                    {"total", result.seconds_total}};
    WriteJsonWithTimings(out.File(FileName(SessionFile::kRetargetReport)), j, 1);
  }
  out.Commit();
  return result;
}

}  // namespace facecap
