// Dense stereo against the synthetic rig's ground truth. The synthetic face (canonical face
// refined to ~50 k vertices, speckled skin texture) is rendered by the 4-camera arc rig at
// 640x480 with sensor noise and unequal exposures; each camera's stereo depth is compared with the
// renderer's true depth resampled into the camera's undistorted grid (median and 90th percentile
// of the absolute error, coverage of the face, gross errors, depth where there is no surface) and
// its normals with the normals of the true depth. A textured plane checks the geometry of
// rectification and conversion exactly; the normal estimator is checked on analytic planes.
#include "reconstruct/stereo.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/rig_renderer.h"
#include "core/error.h"
#include "core/geometry.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"

namespace facecap {
namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

// The renderer's depth (camera z at the centre of each distorted pixel) in the undistorted grid.
struct TrueDepth {
  // Bilinear in the distorted image where the four pixels around the ray's pixel lie on one
  // surface (within 5 mm of each other), else NaN.
  DepthImage depth_mm;
  // 1 where none of the four pixels sees a surface: the ray certainly misses the face.
  std::vector<uint8_t> backdrop;
};

TrueDepth ResampleTrueDepth(const Camera& camera, const RenderedFrame& frame) {
  TrueDepth truth;
  truth.depth_mm = DepthImage::Constant(camera.height, camera.width, kNaNf);
  truth.backdrop.assign(static_cast<size_t>(camera.width) * camera.height, 0);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector2d n((u - camera.K(0, 2)) / camera.K(0, 0),
                              (v - camera.K(1, 2)) / camera.K(1, 1));
      const Eigen::Vector2d p = camera.NormalizedToPixel(n);
      const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= camera.width || y0 + 1 >= camera.height) continue;
      const double a = p.x() - x0, b = p.y() - y0;
      const double d00 = frame.Depth(x0, y0), d10 = frame.Depth(x0 + 1, y0);
      const double d01 = frame.Depth(x0, y0 + 1), d11 = frame.Depth(x0 + 1, y0 + 1);
      const int finite =
          std::isfinite(d00) + std::isfinite(d10) + std::isfinite(d01) + std::isfinite(d11);
      truth.backdrop[static_cast<size_t>(v) * camera.width + u] = finite == 0;
      const double lo = std::min({d00, d10, d01, d11}), hi = std::max({d00, d10, d01, d11});
      if (finite < 4 || hi - lo > 5.0) continue;
      truth.depth_mm(v, u) = static_cast<float>((1 - a) * (1 - b) * d00 + a * (1 - b) * d10 +
                                                (1 - a) * b * d01 + a * b * d11);
    }
  }
  return truth;
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return NAN;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * values.size()));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

struct DepthComparison {
  double median_mm = NAN, p90_mm = NAN, p99_mm = NAN;
  int face_pixels = 0;    // pixels with a true depth
  double coverage = 0.0;  // of the face pixels, those with a stereo depth
  double gross = 0.0;     // of those, errors above 2 mm
  double off_face = 0.0;  // of all stereo pixels, those where the truth is backdrop
};

DepthComparison Compare(const DepthImage& stereo, const TrueDepth& truth) {
  DepthComparison c;
  std::vector<double> errors;
  int stereo_count = 0, off = 0, gross = 0;
  for (Eigen::Index i = 0; i < stereo.size(); ++i) {
    const float s = stereo.data()[i], t = truth.depth_mm.data()[i];
    stereo_count += std::isfinite(s);
    c.face_pixels += std::isfinite(t);
    off += std::isfinite(s) && truth.backdrop[i];
    if (std::isfinite(s) && std::isfinite(t)) {
      errors.push_back(std::abs(double(s) - t));
      gross += errors.back() > 2.0;
    }
  }
  c.median_mm = Quantile(errors, 0.5);
  c.p90_mm = Quantile(errors, 0.9);
  c.p99_mm = Quantile(errors, 0.99);
  c.coverage = double(errors.size()) / std::max(1, c.face_pixels);
  c.gross = double(gross) / std::max<size_t>(1, errors.size());
  c.off_face = double(off) / std::max(1, stereo_count);
  return c;
}

// The angle between two vectors, accurate for small angles too (acos of a float dot is not).
double AngleDegrees(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3d u = a.cast<double>(), v = b.cast<double>();
  return std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / kPi;
}

void PrintPair(const CameraRig& rig, const StereoPairReport& r) {
  std::printf(
      "stereo pair %s-%s: baseline %.1f mm, rectified %dx%d f %.1f px, disparities [%d, %d); "
      "left view %d matched, %d consistent; right view %d matched, %d consistent; "
      "rectify %.1f ms, match both views %.1f ms, refine %.1f ms, check+convert %.1f ms, "
      "total %.1f ms\n",
      rig.cameras[r.left].name.c_str(), rig.cameras[r.right].name.c_str(), r.baseline_mm,
      r.rectified_width, r.rectified_height, r.rectified_focal_px, r.min_disparity,
      r.min_disparity + r.disparity_count, r.matched_left, r.consistent_left, r.matched_right,
      r.consistent_right, 1e3 * r.rectify_seconds, 1e3 * r.match_seconds, 1e3 * r.refine_seconds,
      1e3 * r.convert_seconds, 1e3 * r.total_seconds);
}

// The synthetic face (canonical face refined to ~50 k vertices) with the skin `skin`, rendered
// by every camera of `rig` with sensor noise `noise_sigma` and exposures spread over
// `exposure_stops`; the images and each camera's true depth.
void RenderFace(const CameraRig& rig, const FaceTextureOptions& skin, double noise_sigma,
                double exposure_stops, std::vector<Image>* images, std::vector<TrueDepth>* truth) {
  const CanonicalFace face = LoadCanonicalFace();
  const RefinedFace refined = RefineFace(face, 50000, 1);
  const Texture texture(MakeFaceTexture(face, skin));
  TexturedMesh mesh;
  mesh.positions_mm = MeshPositions(refined.mesh);
  mesh.triangles = MeshTriangles(refined.mesh);
  mesh.uv = refined.uv;
  mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);
  const RigRenderer renderer(rig);
  const int cameras = static_cast<int>(rig.cameras.size());
  const std::vector<double> gains = MakeExposureGains(cameras, exposure_stops, 1);
  for (int c = 0; c < cameras; ++c) {
    SensorOptions sensor;
    sensor.exposure = gains[c];
    sensor.noise_sigma = noise_sigma;
    sensor.noise_seed = NoiseSeed(1, c, 0);
    const RenderedFrame frame = renderer.Render(c, mesh, texture, sensor);
    images->push_back(frame.image);
    truth->push_back(ResampleTrueDepth(rig.cameras[c], frame));
  }
}

class StereoFaceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      rig_ = std::make_unique<CameraRig>(MakeArcRig());
      // A realistic sensor: noise of 1 grey level, exposures differing by up to a quarter stop.
      RenderFace(*rig_, FaceTextureOptions(), 1.0, 0.25, &images_, &truth_);
      // Wall time depends on what else the machine runs; process CPU time (all threads) less so.
      const std::clock_t cpu_start = std::clock();
      depth_ = std::make_unique<StereoDepth>(ComputeStereoDepth(*rig_, images_));
      cpu_seconds_ = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    depth_.reset();
    rig_.reset();
    images_.clear();
    truth_.clear();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static std::unique_ptr<CameraRig> rig_;
  static std::vector<Image> images_;
  static std::vector<TrueDepth> truth_;
  static std::unique_ptr<StereoDepth> depth_;
  static double cpu_seconds_;
  static std::string error_;
};

std::unique_ptr<CameraRig> StereoFaceTest::rig_;
std::vector<Image> StereoFaceTest::images_;
std::vector<TrueDepth> StereoFaceTest::truth_;
std::unique_ptr<StereoDepth> StereoFaceTest::depth_;
double StereoFaceTest::cpu_seconds_ = 0.0;
std::string StereoFaceTest::error_;

// The key accuracy test. Measured with the single-scale matching (pyramid_levels 0, before
// ): median |error| 0.054-0.056 mm (0.13-0.15 mm with SGBM's own sub-pixel estimate,
// subpixel_radius_px = 0), 90th percentile 0.16-0.19 mm, coverage of the face 0.77-0.78 for the
// end cameras (one neighbour each) and 0.85 for the middle ones, errors above 2 mm 0.2-0.5 % of
// the pixels (grazing views at the sides of the face and of the nose), depth where the truth is
// backdrop 0.2-1.1 % (the silhouette); the tolerances left about 2x room. With the default
// coarse-to-fine fill (it adds depth where a block is untextured: the mouth, the outline):
// median 0.056-0.059 mm, p90 0.18-0.21 mm, coverage 0.83-0.89, above 2 mm 0.7-1.2 %, off the
// face 0.4-1.6 %; the gross-error bound (1.2 %) now has almost no room left.
TEST_F(StereoFaceTest, DepthMatchesTheRenderedTruth) {
  ASSERT_EQ(depth_->cameras.size(), 4u);
  ASSERT_EQ(depth_->pairs.size(), 3u);
  std::printf("stereo: %zu pairs and 4 normal maps in %.2f CPU-seconds (%.2f per pair)\n",
              depth_->pairs.size(), cpu_seconds_, cpu_seconds_ / depth_->pairs.size());
  for (const StereoPairReport& r : depth_->pairs) {
    PrintPair(*rig_, r);
    EXPECT_NEAR(r.baseline_mm, 202.2, 0.5);  // 2 x 500 mm x sin(70 / 6 degrees)
    EXPECT_EQ(r.right, r.left + 1);          // camera 0 is on the face's right: the left view
  }
  for (int c = 0; c < 4; ++c) {
    const CameraDepth& cd = depth_->cameras[c];
    const bool end = c == 0 || c == 3;
    ASSERT_EQ(cd.depth_mm.rows(), 480);
    ASSERT_EQ(cd.depth_mm.cols(), 640);
    ASSERT_EQ(cd.normals.rows(), 640 * 480);
    EXPECT_EQ(cd.camera.distortion.norm(), 0.0);
    EXPECT_EQ(cd.camera.K, rig_->cameras[c].K);
    EXPECT_EQ(cd.pair_count, end ? 1 : 2);
    const DepthComparison k = Compare(cd.depth_mm, truth_[c]);
    std::printf(
        "stereo %s: %d face pixels, coverage %.3f, |error| median %.3f mm, p90 %.3f mm, "
        "p99 %.3f mm, above 2 mm %.4f, off the face %.4f\n",
        cd.camera.name.c_str(), k.face_pixels, k.coverage, k.median_mm, k.p90_mm, k.p99_mm, k.gross,
        k.off_face);
    ASSERT_GT(k.face_pixels, 50000) << cd.camera.name;
    EXPECT_LT(k.median_mm, 0.12) << cd.camera.name;
    EXPECT_LT(k.p90_mm, 0.35) << cd.camera.name;
    EXPECT_GT(k.coverage, end ? 0.70 : 0.78) << cd.camera.name;
    EXPECT_LT(k.gross, 0.012) << cd.camera.name;
    EXPECT_LT(k.off_face, 0.025) << cd.camera.name;
    RecordProperty(cd.camera.name + "_median_mm", std::to_string(k.median_mm));
    RecordProperty(cd.camera.name + "_p90_mm", std::to_string(k.p90_mm));
    RecordProperty(cd.camera.name + "_coverage", std::to_string(k.coverage));
  }
}

// Normals from stereo depth against the normals the same plane fit gives on the true depth
// (so that only the stereo error is measured). Measured: median 1.2-1.5 degrees, 90th percentile
// 2.6-3.4 degrees, a normal at 97 % of the depth pixels.
TEST_F(StereoFaceTest, NormalsMatchTheNormalsOfTheTrueDepth) {
  const StereoOptions options;
  for (int c = 0; c < 4; ++c) {
    const CameraDepth& cd = depth_->cameras[c];
    const NormalImage truth = EstimateDepthNormals(
        cd.camera, truth_[c].depth_mm, options.normal_radius_px, options.normal_depth_gap_mm);
    std::vector<double> angles;
    int with_depth = 0, with_normal = 0;
    for (Eigen::Index i = 0; i < cd.depth_mm.size(); ++i) {
      const bool depth = std::isfinite(cd.depth_mm.data()[i]);
      const bool normal = std::isfinite(cd.normals(i, 0));
      with_depth += depth;
      with_normal += normal;
      EXPECT_TRUE(depth || !normal) << "a normal without a depth at pixel " << i;
      if (!normal || !std::isfinite(truth(i, 0))) continue;
      const Eigen::Vector3f n = cd.normals.row(i).transpose();
      ASSERT_NEAR(n.norm(), 1.0f, 1e-4f);
      // Towards the camera: the normal and the viewing ray point against each other.
      const int x = static_cast<int>(i % cd.camera.width),
                y = static_cast<int>(i / cd.camera.width);
      const Eigen::Vector3d ray = cd.camera.K.inverse() * Eigen::Vector3d(x, y, 1.0);
      EXPECT_LT(n.cast<double>().dot(ray), 0.0);
      angles.push_back(AngleDegrees(n, truth.row(i).transpose()));
    }
    const double median = Quantile(angles, 0.5), p90 = Quantile(angles, 0.9);
    std::printf(
        "stereo %s normals: %d of %d depth pixels, angle to truth median %.2f, p90 %.2f "
        "degrees\n",
        cd.camera.name.c_str(), with_normal, with_depth, median, p90);
    EXPECT_GT(with_normal, 0.93 * with_depth) << cd.camera.name;
    EXPECT_LT(median, 3.0) << cd.camera.name;
    EXPECT_LT(p90, 7.0) << cd.camera.name;
  }
}

// A middle camera's map combines two pairs: where both pairs give a depth the combined depth is
// theirs, and requiring both pairs trades coverage for accuracy. (Only the pairs of camera 1 are
// matched: 0-1 and 1-2.)
TEST_F(StereoFaceTest, CombiningTwoPairsKeepsAgreeingDepths) {
  StereoOptions both;
  both.keep_single_pair = false;
  both.pairs = {{0, 1}, {1, 2}};
  const StereoDepth strict = ComputeStereoDepth(*rig_, images_, both);
  {
    const int c = 1;
    const DepthComparison loose = Compare(depth_->cameras[c].depth_mm, truth_[c]);
    const DepthComparison agreeing = Compare(strict.cameras[c].depth_mm, truth_[c]);
    std::printf(
        "stereo %s, depth from both pairs only: coverage %.3f, median %.3f mm, p90 %.3f "
        "mm, above 2 mm %.4f\n",
        rig_->cameras[c].name.c_str(), agreeing.coverage, agreeing.median_mm, agreeing.p90_mm,
        agreeing.gross);
    EXPECT_LT(agreeing.coverage, loose.coverage);
    EXPECT_LT(agreeing.p90_mm, loose.p90_mm);
    EXPECT_LT(agreeing.gross, 0.005);  // two pairs rarely agree on a wrong depth
    // Every strict pixel is also in the default map, with the same depth.
    for (Eigen::Index i = 0; i < strict.cameras[c].depth_mm.size(); ++i) {
      const float s = strict.cameras[c].depth_mm.data()[i];
      if (std::isfinite(s)) {
        ASSERT_EQ(s, depth_->cameras[c].depth_mm.data()[i]);
      }
    }
  }
  // Camera 0 has one pair: the option changes nothing there.
  EXPECT_EQ(strict.cameras[0].depth_mm.cwiseEqual(depth_->cameras[0].depth_mm).count() +
                (strict.cameras[0].depth_mm.array().isNaN() &&
                 depth_->cameras[0].depth_mm.array().isNaN())
                    .count(),
            640 * 480);
}

TEST_F(StereoFaceTest, RejectsInvalidInput) {
  std::vector<Image> three(images_.begin(), images_.begin() + 3);
  EXPECT_THROW(ComputeStereoDepth(*rig_, three), InvalidInput);
  std::vector<Image> small = images_;
  small[2] = Image(320, 240);
  EXPECT_THROW(ComputeStereoDepth(*rig_, small), InvalidInput);
  StereoOptions options;
  options.pairs = {{0, 4}};
  EXPECT_THROW(ComputeStereoDepth(*rig_, images_, options), InvalidInput);
  options.pairs = {{0, 1}, {1, 0}};
  EXPECT_THROW(ComputeStereoDepth(*rig_, images_, options), InvalidInput);
  // A depth range whose disparities would not fit the rectified image.
  options = StereoOptions();
  options.min_depth_mm = 60.0;
  EXPECT_THROW(MatchStereoPair(rig_->cameras[0], rig_->cameras[1], images_[0], images_[1], options),
               InvalidInput);
  // Two cameras at one place, and two stacked vertically.
  Camera copy = rig_->cameras[1];
  copy.name = "copy";
  EXPECT_THROW(MatchStereoPair(rig_->cameras[1], copy, images_[1], images_[1]), InvalidInput);
  Camera above = rig_->cameras[1];
  above.name = "above";
  above.t = rig_->cameras[1].t + Eigen::Vector3d(0.0, 150.0, 0.0);  // 150 mm up in the image
  EXPECT_THROW(MatchStereoPair(rig_->cameras[1], above, images_[1], images_[1]), InvalidInput);
}

// Natural skin: no make-up speckle, pores of 0.07-0.17 mm (a tenth of a pixel here),
// +-6 % mottled pigment, a subsurface-like softening, 2 grey levels of noise. At 640x480 almost
// nothing is left for a 5 x 5 block at full resolution; the coarse-to-fine matching
// (StereoOptions::pyramid_levels) finds the skin's low-frequency pigment and shading at a
// quarter of the resolution and refines it level by level. Measured (pyramid_levels 0 against
// the default 2): coverage of the face 0.10-0.13 against 0.52-0.60; with the coarse-to-fine
// depth, median |error| 0.26-0.30 mm, p90 0.83-0.92 mm, above 2 mm 1.5-2.1 %, depth where the
// truth is backdrop 0.7-2.3 % (the silhouette, as on speckled skin). The speckled face's median
// is 0.055 mm: smooth skin at this resolution is measured five times less precisely.
TEST(StereoNaturalSkinTest, CoarseToFineCoversSmoothSkin) {
  FaceTextureOptions skin;
  skin.speckle_coverage = 0.0;
  skin.pore_diameter_mm = 0.12;
  skin.pores_per_mm2 = 0.8;
  skin.pore_darkness = 0.25;
  skin.mottle = 0.06;
  skin.subsurface_mm = 0.25;
  skin.subsurface_mix = 0.5;
  const CameraRig rig = MakeArcRig();
  std::vector<Image> images;
  std::vector<TrueDepth> truth;
  RenderFace(rig, skin, 2.0, 0.35, &images, &truth);
  StereoOptions single;
  single.pyramid_levels = 0;
  const StereoDepth fine = ComputeStereoDepth(rig, images, single);
  const StereoDepth coarse = ComputeStereoDepth(rig, images);  // the default: 2 levels
  for (int c = 0; c < 4; ++c) {
    const DepthComparison f = Compare(fine.cameras[c].depth_mm, truth[c]);
    const DepthComparison k = Compare(coarse.cameras[c].depth_mm, truth[c]);
    std::printf(
        "natural skin %s: coverage %.3f single-scale, %.3f coarse-to-fine; |error| median "
        "%.3f mm, p90 %.3f, above 2 mm %.4f, off the face %.4f\n",
        rig.cameras[c].name.c_str(), f.coverage, k.coverage, k.median_mm, k.p90_mm, k.gross,
        k.off_face);
    EXPECT_LT(f.coverage, 0.2) << "the condition is meant to defeat single-scale matching";
    EXPECT_GT(k.coverage, 0.40) << rig.cameras[c].name;
    EXPECT_GT(k.coverage, 3.0 * f.coverage) << rig.cameras[c].name;
    EXPECT_LT(k.median_mm, 0.45) << rig.cameras[c].name;
    EXPECT_LT(k.p90_mm, 1.3) << rig.cameras[c].name;
    EXPECT_LT(k.gross, 0.04) << rig.cameras[c].name;
    EXPECT_LT(k.off_face, 0.04) << rig.cameras[c].name;
  }
}

TEST(StereoOptionsTest, CheckNamesTheBadField) {
  EXPECT_NO_THROW(StereoOptions().Check());
  auto expect_bad = [](StereoOptions options, const std::string& field) {
    try {
      options.Check();
      ADD_FAILURE() << field << " was accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  StereoOptions o;
  o.max_depth_mm = 300.0;
  expect_bad(o, "min_depth_mm");
  o = StereoOptions();
  o.block_size = 4;
  expect_bad(o, "block_size");
  o = StereoOptions();
  o.penalty_large = 4.0;
  expect_bad(o, "penalty_small");
  o = StereoOptions();
  o.uniqueness_ratio = 101;
  expect_bad(o, "uniqueness_ratio");
  o = StereoOptions();
  o.rectified_scale = 0.0;
  expect_bad(o, "rectified_scale");
  o = StereoOptions();
  o.pairs = {{2, 2}};
  expect_bad(o, "pairs");
  o = StereoOptions();
  o.pyramid_levels = 5;
  expect_bad(o, "pyramid_levels");
  o = StereoOptions();
  o.coarse_block_size = 4;
  expect_bad(o, "coarse_block_size");
  o = StereoOptions();
  o.coarse_penalty_large = 2.0;
  expect_bad(o, "coarse_penalty_large");
  o = StereoOptions();
  o.coarse_refine_radius_px = 0;
  expect_bad(o, "coarse_refine_radius_px");
  o = StereoOptions();
  o.coarse_max_sigma_px = 0.0;
  expect_bad(o, "coarse_max_sigma_px");
  o = StereoOptions();
  o.coarse_min_texture_grey = NAN;
  expect_bad(o, "coarse_min_texture_grey");
  o = StereoOptions();
  o.normal_radius_px = 0;
  expect_bad(o, "normal_radius_px");
  o = StereoOptions();
  o.agreement_mm = -1.0;
  expect_bad(o, "agreement_mm");
  o = StereoOptions();
  o.min_texture_grey = NAN;
  expect_bad(o, "min_texture_grey");
}

// The whole geometry chain (rectification, the principal points chosen for the pair, disparity to
// depth, the homography into each camera's undistorted grid, through the lens distortion) on a
// textured plane whose depth is known exactly at every pixel. Measured: median |error| 0.03 mm
// (0.09-0.11 mm with SGBM's own sub-pixel estimate; a plane facing both cameras, at one
// disparity, came out 0.28 mm too far without the refinement), 99th percentile 0.13 mm, normals
// within 0.7-0.85 degrees, every pixel of the plane covered.
TEST(StereoPlaneTest, TiltedPlaneDepthAndNormalAreExact) {
  const CameraRig rig = MakeArcRig();
  // A plane through the rig's target, turned 20 degrees about the vertical axis, 200 mm wide.
  const Eigen::Vector3d center(0.0, -30.0, 0.0);
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(20.0 * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d ex = turn * Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d normal_in_world = turn * Eigen::Vector3d::UnitZ();
  const double half = 100.0;
  TexturedMesh plane;
  plane.positions_mm.resize(4, 3);
  plane.positions_mm.row(0) = (center - half * ex - half * ey).transpose();
  plane.positions_mm.row(1) = (center + half * ex - half * ey).transpose();
  plane.positions_mm.row(2) = (center + half * ex + half * ey).transpose();
  plane.positions_mm.row(3) = (center - half * ex + half * ey).transpose();
  plane.triangles.resize(2, 3);
  plane.triangles << 0, 1, 2, 0, 2, 3;
  plane.uv.resize(4, 2);
  plane.uv << 0, 1, 1, 1, 1, 0, 0, 0;
  // Random grey texels of 1.6 mm (about 2.7 px at 500 mm): texture everywhere.
  std::mt19937 random(7);
  std::uniform_int_distribution<int> grey(40, 230);
  Image pattern(125, 125);
  for (int y = 0; y < 125; ++y) {
    for (int x = 0; x < 125; ++x) {
      const uint8_t g = static_cast<uint8_t>(grey(random));
      pattern.Set(x, y, {g, g, g});
    }
  }
  const Texture texture(pattern);
  RigRenderOptions render_options;
  render_options.lighting.lights.clear();
  render_options.lighting.ambient = Eigen::Vector3d::Constant(0.9);
  const RigRenderer renderer(rig, render_options);
  const int a = 1, b = 2;
  const StereoPairDepth pair =
      MatchStereoPair(rig.cameras[a], rig.cameras[b], renderer.Render(a, plane, texture).image,
                      renderer.Render(b, plane, texture).image);
  CameraRig two;
  two.cameras = {rig.cameras[a], rig.cameras[b]};
  PrintPair(two, pair.report);
  for (int k = 0; k < 2; ++k) {
    const Camera& camera = pair.views[k].camera;
    const Eigen::Vector3d n_cam = camera.R * normal_in_world;
    const double offset = n_cam.dot(camera.PointInCamera(center));  // plane: n . p = offset
    std::vector<double> errors, angles;
    int plane_pixels = 0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const Eigen::Vector3d ray = camera.K.inverse() * Eigen::Vector3d(x, y, 1.0);
        const double z = offset / n_cam.dot(ray);  // camera z along the ray (x, y, 1)
        const Eigen::Vector3d p = z * ray;
        const Eigen::Vector3d local = camera.R.transpose() * (p - camera.t) - center;
        if (std::abs(local.dot(ex)) > half - 10.0 || std::abs(local.dot(ey)) > half - 10.0) {
          continue;
        }
        // Only rays the real camera saw (the lens maps a few grid pixels outside its image).
        const Eigen::Vector2d seen =
            rig.cameras[k == 0 ? a : b].Project(camera.R.transpose() * (p - camera.t));
        if (seen.x() < 8 || seen.y() < 8 || seen.x() > camera.width - 9 ||
            seen.y() > camera.height - 9) {
          continue;
        }
        ++plane_pixels;
        const float d = pair.views[k].Depth(x, y);
        if (!std::isfinite(d)) continue;
        errors.push_back(std::abs(d - z));
        const Eigen::Vector3f n = pair.views[k].normals.row(y * camera.width + x).transpose();
        if (std::isfinite(n.x())) {
          angles.push_back(AngleDegrees(n, n_cam.normalized().cast<float>()));
        }
      }
    }
    const double coverage = double(errors.size()) / plane_pixels;
    const double median = Quantile(errors, 0.5), p99 = Quantile(errors, 0.99);
    const double angle = Quantile(angles, 0.5);
    std::printf(
        "stereo plane, %s: coverage %.3f, |error| median %.4f mm, p99 %.4f mm, normal "
        "median %.2f degrees\n",
        camera.name.c_str(), coverage, median, p99, angle);
    EXPECT_GT(coverage, 0.95) << camera.name;
    EXPECT_LT(median, 0.06) << camera.name;
    EXPECT_LT(p99, 0.25) << camera.name;
    EXPECT_LT(angle, 1.7) << camera.name;
  }
}

// The plane fit on exact planes: the normal is the plane's to rounding, oriented towards the
// camera, and a depth edge does not bend the normals beside it.
TEST(EstimateDepthNormalsTest, PlanesGiveTheirNormalsAcrossADepthEdge) {
  Camera camera;
  camera.name = "pinhole";
  camera.width = 120;
  camera.height = 90;
  camera.K << 200.0, 0.0, 59.5, 0.0, 201.0, 44.5, 0.0, 0.0, 1.0;
  const Eigen::Vector3d n_near = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();
  const Eigen::Vector3d n_far = Eigen::Vector3d(-0.4, 0.1, -1.0).normalized();
  DepthImage depth(camera.height, camera.width);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Eigen::Vector3d ray = camera.K.inverse() * Eigen::Vector3d(x, y, 1.0);
      // Left half: a plane through (0, 0, 400); right half: one through (0, 0, 450).
      const bool near = x < 60;
      const Eigen::Vector3d& n = near ? n_near : n_far;
      depth(y, x) =
          static_cast<float>(n.dot(Eigen::Vector3d(0, 0, near ? 400.0 : 450.0)) / n.dot(ray));
    }
  }
  depth(40, 30) = kNaNf;  // a hole
  const NormalImage normals = EstimateDepthNormals(camera, depth, 3, 5.0);
  double worst = 0.0;
  int estimated = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Eigen::Vector3f n = normals.row(y * camera.width + x).transpose();
      if (x == 30 && y == 40) {
        EXPECT_TRUE(std::isnan(n.x()));
        continue;
      }
      if (!std::isfinite(n.x())) continue;
      ++estimated;
      worst = std::max(worst, AngleDegrees(n, (x < 60 ? n_near : n_far).cast<float>()));
    }
  }
  // The planes change by up to 3.6 mm across the window (a 5 mm gap keeps them whole), the depth
  // edge by 27 mm or more; corners and borders keep half of their window: every pixel but the
  // hole has a normal.
  EXPECT_EQ(estimated, camera.width * camera.height - 1);
  EXPECT_LT(worst, 0.01);
  EXPECT_THROW(EstimateDepthNormals(camera, DepthImage(10, 10), 3, 3.0), InvalidInput);
  EXPECT_THROW(EstimateDepthNormals(camera, depth, 0, 3.0), InvalidInput);
}

TEST(UndistortedCameraTest, KeepsEverythingButTheDistortion) {
  const Camera camera = MakeArcRig().cameras[2];
  const Camera pinhole = UndistortedCamera(camera);
  EXPECT_EQ(pinhole.name, camera.name);
  EXPECT_EQ(pinhole.K, camera.K);
  EXPECT_EQ(pinhole.R, camera.R);
  EXPECT_EQ(pinhole.t, camera.t);
  EXPECT_EQ(pinhole.width, camera.width);
  EXPECT_EQ(pinhole.distortion.norm(), 0.0);
  ASSERT_GT(camera.distortion.norm(), 0.0);
  // A point projects with the pinhole model K (X / Z, Y / Z).
  const Eigen::Vector3d p(20.0, -10.0, 30.0);
  const Eigen::Vector3d q = camera.K * camera.PointInCamera(p);
  EXPECT_LT((pinhole.Project(p) - q.head<2>() / q.z()).norm(), 1e-9);
}

}  // namespace
}  // namespace facecap

namespace facecap {
namespace {

// Default pairs: neighbours along the arc; with two rows (every other camera above, as the
// high-definition rig has them), neighbours within a row, never one above the other.
TEST(SideBySidePairsTest, PairsNeighboursAlongTheRows) {
  const CameraRig arc = MakeArcRig();
  const std::vector<std::array<int, 2>> expected = {{0, 1}, {1, 2}, {2, 3}};
  EXPECT_EQ(SideBySidePairs(arc), expected);

  ArcRigOptions two_rows;
  two_rows.camera_count = 8;
  two_rows.arc_degrees = 80.0;
  const CameraRig rig = MakeArcRig(two_rows);
  const auto pairs = SideBySidePairs(rig);
  EXPECT_FALSE(pairs.empty());
  for (const auto& [a, b] : pairs) {
    const Eigen::Vector3d baseline =
        rig.cameras[a].R * (rig.cameras[b].Center() - rig.cameras[a].Center());
    EXPECT_GT(std::abs(baseline.x()), 2.0 * std::abs(baseline.y())) << a << "-" << b;
    // Same row: the cameras' heights agree.
    EXPECT_NEAR(rig.cameras[a].Center().y(), rig.cameras[b].Center().y(), 1.0) << a << "-" << b;
  }
  // Every camera takes part in a pair.
  std::vector<int> count(rig.cameras.size(), 0);
  for (const auto& [a, b] : pairs) ++count[a], ++count[b];
  for (size_t c = 0; c < count.size(); ++c) EXPECT_GE(count[c], 1) << "camera " << c;
}

}  // namespace
}  // namespace facecap
