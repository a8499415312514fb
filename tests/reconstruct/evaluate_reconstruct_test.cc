// Evaluation of reconstruct (reconstruct/evaluate_reconstruct.h) on a small synthetic session that
// went through the real capture stage, with FAKE reconstruct/ folders written from the ground
// truth carried into capture's world: the exact truth measures zero; a known offset along the
// normals shows as geometry error and as drift, but not as footpoint drift; a known sliding along
// the surface shows as drift with zero geometry error (drift measures correspondence, not surface
// distance); a frame mapping off by one is seen; bad sessions are refused with one line and nothing
// written.
#include "reconstruct/evaluate_reconstruct.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/capture_stage.h"
#include "capture/sync.h"
#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/image.h"
#include "core/mesh_io.h"
#include "core/sequence.h"
#include "synth/synth_session.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

namespace fs = std::filesystem;

// 3 cameras at 320x240 (calibrated to ~1 mm: enough, the fakes are built with the same
// alignment), a 6-frame jaw drop so that frames differ, 2 000 vertices.
SynthOptions Session() {
  SynthOptions o;
  o.vertices = 2000;
  o.texture_size = 512;
  o.rig.camera_count = 3;
  o.rig.width = 320;
  o.rig.height = 240;
  o.supersample = 1;
  o.frames = 6;
  o.timeline_yaml =
      "keyframes:\n  - {frame: 0, field: jaw_drop, weight: 0}\n"
      "  - {frame: 5, field: jaw_drop, weight: 1}\n";
  o.heldout_frames = 0;
  o.calibration_frames = 36;
  o.lead_in_frames = 5;
  o.flash_frame = 3;
  o.max_offset_frames = 2;
  o.seed = 3;
  return o;
}

// A fake reconstruct/ folder: `frames[i]` (true world, #V by 3) is tracked frame i, synchronized
// frame first_frame + i; the reference mesh is frames[0]. Positions are carried into capture's
// world with calibrated_from_truth.
void WriteFakeReconstruction(const std::string& session, const Mesh& topology,
                             const std::vector<PositionsD>& frames, int first_frame,
                             const RigidTransform& calibrated_from_truth,
                             const nlohmann::json& extra = nlohmann::json::object()) {
  const std::string dir = session + "/reconstruct";
  fs::remove_all(dir);
  fs::create_directories(dir);
  MeshSequence sequence(topology);
  sequence.Clear();
  for (const PositionsD& truth : frames) {
    PositionsD p(truth.rows(), 3);
    for (Eigen::Index v = 0; v < truth.rows(); ++v) {
      p.row(v) = calibrated_from_truth.Apply(truth.row(v).transpose()).transpose();
    }
    sequence.AddFrame(p.cast<float>());
  }
  WriteMesh(dir + "/reference.ply", sequence.FrameMesh(0));
  WriteMesh(dir + "/sequence.ply", sequence.FrameMesh(0));
  PointCache cache;
  cache.num_points = sequence.num_vertices();
  cache.start_frame = static_cast<float>(first_frame);
  cache.num_samples = sequence.num_frames();
  for (int f = 0; f < sequence.num_frames(); ++f) {
    const auto frame = sequence.Frame(f);
    cache.xyz.insert(cache.xyz.end(), frame.data(), frame.data() + frame.size());
  }
  WritePc2(dir + "/sequence.pc2", cache);
  nlohmann::json j = {
      {"first_frame", first_frame},
      {"frame_count", static_cast<int>(frames.size())},
      {"reference_frame", first_frame},
      {"vertices", sequence.num_vertices()},
      {"seconds", {{"reference", 2.0}, {"tracking", 1.5}, {"total", 3.5}, {"per_frame", 0.3}}}};
  j.update(extra);
  WriteTextAtomically(dir + "/reconstruct.json", j.dump(2));
}

// The session every check below shares: synthesized, run through the real capture stage, with
// the ground truth's rig aligned to capture's. Building it takes most of this file's time (~7 s),
// and ctest (gtest_discover_tests) runs every TEST in a process of its own, so it is built once,
// in the single TEST that runs all the checks on it (EvaluateReconstructTest.OnACapturedSession).
class CapturedSession {
 public:
  CapturedSession() : session_(dir_.File("s")) {
    RunSynthSession(Session(), session_);
    RunCaptureStage(session_);
    truth_ = LoadSequence(session_ + "/ground_truth/sequence.ply",
                          session_ + "/ground_truth/sequence.pc2");
    const RigidTransform truth_from_calibrated =
        AlignRigs(ReadRigYaml(session_ + "/capture/rig.yaml"),
                  ReadRigYaml(session_ + "/ground_truth/rig.yaml"));
    calibrated_from_truth_ = truth_from_calibrated.Inverse();
    std::ifstream in(session_ + "/ground_truth/sync.json");
    const nlohmann::json sync = nlohmann::json::parse(in);
    const nlohmann::json& cam0 = sync["face"]["cameras"][0];
    truth_offset_ =
        cam0["first_performance_video_frame"].get<int>() - cam0["flash_video_frame"].get<int>();
  }
  CapturedSession(const CapturedSession&) = delete;
  CapturedSession& operator=(const CapturedSession&) = delete;

  const std::string& session() const { return session_; }
  const MeshSequence& truth() const { return truth_; }
  const RigidTransform& calibrated_from_truth() const { return calibrated_from_truth_; }
  int truth_offset() const { return truth_offset_; }
  std::string File(const std::string& name) const { return dir_.File(name); }

  std::vector<PositionsD> TrueFrames() const {
    std::vector<PositionsD> frames;
    for (int f = 0; f < truth_.num_frames(); ++f) {
      frames.push_back(truth_.Frame(f).cast<double>());
    }
    return frames;
  }
  // Replaces the session's reconstruct/ folder with a fake of `frames`.
  void WriteFake(const std::vector<PositionsD>& frames, int first_frame,
                 const nlohmann::json& extra = nlohmann::json::object()) const {
    WriteFakeReconstruction(session_, truth_.topology(), frames, first_frame,
                            calibrated_from_truth_, extra);
  }
  // A copy of the session (without videos) to break.
  std::string Copy(const std::string& name) const {
    const std::string copy = dir_.File(name);
    fs::remove_all(copy);
    fs::create_directories(copy);
    for (const char* part : {"session.yaml", "capture", "ground_truth", "reconstruct"}) {
      fs::copy(session_ + "/" + part, copy + "/" + part, fs::copy_options::recursive);
    }
    return copy;
  }

 private:
  testing::TempDir dir_;
  std::string session_;
  MeshSequence truth_;
  RigidTransform calibrated_from_truth_;
  int truth_offset_ = 0;
};

TEST(AlignRigsTest, RecoversAKnownRigidTransform) {
  const CameraRig truth = MakeArcRig();
  RigidTransform truth_from_calibrated;
  truth_from_calibrated.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1.0, 0.2).normalized()).toRotationMatrix();
  truth_from_calibrated.translation = Eigen::Vector3d(120.0, -40.0, 510.0);
  // x_cam = R_true x_true + t_true with x_true = T x_cal: R_cal = R_true T.R, t_cal = R_true T.t
  // + t_true.
  CameraRig calibrated = truth;
  for (Camera& c : calibrated.cameras) {
    c.t = c.R * truth_from_calibrated.translation + c.t;
    c.R = c.R * truth_from_calibrated.rotation;
  }
  double rms = -1;
  const RigidTransform found = AlignRigs(calibrated, truth, 100.0, &rms);
  EXPECT_TRUE(found.rotation.isApprox(truth_from_calibrated.rotation, 1e-9));
  EXPECT_LT((found.translation - truth_from_calibrated.translation).norm(), 1e-7);
  EXPECT_LT(rms, 1e-7);

  // A camera moved by 2 mm: the fit spreads it, the residual shows it.
  calibrated.cameras[1].t += calibrated.cameras[1].R * Eigen::Vector3d(2.0, 0, 0);
  AlignRigs(calibrated, truth, 100.0, &rms);
  EXPECT_GT(rms, 0.3);
  EXPECT_LT(rms, 2.0);

  calibrated.cameras[2].name = "camXX";
  try {
    AlignRigs(calibrated, truth);
    FAIL() << "mismatched names were accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("camXX"), std::string::npos) << e.what();
  }
}

TEST(DistanceStatsTest, RmsNearestRankPercentileMaxAndSignedMean) {
  std::vector<double> d, s;
  for (int i = 1; i <= 20; ++i) {
    d.push_back(i);
    s.push_back(i % 2 ? -i : i);
  }
  const DistanceStats stats = ComputeDistanceStats(d, s);
  EXPECT_EQ(stats.count, 20);
  EXPECT_NEAR(stats.rms_mm, std::sqrt(2870.0 / 20.0), 1e-12);  // sum of squares 1..20 = 2870
  EXPECT_EQ(stats.p95_mm, 19.0);                               // rank ceil(0.95 * 20) = 19
  EXPECT_EQ(stats.max_mm, 20.0);
  EXPECT_NEAR(stats.mean_signed_mm, 0.5, 1e-12);  // (-1 + 2 - 3 + ... + 20) / 20 = 10 / 20
  EXPECT_EQ(ComputeDistanceStats({}).count, 0);
  EXPECT_THROW(ComputeDistanceStats({1.0, 2.0}, {1.0}), InvalidInput);
}

void TheExactTruthMeasuresZero(const CapturedSession& cs) {
  cs.WriteFake(cs.TrueFrames(), cs.truth_offset());
  const ReconstructEvaluation r = EvaluateReconstruct(cs.session());
  ASSERT_EQ(r.cameras.size(), 3u);
  EXPECT_EQ(r.truth_offset, cs.truth_offset());
  EXPECT_EQ(r.frame_count, cs.truth().num_frames());
  for (const CameraEvaluation& c : r.cameras) {
    EXPECT_EQ(c.sync_error_frames, 0) << c.name;  // the flash gives the exact zero frames
    // Real calibration at 320x240 (capture_stage_test measured 0.55-1.14 mm there): non-zero,
    // but of that order.
    EXPECT_GT(c.reprojection_rms_px, 0.0) << c.name;
    EXPECT_LT(c.centre_error_mm, 3.0) << c.name;
    EXPECT_LT(c.rotation_error_deg, 0.5) << c.name;
    EXPECT_LT(std::abs(c.focal_error_percent), 2.0) << c.name;
  }
  // Float positions (~100 mm, 24-bit mantissa: ~1e-5 mm) are all that separates them.
  EXPECT_LT(r.reference_geometry.max_mm, 1e-3);
  EXPECT_LT(r.tracked_geometry.max_mm, 1e-3);
  EXPECT_LT(r.reference_geometry_refit.max_mm, 1e-3);
  EXPECT_LT(r.refit_rotation_deg, 1e-3);
  ASSERT_EQ(r.frames.size(), size_t(cs.truth().num_frames()));
  for (size_t i = 0; i < r.frames.size(); ++i) {
    EXPECT_EQ(r.frames[i].truth_frame, int(i));
    EXPECT_EQ(r.frames[i].frame, cs.truth_offset() + int(i));
    EXPECT_LT(r.frames[i].drift.max_mm, 1e-3) << "frame " << i;
  }
  EXPECT_LT(r.last_drift.rms_mm, 1e-3);
  // Three cameras over 70 degrees see most of the face; all of what they see is covered.
  EXPECT_GT(r.seen_area_fraction, 0.5);
  EXPECT_LT(r.seen_area_fraction, 1.0);
  EXPECT_GT(r.coverage, 0.999);
  ASSERT_TRUE(r.seconds_per_frame.has_value());
  EXPECT_EQ(*r.seconds_per_frame, 0.3);
  // The goal table: geometry, drift and time pass; nothing is left unreported here.
  ASSERT_EQ(r.goals.size(), 6u);
  for (const GoalCheck& g : r.goals) EXPECT_TRUE(g.reported) << g.figure;
  EXPECT_TRUE(r.goals[2].pass && r.goals[3].pass && r.goals[4].pass && r.goals[5].pass);
  ::testing::Test::RecordProperty("alignment_rms_mm", std::to_string(r.alignment_rms_mm));
  ::testing::Test::RecordProperty("reference_geometry_max_mm",
                                  std::to_string(r.reference_geometry.max_mm));
  std::cout << r.ToText();
}

void AFrameMappingOffByOneIsSeen(const CapturedSession& cs) {
  // Tracked frame i holds true frame i + 1 but claims to be frame i: the jaw drop shows.
  std::vector<PositionsD> frames = cs.TrueFrames();
  frames.erase(frames.begin());
  cs.WriteFake(frames, cs.truth_offset());
  const ReconstructEvaluation r = EvaluateReconstruct(cs.session());
  EXPECT_GT(r.tracked_geometry.max_mm, 0.3);
  EXPECT_GT(r.frames.back().drift.max_mm, 1.0);
  // The same frames with the right first_frame measure zero again.
  cs.WriteFake(frames, cs.truth_offset() + 1);
  const ReconstructEvaluation right = EvaluateReconstruct(cs.session());
  EXPECT_EQ(right.frames[0].truth_frame, 1);
  EXPECT_LT(right.tracked_geometry.max_mm, 1e-3);
}

void AnOffsetAlongTheNormalsIsGeometryError(const CapturedSession& cs) {
  const double offset_mm = 0.3;
  const Triangles triangles = MeshTriangles(cs.truth().topology());
  std::vector<PositionsD> frames = cs.TrueFrames();
  for (PositionsD& p : frames) p += offset_mm * VertexNormals(triangles, p);
  cs.WriteFake(frames, cs.truth_offset());
  const ReconstructEvaluation r = EvaluateReconstruct(cs.session());
  // Along a vertex normal of a curved piecewise-flat surface the distance is at most the
  // offset, and close to it (the normals are outwards: the signed mean is +).
  EXPECT_NEAR(r.reference_geometry.rms_mm, offset_mm, 0.02);
  EXPECT_LE(r.reference_geometry.max_mm, offset_mm + 1e-3);
  EXPECT_NEAR(r.reference_geometry.mean_signed_mm, offset_mm, 0.02);
  EXPECT_NEAR(r.tracked_geometry.rms_mm, offset_mm, 0.02);
  // Drift includes the distance from the surface; the footpoint hardly moves.
  EXPECT_NEAR(r.last_drift.rms_mm, offset_mm, 0.03);
  EXPECT_LT(r.frames.back().footpoint_drift.rms_mm, 0.05);
  EXPECT_LT(r.frames.front().footpoint_drift.max_mm, 1e-9);  // 0 at the reference by definition
  // The frames the report renders: the jaw drops until the last frame, which is therefore the
  // one of largest motion; their per-vertex errors are the offset, outwards.
  ASSERT_EQ(r.showcase.size(), 2u);
  EXPECT_EQ(r.showcase[0].frame.index, 0);
  EXPECT_EQ(r.showcase[0].frame.role, "first");
  EXPECT_EQ(r.showcase[1].frame.index, r.frame_count - 1);
  EXPECT_EQ(r.showcase[1].frame.role, "largest motion, last");
  EXPECT_GT(r.showcase[1].frame.motion_rms_mm, 1.0);
  for (const auto& e : r.showcase) {
    ASSERT_EQ(static_cast<int>(e.signed_error_mm.size()), r.tracked_vertices);
    double sum = 0;
    for (const double d : e.signed_error_mm) sum += d;
    EXPECT_NEAR(sum / r.tracked_vertices, offset_mm, 0.02) << e.frame.role;
  }
  // Coverage within 1 mm: all of it.
  EXPECT_GT(r.coverage, 0.999);
  ::testing::Test::RecordProperty("offset_geometry_rms_mm",
                                  std::to_string(r.reference_geometry.rms_mm));
  ::testing::Test::RecordProperty("offset_footpoint_drift_mm",
                                  std::to_string(r.frames.back().footpoint_drift.rms_mm));
  std::cout << "normal offset " << offset_mm << " mm: geometry RMS " << r.reference_geometry.rms_mm
            << " (mean signed " << r.reference_geometry.mean_signed_mm << "), drift RMS "
            << r.last_drift.rms_mm << ", footpoint " << r.frames.back().footpoint_drift.rms_mm
            << "\n";
}

void SlidingAlongTheSurfaceIsDriftNotGeometryError(const CapturedSession& cs) {
  // In tracked frame i >= 1, every vertex moves by 0.1 i mm from its true position towards the
  // centroid of its first triangle (on true frame i): it stays exactly on the true surface.
  const Triangles triangles = MeshTriangles(cs.truth().topology());
  std::vector<int> first_triangle(cs.truth().num_vertices(), -1);
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (first_triangle[triangles(t, k)] < 0) first_triangle[triangles(t, k)] = int(t);
    }
  }
  std::vector<PositionsD> frames = cs.TrueFrames();
  std::vector<double> expected_rms(frames.size(), 0.0);
  for (size_t i = 1; i < frames.size(); ++i) {
    const PositionsD truth = frames[i];
    double sum = 0;
    for (Eigen::Index v = 0; v < truth.rows(); ++v) {
      const int t = first_triangle[v];
      const Eigen::Vector3d centroid =
          (truth.row(triangles(t, 0)) + truth.row(triangles(t, 1)) + truth.row(triangles(t, 2)))
              .transpose() /
          3.0;
      const Eigen::Vector3d p = truth.row(v).transpose();
      const double lambda = std::min(0.1 * double(i) / (centroid - p).norm(), 0.9);
      frames[i].row(v) = (p + lambda * (centroid - p)).transpose();
      sum += (lambda * (centroid - p)).squaredNorm();
    }
    expected_rms[i] = std::sqrt(sum / truth.rows());
  }
  cs.WriteFake(frames, cs.truth_offset());
  const ReconstructEvaluation r = EvaluateReconstruct(cs.session());
  EXPECT_LT(r.tracked_geometry.max_mm, 1e-3);  // on the surface
  ASSERT_EQ(r.frames.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    // Nearly every vertex moves the full 0.1 i mm (a few near tiny triangles less).
    if (i > 0) {
      EXPECT_GT(expected_rms[i], 0.09 * double(i));
    }
    EXPECT_NEAR(r.frames[i].drift.rms_mm, expected_rms[i], 1e-3) << "frame " << i;
    // On the surface, the footpoint is the vertex itself.
    EXPECT_NEAR(r.frames[i].footpoint_drift.rms_mm, expected_rms[i], 1e-3) << "frame " << i;
  }
  EXPECT_NEAR(r.last_drift.rms_mm, 0.1 * double(frames.size() - 1), 0.01);
  std::cout << "sliding 0.1 mm per frame: geometry max " << r.tracked_geometry.max_mm
            << " mm, last drift RMS " << r.last_drift.rms_mm << " (expected " << expected_rms.back()
            << "), footpoint " << r.frames.back().footpoint_drift.rms_mm << "\n";
  ::testing::Test::RecordProperty("sliding_last_drift_rms_mm", std::to_string(r.last_drift.rms_mm));
}

void ARigidPoseErrorIsRemovedByTheRefit(const CapturedSession& cs) {
  // Every frame turned by 0.3 degrees about a vertical axis through the face: geometry error
  // (up to ~0.4 mm at 75 mm from the axis), which the rigid refit of the reference removes.
  std::vector<PositionsD> frames = cs.TrueFrames();
  const Eigen::Vector3d centre = frames[0].colwise().mean().transpose();
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.3 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (PositionsD& p : frames) {
    for (Eigen::Index v = 0; v < p.rows(); ++v) {
      p.row(v) = (centre + turn * (p.row(v).transpose() - centre)).transpose();
    }
  }
  cs.WriteFake(frames, cs.truth_offset());
  const ReconstructEvaluation r = EvaluateReconstruct(cs.session());
  EXPECT_GT(r.reference_geometry.rms_mm, 0.05);
  // Measured: 0.0005 mm and 0.2988 degrees after 30 point-to-point iterations.
  EXPECT_LT(r.reference_geometry_refit.rms_mm, 0.005);
  EXPECT_NEAR(r.refit_rotation_deg, 0.3, 0.01);
  std::cout << "turned 0.3 deg: geometry RMS " << r.reference_geometry.rms_mm
            << " mm, after the refit " << r.reference_geometry_refit.rms_mm << " mm (refit "
            << r.refit_rotation_deg << " deg, " << r.refit_translation_mm << " mm)\n";
}

void KnownCalibrationAndSyncErrorsAreReported(const CapturedSession& cs) {
  cs.WriteFake(cs.TrueFrames(), cs.truth_offset());
  const std::string s = cs.Copy("calibration_errors");
  const ReconstructEvaluation before = EvaluateReconstruct(s);
  // Intrinsics do not enter the alignment: a 1 % longer focal length and a principal point 3 px
  // off in cam01 show exactly; a zero frame one late shows as sync error 1.
  CameraRig rig = ReadRigYaml(s + "/capture/rig.yaml");
  rig.cameras[1].K(0, 0) *= 1.01;
  rig.cameras[1].K(1, 1) *= 1.01;
  const Eigen::Vector2d pp_before = rig.cameras[1].K.block<2, 1>(0, 2);
  rig.cameras[1].K(0, 2) += 3.0;
  WriteRigYaml(s + "/capture/rig.yaml", rig);
  SessionSync sync = ReadSyncJson(s + "/capture/sync.json");
  sync.face.cameras[2].zero_frame += 1;
  WriteSyncJson(s + "/capture/sync.json", sync);
  const ReconstructEvaluation r = EvaluateReconstruct(s);
  const double f_before = 1.0 + before.cameras[1].focal_error_percent / 100.0;
  EXPECT_NEAR(r.cameras[1].focal_error_percent, 100.0 * (1.01 * f_before - 1.0), 1e-6);
  const CameraRig truth = ReadRigYaml(s + "/ground_truth/rig.yaml");
  EXPECT_NEAR(r.cameras[1].principal_point_error_px,
              (pp_before + Eigen::Vector2d(3, 0) - truth.cameras[1].K.block<2, 1>(0, 2)).norm(),
              1e-9);
  EXPECT_EQ(r.cameras[2].sync_error_frames, 1);
  EXPECT_EQ(r.cameras[0].sync_error_frames, 0);
  EXPECT_EQ(r.cameras[1].centre_error_mm, before.cameras[1].centre_error_mm);
}

void WritesTheEvaluationFolderAtomically(const CapturedSession& cs) {
  cs.WriteFake(cs.TrueFrames(), cs.truth_offset());
  const std::string s = cs.Copy("written");
  ReconstructEvaluationOptions options;
  options.image_width = 500;
  options.image_height = 400;
  const ReconstructEvaluation r = RunReconstructEvaluation(s, options);
  const std::string out = s + "/evaluation/reconstruct";
  std::ifstream in(out + "/evaluation.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["cameras"].size(), 3u);
  EXPECT_EQ(j["tracked"]["per_frame"].size(), r.frames.size());
  EXPECT_EQ(j["reference"]["geometry"]["rms_mm"].get<double>(), r.reference_geometry.rms_mm);
  // The figures' goals here, the tracking time's with the timings (core/json_file.h).
  EXPECT_EQ(j["goals"].size(), 5u);
  EXPECT_FALSE(j.contains("seconds"));
  std::ifstream tin(out + "/evaluation.timings.json");
  const nlohmann::json t = nlohmann::json::parse(tin);
  ASSERT_EQ(t["goals"].size(), 1u);
  EXPECT_EQ(t["goals"][0]["figure"], "tracking time per frame");
  EXPECT_EQ(t["goals"][0]["result"], "pass");
  EXPECT_TRUE(t["seconds"].contains("evaluation"));
  // The per-vertex errors for the report's renders, rounded to 0.001 mm.
  {
    std::ifstream vin(out + "/vertex_errors.json");
    const nlohmann::json v = nlohmann::json::parse(vin);
    ASSERT_EQ(v["reference"]["signed_error_mm"].size(), r.reference_signed_error_mm.size());
    for (size_t i = 0; i < r.reference_signed_error_mm.size(); ++i) {
      ASSERT_NEAR(v["reference"]["signed_error_mm"][i].get<double>(),
                  r.reference_signed_error_mm[i], 0.0005 + 1e-12);
    }
    EXPECT_EQ(v["reference"]["geometry"]["rms_mm"].get<double>(), r.reference_geometry.rms_mm);
    EXPECT_EQ(v["colour_limit_mm"].get<double>(), r.colour_limit_mm);
    ASSERT_EQ(v["frames"].size(), r.showcase.size());
    for (size_t k = 0; k < r.showcase.size(); ++k) {
      EXPECT_EQ(v["frames"][k]["index"].get<int>(), r.showcase[k].frame.index);
      EXPECT_EQ(v["frames"][k]["frame"].get<int>(), r.first_frame + r.showcase[k].frame.index);
      EXPECT_EQ(v["frames"][k]["signed_error_mm"].size(), static_cast<size_t>(r.tracked_vertices));
    }
  }
  const Image picture = ReadPng(out + "/geometry_error.png");
  EXPECT_EQ(picture.width, 500);
  EXPECT_GT(picture.height, 400);
  // The mesh is drawn: some pixel of the render area is not background.
  int drawn = 0;
  for (int y = 60; y < 400; ++y) {
    for (int x = 0; x < 500; ++x) drawn += picture.At(x, y) != Rgb{255, 255, 255};
  }
  EXPECT_GT(drawn, 500 * 340 / 10);

  // A failing evaluation (reconstruct.json out of step with the PC2) leaves the earlier one.
  const auto written = fs::last_write_time(out + "/evaluation.json");
  WriteTextAtomically(s + "/reconstruct/reconstruct.json", R"({"frame_count": 99})");
  EXPECT_THROW(RunReconstructEvaluation(s, options), InvalidInput);
  EXPECT_EQ(fs::last_write_time(out + "/evaluation.json"), written);
  for (const auto& e : fs::directory_iterator(s + "/evaluation")) {
    EXPECT_EQ(e.path().filename().string(), "reconstruct") << "left behind: " << e.path();
  }
  // Missing keys are figures not reported, not errors: the frames come from the PC2.
  WriteTextAtomically(s + "/reconstruct/reconstruct.json", "{}");
  const ReconstructEvaluation bare = RunReconstructEvaluation(s, options);
  EXPECT_EQ(bare.first_frame, cs.truth_offset());
  EXPECT_FALSE(bare.seconds_per_frame.has_value());
  EXPECT_FALSE(bare.goals[5].reported);
  EXPECT_FALSE(bare.goals[5].pass);
}

// The message of the error `f` throws as E; fails when it throws nothing or something else.
template <typename E>
std::string Message(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "nothing was thrown";
  return "";
}

void BadSessionsAreRefusedWithOneLine(const CapturedSession& cs) {
  cs.WriteFake(cs.TrueFrames(), cs.truth_offset());
  auto contains = [](const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos && text.find('\n') == std::string::npos;
  };
  {
    const std::string s = cs.Copy("no_truth");
    fs::remove_all(s + "/ground_truth");
    const std::string m = Message<IoError>([&] { RunReconstructEvaluation(s); });
    EXPECT_TRUE(contains(m, "ground truth")) << m;
    EXPECT_FALSE(fs::exists(s + "/evaluation/reconstruct"));
  }
  {
    const std::string s = cs.Copy("no_reconstruct");
    fs::remove_all(s + "/reconstruct");
    const std::string m = Message<IoError>([&] { RunReconstructEvaluation(s); });
    EXPECT_TRUE(contains(m, "facecap reconstruct")) << m;
    EXPECT_FALSE(fs::exists(s + "/evaluation/reconstruct"));
  }
  {
    const std::string s = cs.Copy("no_pc2");
    fs::remove(s + "/reconstruct/sequence.pc2");
    const std::string m = Message<IoError>([&] { EvaluateReconstruct(s); });
    EXPECT_TRUE(contains(m, "sequence.pc2")) << m;
  }
  {
    const std::string s = cs.Copy("renamed_camera");
    CameraRig rig = ReadRigYaml(s + "/capture/rig.yaml");
    rig.cameras[1].name = "camXX";
    WriteRigYaml(s + "/capture/rig.yaml", rig);
    const std::string m = Message<InvalidInput>([&] { EvaluateReconstruct(s); });
    EXPECT_TRUE(contains(m, "camXX")) << m;
  }
  {
    // Frames past the end of the truth: starting one frame late with every true frame.
    const std::string s = cs.Copy("late_frames");
    WriteFakeReconstruction(s, cs.truth().topology(), cs.TrueFrames(), cs.truth_offset() + 1,
                            cs.calibrated_from_truth());
    const std::string m = Message<InvalidInput>([&] { RunReconstructEvaluation(s); });
    EXPECT_TRUE(contains(m, "outside the ground truth")) << m;
    EXPECT_FALSE(fs::exists(s + "/evaluation/reconstruct"));
  }
  {
    const std::string s = cs.Copy("no_session");
    fs::remove(s + "/session.yaml");
    EXPECT_THROW(EvaluateReconstruct(s), IoError);
    EXPECT_THROW(EvaluateReconstruct(cs.File("does_not_exist")), IoError);
  }
}

// Runs one check on the shared session under a trace that names it, so that every failure says
// which check it belongs to; a fatal failure (ASSERT_*) or an exception ends only that check.
void RunCheck(const char* name, void (*check)(const CapturedSession&), const CapturedSession& cs) {
  SCOPED_TRACE(std::string("check ") + name);
  std::cout << "[ CHECK    ] " << name << std::endl;
  try {
    check(cs);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "check " << name << " threw: " << e.what();
  }
}

// Every check that needs the synthesized, captured session, in one TEST so that the session is
// built once per ctest run (each former TEST is now one check; they run in this order, each
// writing the fake reconstruction it needs first).
TEST(EvaluateReconstructTest, OnACapturedSession) {
  std::unique_ptr<CapturedSession> cs;
  try {
    cs = std::make_unique<CapturedSession>();
  } catch (const std::exception& e) {
    FAIL() << "building the captured session failed: " << e.what();
  }
  const std::pair<const char*, void (*)(const CapturedSession&)> checks[] = {
      {"TheExactTruthMeasuresZero", &TheExactTruthMeasuresZero},
      {"AFrameMappingOffByOneIsSeen", &AFrameMappingOffByOneIsSeen},
      {"AnOffsetAlongTheNormalsIsGeometryError", &AnOffsetAlongTheNormalsIsGeometryError},
      {"SlidingAlongTheSurfaceIsDriftNotGeometryError",
       &SlidingAlongTheSurfaceIsDriftNotGeometryError},
      {"ARigidPoseErrorIsRemovedByTheRefit", &ARigidPoseErrorIsRemovedByTheRefit},
      {"KnownCalibrationAndSyncErrorsAreReported", &KnownCalibrationAndSyncErrorsAreReported},
      {"WritesTheEvaluationFolderAtomically", &WritesTheEvaluationFolderAtomically},
      {"BadSessionsAreRefusedWithOneLine", &BadSessionsAreRefusedWithOneLine},
  };
  for (const auto& [name, check] : checks) RunCheck(name, check, *cs);
}

}  // namespace
}  // namespace facecap
