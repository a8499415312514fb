// Tracking (reconstruct/tracking.h) against the synthetic rig's ground truth: multi-view
// triangulation recovers known points and drops a bad view; the synthetic face (~21.6 k vertices),
// posed by a keyframed performance (jaw drop, smile, brow raise: up, held, most of the way down)
// and rendered by four 640x480 cameras at 500 mm, is tracked from its ground-truth frame-0 mesh to
// sub-millimetre accuracy on every frame without drift; inputs that cannot be tracked are refused.
//
// Built twice: tracking_test (the default run) and tracking_slow_test (label slow, compiled with
// FACECAP_SLOW_TESTS: the same capture tracked without the anchor term and with other settings,
// printing every figure).
#include "reconstruct/tracking.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/rig_renderer.h"
#include "core/error.h"
#include "core/geometry.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"
#include "synth/expressions.h"

namespace facecap {
namespace {

#ifndef FACECAP_SLOW_TESTS
// ---------------------------------------------------------------------------------------------
// Triangulation.

TEST(TriangulatePointTest, RecoversAPointFromItsDistortedProjections) {
  const CameraRig rig = MakeArcRig();
  const Eigen::Vector3d point(12.0, -35.0, 20.0);
  std::vector<PointObservation> observations;
  for (int c = 0; c < 4; ++c) observations.push_back({c, rig.cameras[c].Project(point)});
  const TriangulatedPoint result = TriangulatePoint(rig, observations);
  ASSERT_TRUE(result.valid);
  EXPECT_EQ(result.views_used, 4);
  EXPECT_LT((result.point_in_world - point).norm(), 1e-6);
  EXPECT_LT(result.rms_residual_px, 1e-6);
}

TEST(TriangulatePointTest, DropsTheViewThatDisagrees) {
  const CameraRig rig = MakeArcRig();
  const Eigen::Vector3d point(-20.0, 10.0, 5.0);
  std::vector<PointObservation> observations;
  for (int c = 0; c < 4; ++c) observations.push_back({c, rig.cameras[c].Project(point)});
  // 0.1 px of noise on the good views, 15 px off on camera 2 (a flow failure).
  observations[0].pixel += Eigen::Vector2d(0.1, -0.05);
  observations[1].pixel += Eigen::Vector2d(-0.08, 0.1);
  observations[2].pixel += Eigen::Vector2d(15.0, 4.0);
  observations[3].pixel += Eigen::Vector2d(0.02, 0.09);
  const TriangulatedPoint result = TriangulatePoint(rig, observations);
  ASSERT_TRUE(result.valid);
  EXPECT_EQ(result.views_used, 3);
  EXPECT_FALSE(result.used[2]);
  EXPECT_TRUE(result.used[0] && result.used[1] && result.used[3]);
  // 0.1 px is 0.06 mm at 500 mm; triangulated over three views the point is that close.
  EXPECT_LT((result.point_in_world - point).norm(), 0.2);
  EXPECT_LT(result.rms_residual_px, 0.15);

  // Two views that disagree cannot tell which is wrong: no point.
  const TriangulatedPoint two = TriangulatePoint(rig, {observations[1], observations[2]});
  EXPECT_FALSE(two.valid);
  EXPECT_THROW(TriangulatePoint(rig, {{0, observations[0].pixel}, {7, observations[1].pixel}}),
               InvalidInput);
}

TEST(TrackingOptionsTest, CheckNamesTheBadField) {
  EXPECT_NO_THROW(TrackingOptions().Check());
  auto message = [](TrackingOptions options) {
    try {
      options.Check();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  TrackingOptions options;
  options.anchor_weight = 1.5;
  EXPECT_NE(message(options).find("anchor_weight"), std::string::npos);
  options = TrackingOptions();
  options.triangulation.min_views = 1;
  EXPECT_NE(message(options).find("min_views"), std::string::npos);
  options = TrackingOptions();
  options.smoothing_length_mm = NAN;
  EXPECT_NE(message(options).find("smoothing_length_mm"), std::string::npos);
  options = TrackingOptions();
  options.temporal_weight = 0.0;
  EXPECT_NE(message(options).find("temporal_weight"), std::string::npos);
  options = TrackingOptions();
  options.reanchor_margin = NAN;
  EXPECT_NE(message(options).find("reanchor_margin"), std::string::npos);
  options = TrackingOptions();
  options.min_correlation = 1.5;
  EXPECT_NE(message(options).find("min_correlation"), std::string::npos);
  options = TrackingOptions();
  options.membrane_stretch = 0.5;
  EXPECT_NE(message(options).find("membrane_stretch"), std::string::npos);
}

#endif  // FACECAP_SLOW_TESTS

// ---------------------------------------------------------------------------------------------
// The synthetic capture: the canonical face refined to 21 625 vertices with its speckled texture,
// a keyframed performance, four cameras at 640x480 on a 70 degree arc at 500 mm with their own
// lens distortion and exposure, and 1 grey level of sensor noise.

constexpr int kFrames = 18;

struct Scene {
  CanonicalFace canonical;
  RefinedFace refined;
  std::unique_ptr<Texture> texture;
  std::unique_ptr<ExpressionModel> model;
  MeshSequence truth;
  std::unique_ptr<RigRenderer> renderer;
  std::vector<double> gains;
  // frames[camera][frame] and, per frame, the number of cameras that see each vertex (from the
  // renderer's depth buffers: the ground truth's visibility, independent of the tracker's).
  std::vector<std::vector<Image>> frames;
  std::vector<std::vector<int>> seen_by;
};

// Expressions ramp up to frame 8, hold to kMiddleFrame + 1 and fall to 30 % of their peak at the
// last frame: the motion goes on to the end, so a tracker that drifts ends worse than it was in
// the middle, while the last pose is easier than the middle one.
constexpr int kMiddleFrame = 9;

Timeline Performance() {
  std::vector<ExpressionKeyframe> keyframes;
  auto ramp = [&](const std::string& field, int start, int peak_frame, double peak) {
    keyframes.push_back({start, field, 0.0});
    keyframes.push_back({peak_frame, field, peak});
    keyframes.push_back({kMiddleFrame + 1, field, peak});
    keyframes.push_back({kFrames - 1, field, 0.3 * peak});
  };
  ramp("jaw_drop", 0, 8, 0.6);
  for (const char* side : {"_left", "_right"}) {
    ramp(std::string("inner_brow_raiser") + side, 0, 6, 1.0);
    ramp(std::string("outer_brow_raiser") + side, 2, 8, 0.8);
    ramp(std::string("lip_corner_puller") + side, 1, 8, 0.8);
  }
  return KeyframeTimeline(keyframes, kFrames, "tracking_test");
}

// Whether the rendered depth at a vertex's projection is the vertex's own depth (the four pixels
// around it on one surface, within 1 mm of the vertex).
bool SeenInRender(const Camera& camera, const RenderedFrame& frame, const Eigen::Vector3d& p) {
  const Eigen::Vector2d u = camera.Project(p);
  if (!u.allFinite()) return false;
  const int x0 = static_cast<int>(std::floor(u.x())), y0 = static_cast<int>(std::floor(u.y()));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= camera.width || y0 + 1 >= camera.height) return false;
  const double a = u.x() - x0, b = u.y() - y0;
  const double d00 = frame.Depth(x0, y0), d10 = frame.Depth(x0 + 1, y0);
  const double d01 = frame.Depth(x0, y0 + 1), d11 = frame.Depth(x0 + 1, y0 + 1);
  if (!std::isfinite(d00 + d10 + d01 + d11)) return false;
  const double depth =
      (1 - a) * (1 - b) * d00 + a * (1 - b) * d10 + (1 - a) * b * d01 + a * b * d11;
  return std::abs(depth - camera.PointInCamera(p).z()) < 1.0;
}

const Scene& GetScene() {
  static const std::unique_ptr<Scene> scene = [] {
    auto s = std::make_unique<Scene>();
    s->canonical = LoadCanonicalFace();
    s->refined = RefineFace(s->canonical, 20000, 1);
    s->texture = std::make_unique<Texture>(MakeFaceTexture(s->canonical));
    s->model = std::make_unique<ExpressionModel>(s->refined);
    s->truth = Perform(*s->model, Performance());
    s->renderer = std::make_unique<RigRenderer>(MakeArcRig());
    const CameraRig& rig = s->renderer->rig();
    const int cameras = static_cast<int>(rig.cameras.size());
    s->gains = MakeExposureGains(cameras);
    s->frames.assign(cameras, std::vector<Image>(kFrames));
    s->seen_by.assign(kFrames, std::vector<int>(s->truth.num_vertices(), 0));
    TexturedMesh mesh;
    mesh.triangles = MeshTriangles(s->truth.topology());
    mesh.uv = s->refined.uv;
    for (int f = 0; f < kFrames; ++f) {
      mesh.positions_mm = PositionsF(s->truth.Frame(f)).cast<double>();
      mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);
      for (int c = 0; c < cameras; ++c) {
        const Camera& camera = rig.cameras[c];
        SensorOptions sensor;
        sensor.exposure = s->gains[c];
        sensor.noise_sigma = 1.0;
        sensor.noise_seed = NoiseSeed(1, c, f);
        RenderedFrame frame = s->renderer->Render(c, mesh, *s->texture, sensor);
        for (int v = 0; v < s->truth.num_vertices(); ++v) {
          const Eigen::Vector3d p = mesh.positions_mm.row(v).transpose();
          const Eigen::Vector3d n = mesh.normals.row(v).transpose();
          // Front-facing (within 70 degrees) and the surface the camera sees.
          if (n.dot((camera.Center() - p).normalized()) > 0.34 && SeenInRender(camera, frame, p)) {
            ++s->seen_by[f][v];
          }
        }
        s->frames[c][f] = std::move(frame.image);
      }
    }
    return s;
  }();
  return *scene;
}

struct FrameError {
  double rms = 0, p95 = 0, max = 0;
  int count = 0;
};

FrameError ErrorOf(const Scene& scene, const MeshSequence& tracked, int f) {
  std::vector<double> errors;
  const auto truth = scene.truth.Frame(f);
  const auto estimate = tracked.Frame(f);
  for (int v = 0; v < scene.truth.num_vertices(); ++v) {
    if (scene.seen_by[f][v] < 2) continue;
    errors.push_back((truth.row(v) - estimate.row(v)).cast<double>().norm());
  }
  FrameError e;
  e.count = static_cast<int>(errors.size());
  if (errors.empty()) return e;
  double sum = 0;
  for (double x : errors) sum += x * x;
  e.rms = std::sqrt(sum / errors.size());
  std::sort(errors.begin(), errors.end());
  e.p95 = errors[static_cast<size_t>(0.95 * (errors.size() - 1))];
  e.max = errors.back();
  return e;
}

TrackingResult Track(const TrackingOptions& options = TrackingOptions()) {
  const Scene& scene = GetScene();
  // Frames come from a callback, as from a video decoder: the tracker holds only two per camera.
  std::vector<int> counts(scene.frames.size(), kFrames);
  CallbackFrameSource source(counts, [&scene](int c, int f) { return scene.frames[c][f]; });
  return TrackMesh(scene.renderer->rig(), source, scene.truth.FrameMesh(0), options);
}

void Print(const std::string& label, const Scene& scene, const TrackingResult& result) {
  std::cout << label << "\n  frame  rms_mm  p95_mm  max_mm  vertices  coverage  residual_px  "
            << "smooth_only  anchored  rejected\n";
  for (int f = 1; f < kFrames; ++f) {
    const FrameError e = ErrorOf(scene, result.sequence, f);
    const TrackingFrameQuality& q = result.quality[f - 1];
    std::cout << std::fixed << std::setprecision(3) << "  " << std::setw(5) << f << "  "
              << std::setw(6) << e.rms << "  " << std::setw(6) << e.p95 << "  " << std::setw(6)
              << e.max << "  " << std::setw(8) << e.count << "  " << std::setw(8) << q.coverage
              << "  " << std::setw(11) << q.mean_residual_px << "  " << std::setw(11)
              << q.smoothness_only_fraction << "  " << std::setw(8) << q.anchored_fraction << "  "
              << std::setw(8) << q.rejected_views << "\n";
  }
  std::cout.unsetf(std::ios::fixed);
}

// The frame on the way up whose pose is nearest the last frame's (the performance falls back to
// 30 % of its peaks): a tracker that does not drift is no worse at the end than there.
int MatchingEarlyFrame() {
  const Timeline timeline = Performance();
  const std::vector<double>& last = timeline.weights[kFrames - 1];
  int best = 1;
  double best_distance = 1e300;
  for (int f = 1; f <= kMiddleFrame; ++f) {
    double distance = 0.0;
    for (size_t i = 0; i < last.size(); ++i) {
      distance += (timeline.weights[f][i] - last[i]) * (timeline.weights[f][i] - last[i]);
    }
    if (distance < best_distance) {
      best_distance = distance;
      best = f;
    }
  }
  return best;
}

#ifndef FACECAP_SLOW_TESTS

// A synchronized capture of 3 frames of blank images, for the input checks.
std::vector<int> Counts(std::vector<int> counts) { return counts; }
Image Blank(int, int) { return Image(640, 480, {40, 40, 40}); }

TEST(TrackMeshTest, RefusesInputsItCannotTrack) {
  const CameraRig rig = MakeArcRig();
  const Mesh face = LoadCanonicalFace().mesh;
  auto message = [&](TrackingFrameSource& source, const Mesh& mesh) {
    try {
      TrackMesh(rig, source, mesh);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  // Cameras that are not synchronized to a common frame range.
  CallbackFrameSource unsynchronized(Counts({3, 3, 2, 3}), Blank);
  const std::string frames = message(unsynchronized, face);
  EXPECT_NE(frames.find("cam02 has 2 frames"), std::string::npos) << frames;
  std::vector<std::vector<Image>> held(4, std::vector<Image>(2, Blank(0, 0)));
  held[3].pop_back();
  InMemoryFrameSource in_memory(held);
  EXPECT_NE(message(in_memory, face).find("cam03 has 1 frame,"), std::string::npos);
  // A reference with a NaN coordinate.
  Mesh broken = face;
  broken.point(broken.vertex_handle(17)) = Eigen::Vector3d(0.0, NAN, 1.0);
  CallbackFrameSource source(Counts({3, 3, 3, 3}), Blank);
  const std::string nan = message(source, broken);
  EXPECT_NE(nan.find("vertex 17"), std::string::npos) << nan;
  // Fewer cameras in the footage than in the rig, no frames at all, a point cloud.
  CallbackFrameSource three_cameras(Counts({3, 3, 3}), Blank);
  EXPECT_NE(message(three_cameras, face).find("3 cameras"), std::string::npos);
  CallbackFrameSource empty(Counts({0, 0, 0, 0}), Blank);
  EXPECT_NE(message(empty, face).find("no frames"), std::string::npos);
  Mesh points;
  points.add_vertex(Eigen::Vector3d::Zero());
  EXPECT_NE(message(source, points).find("no triangles"), std::string::npos);
  // Frames of the wrong size.
  CallbackFrameSource small(Counts({3, 3, 3, 3}), [](int, int) { return Image(320, 240); });
  const std::string size = message(small, face);
  EXPECT_NE(size.find("320x240"), std::string::npos) << size;
  // Invalid options.
  TrackingOptions options;
  options.anchor_weight = -1.0;
  EXPECT_THROW(TrackMesh(rig, source, face, options), InvalidInput);
  // One frame: nothing to track, the reference comes back.
  CallbackFrameSource one(Counts({1, 1, 1, 1}), Blank);
  const TrackingResult single = TrackMesh(rig, one, face);
  EXPECT_EQ(single.sequence.num_frames(), 1);
  EXPECT_TRUE(single.quality.empty());
}

// The key test: the tracked sequence against the ground truth, over the vertices at least two
// cameras see (the front of the face, about 20.3 k of the 21.6 k vertices).
TEST(TrackMeshTest, TracksTheSyntheticPerformanceWithoutDrift) {
  const Scene& scene = GetScene();
  ASSERT_GT(scene.truth.num_vertices(), 15000);
  const TrackingResult result = Track();
  ASSERT_EQ(result.sequence.num_frames(), kFrames);
  ASSERT_EQ(static_cast<int>(result.quality.size()), kFrames - 1);
  ASSERT_EQ(static_cast<int>(result.timing.size()), kFrames - 1);
  Print("default options", scene, result);
  EXPECT_TRUE(PositionsF(result.sequence.Frame(0)) == PositionsF(scene.truth.Frame(0)));

  // Measured (2-core machine, 21 625 vertices, 1 px = 0.6 mm): RMS 0.04 mm at frame 1, at most
  // 0.19 mm (frames 8-10, the peak of the expression), 0.08 mm at the end; the 95th percentile at
  // most 0.41 mm. Nearly all the error sits at the inner lip contours, where the mouth's closing
  // sheet stretches beside the lips and DIS's 8-pixel patches blend both (the largest errors,
  // 2.2 mm, are there). Tolerances: half as much again.
  for (int f = 1; f < kFrames; ++f) {
    const FrameError e = ErrorOf(scene, result.sequence, f);
    ASSERT_GT(e.count, 19000) << "frame " << f;
    EXPECT_LT(e.rms, 0.3) << "frame " << f;
    EXPECT_LT(e.p95, 0.6) << "frame " << f;
    RecordProperty("frame" + std::to_string(f) + "_rms_mm", std::to_string(e.rms));
    // The quality figures (measured: coverage 0.95-0.96, residual 0.013-0.031 px, 0.6-1.2 % of
    // the seen vertices without data, 94-100 % of the observations anchored).
    const TrackingFrameQuality& q = result.quality[f - 1];
    EXPECT_EQ(q.frame, f);
    EXPECT_GT(q.coverage, 0.9) << "frame " << f;
    EXPECT_GE(q.visible_fraction, q.coverage) << "frame " << f;
    EXPECT_LT(q.mean_residual_px, 0.1) << "frame " << f;
    EXPECT_LT(q.smoothness_only_fraction, 0.05) << "frame " << f;
    EXPECT_GT(q.anchored_fraction, 0.85) << "frame " << f;
    // The solves: each pass factorises once; its robust re-solves run conjugate gradients, which
    // fall back to a factorisation only where they do not converge.
    const TrackingFrameTiming& timing = result.timing[f - 1];
    EXPECT_EQ(timing.frame, f);
    EXPECT_EQ(timing.work.iterative_solves, 2 * TrackingOptions().robust_iterations);
    EXPECT_GE(timing.work.factorisations, 2) << "frame " << f;
    EXPECT_LE(timing.work.factorisations, 2 + timing.work.iterative_solves) << "frame " << f;
  }
  int factorisations = 0, iterations = 0;
  for (const TrackingFrameTiming& timing : result.timing) {
    factorisations += timing.work.factorisations;
    iterations += timing.work.iterations;
  }
  std::cout << "solves: " << factorisations << " factorisations, " << iterations
            << " conjugate-gradient iterations over " << kFrames - 1 << " frames\n";
  // Drift: the last pose (30 % of the peaks) matches an early frame of the ramp up (frame 3);
  // measured 0.079 mm RMS at the end against 0.090 there (sequential flow alone, which drifts:
  // 0.143 against 0.107, see tracking_slow_test). The end is not worse than the way up.
  const int early = MatchingEarlyFrame();
  const FrameError at_early = ErrorOf(scene, result.sequence, early);
  const FrameError at_middle = ErrorOf(scene, result.sequence, kMiddleFrame);
  const FrameError at_end = ErrorOf(scene, result.sequence, kFrames - 1);
  std::cout << "drift: RMS " << at_end.rms << " mm at the end, " << at_early.rms << " at frame "
            << early << " (similar pose), " << at_middle.rms << " in the middle\n";
  EXPECT_LT(at_end.rms, at_early.rms + 0.01);
  EXPECT_LT(at_end.p95, at_early.p95 + 0.02);
  EXPECT_LT(at_end.rms, at_middle.rms);
}

#else  // FACECAP_SLOW_TESTS

// Why both flows (see reconstruct/tracking.h): without the anchor the error the motion builds up
// stays behind when the face relaxes. Also figures for the other settings.
TEST(TrackMeshSlowTest, TheAnchorTermKeepsDriftOut) {
  const Scene& scene = GetScene();
  const TrackingResult anchored = Track();
  TrackingOptions sequential_only;
  sequential_only.anchor_weight = 0.0;
  const TrackingResult sequential = Track(sequential_only);
  Print("default options", scene, anchored);
  Print("sequential flow only (anchor_weight 0)", scene, sequential);
  const int early = MatchingEarlyFrame();
  const FrameError a_end = ErrorOf(scene, anchored.sequence, kFrames - 1);
  const FrameError s_end = ErrorOf(scene, sequential.sequence, kFrames - 1);
  const FrameError s_early = ErrorOf(scene, sequential.sequence, early);
  // Measured: 0.079 mm RMS at the end with the anchor, 0.143 without (0.107 at frame 3).
  EXPECT_LT(a_end.rms, 0.75 * s_end.rms);
  EXPECT_GT(s_end.rms, s_early.rms);
}

TEST(TrackMeshSlowTest, OtherSettingsStayWithinTheAim) {
  const Scene& scene = GetScene();
  struct Setting {
    std::string label;
    TrackingOptions options;
  };
  std::vector<Setting> settings(3);
  settings[0].label = "DIS medium (half resolution)";
  settings[0].options.flow_preset = FlowPreset::kMedium;
  settings[1].label = "smoothness of the displacement from the reference";
  settings[1].options.smoothness_reference = SmoothnessReference::kReferenceFrame;
  settings[2].label = "uniform Laplacian";
  settings[2].options.laplacian = LaplacianWeights::kUniform;
  for (const Setting& setting : settings) {
    const TrackingResult result = Track(setting.options);
    Print(setting.label, scene, result);
    double worst = 0.0;
    for (int f = 1; f < kFrames; ++f)
      worst = std::max(worst, ErrorOf(scene, result.sequence, f).rms);
    // The project's aim at 640x480 and 500 mm.
    EXPECT_LT(worst, 0.5) << setting.label;
  }
}

#endif  // FACECAP_SLOW_TESTS

}  // namespace
}  // namespace facecap
