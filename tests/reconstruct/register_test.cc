// Non-rigid registration (reconstruct/register.h) against ground truth. A synthetic performance of
// the canonical face (synth/expressions.h: jaw drop and smile ramping up) is posed on two
// refinements of the face with different topologies; the frames the algorithm sees come from the
// other refinement (and are decimated differently per frame), so it never sees a correspondence,
// while the test knows where each template vertex belongs: at its own posed position.
//
// Built twice: register_test (the default run) and register_slow_test (label slow, compiled
// with FACECAP_SLOW_TESTS: the 8 k vertex template over 6 frames, printing every figure).
#include "reconstruct/register.h"

#include <gtest/gtest.h>

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"

namespace facecap {
namespace {

const CanonicalFace& Canonical() {
  static const CanonicalFace face = LoadCanonicalFace();
  return face;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  const size_t k = std::min(values.size() - 1, size_t(std::floor(p / 100.0 * values.size())));
  std::nth_element(values.begin(), values.begin() + long(k), values.end());
  return values[k];
}

double Rms(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v * v;
  return values.empty() ? 0.0 : std::sqrt(sum / values.size());
}

// Removes vertices by quadric-error half-edge collapses down to `vertices`; the vertices that
// remain do not move, so they stay on the original surface.
Mesh Decimate(Mesh mesh, int vertices) {
  OpenMesh::Decimater::DecimaterT<Mesh> decimater(mesh);
  OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
  decimater.add(quadric);
  decimater.initialize();
  decimater.decimate_to(size_t(vertices));
  mesh.garbage_collection();
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// A performance meshed twice

struct PerformanceSpec {
  int template_vertices = 1900;  // RefineFace picks the nearest reachable count (1 833)
  int target_vertices = 5600;    // 5 425, another topology of the same face
  // Each target frame is decimated to this share of its vertices, minus 3 % per frame modulo 3,
  // so that consecutive frames have different topologies too (1 = not decimated).
  double decimate_to = 0.85;
  int frames = 3;
  double jaw_drop = 0.5;  // weights at the last frame, ramping linearly from 0 at frame 0
  double smile = 0.8;
};

struct Performance {
  PerformanceSpec spec;
  Mesh template_mesh;                  // frame 0 of the truth: what the algorithm starts from
  MeshSequence truth;                  // the template's vertices through the performance
  std::vector<Mesh> targets;           // frame f, meshed independently (targets[0] is the template)
  std::vector<int> landmark_vertices;  // template vertices of detector-like landmarks
};

// Canonical vertices where a landmark detector puts its points (in the manner of the 68-point
// model): lip contours, jaw line, nose, eye corners and lids, brows. RefineFace keeps the
// canonical ids, so these are template vertex ids too.
const std::vector<int>& LandmarkCanonicalIds() {
  static const std::vector<int> ids = {61,  291, 0,   17,  13,  14,  78,  308, 40,
                                       270, 91,  321, 37,  267, 84,  314,            // lips
                                       152, 172, 397, 136, 365, 150, 379, 58,  288,  // jaw
                                       1,   4,   98,  327, 168, 6,   2,              // nose
                                       33,  133, 362, 263, 159, 145, 386, 374,       // eyes
                                       70,  105, 107, 336, 334, 300};                // brows
  return ids;
}

Performance MakePerformance(const PerformanceSpec& spec) {
  // No relief: RefineFace limits its relief's wavelength by the mesh's edge length, so two
  // resolutions would carry different relief, i.e. not be the same surface.
  const RefinedFace a = RefineFace(Canonical(), spec.template_vertices, 1, 0.0, 0.0);
  const RefinedFace b = RefineFace(Canonical(), spec.target_vertices, 1, 0.0, 0.0);
  const ExpressionModel model_a(a), model_b(b);
  const int last = spec.frames - 1;
  const Timeline timeline = KeyframeTimeline({{0, "jaw_drop", 0.0},
                                              {last, "jaw_drop", spec.jaw_drop},
                                              {0, "lip_corner_puller_left", 0.0},
                                              {last, "lip_corner_puller_left", spec.smile},
                                              {0, "lip_corner_puller_right", 0.0},
                                              {last, "lip_corner_puller_right", spec.smile}},
                                             spec.frames, "register_test");
  Performance p;
  p.spec = spec;
  p.truth = Perform(model_a, timeline);
  p.template_mesh = p.truth.FrameMesh(0);
  const MeshSequence on_b = Perform(model_b, timeline);
  p.targets.resize(size_t(spec.frames));
  p.targets[0] = p.template_mesh;
  for (int f = 1; f < spec.frames; ++f) {
    Mesh target = on_b.FrameMesh(f);
    if (spec.decimate_to < 1.0) {
      const double share = spec.decimate_to - 0.03 * (f % 3);
      target = Decimate(target, int(share * target.n_vertices()));
    }
    p.targets[size_t(f)] = target;
  }
  p.landmark_vertices = LandmarkCanonicalIds();
  return p;
}

// Landmarks of frame f: the true positions of the landmark vertices with Gaussian noise of
// sigma_mm per coordinate (what a triangulated 2D detector gives).
std::vector<RegistrationLandmark> NoisyLandmarks(const Performance& p, int f, double sigma_mm) {
  std::mt19937 random(1000u + uint32_t(f));
  std::normal_distribution<double> noise(0.0, sigma_mm);
  std::vector<RegistrationLandmark> landmarks;
  for (int v : p.landmark_vertices) {
    RegistrationLandmark l;
    l.vertex = v;
    l.target_position = p.truth.Frame(f).row(v).cast<double>().transpose();
    for (int k = 0; k < 3; ++k) l.target_position[k] += noise(random);
    landmarks.push_back(l);
  }
  return landmarks;
}

FrameSource SourceOf(const Performance& p, double landmark_sigma_mm = -1.0) {
  FrameSource source;
  source.num_frames = int(p.targets.size());
  source.mesh = [&p](int f) { return p.targets[size_t(f)]; };
  if (landmark_sigma_mm >= 0) {
    source.landmarks = [&p, landmark_sigma_mm](int f) {
      return NoisyLandmarks(p, f, landmark_sigma_mm);
    };
  }
  return source;
}

// Accuracy of frame f of a registration against the truth.
struct FrameErrors {
  // |registered vertex - its true position| (mm) over all template vertices.
  double correspondence_rms_mm = 0, correspondence_p95_mm = 0, correspondence_max_mm = 0;
  // Distance of the registered vertices to the target surface (mm), where the closest point
  // is not on the target's boundary (beyond it the template has nothing to lie on).
  double surface_rms_mm = 0, surface_p95_mm = 0;
  // How far the true positions themselves lie from the target surface: the floor that the
  // two meshings of one face impose.
  double truth_surface_rms_mm = 0;
  // RMS of the true motion since frame 0, and the share of it the registration found:
  // sum (registered - rest) . (truth - rest) / sum |truth - rest|^2.
  double motion_rms_mm = 0, motion_found = 0;
};

FrameErrors Measure(const Performance& p, const MeshSequence& registered, int f) {
  const PositionsD got = registered.Frame(f).cast<double>();
  const PositionsD truth = p.truth.Frame(f).cast<double>();
  const PositionsD rest = p.truth.Frame(0).cast<double>();
  const Mesh& target = p.targets[size_t(f)];
  const SurfaceLocator surface(MeshTriangles(target), MeshPositions(target));
  std::vector<double> error, distance, truth_distance;
  for (Eigen::Index v = 0; v < got.rows(); ++v) {
    error.push_back((got.row(v) - truth.row(v)).norm());
    const SurfaceLocator::Hit hit = surface.Closest(got.row(v).transpose());
    if (!hit.on_boundary) distance.push_back(hit.distance);
    truth_distance.push_back(surface.Closest(truth.row(v).transpose()).distance);
  }
  FrameErrors e;
  e.correspondence_rms_mm = Rms(error);
  e.correspondence_p95_mm = Percentile(error, 95);
  e.correspondence_max_mm = *std::max_element(error.begin(), error.end());
  e.surface_rms_mm = Rms(distance);
  e.surface_p95_mm = Percentile(distance, 95);
  e.truth_surface_rms_mm = Rms(truth_distance);
  e.motion_rms_mm = std::sqrt((truth - rest).rowwise().squaredNorm().mean());
  e.motion_found = ((got - rest).array() * (truth - rest).array()).sum() /
                   std::max((truth - rest).squaredNorm(), 1e-300);
  return e;
}

// Prints the registration's own figures and the errors against the truth, frame by frame.
std::vector<FrameErrors> MeasureAll(const Performance& p, const SequenceRegistration& r,
                                    const std::string& title) {
  std::printf("%s: template %d vertices, %d frames\n%s", title.c_str(), r.sequence.num_vertices(),
              r.sequence.num_frames(), r.ToText().c_str());
  std::printf(
      "  frame  motion  found  corr RMS  corr p95  corr max  surf RMS  surf p95  truth-surf\n");
  std::vector<FrameErrors> errors(1);
  for (int f = 1; f < r.sequence.num_frames(); ++f) {
    const FrameErrors e = Measure(p, r.sequence, f);
    std::printf("  %5d  %6.3f  %5.3f  %8.3f  %8.3f  %8.3f  %8.4f  %8.4f  %10.4f\n", f,
                e.motion_rms_mm, e.motion_found, e.correspondence_rms_mm, e.correspondence_p95_mm,
                e.correspondence_max_mm, e.surface_rms_mm, e.surface_p95_mm,
                e.truth_surface_rms_mm);
    errors.push_back(e);
  }
  return errors;
}

#ifndef FACECAP_SLOW_TESTS

// ---------------------------------------------------------------------------------------------
// Closest points

TEST(SurfaceLocator, FindsTheClosestPointOfEveryTriangleExactly) {
  // The canonical face (468 vertices): long thin triangles and a mouth sheet, the worst case for
  // sample-based search; one triangle made huge on top.
  Mesh mesh = Canonical().mesh;
  const Triangles triangles = MeshTriangles(mesh);
  PositionsD positions = MeshPositions(mesh);
  positions.row(triangles(0, 0)) += Eigen::RowVector3d(0, 0, 40);  // a spike: one large triangle
  const SurfaceLocator locator(triangles, positions);
  std::mt19937 random(7);
  std::uniform_real_distribution<double> box(-90.0, 90.0);
  int boundary_hits = 0;
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3d query(box(random), box(random), box(random) * 0.5);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
      // Brute force: the closest point of triangle f by dense barycentric sampling is an upper
      // bound; the exact one comes from projecting onto the plane and the edges.
      const Eigen::Vector3d a = positions.row(triangles(f, 0)), b = positions.row(triangles(f, 1)),
                            c = positions.row(triangles(f, 2));
      const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
      const Eigen::Vector3d in_plane = query - n * n.dot(query - a);
      const Eigen::Vector3d e0 = b - a, e1 = c - a, w = in_plane - a;
      const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1);
      const double det = d00 * d11 - d01 * d01;
      const double v = (d11 * e0.dot(w) - d01 * e1.dot(w)) / det;
      const double u = (d00 * e1.dot(w) - d01 * e0.dot(w)) / det;
      if (v >= 0 && u >= 0 && u + v <= 1) best = std::min(best, (query - in_plane).norm());
      for (const auto& [p0, p1] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
        const double t = std::clamp((query - p0).dot(p1 - p0) / (p1 - p0).squaredNorm(), 0.0, 1.0);
        best = std::min(best, (query - (p0 + t * (p1 - p0))).norm());
      }
    }
    const SurfaceLocator::Hit hit = locator.Closest(query);
    ASSERT_NEAR(hit.distance, best, 1e-9 * (1 + best)) << "query " << query.transpose();
    EXPECT_NEAR((hit.point - query).norm(), hit.distance, 1e-9 * (1 + best));
    const Eigen::Vector3d from_barycentric =
        hit.barycentric[0] * positions.row(triangles(hit.triangle, 0)).transpose() +
        hit.barycentric[1] * positions.row(triangles(hit.triangle, 1)).transpose() +
        hit.barycentric[2] * positions.row(triangles(hit.triangle, 2)).transpose();
    EXPECT_LT((from_barycentric - hit.point).norm(), 1e-9);
    boundary_hits += hit.on_boundary ? 1 : 0;
  }
  // Queries far outside the face's outline end on the boundary; those above the face do not.
  EXPECT_GT(boundary_hits, 200);
  EXPECT_LT(boundary_hits, 1900);
  const Eigen::Vector3d above_nose =
      positions.row(kCanonicalPronasale).transpose() + Eigen::Vector3d(0, 0, 5);
  EXPECT_FALSE(locator.Closest(above_nose).on_boundary);
  EXPECT_NEAR(locator.Closest(above_nose).distance, 5.0, 0.5);
}

TEST(SurfaceLocator, RefusesBadInput) {
  const Mesh& mesh = Canonical().mesh;
  EXPECT_THROW(SurfaceLocator(Triangles(0, 3), MeshPositions(mesh)), InvalidInput);
  PositionsD positions = MeshPositions(mesh);
  positions(5, 1) = std::nan("");
  EXPECT_THROW(SurfaceLocator(MeshTriangles(mesh), positions), InvalidInput);
  Triangles triangles = MeshTriangles(mesh);
  triangles(0, 0) = 9999;
  EXPECT_THROW(SurfaceLocator(triangles, MeshPositions(mesh)), InvalidInput);
}

// ---------------------------------------------------------------------------------------------
// Options

TEST(NonrigidIcpOptions, CheckNamesTheBadField) {
  auto message = [](const NonrigidIcpOptions& o) {
    try {
      o.Check();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message(NonrigidIcpOptions()), "");
  NonrigidIcpOptions o;
  o.stiffness = {1.0, 2.0};
  EXPECT_NE(message(o).find("stiffness[1] = 2"), std::string::npos) << message(o);
  o = {};
  o.stiffness = {};
  EXPECT_NE(message(o).find("stiffness"), std::string::npos);
  o = {};
  o.max_distance_mm = 0;
  EXPECT_NE(message(o).find("max_distance_mm = 0"), std::string::npos) << message(o);
  o = {};
  o.max_normal_angle_deg = 200;
  EXPECT_NE(message(o).find("max_normal_angle_deg = 200"), std::string::npos);
  o = {};
  o.mm_per_unit = -1;
  EXPECT_NE(message(o).find("mm_per_unit = -1"), std::string::npos);
  o = {};
  o.max_iterations_per_stiffness = 0;
  EXPECT_NE(message(o).find("max_iterations_per_stiffness = 0"), std::string::npos);
  o = {};
  o.landmark_weight = std::nan("");
  EXPECT_NE(message(o).find("landmark_weight"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// One registration

// The ~1.9 k vertex face, and the ~5.4 k one (another topology of the same surface).
const RefinedFace& CoarseFace() {
  static const RefinedFace face = RefineFace(Canonical(), 1900, 1, 0.0, 0.0);
  return face;
}
const RefinedFace& FinerFace() {
  static const RefinedFace face = RefineFace(Canonical(), 5600, 1, 0.0, 0.0);
  return face;
}

RigidTransform HeadMotion() {
  RigidTransform t;
  t.rotation = Eigen::AngleAxisd(4.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
                   .toRotationMatrix();
  t.translation = Eigen::Vector3d(2.0, -3.0, 1.5);
  return t;
}

Mesh Moved(Mesh mesh, const RigidTransform& t) {
  for (const auto v : mesh.vertices()) mesh.point(v) = t.Apply(mesh.point(v));
  return mesh;
}

TEST(RegisterNonrigid, RecoversRigidHeadMotionAcrossMeshings) {
  // A rigid motion is what the rigid pre-alignment and the stiff first steps must find: the
  // head turned by 4 degrees and moved by 3.9 mm, the target meshed with 3x the vertices.
  const Mesh& template_mesh = CoarseFace().mesh;
  const RigidTransform motion = HeadMotion();
  const Mesh target = Moved(FinerFace().mesh, motion);
  const NonrigidIcpResult r = RegisterNonrigid(template_mesh, {}, target, NonrigidIcpOptions());
  std::vector<double> error;
  const PositionsD rest = MeshPositions(template_mesh);
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    error.push_back(
        (r.positions.row(v).transpose() - motion.Apply(rest.row(v).transpose())).norm());
  }
  std::printf(
      "rigid motion: correspondence RMS %.4f mm, p95 %.4f mm, max %.4f mm; surface RMS "
      "%.4f mm; kept %.1f %%; rigid fit off by %.3f deg\n",
      Rms(error), Percentile(error, 95), *std::max_element(error.begin(), error.end()),
      r.rms_distance_mm, r.kept_percent(),
      Eigen::AngleAxisd(r.rigid.rotation * motion.rotation.transpose()).angle() * 180 / M_PI);
  // Measured: 0.135 mm RMS, 0.26 mm p95, 0.39 mm max, of which ~0.085 mm RMS is the two
  // meshings' disagreement (subdividing to different levels smooths the canonical face
  // differently; see the sequence tests' truth-surf column); surface 0.002 mm RMS; the
  // point-to-plane rigid fit within 0.015 degrees (point-to-point ICP stopped 0.7 degrees off:
  // a face turning about its vertical axis slides along itself).
  EXPECT_LT(Rms(error), 0.2);
  EXPECT_LT(Percentile(error, 95), 0.35);
  EXPECT_LT(r.rms_distance_mm, 0.01);
  EXPECT_GT(r.kept_percent(), 95.0);
  EXPECT_LT(Eigen::AngleAxisd(r.rigid.rotation * motion.rotation.transpose()).angle() * 180 / M_PI,
            0.1);
}

TEST(RegisterNonrigid, RefusesMeshesThatDoNotOverlap) {
  RigidTransform far;
  far.translation = Eigen::Vector3d(0, 0, 400);  // the target 40 cm away (or in other units)
  const Mesh target = Moved(FinerFace().mesh, far);
  NonrigidIcpOptions options;
  options.rigid_iterations = 0;
  try {
    RegisterNonrigid(CoarseFace().mesh, {}, target, options);
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("within 5 mm"), std::string::npos) << message;
    EXPECT_NE(message.find("median distance 3"), std::string::npos) << message;
    EXPECT_NE(message.find("different frames or units"), std::string::npos) << message;
  }
}

TEST(RegisterNonrigid, RefusesBadInput) {
  const Mesh& mesh = CoarseFace().mesh;
  const NonrigidIcpOptions options;
  std::vector<RegistrationLandmark> landmarks(1);
  landmarks[0].vertex = int(mesh.n_vertices());
  EXPECT_THROW(RegisterNonrigid(mesh, {}, mesh, options, landmarks), InvalidInput);
  landmarks[0].vertex = 0;
  landmarks[0].target_position.x() = std::nan("");
  EXPECT_THROW(RegisterNonrigid(mesh, {}, mesh, options, landmarks), InvalidInput);
  PositionsD positions = MeshPositions(mesh);
  EXPECT_THROW(RegisterNonrigid(mesh, positions.topRows(10), mesh, options), InvalidInput);
  positions(3, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(RegisterNonrigid(mesh, positions, mesh, options), InvalidInput);
  NonrigidIcpOptions bad;
  bad.stiffness = {0.1, 0.5};
  EXPECT_THROW(RegisterNonrigid(mesh, {}, mesh, bad), InvalidInput);
}

TEST(RegisterNonrigid, LeavesATemplateOnItsOwnSurfaceWhereItIs) {
  // Registering a mesh onto itself must not move it: every correspondence is the vertex itself,
  // under either edge weighting and data weighting.
  const Mesh& mesh = CoarseFace().mesh;
  NonrigidIcpOptions other;
  other.edge_weighting = EdgeWeighting::kCotangent;
  other.area_weighted_data = true;
  for (const NonrigidIcpOptions& options : {NonrigidIcpOptions(), other}) {
    const NonrigidIcpResult r = RegisterNonrigid(mesh, {}, mesh, options);
    const double moved =
        std::sqrt((r.positions - MeshPositions(mesh)).rowwise().squaredNorm().mean());
    EXPECT_LT(moved, 1e-6);
    EXPECT_LT(r.rms_distance_mm, 1e-6);
    EXPECT_EQ(r.num_vertices, int(mesh.n_vertices()));
    // Only the outline's vertices are rejected (their closest points lie on the boundary).
    EXPECT_GT(r.kept_percent(), 90.0);
  }
}

// ---------------------------------------------------------------------------------------------
// Sequences

const Performance& DefaultPerformance() {
  static const Performance p = MakePerformance(PerformanceSpec());
  return p;
}

TEST(RegisterSequence, FollowsAPerformanceOnIndependentMeshes) {
  const Performance& p = DefaultPerformance();
  const SequenceRegistration r = RegisterSequence(SourceOf(p), SequenceRegistrationOptions());
  ASSERT_EQ(r.sequence.num_frames(), p.spec.frames);
  ASSERT_EQ(r.sequence.num_vertices(), int(p.template_mesh.n_vertices()));
  ASSERT_EQ(int(r.frames.size()), p.spec.frames);
  // Frame 0 is the template itself, exactly.
  EXPECT_EQ((r.sequence.Frame(0) - p.truth.Frame(0)).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_EQ(r.sequence.topology().n_faces(), p.template_mesh.n_faces());
  for (int f = 1; f < p.spec.frames; ++f) {
    EXPECT_NE(p.targets[size_t(f)].n_vertices(), p.targets[size_t(f) - 1].n_vertices());
  }
  const std::vector<FrameErrors> e = MeasureAll(p, r, "geometry only");
  // Measured (template 1 833 vertices, targets 4 448 and 4 285 vertices, 2 steps to a jaw drop
  // of 0.5 and a smile of 0.8: 2.2 and 4.4 mm RMS of motion):
  //   surface distance 0.027 / 0.033 mm RMS, 0.013 / 0.016 mm p95 (the registration's own
  //   figure over kept correspondences: 0.006 mm), 98 % kept;
  //   correspondence 1.06 / 2.07 mm RMS, p95 2.5 / 4.9 mm, 59 % of the motion found: motion
  //   along the surface is seen only through the shape it changes (see register.h), so the
  //   error grows with every frame of sliding. Bounds: ~15 % above these.
  for (int f = 1; f < p.spec.frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_LT(e[size_t(f)].surface_rms_mm, 0.05);
    EXPECT_LT(e[size_t(f)].surface_p95_mm, 0.025);
    EXPECT_LT(r.frames[size_t(f)].rms_distance_mm, 0.015);
    EXPECT_GT(r.frames[size_t(f)].kept_percent, 95.0);
    // Far better than not following at all (error = motion), every frame.
    EXPECT_LT(e[size_t(f)].correspondence_rms_mm, 0.55 * e[size_t(f)].motion_rms_mm);
    EXPECT_GT(e[size_t(f)].motion_found, 0.5);
  }
  const FrameErrors& last = e.back();
  EXPECT_LT(last.correspondence_rms_mm, 2.4);
  EXPECT_LT(last.correspondence_p95_mm, 5.6);
  // The two meshings of one face agree to 0.085 mm RMS (the chords of 1 833 vertices): the
  // errors above are the registration's, not the test's.
  EXPECT_LT(last.truth_surface_rms_mm, 0.1);
}

TEST(RegisterSequence, LandmarksPinDownTheSliding) {
  // 46 detector-like landmarks per frame with 0.5 mm of noise per coordinate.
  const Performance& p = DefaultPerformance();
  const SequenceRegistration r = RegisterSequence(SourceOf(p, 0.5), SequenceRegistrationOptions());
  const std::vector<FrameErrors> e = MeasureAll(p, r, "with landmarks");
  // Measured: correspondence 0.62 / 1.17 mm RMS (p95 1.33 / 2.53 mm, against 1.06 / 2.07 and
  // 2.5 / 4.9 without landmarks), 87 % of the motion found; surface 0.075 / 0.067 mm RMS but
  // 0.017 / 0.020 mm p95 (a landmark pulls its own vertex off the surface by its noise).
  const FrameErrors& last = e.back();
  EXPECT_LT(last.correspondence_rms_mm, 1.35);
  EXPECT_LT(last.correspondence_p95_mm, 2.9);
  EXPECT_GT(last.motion_found, 0.8);
  EXPECT_LT(last.surface_rms_mm, 0.1);
  EXPECT_LT(last.surface_p95_mm, 0.03);
  for (int f = 1; f < p.spec.frames; ++f) EXPECT_GT(r.frames[size_t(f)].kept_percent, 95.0);
}

TEST(RegisterSequence, NamesTheFrameThatFails) {
  const Performance& p = DefaultPerformance();
  FrameSource source = SourceOf(p);
  source.num_frames = 2;
  source.name = [](int f) { return "take/f" + std::to_string(f) + ".ply"; };
  const Mesh far = Moved(p.targets[1], [] {
    RigidTransform t;
    t.translation = Eigen::Vector3d(300, 0, 0);
    return t;
  }());
  source.mesh = [&p, &far](int f) { return f == 1 ? far : p.targets[size_t(f)]; };
  try {
    RegisterSequence(source, SequenceRegistrationOptions());
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()).rfind("take/f1.ply (frame 1): ", 0), 0u) << e.what();
  }
  FrameSource empty;
  EXPECT_THROW(RegisterSequence(empty, SequenceRegistrationOptions()), InvalidInput);
}

#else  // FACECAP_SLOW_TESTS

TEST(RegisterSequenceSlow, EightThousandVerticesOverSixFrames) {
  PerformanceSpec spec;
  spec.template_vertices = 8000;  // 7 257
  spec.target_vertices = 12000;   // 12 178
  spec.frames = 6;
  const Performance p = MakePerformance(spec);
  const SequenceRegistration geometry =
      RegisterSequence(SourceOf(p), SequenceRegistrationOptions());
  const std::vector<FrameErrors> g = MeasureAll(p, geometry, "geometry only");
  const SequenceRegistration landmarks =
      RegisterSequence(SourceOf(p, 0.5), SequenceRegistrationOptions());
  const std::vector<FrameErrors> l = MeasureAll(p, landmarks, "with landmarks (0.5 mm noise)");
  // Measured (template 7 257 vertices, targets 9 620-10 351, 5 steps to 4.4 mm RMS of motion):
  // geometry only: surface 0.004-0.007 mm RMS, p95 0.008 mm in every frame; correspondence
  // 0.39 / 0.79 / 1.18 / 1.54 / 1.90 mm RMS (p95 4.45 mm at the end), 64 % of the motion found;
  // with landmarks (46, 0.5 mm noise): 0.33 / 0.53 / 0.70 / 0.93 / 1.19 mm RMS (p95 2.7 mm),
  // 85 % found. Two meshings' floor: 0.023 mm RMS.
  for (int f = 1; f < spec.frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    EXPECT_LT(g[size_t(f)].surface_rms_mm, 0.02);
    EXPECT_LT(g[size_t(f)].surface_p95_mm, 0.02);
    EXPECT_LT(g[size_t(f)].correspondence_rms_mm, 0.5 * g[size_t(f)].motion_rms_mm);
    EXPECT_LT(l[size_t(f)].correspondence_rms_mm, g[size_t(f)].correspondence_rms_mm);
  }
  EXPECT_LT(g.back().correspondence_rms_mm, 2.2);
  EXPECT_LT(l.back().correspondence_rms_mm, 1.35);
}

#endif  // FACECAP_SLOW_TESTS

}  // namespace
}  // namespace facecap
