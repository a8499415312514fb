// Triangulation, snapping and fusion over frames, from detections made by projecting known
// vertices of a moving mesh into a calibrated rig (with pixel noise, a wrong view and a wrong
// frame): the fused landmark is the true vertex, the wrong view is dropped and the wrong frame
// rejected by the stability test.
#include "landmarks/multiview_landmarks.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/error.h"
#include "synth/canonical_face.h"

namespace facecap {
namespace {

struct Scene {
  CameraRig rig;
  MeshSequence sequence;
};

// The refined canonical face moving rigidly (the head turning by up to 6 degrees and shifting by
// up to 8 mm) over 6 frames, filmed by the arc of `cameras` cameras. With hole_radius_mm, the
// faces within that distance of the left inner eye corner are taken out, as when the
// reconstruction does not reach it.
Scene MakeScene(int cameras = 3, double hole_radius_mm = 0) {
  Scene scene;
  ArcRigOptions rig_options;
  rig_options.camera_count = cameras;
  scene.rig = MakeArcRig(rig_options);
  RefinedFace face = RefineFace(LoadCanonicalFace(), 8000);
  if (hole_radius_mm > 0) {
    Mesh& mesh = face.mesh;
    const Eigen::Vector3d corner = mesh.point(Mesh::VertexHandle(kCanonicalEndocanthionLeft));
    mesh.request_face_status();
    mesh.request_edge_status();
    mesh.request_vertex_status();
    for (const auto fh : mesh.faces()) {
      for (const auto vh : mesh.fv_range(fh)) {
        if ((mesh.point(vh) - corner).norm() < hole_radius_mm) {
          mesh.delete_face(fh, true);
          break;
        }
      }
    }
    mesh.garbage_collection();
  }
  scene.sequence = MeshSequence(face.mesh);
  const PositionsD rest = MeshPositions(face.mesh);
  for (int f = 1; f < 6; ++f) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.02 * f, Eigen::Vector3d(0.3, 1, 0.1).normalized()).toRotationMatrix();
    const Eigen::Vector3d t(1.5 * f, -0.8 * f, 0.5 * f);
    PositionsF frame(rest.rows(), 3);
    for (Eigen::Index v = 0; v < rest.rows(); ++v) {
      frame.row(v) = (R * rest.row(v).transpose() + t).cast<float>().transpose();
    }
    scene.sequence.AddFrame(frame);
  }
  return scene;
}

Eigen::Vector3d VertexAt(const MeshSequence& sequence, int frame, int v) {
  return sequence.Frame(frame).row(v).cast<double>().transpose();
}

TEST(MultiViewLandmarksTest, FusesFramesRejectsAWrongViewAndAWrongFrame) {
  const Scene scene = MakeScene();
  const int left = kCanonicalEndocanthionLeft, right = kCanonicalEndocanthionRight;
  // A vertex about 4 mm from the left corner: where a wrong detection puts it in frame 3.
  int wrong = -1;
  for (int v = 0; v < scene.sequence.num_vertices(); ++v) {
    const double d = (VertexAt(scene.sequence, 0, v) - VertexAt(scene.sequence, 0, left)).norm();
    if (d > 3.5 && d < 4.5) {
      wrong = v;
      break;
    }
  }
  ASSERT_GE(wrong, 0);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::vector<FrameDetections> detections;
  for (int f = 0; f < 6; ++f) {
    FrameDetections frame;
    frame.sequence_frame = f;
    for (int c = 0; c < 3; ++c) {
      FaceDetection2d d;
      d.score = 1.0;
      for (auto& p : d.points) p.setZero();
      const Camera& camera = scene.rig.cameras[c];
      d.points[42] = camera.Project(VertexAt(scene.sequence, f, f == 3 ? wrong : left)) +
                     Eigen::Vector2d(noise(rng), noise(rng));
      d.points[39] = camera.Project(VertexAt(scene.sequence, f, right)) +
                     Eigen::Vector2d(noise(rng), noise(rng));
      // Frame 2: camera 0 misplaces the right corner by 25 px.
      if (f == 2 && c == 0) d.points[39] += Eigen::Vector2d(25.0, -10.0);
      frame.views.push_back(d);
    }
    detections.push_back(frame);
  }
  for (const bool fit_on_surface : {false, true}) {
    MultiViewLandmarkOptions options;
    options.fit_on_surface = fit_on_surface;
    SCOPED_TRACE(fit_on_surface ? "fit on the surface" : "nearest surface point");
    const std::vector<LandmarkEstimate> found =
        TriangulateLandmarks(scene.rig, scene.sequence, detections,
                             {"endocanthion_left", "endocanthion_right"}, options);
    ASSERT_EQ(found.size(), 2u);
    const LandmarkEstimate& l = found[0];
    const LandmarkEstimate& r = found[1];
    const double left_mm = (l.surface_point - VertexAt(scene.sequence, 0, left)).norm();
    const double right_mm = (r.surface_point - VertexAt(scene.sequence, 0, right)).norm();
    std::printf(
        "%s: left %.3f mm (vertex %d, truth %d, %d used, %d rejected), right %.3f mm (vertex "
        "%d, truth %d, %.2f views)\n",
        fit_on_surface ? "surface fit" : "nearest point", left_mm, l.vertex, left, l.frames_used,
        l.frames_rejected, right_mm, r.vertex, right, r.mean_views);
    // 0.5 px of noise at 1 px = 0.6 mm, over 3 views and 5-6 frames: well under 0.5 mm.
    EXPECT_LT(left_mm, 0.5);
    EXPECT_LT(right_mm, 0.5);
    EXPECT_EQ(l.frames_rejected, 1);  // frame 3
    EXPECT_EQ(l.frames_used, 5);
    EXPECT_EQ(r.frames_used, 6);
    EXPECT_LT(r.mean_views, 3.0);  // frame 2's camera 0 dropped
    EXPECT_EQ(l.vertex, left);
    EXPECT_EQ(r.vertex, right);
    // One bad frame of one view is no bias: no view is left out.
    EXPECT_TRUE(l.excluded_cameras.empty());
    EXPECT_TRUE(r.excluded_cameras.empty());
  }
}

TEST(MultiViewLandmarksTest, LeavesOutAViewBiasedInEveryFrame) {
  // Of the 4 cameras of the default rig, camera 0 puts the right corner 7 px towards the temple
  // in every frame (as dlib does with the far eye's inner corner at 35 degrees: 6-8 px on the
  // default session); the others see it with 0.5 px of noise. (With 3 views least squares
  // spreads a 5 px bias to 2.6 / 1.9 / 1.6 px, which this test cannot tell from noise.)
  const Scene scene = MakeScene(4);
  const int right = kCanonicalEndocanthionRight;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::vector<FrameDetections> detections;
  for (int f = 0; f < 6; ++f) {
    FrameDetections frame;
    frame.sequence_frame = f;
    for (int c = 0; c < 4; ++c) {
      FaceDetection2d d;
      for (auto& p : d.points) p.setZero();
      d.points[39] = scene.rig.cameras[c].Project(VertexAt(scene.sequence, f, right)) +
                     Eigen::Vector2d(noise(rng), noise(rng));
      if (c == 0) d.points[39] += Eigen::Vector2d(-7.0, 0.0);
      frame.views.push_back(d);
    }
    detections.push_back(frame);
  }
  double error_mm[2] = {0, 0};
  for (const bool reject : {false, true}) {
    SCOPED_TRACE(reject ? "biased view rejection on" : "off");
    MultiViewLandmarkOptions options;
    if (!reject) options.max_view_bias_px = 0;
    const auto found = TriangulateLandmarks(scene.rig, scene.sequence, detections,
                                            {"endocanthion_right"}, options);
    ASSERT_EQ(found.size(), 1u);
    error_mm[reject] = (found[0].surface_point - VertexAt(scene.sequence, 0, right)).norm();
    ASSERT_EQ(found[0].view_bias_px.size(), 4u);
    std::printf("rejection %s: %.3f mm, view bias %.1f %.1f %.1f %.1f px, %zu left out\n",
                reject ? "on" : "off", error_mm[reject], found[0].view_bias_px[0],
                found[0].view_bias_px[1], found[0].view_bias_px[2], found[0].view_bias_px[3],
                found[0].excluded_cameras.size());
    if (reject) {
      ASSERT_EQ(found[0].excluded_cameras.size(), 1u);
      EXPECT_EQ(found[0].excluded_cameras[0], scene.rig.cameras[0].name);
      EXPECT_LT(error_mm[1], 0.5);
    } else {
      EXPECT_TRUE(found[0].excluded_cameras.empty());
    }
  }
  EXPECT_LT(error_mm[1], error_mm[0]);
}

TEST(MultiViewLandmarksTest, TooFewViewsGiveNoLandmarkAndSayWhy) {
  const Scene scene = MakeScene();
  std::vector<FrameDetections> detections(1);
  detections[0].sequence_frame = 0;
  detections[0].views.resize(3);
  FaceDetection2d d;
  for (auto& p : d.points) p.setZero();
  detections[0].views[1] = d;  // one view only
  std::vector<std::string> failures;
  const auto found = TriangulateLandmarks(scene.rig, scene.sequence, detections,
                                          {"endocanthion_left"}, {}, &failures);
  EXPECT_TRUE(found.empty());
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("endocanthion_left"), std::string::npos);
  EXPECT_NE(failures[0].find("1 with the face detected in fewer than 2 views"), std::string::npos)
      << failures[0];
}

// A landmark the views agree on but the tracked mesh does not reach (the reconstruction left
// that part of the face out): the reason names the reconstruction and the distance.
TEST(MultiViewLandmarksTest, ALandmarkOffTheMeshSaysTheReconstructionDoesNotReachIt) {
  const Scene scene = MakeScene(2);
  const int left = kCanonicalEndocanthionLeft;
  std::vector<FrameDetections> detections;
  for (int f = 0; f < 2; ++f) {
    FrameDetections frame;
    frame.sequence_frame = f;
    // The eye corner seen 12 mm in front of the skin, exactly in every view.
    const Eigen::Vector3d off = VertexAt(scene.sequence, f, left) + Eigen::Vector3d(0, 0, 12.0);
    for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
      FaceDetection2d d;
      for (auto& p : d.points) p.setZero();
      d.points[42] = scene.rig.cameras[c].Project(off);
      frame.views.push_back(d);
    }
    detections.push_back(frame);
  }
  std::vector<std::string> failures;
  MultiViewLandmarkOptions mesh_only;
  mesh_only.max_rig_distance_mm = 0;  // no landmark from the views alone
  const auto found = TriangulateLandmarks(scene.rig, scene.sequence, detections,
                                          {"endocanthion_left"}, mesh_only, &failures);
  EXPECT_TRUE(found.empty());
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("2 triangulated"), std::string::npos) << failures[0];
  EXPECT_NE(failures[0].find("mm off the tracked mesh"), std::string::npos) << failures[0];
  EXPECT_NE(failures[0].find("the reconstruction does not reach it"), std::string::npos)
      << failures[0];
}

// The mesh has a hole of 10 mm around the left inner eye corner (its stereo found no depth
// there); the corner is detected with 0.5 px of noise while the head moves. By default it comes
// from the views and the rig alone: marked, no vertex, at the true frame-0 point.
TEST(MultiViewLandmarksTest, ALandmarkTheMeshDoesNotReachComesFromTheViewsAlone) {
  const Scene full = MakeScene(3);
  const Scene holed = MakeScene(3, 10.0);
  const int left = kCanonicalEndocanthionLeft, right = kCanonicalEndocanthionRight;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::vector<FrameDetections> detections;
  for (int f = 0; f < 6; ++f) {
    FrameDetections frame;
    frame.sequence_frame = f;
    for (size_t c = 0; c < full.rig.cameras.size(); ++c) {
      FaceDetection2d d;
      for (auto& p : d.points) p.setZero();
      const Camera& camera = full.rig.cameras[c];
      d.points[42] = camera.Project(VertexAt(full.sequence, f, left)) +
                     Eigen::Vector2d(noise(rng), noise(rng));
      d.points[39] = camera.Project(VertexAt(full.sequence, f, right)) +
                     Eigen::Vector2d(noise(rng), noise(rng));
      frame.views.push_back(d);
    }
    detections.push_back(frame);
  }
  std::vector<std::string> failures;
  const auto found =
      TriangulateLandmarks(holed.rig, holed.sequence, detections,
                           {"endocanthion_left", "endocanthion_right"}, {}, &failures);
  ASSERT_EQ(found.size(), 2u);
  const LandmarkEstimate& l = found[0];
  const LandmarkEstimate& r = found[1];
  const Eigen::Vector3d true_left = VertexAt(full.sequence, 0, left);
  const Eigen::Vector3d true_right = VertexAt(full.sequence, 0, right);
  const double left_mm = (l.surface_point - true_left).norm();
  const double right_mm = (r.surface_point - true_right).norm();
  std::printf("left from the views alone: %.3f mm from the truth, %.1f mm off the mesh, %d "
              "frames; right on the mesh: %.3f mm\n",
              left_mm, l.off_mesh_mm, l.frames_used, right_mm);
  EXPECT_TRUE(l.from_rig);
  EXPECT_EQ(l.vertex, -1);
  EXPECT_GT(l.off_mesh_mm, 5.0);  // beyond max_surface_distance_mm: it could not be snapped
  EXPECT_EQ(l.frames_used, 6);
  EXPECT_EQ(l.frames_failed, 0);
  // Carried to frame 0 by the motion of the hole's rim, which moves rigidly with the corner
  // here: only the detections' noise remains (0.5 px at 1 px = 0.6 mm over 3 views, 6 frames).
  EXPECT_LT(left_mm, 0.5);
  EXPECT_FALSE(r.from_rig);
  EXPECT_GE(r.vertex, 0);
  EXPECT_LT(right_mm, 0.5);
  // Off, the same corner is left out and the reason names the reconstruction.
  MultiViewLandmarkOptions mesh_only;
  mesh_only.max_rig_distance_mm = 0;
  failures.clear();
  const auto without = TriangulateLandmarks(holed.rig, holed.sequence, detections,
                                            {"endocanthion_left"}, mesh_only, &failures);
  EXPECT_TRUE(without.empty());
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("does not reach it"), std::string::npos) << failures[0];
}

TEST(MultiViewLandmarksTest, InvalidInputs) {
  const Scene scene = MakeScene();
  std::vector<FrameDetections> detections(1);
  detections[0].views.resize(2);  // the rig has 3 cameras
  EXPECT_THROW(TriangulateLandmarks(scene.rig, scene.sequence, detections, {"pronasale"}),
               InvalidInput);
  detections[0].views.resize(3);
  EXPECT_THROW(TriangulateLandmarks(scene.rig, scene.sequence, detections, {"glabella"}),
               InvalidInput);
  detections[0].sequence_frame = 6;
  EXPECT_THROW(TriangulateLandmarks(scene.rig, scene.sequence, detections, {"pronasale"}),
               InvalidInput);
  detections[0].sequence_frame = 0;
  for (double bad : {-1.0, std::nan("")}) {
    MultiViewLandmarkOptions options;
    options.max_rig_distance_mm = bad;
    EXPECT_THROW(options.Check(), InvalidInput);
  }
}

}  // namespace
}  // namespace facecap
