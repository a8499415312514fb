// Retargeting (animate/retarget.h) onto the canonical face with other proportions at another
// resolution (synth/target_face.h): the goal for the mouth opening and the eye closure
// peak on the source's frames, with the source's magnitudes times the anthropometric ratio within
// 10 %) and the errors of item 8 (a target without usable landmarks, a source without feature
// points or landmarks: one line, nothing written).
#include "animate/retarget.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/mesh_io.h"
#include "core/synthetic_surfaces.h"
#include "interpolate/sensor_placement.h"
#include "reconstruct/register.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"
#include "synth/synth_session.h"
#include "synth/target_face.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

// The names the landmarks stage writes for a session (landmarks/landmarks_stage.cc).
const char* const kSessionLandmarks[] = {
    "endocanthion_left",        "endocanthion_right",        "exocanthion_left",
    "exocanthion_right",        "pronasale",                 "cheilion_left",
    "cheilion_right",           "labiale_superius",          "labiale_inferius",
    "palpebrale_superius_right", "palpebrale_inferius_right", "palpebrale_superius_left",
    "palpebrale_inferius_left"};

// 24 frames: the jaw opens to its peak at frame 6, both eyes close to their peak at frame 16.
Timeline JawAndEyes() {
  return KeyframeTimeline({{0, "jaw_drop", 0.0},
                           {6, "jaw_drop", 0.8},
                           {12, "jaw_drop", 0.0},
                           {10, "eye_closure_left", 0.0},
                           {16, "eye_closure_left", 1.0},
                           {22, "eye_closure_left", 0.0},
                           {10, "eye_closure_right", 0.0},
                           {16, "eye_closure_right", 0.9},
                           {22, "eye_closure_right", 0.0}},
                          24, "jaw_and_eyes");
}

struct SmallSource {
  RefinedFace face;
  RetargetSource source;
};

// The canonical face at ~2 000 vertices performing JawAndEyes() with a small head motion (up to
// 4 degrees and 3 mm), the session's landmark names, feature points = landmarks + farthest points.
SmallSource MakeSmallSource(const CanonicalFace& canonical, int points) {
  SmallSource s;
  s.face = RefineFace(canonical, 2000, 1);
  const ExpressionModel model(s.face);
  MeshSequence performed = Perform(model, JawAndEyes());
  for (int f = 0; f < performed.num_frames(); ++f) {
    const double a = 4.0 * M_PI / 180.0 * std::sin(M_PI * f / 23.0);
    const Eigen::Matrix3f r =
        Eigen::AngleAxisf(static_cast<float>(a), Eigen::Vector3f(0.3f, 1.0f, 0.1f).normalized())
            .toRotationMatrix();
    const Eigen::RowVector3f t(static_cast<float>(3.0 * a / 0.07), 0.0f, 1.0f * f / 23.0f);
    Eigen::Map<PositionsF> x = performed.MutableFrame(f);
    if (f > 0) x = (x * r.transpose()).rowwise() + t;
  }
  s.source.sequence = performed;
  s.source.landmarks.mm_per_unit = 1.0;
  std::vector<int> fixed;
  for (const char* name : kSessionLandmarks) {
    for (const auto& [n, id] : SynthCanonicalLandmarks()) {
      if (n != name) continue;
      Landmark l;
      l.name = n;
      l.vertex = s.face.canonical_to_refined[id];
      l.position = performed.Frame(0).row(l.vertex).cast<double>().transpose();
      s.source.landmarks.landmarks.push_back(l);
      fixed.push_back(l.vertex);
    }
  }
  // The lid and inner lip contours (MediaPipe ids, mirrored), both eyes: the sharpest edges, which
  // the paper's segment-edge points sample on a real selection (farthest points alone at 300 of
  // 2 000 vertices leave the lids so sparse that the source's own RBF reconstruction from them
  // keeps only 55 % of the eye closure, docs/retarget.md).
  for (int id : {246, 161, 160, 159, 158, 157, 173, 33, 7, 163, 144, 145, 153, 154, 155, 133, 78,
                 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 95, 88, 178, 87, 14, 317, 402, 318,
                 324}) {
    for (int c : {id, CanonicalMirror(id)}) {
      const int v = s.face.canonical_to_refined[c];
      if (std::find(fixed.begin(), fixed.end(), v) == fixed.end()) fixed.push_back(v);
    }
  }
  const PositionsD rest = MeshPositions(s.face.mesh);
  std::vector<int> vertices = fixed;
  PadWithFarthestPoints(BuildAdjacency(s.face.mesh), rest, points, &vertices);
  s.source.feature_points.strategy = "farthest";
  for (size_t i = 0; i < vertices.size(); ++i) {
    FeaturePointEntry e;
    e.vertex = vertices[i];
    const size_t landmarks = std::size(kSessionLandmarks);
    e.role = i < landmarks ? "landmark" : i < fixed.size() ? "edge" : "farthest";
    if (i < landmarks) e.name = kSessionLandmarks[i];
    s.source.feature_points.points.push_back(e);
  }
  return s;
}

TargetFaceOptions OtherProportions() {
  TargetFaceOptions o;
  o.vertices = 6000;
  o.intercanthal_width = 1.10;
  o.mouth_width = 1.15;
  o.face_height = 1.08;
  o.rotation_deg = Eigen::Vector3d(5, 25, -3);
  o.translation_mm = Eigen::Vector3d(20, -10, 400);
  return o;
}

double Distance(const Eigen::Map<const PositionsF>& x, int a, int b) {
  return (x.row(a) - x.row(b)).cast<double>().norm();
}

// The largest |d(f) - d(0)| and its frame.
std::pair<int, double> Peak(const MeshSequence& s, int a, int b) {
  const double d0 = Distance(s.Frame(0), a, b);
  std::pair<int, double> best{0, 0.0};
  for (int f = 0; f < s.num_frames(); ++f) {
    const double c = Distance(s.Frame(f), a, b) - d0;
    if (std::abs(c) > std::abs(best.second)) best = {f, c};
  }
  return best;
}

TEST(TargetFaceTest, ProportionsHoldAndExpressionsPlaceOnIt) {
  const CanonicalFace canonical = LoadCanonicalFace();
  const TargetFace t = MakeTargetFace(canonical, OtherProportions());
  const FaceProportions& p = t.proportions;
  const FaceProportions& c = t.canonical_proportions;
  EXPECT_NEAR(p.intercanthal_mm / c.intercanthal_mm, 1.10, 1e-6);
  EXPECT_NEAR(p.mouth_width_mm / c.mouth_width_mm, 1.15, 1e-6);
  EXPECT_NEAR(p.nose_width_mm / c.nose_width_mm, 1.0, 1e-6);
  EXPECT_NEAR(p.nose_length_mm / c.nose_length_mm, 1.0, 1e-6);
  EXPECT_NEAR(p.face_height_mm / c.face_height_mm, 1.08, 1e-6);
  // The landmarks are the mesh's vertices in the world frame, and the warp maps the rest of the
  // face frame onto the target (the true correspondence).
  const PositionsD world = MeshPositions(t.mesh);
  ASSERT_EQ(t.landmarks.landmarks.size(), TargetFaceLandmarks().size());
  for (const Landmark& l : t.landmarks.landmarks) {
    EXPECT_LT((*l.position - world.row(l.vertex).transpose()).norm(), 1e-9) << l.name;
  }
  const RefinedFace same = RefineFace(canonical, 6000, 2);
  const PositionsD rest = MeshPositions(same.mesh);
  for (int v = 0; v < rest.rows(); v += 97) {
    const Eigen::Vector3d q =
        t.world_from_face.Apply(t.warp.Apply(rest.row(v).transpose()));
    EXPECT_LT((q - world.row(v).transpose()).norm(), 1e-9) << v;
  }
  // The warp folds nothing: every triangle keeps its orientation.
  const Triangles tri = MeshTriangles(t.face_frame_mesh);
  const PositionsD warped = MeshPositions(t.face_frame_mesh);
  int flipped = 0;
  for (int f = 0; f < tri.rows(); ++f) {
    auto normal = [&](const PositionsD& x) {
      return Eigen::Vector3d((x.row(tri(f, 1)) - x.row(tri(f, 0)))
                                 .cross(x.row(tri(f, 2)) - x.row(tri(f, 0))));
    };
    if (normal(rest).dot(normal(warped)) <= 0.0) ++flipped;
  }
  EXPECT_EQ(flipped, 0);
  // The same expressions act on the target: the jaw opens it.
  const MeshSequence own = PerformTargetFace(t, JawAndEyes());
  const auto ls = t.landmarks.Find("labiale_superius")->vertex;
  const auto li = t.landmarks.Find("labiale_inferius")->vertex;
  EXPECT_EQ(Peak(own, ls, li).first, 6);
  EXPECT_GT(Peak(own, ls, li).second, 5.0);

  TargetFaceOptions bad;
  bad.mouth_width = 1.6;
  EXPECT_THROW(bad.Check(), InvalidInput);
}

// One TEST for the expensive fixture (the goal), with SCOPED_TRACE sections.
TEST(RetargetTest, KeepsThePerformanceOnAFaceWithOtherProportions) {
  const CanonicalFace canonical = LoadCanonicalFace();
  const SmallSource small = MakeSmallSource(canonical, 300);
  const TargetFace face = MakeTargetFace(canonical, OtherProportions());
  RetargetTarget target;
  target.mesh = face.mesh;
  target.landmarks = face.landmarks;

  RetargetResult result;
  {
    SCOPED_TRACE("retarget with the defaults (non-rigid ICP, geodesic cut)");
    result = Retarget(small.source, target, RetargetOptions());
    ASSERT_EQ(result.sequence.num_vertices(), static_cast<int>(face.mesh.n_vertices()));
    ASSERT_EQ(result.sequence.num_frames(), 24);
    EXPECT_GE(static_cast<int>(result.target_feature_vertices.size()), 290);
    // The anthropometric ratios are the target generator's.
    for (const RetargetRatio& r : result.ratios) {
      if (r.region == "eyes") {
        EXPECT_NEAR(r.ratio, 1.10, 0.01);
      } else if (r.region == "mouth") {
        EXPECT_NEAR(r.ratio, 1.15, 0.01);
      }
    }
    EXPECT_GT(result.cut_mouth_edges, 0);
    EXPECT_GT(result.cut_eye_edges, 0);
    std::printf("%s", result.ToText().c_str());
  }
  {
    SCOPED_TRACE("the goal: peaks on the source's frames, magnitudes times the ratio within 10 %");
    ASSERT_EQ(result.measures.size(), 3u);
    for (const RetargetMeasure& m : result.measures) {
      SCOPED_TRACE(m.name);
      EXPECT_EQ(m.source_peak_frame, m.name == "mouth_opening" ? 6 : 16);
      EXPECT_EQ(m.target_peak_frame, m.source_peak_frame);
      EXPECT_TRUE(m.peaks_agree);
      EXPECT_GT(std::abs(m.source_change), m.name == "mouth_opening" ? 5.0 : 3.0);
      EXPECT_NEAR(m.agreement, 1.0, 0.10);
      // The region's scale at those points is the region's ratio.
      EXPECT_NEAR(m.expected_ratio, m.name == "mouth_opening" ? 1.15 : 1.10, 0.02);
    }
  }
  {
    SCOPED_TRACE("against the target making the same expressions itself");
    // The expression library's motions are millimetres placed by landmarks, not scaled with the
    // face: the target's own jaw drop and lid closure are about the source's, so only the timing
    // compares (the whole curve, not only its peak).
    const MeshSequence own = PerformTargetFace(face, JawAndEyes());
    for (const RetargetMeasure& m : result.measures) {
      SCOPED_TRACE(m.name);
      const auto [frame, change] = Peak(own, m.target_vertices[0], m.target_vertices[1]);
      std::vector<double> d;
      for (int f = 0; f < own.num_frames(); ++f) {
        d.push_back(Distance(own.Frame(f), m.target_vertices[0], m.target_vertices[1]));
      }
      const Eigen::Map<const Eigen::VectorXd> a(d.data(), d.size());
      const Eigen::Map<const Eigen::VectorXd> b(m.target_distance.data(), m.target_distance.size());
      const Eigen::VectorXd ac = a.array() - a.mean(), bc = b.array() - b.mean();
      const double correlation = ac.dot(bc) / (ac.norm() * bc.norm());
      std::printf("%s: retargeted %.2f mm at frame %d, own expressions %.2f mm at frame %d, "
                  "source %.2f mm; correlation of the curves %.4f\n",
                  m.name.c_str(), m.target_change, m.target_peak_frame, change, frame,
                  m.source_change, correlation);
      EXPECT_EQ(frame, m.target_peak_frame);
      EXPECT_GT(correlation, 0.98);
    }
  }
  {
    SCOPED_TRACE("what the non-rigid ICP and the cut buy");
    // Correspondence truth: a source vertex's rest position in the face frame, warped as the
    // target was, on the target surface.
    const SurfaceLocator locator(MeshTriangles(face.mesh), MeshPositions(face.mesh));
    const PositionsD source_rest = MeshPositions(small.face.mesh);
    const PositionsD target_rest = MeshPositions(face.mesh);
    auto error = [&](const RetargetResult& r) {
      double ss = 0.0;
      for (size_t i = 0; i < r.target_feature_vertices.size(); ++i) {
        const Eigen::Vector3d truth = locator
                                          .Closest(face.world_from_face.Apply(face.warp.Apply(
                                              source_rest.row(r.source_feature_vertices[i]).transpose())))
                                          .point;
        ss += (target_rest.row(r.target_feature_vertices[i]).transpose() - truth).squaredNorm();
      }
      return std::sqrt(ss / r.target_feature_vertices.size());
    };
    RetargetOptions no_icp, no_cut;
    no_icp.nonrigid_icp = false;
    no_cut.cut = false;
    const RetargetResult without_icp = Retarget(small.source, target, no_icp);
    const RetargetResult without_cut = Retarget(small.source, target, no_cut);
    const double e_icp = error(result), e_plain = error(without_icp);
    std::printf("feature point correspondence error: %.3f mm RMS with ICP, %.3f mm without\n",
                e_icp, e_plain);
    EXPECT_LT(e_icp, 1.2);
    EXPECT_LT(e_icp, 0.7 * e_plain);
    for (size_t k = 0; k < result.dense_checks.size(); ++k) {
      std::printf("dense check %s: %.1f %% (defaults), %.1f %% (no ICP), %.1f %% (no cut)\n",
                  result.dense_checks[k].region.c_str(), 100 * result.dense_checks[k].relative,
                  100 * without_icp.dense_checks[k].relative,
                  100 * without_cut.dense_checks[k].relative);
    }
    for (size_t k = 0; k < result.measures.size(); ++k) {
      std::printf("%s agreement: %.3f (defaults), %.3f (no ICP), %.3f (no cut)\n",
                  result.measures[k].name.c_str(), result.measures[k].agreement,
                  without_icp.measures[k].agreement, without_cut.measures[k].agreement);
    }
  }
}

TEST(RetargetTest, MissingLandmarksAreOneLineNamingThem) {
  const CanonicalFace canonical = LoadCanonicalFace();
  const SmallSource small = MakeSmallSource(canonical, 60);
  TargetFaceOptions o;
  o.vertices = 2000;
  const TargetFace face = MakeTargetFace(canonical, o);
  RetargetTarget target;
  target.mesh = face.mesh;
  for (const Landmark& l : face.landmarks.landmarks) {
    if (l.name != "endocanthion_right") target.landmarks.landmarks.push_back(l);
  }
  try {
    Retarget(small.source, target, RetargetOptions());
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("target landmarks lack endocanthion_right"),
              std::string::npos)
        << e.what();
  }
  RetargetSource no_nose = small.source;
  no_nose.landmarks.landmarks.erase(no_nose.landmarks.landmarks.begin() + 4);  // pronasale
  target.landmarks = face.landmarks;
  try {
    Retarget(no_nose, target, RetargetOptions());
    FAIL() << "no error";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("source landmarks lack pronasale"), std::string::npos)
        << e.what();
  }
}

// The command line: a sphere as the target, a session without feature points.
TEST(RetargetCliTest, UnusableInputsAreOneLineAndNothingWritten) {
  testing::TempDir dir;
  const CanonicalFace canonical = LoadCanonicalFace();
  const SmallSource small = MakeSmallSource(canonical, 60);
  const std::string session = dir.File("s");
  fs::create_directories(session + "/reconstruct");
  fs::create_directories(session + "/landmarks");
  WriteMesh(session + "/reconstruct/sequence.ply", small.source.sequence.FrameMesh(0));
  WriteSequencePc2(session + "/reconstruct/sequence.pc2", small.source.sequence);
  WriteLandmarks(session + "/landmarks/landmarks.json", small.source.landmarks);
  TargetFaceOptions o;
  o.vertices = 2000;
  o.mouth_width = 1.1;
  const TargetFace face = MakeTargetFace(canonical, o);
  WriteTargetFace(face, dir.File("face.ply"), dir.File("face.json"));
  WriteMesh(dir.File("sphere.ply"), MakeIcosphere(60.0, 4).mesh);

  std::string out;
  const std::string common = "retarget --source " + session + " --out " + dir.File("out");
  EXPECT_EQ(testing::RunFacecap(common + " --target " + dir.File("face.ply") +
                                    " --target-landmarks " + dir.File("face.json") + " -q",
                                &out),
            1);
  EXPECT_NE(out.find("run facecap select"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_FALSE(fs::exists(dir.File("out")));

  // With feature points, the sphere has no landmarks.
  fs::create_directories(session + "/select");
  nlohmann::json doc;
  doc["points"] = nlohmann::json::array();
  for (const FeaturePointEntry& e : small.source.feature_points.points) {
    doc["points"].push_back({{"vertex", e.vertex}, {"role", e.role}});
  }
  std::ofstream(session + "/select/feature_points.json") << doc.dump();
  EXPECT_EQ(testing::RunFacecap(common + " --target " + dir.File("sphere.ply") + " -q", &out),
            1);
  EXPECT_NE(out.find("has no usable landmarks"), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_FALSE(fs::exists(dir.File("out")));

  // The face with its landmarks: the whole folder.
  EXPECT_EQ(testing::RunFacecap(common + " --target " + dir.File("face.ply") +
                                    " --target-landmarks " + dir.File("face.json") + " -q",
                                &out),
            0)
      << out;
  for (const char* f : {"target.ply", "target.pc2", "target.glb", "retarget.json",
                        "feature_points.json"}) {
    EXPECT_TRUE(fs::exists(dir.File("out") + "/" + f)) << f;
  }
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir.File("out/retarget.json")));
  EXPECT_EQ(j["measures"].size(), 3u);
  const MeshSequence result =
      LoadSequence(dir.File("out/target.ply"), dir.File("out/target.pc2"));
  EXPECT_EQ(result.num_frames(), 24);
  EXPECT_EQ(result.num_vertices(), static_cast<int>(face.mesh.n_vertices()));
}

}  // namespace
}  // namespace facecap
