// The rig renderer against its ground truth: a vertex projected with its camera lands where the
// renderer drew it (the depth buffer at the projection holds the vertex's depth; a dot painted at
// the vertex's UV is centred on the projection to sub-pixel accuracy), a plane's depth is exact
// through the lens distortion at every pixel, renders are deterministic and independent of
// threading, the backdrop separates from the face, exposure and noise act as specified.
#include "capture/rig_renderer.h"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "core/error.h"
#include "core/geometry.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"

namespace facecap {
namespace {

double Luminance(const Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// Bilinear depth at a pixel position (OpenCV convention); NaN unless the four pixels around it
// hold depths of one surface.
// `range`, when given, receives the depth range of the four pixels.
double DepthAt(const RenderedFrame& frame, const Eigen::Vector2d& pixel, double* range = nullptr) {
  const int x0 = static_cast<int>(std::floor(pixel.x())),
            y0 = static_cast<int>(std::floor(pixel.y()));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= frame.image.width || y0 + 1 >= frame.image.height) return NAN;
  const double a = pixel.x() - x0, b = pixel.y() - y0;
  const double d00 = frame.Depth(x0, y0), d10 = frame.Depth(x0 + 1, y0);
  const double d01 = frame.Depth(x0, y0 + 1), d11 = frame.Depth(x0 + 1, y0 + 1);
  const double lo = std::min({d00, d10, d01, d11}), hi = std::max({d00, d10, d01, d11});
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi - lo > 5.0) return NAN;
  if (range) *range = hi - lo;
  return (1 - a) * (1 - b) * d00 + a * (1 - b) * d10 + (1 - a) * b * d01 + a * b * d11;
}

class RigRendererTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      face_ = std::make_unique<CanonicalFace>(LoadCanonicalFace());
      refined_ = std::make_unique<RefinedFace>(RefineFace(*face_, 50000, 1));
      FaceTextureOptions texture_options;
      texture_options.size = 1024;  // the texture matters little here; quicker to paint
      texture_ = std::make_unique<Texture>(MakeFaceTexture(*face_, texture_options));
      mesh_ = std::make_unique<TexturedMesh>();
      mesh_->positions_mm = MeshPositions(refined_->mesh);
      mesh_->triangles = MeshTriangles(refined_->mesh);
      mesh_->uv = refined_->uv;
      mesh_->normals = VertexNormals(mesh_->triangles, mesh_->positions_mm);
      renderer_ = std::make_unique<RigRenderer>(MakeArcRig());
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    renderer_.reset();
    mesh_.reset();
    texture_.reset();
    refined_.reset();
    face_.reset();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static const CameraRig& Rig() { return renderer_->rig(); }
  // Cosine between a vertex's normal and the direction to the camera.
  static double Facing(const Camera& camera, int v) {
    const Eigen::Vector3d p = mesh_->positions_mm.row(v).transpose();
    return mesh_->normals.row(v).dot((camera.Center() - p).normalized());
  }

  static std::unique_ptr<CanonicalFace> face_;
  static std::unique_ptr<RefinedFace> refined_;
  static std::unique_ptr<Texture> texture_;
  static std::unique_ptr<TexturedMesh> mesh_;
  static std::unique_ptr<RigRenderer> renderer_;
  static std::string error_;
};

std::unique_ptr<CanonicalFace> RigRendererTest::face_;
std::unique_ptr<RefinedFace> RigRendererTest::refined_;
std::unique_ptr<Texture> RigRendererTest::texture_;
std::unique_ptr<TexturedMesh> RigRendererTest::mesh_;
std::unique_ptr<RigRenderer> RigRendererTest::renderer_;
std::string RigRendererTest::error_;

// The key test of the rig: a ground-truth vertex projected with its
// ground-truth camera lands where the renderer drew it, checked against the depth buffer.
TEST_F(RigRendererTest, DepthAtTheProjectionOfAVertexIsTheVertexDepth) {
  for (int c = 0; c < static_cast<int>(Rig().cameras.size()); ++c) {
    const Camera& camera = Rig().cameras[c];
    const RenderedFrame frame = renderer_->Render(c, *mesh_, *texture_);
    ASSERT_EQ(frame.image.width, camera.width);
    ASSERT_EQ(frame.depth_mm.size(), static_cast<size_t>(camera.width * camera.height));
    int tested = 0, visible = 0, behind = 0;
    std::vector<double> errors;
    for (int v = 0; v < static_cast<int>(mesh_->positions_mm.rows()); ++v) {
      if (Facing(camera, v) < 0.3) continue;
      const Eigen::Vector3d p = mesh_->positions_mm.row(v).transpose();
      double range = 0.0;
      const double depth = DepthAt(frame, camera.Project(p), &range);
      if (!std::isfinite(depth)) continue;
      ++tested;
      const double error = depth - camera.PointInCamera(p).z();
      // Interpolating depth between pixel centres on a faceted surface with relief errs by a
      // fraction of the depth change across the pixel: that is the tolerance.
      const double tolerance = 0.02 + 0.25 * range;
      // What the camera sees at the vertex's pixel is not behind the vertex.
      if (error > tolerance) ++behind;
      if (std::abs(error) <= tolerance) {
        ++visible;
        errors.push_back(std::abs(error));
      }
    }
    ASSERT_GT(tested, 10000) << camera.name;
    EXPECT_LT(behind, 0.002 * tested) << camera.name;
    // Front-facing vertices are visible except where the nose hides them (side cameras).
    EXPECT_GT(visible, 0.93 * tested) << camera.name;
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    EXPECT_LT(errors[errors.size() / 2], 0.01) << camera.name;
    RecordProperty(camera.name + "_median_depth_error_mm",
                   std::to_string(errors[errors.size() / 2]));
    RecordProperty(camera.name + "_behind", std::to_string(behind));
  }
}

// A dot painted at a vertex's UV appears centred on the vertex's projection (sub-pixel; through
// the supersampling, the texture filtering and the lens distortion).
TEST_F(RigRendererTest, DotsPaintedAtVerticesAreCentredOnTheirProjections) {
  // Dots at canonical vertices at least 10 mm apart (canonical vertex i is refined vertex i),
  // except on the inner lip and lid contours: the triangles spanning the mouth and the eyes are
  // degenerate in UV, so a dot there shows on both lips or lids.
  const std::set<int> contours = {78,  191, 80,  81,  82,  13,  312, 311, 310, 415, 308, 95,  88,
                                  178, 87,  14,  317, 402, 318, 324, 246, 161, 160, 159, 158, 157,
                                  173, 33,  7,   163, 144, 145, 153, 154, 155, 133, 466, 388, 387,
                                  386, 385, 384, 398, 263, 249, 390, 373, 374, 380, 381, 382, 362};
  std::vector<int> dots;
  for (int v = 0; v < kCanonicalVertexCount; ++v) {
    if (contours.count(v)) continue;
    const Eigen::Vector3d p = mesh_->positions_mm.row(v).transpose();
    bool far = true;
    for (int d : dots) far = far && (mesh_->positions_mm.row(d).transpose() - p).norm() > 10.0;
    if (far) dots.push_back(v);
  }
  ASSERT_GT(dots.size(), 60u);
  const int size = 2048;
  const double sigma_texels = 6.0;  // about 0.7 mm on the surface
  Image plain(size, size, {230, 230, 230});
  Image dotted = plain;
  for (int d : dots) {
    const double cx = mesh_->uv(d, 0) * size, cy = mesh_->uv(d, 1) * size;
    const int r = static_cast<int>(std::ceil(3.5 * sigma_texels));
    for (int y = static_cast<int>(cy) - r; y <= static_cast<int>(cy) + r; ++y) {
      for (int x = static_cast<int>(cx) - r; x <= static_cast<int>(cx) + r; ++x) {
        if (!dotted.Contains(x, y)) continue;
        const double d2 = (x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy);
        const double g = std::exp(-d2 / (2 * sigma_texels * sigma_texels));
        const uint8_t value = static_cast<uint8_t>(
            std::lround(255.0 * LinearToSrgb(SrgbToLinear(230 / 255.0) * (1.0 - 0.9 * g))));
        dotted.Set(x, y, {value, value, value});
      }
    }
  }
  // Flat lighting, so that shading adds nothing.
  RigRenderOptions options;
  options.lighting.lights.clear();
  options.lighting.ambient = Eigen::Vector3d::Constant(0.7);
  const RigRenderer renderer(MakeArcRig(), options);
  const Texture plain_texture(plain), dotted_texture(dotted);
  double sum2 = 0.0, worst = 0.0;
  int count = 0;
  for (int c = 0; c < static_cast<int>(renderer.rig().cameras.size()); ++c) {
    const Camera& camera = renderer.rig().cameras[c];
    const RenderedFrame base = renderer.Render(c, *mesh_, plain_texture);
    const RenderedFrame frame = renderer.Render(c, *mesh_, dotted_texture);
    for (int d : dots) {
      if (Facing(camera, d) < 0.6) continue;
      const Eigen::Vector3d p = mesh_->positions_mm.row(d).transpose();
      const Eigen::Vector2d projection = camera.Project(p);
      const double depth = DepthAt(frame, projection);
      if (!(std::abs(depth - camera.PointInCamera(p).z()) < 0.1)) continue;  // hidden
      const int r = 6;
      const int px = static_cast<int>(std::lround(projection.x()));
      const int py = static_cast<int>(std::lround(projection.y()));
      if (px - r < 0 || py - r < 0 || px + r >= camera.width || py + r >= camera.height) continue;
      Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
      double total = 0.0;
      bool whole = true;
      for (int y = py - r; y <= py + r; ++y) {
        for (int x = px - r; x <= px + r; ++x) {
          whole = whole && std::isfinite(frame.Depth(x, y));
          const double w = Luminance(base.image.At(x, y)) - Luminance(frame.image.At(x, y));
          weighted += w * Eigen::Vector2d(x, y);
          total += w;
        }
      }
      if (!whole) continue;  // the dot is cut by the silhouette
      ASSERT_GT(total, 50.0);
      const double error = (weighted / total - projection).norm();
      EXPECT_LT(error, 0.3) << camera.name << " vertex " << d;
      worst = std::max(worst, error);
      sum2 += error * error;
      ++count;
    }
  }
  EXPECT_GT(count, 120);
  EXPECT_LT(std::sqrt(sum2 / count), 0.1);
  RecordProperty("dot_centroid_rms_px", std::to_string(std::sqrt(sum2 / count)));
  RecordProperty("dot_centroid_max_px", std::to_string(worst));
  RecordProperty("dots_measured", count);
}

// Every pixel's depth is the depth of the plane along that pixel's (distorted) ray.
TEST_F(RigRendererTest, PlaneDepthIsExactThroughTheLensDistortion) {
  TexturedMesh plane;
  const double z = -60.0, half = 700.0;
  plane.positions_mm.resize(4, 3);
  plane.positions_mm << -half, -half, z, half, -half, z, half, half, z, -half, half, z;
  plane.triangles.resize(2, 3);
  plane.triangles << 0, 1, 2, 0, 2, 3;
  plane.uv.resize(4, 2);
  plane.uv << 0, 1, 1, 1, 1, 0, 0, 0;
  const Texture texture(Image(4, 4, {128, 128, 128}));
  for (int c = 0; c < static_cast<int>(Rig().cameras.size()); ++c) {
    const Camera& camera = Rig().cameras[c];
    const RenderedFrame frame = renderer_->Render(c, plane, texture);
    const Eigen::Vector3d center = camera.Center();
    double worst = 0.0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        const Eigen::Vector2d n = camera.PixelToNormalized(Eigen::Vector2d(x, y));
        const Eigen::Vector3d ray = camera.R.transpose() * Eigen::Vector3d(n.x(), n.y(), 1.0);
        const double expected = (z - center.z()) / ray.z();  // camera z along a ray (n, 1)
        worst = std::max(worst, std::abs(frame.Depth(x, y) - expected));
      }
    }
    EXPECT_LT(worst, 0.01) << camera.name;  // NaN (a hole) fails too
  }
}

TEST_F(RigRendererTest, SameInputsGiveIdenticalImagesOnAnyNumberOfThreads) {
  SensorOptions sensor;
  sensor.noise_sigma = 2.0;
  sensor.noise_seed = NoiseSeed(1, 2, 0);
  const RenderedFrame a = renderer_->Render(2, *mesh_, *texture_, sensor);
  RenderedFrame b;
  tbb::task_arena one_thread(1);
  one_thread.execute([&] { b = renderer_->Render(2, *mesh_, *texture_, sensor); });
  EXPECT_EQ(a.image.rgb, b.image.rgb);
  EXPECT_EQ(0, std::memcmp(a.depth_mm.data(), b.depth_mm.data(), a.depth_mm.size() * 4));
  sensor.noise_seed = NoiseSeed(1, 2, 1);
  const RenderedFrame c = renderer_->Render(2, *mesh_, *texture_, sensor);
  EXPECT_NE(a.image.rgb, c.image.rgb);
  // A renderer built again from the same rig and options renders the same image.
  const RigRenderer again(MakeArcRig());
  sensor.noise_seed = NoiseSeed(1, 2, 0);
  EXPECT_EQ(again.Render(2, *mesh_, *texture_, sensor).image.rgb, a.image.rgb);
}

TEST_F(RigRendererTest, BackdropIsDarkFaintlyTexturedAndSeparatesFromTheFace) {
  for (int c = 0; c < static_cast<int>(Rig().cameras.size()); ++c) {
    const RenderedFrame frame = renderer_->Render(c, *mesh_, *texture_);
    const int W = frame.image.width, H = frame.image.height;
    double sum = 0.0, sum2 = 0.0;
    int background = 0, face = 0, bright_face = 0, bright_background = 0;
    for (int y = 2; y < H - 2; ++y) {
      for (int x = 2; x < W - 2; ++x) {
        const double lum = Luminance(frame.image.At(x, y));
        // Away from the silhouette: all 5 x 5 neighbours on the same side.
        int finite = 0;
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) finite += std::isfinite(frame.Depth(x + dx, y + dy));
        }
        if (finite == 0) {
          ++background;
          sum += lum;
          sum2 += lum * lum;
          bright_background += lum > 60.0;
        } else if (finite == 25) {
          ++face;
          bright_face += lum > 60.0;
        }
      }
    }
    ASSERT_GT(background, 0.3 * W * H);
    ASSERT_GT(face, 0.1 * W * H);
    const double mean = sum / background;
    const double sd = std::sqrt(sum2 / background - mean * mean);
    EXPECT_GT(mean, 15.0);
    EXPECT_LT(mean, 50.0);
    EXPECT_GT(sd, 0.5);  // not flat
    EXPECT_LT(sd, 6.0);  // but faint
    EXPECT_EQ(bright_background, 0);
    EXPECT_GT(bright_face, 0.97 * face);
  }
}

TEST_F(RigRendererTest, ExposureBrightensAndNoiseHasItsSigma) {
  const RenderedFrame base = renderer_->Render(1, *mesh_, *texture_);
  SensorOptions sensor;
  sensor.exposure = 1.5;
  const RenderedFrame brighter = renderer_->Render(1, *mesh_, *texture_, sensor);
  double sum_base = 0.0, sum_brighter = 0.0;
  for (size_t i = 0; i < base.depth_mm.size(); ++i) {
    if (!std::isfinite(base.depth_mm[i])) continue;
    for (int k = 0; k < 3; ++k) {
      sum_base += base.image.rgb[3 * i + k];
      sum_brighter += brighter.image.rgb[3 * i + k];
    }
  }
  EXPECT_GT(sum_brighter / sum_base, 1.12);  // 1.5x linear is ~1.18x in sRGB, minus clipping
  sensor.exposure = 1.0;
  sensor.noise_sigma = 2.0;
  sensor.noise_seed = 5;
  const RenderedFrame noisy = renderer_->Render(1, *mesh_, *texture_, sensor);
  double sum2 = 0.0;
  for (size_t i = 0; i < base.image.rgb.size(); ++i) {
    const double d = double(noisy.image.rgb[i]) - base.image.rgb[i];
    sum2 += d * d;
  }
  EXPECT_NEAR(std::sqrt(sum2 / base.image.rgb.size()), 2.0, 0.1);
  EXPECT_EQ(noisy.depth_mm.size(), base.depth_mm.size());
}

TEST_F(RigRendererTest, RejectsInvalidInput) {
  EXPECT_THROW(renderer_->Render(4, *mesh_, *texture_), InvalidInput);
  EXPECT_THROW(renderer_->Render(-1, *mesh_, *texture_), InvalidInput);
  TexturedMesh broken = *mesh_;
  broken.uv.conservativeResize(10, 2);
  EXPECT_THROW(renderer_->Render(0, broken, *texture_), InvalidInput);
  broken = *mesh_;
  broken.triangles(5, 1) = static_cast<int>(broken.positions_mm.rows());
  EXPECT_THROW(renderer_->Render(0, broken, *texture_), InvalidInput);
  EXPECT_THROW(renderer_->Render(0, *mesh_, Texture()), InvalidInput);
  SensorOptions sensor;
  sensor.noise_sigma = -1;
  EXPECT_THROW(renderer_->Render(0, *mesh_, *texture_, sensor), InvalidInput);
  RigRenderOptions options;
  options.supersample = 0;
  EXPECT_THROW(RigRenderer(MakeArcRig(), options), InvalidInput);
  CameraRig folded = MakeArcRig();
  folded.cameras[0].distortion << -2.0, 0, 0, 0, 0;  // folds inside the image
  EXPECT_THROW(RigRenderer{folded}, InvalidInput);
}

// A quad in front of the cameras, wound and with normals facing them, or the reverse.
TexturedMesh Quad(bool facing_the_cameras) {
  TexturedMesh quad;
  quad.positions_mm.resize(4, 3);
  quad.positions_mm << -60, -90, 0, 60, -90, 0, 60, 30, 0, -60, 30, 0;
  quad.triangles.resize(2, 3);
  if (facing_the_cameras) {
    quad.triangles << 0, 1, 2, 0, 2, 3;
  } else {
    quad.triangles << 0, 2, 1, 0, 3, 2;
  }
  quad.uv.resize(4, 2);
  quad.uv << 0, 1, 1, 1, 1, 0, 0, 0;
  quad.normals.resize(4, 3);
  for (int i = 0; i < 4; ++i) quad.normals.row(i) << 0, 0, facing_the_cameras ? 1 : -1;
  return quad;
}

TEST(RigRendererOptionsTest, BackFacesAreLitFromTheirVisibleSideOrCulled) {
  Image checker(8, 8);
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 8; ++x)
      checker.Set(x, y, (x + y) % 2 ? Rgb{200, 60, 60} : Rgb{60, 60, 200});
  }
  const Texture texture(checker);
  const RigRenderer two_sided(MakeArcRig());
  const RenderedFrame front = two_sided.Render(1, Quad(true), texture);
  const RenderedFrame back = two_sided.Render(1, Quad(false), texture);
  EXPECT_EQ(front.image.rgb, back.image.rgb);
  int drawn = 0;
  for (float d : front.depth_mm) drawn += std::isfinite(d);
  EXPECT_GT(drawn, 10000);

  RigRenderOptions options;
  options.two_sided = false;
  const RigRenderer culling(MakeArcRig(), options);
  EXPECT_EQ(culling.Render(1, Quad(true), texture).image.rgb, front.image.rgb);
  const RenderedFrame culled = culling.Render(1, Quad(false), texture);
  for (float d : culled.depth_mm) ASSERT_TRUE(std::isnan(d));
}

TEST(RigRendererOptionsTest, TrianglesReachingBehindTheNearPlaneAreNotDrawn) {
  const RigRenderer renderer(MakeArcRig());
  const Camera& camera = renderer.rig().cameras[1];
  TexturedMesh quad = Quad(true);
  // Vertex 1 moves 10 mm in front of the camera's centre (inside near_mm = 20): triangle 0
  // (vertices 0 1 2) disappears, triangle 1 (0 2 3) stays.
  quad.positions_mm.row(1) = (camera.Center() + 10.0 * camera.ViewDirection()).transpose();
  const RenderedFrame frame = renderer.Render(1, quad, Texture(Image(2, 2, {128, 128, 128})));
  const Eigen::Vector3d centroid_kept =
      (quad.positions_mm.row(0) + quad.positions_mm.row(2) + quad.positions_mm.row(3)) / 3.0;
  const Eigen::Vector2d kept = camera.Project(centroid_kept);
  EXPECT_TRUE(std::isfinite(frame.Depth(static_cast<int>(kept.x()), static_cast<int>(kept.y()))));
  int drawn = 0;
  for (float d : frame.depth_mm) drawn += std::isfinite(d);
  const RenderedFrame whole = renderer.Render(1, Quad(true), Texture(Image(2, 2, {128, 128, 128})));
  int whole_drawn = 0;
  for (float d : whole.depth_mm) whole_drawn += std::isfinite(d);
  EXPECT_GT(drawn, 0.3 * whole_drawn);
  EXPECT_LT(drawn, 0.7 * whole_drawn);
}

// The quad of Quad() as a grid of 1 mm cells (Gouraud shading needs vertices where light
// changes), facing the cameras, plus, when `occluder`, a 20 x 20 mm square 30 mm in front of its
// centre (x 0, y -30).
TexturedMesh Grid(bool occluder) {
  constexpr int kX = 121, kY = 121;
  TexturedMesh mesh;
  const int extra = occluder ? 4 : 0;
  mesh.positions_mm.resize(kX * kY + extra, 3);
  mesh.uv.resize(kX * kY + extra, 2);
  for (int j = 0; j < kY; ++j) {
    for (int i = 0; i < kX; ++i) {
      mesh.positions_mm.row(j * kX + i) << -60.0 + i, -90.0 + j, 0.0;
      mesh.uv.row(j * kX + i) << i / double(kX - 1), 1.0 - j / double(kY - 1);
    }
  }
  const int quads = (kX - 1) * (kY - 1);
  mesh.triangles.resize(2 * quads + (occluder ? 2 : 0), 3);
  int f = 0;
  for (int j = 0; j + 1 < kY; ++j) {
    for (int i = 0; i + 1 < kX; ++i) {
      const int a = j * kX + i, b = a + 1, c = a + kX + 1, d = a + kX;
      mesh.triangles.row(f++) << a, b, c;
      mesh.triangles.row(f++) << a, c, d;
    }
  }
  if (occluder) {
    const int o = kX * kY;
    mesh.positions_mm.row(o) << -10, -40, 30;
    mesh.positions_mm.row(o + 1) << 10, -40, 30;
    mesh.positions_mm.row(o + 2) << 10, -20, 30;
    mesh.positions_mm.row(o + 3) << -10, -20, 30;
    for (int k = 0; k < 4; ++k) mesh.uv.row(o + k) << 0.5, 0.5;
    mesh.triangles.row(f++) << o, o + 1, o + 2;
    mesh.triangles.row(f++) << o, o + 2, o + 3;
  }
  return mesh;
}

double LuminanceAt(const RenderedFrame& frame, const Eigen::Vector2d& pixel) {
  double sum = 0.0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      sum += Luminance(frame.image.At(static_cast<int>(std::lround(pixel.x())) + dx,
                                      static_cast<int>(std::lround(pixel.y())) + dy));
    }
  }
  return sum / 9.0;
}

TEST(RigRendererOptionsTest, ShadowsFallWhereTheOccluderHidesTheLight) {
  RigRenderOptions options;
  options.lighting.lights = {{Eigen::Vector3d(1.0, 0.0, 1.0), Eigen::Vector3d(0.8, 0.8, 0.8)}};
  options.lighting.ambient = Eigen::Vector3d(0.1, 0.1, 0.1);
  const RigRenderer lit(MakeArcRig(), options);
  options.shadows = true;
  const RigRenderer shadowed(MakeArcRig(), options);
  const TexturedMesh mesh = Grid(true);
  const Texture grey(Image(2, 2, {180, 180, 180}));
  const Camera& camera = lit.rig().cameras[1];
  const RenderedFrame plain = lit.Render(1, mesh, grey);
  const RenderedFrame frame = shadowed.Render(1, mesh, grey);
  // The light comes from +x at 45 degrees: the square 30 mm in front casts its shadow 30 mm
  // towards -x, centred on (-30, -30, 0); the point mirrored at +30 is lit.
  const Eigen::Vector2d in_shadow = camera.Project(Eigen::Vector3d(-30, -30, 0));
  const Eigen::Vector2d in_light = camera.Project(Eigen::Vector3d(30, -30, 0));
  const double expected_dark = 255.0 * LinearToSrgb(SrgbToLinear(180 / 255.0) * 0.1);
  EXPECT_NEAR(LuminanceAt(frame, in_shadow), expected_dark, 2.0);
  EXPECT_GT(LuminanceAt(plain, in_shadow), 2.0 * expected_dark);
  EXPECT_NEAR(LuminanceAt(frame, in_light), LuminanceAt(plain, in_light), 0.5);
  // Visibilities computed once per pose and carried by the mesh give the same image.
  TexturedMesh carried = mesh;
  carried.light_visibility = shadowed.LightVisibility(mesh);
  ASSERT_EQ(carried.light_visibility.size(), 1u);
  EXPECT_EQ(shadowed.Render(1, carried, grey).image.rgb, frame.image.rgb);
  EXPECT_TRUE(lit.LightVisibility(mesh).empty());
  carried.light_visibility[0].pop_back();
  EXPECT_THROW(shadowed.Render(1, carried, grey), InvalidInput);
  // Without an occluder nothing is shadowed (no self-shadowing of the plane).
  const TexturedMesh open = Grid(false);
  EXPECT_EQ(shadowed.Render(1, open, grey).image.rgb, lit.Render(1, open, grey).image.rgb);
}

TEST(RigRendererOptionsTest, SpecularHighlightSitsWhereTheLightMirrorsIntoTheCamera) {
  const TexturedMesh mesh = Grid(false);
  const Texture grey(Image(2, 2, {120, 120, 120}));
  const CameraRig rig = MakeArcRig();
  for (int c : {0, 1, 2}) {
    const Camera& camera = rig.cameras[c];
    // A light mirrored from the camera about the plane's normal at p0: the halfway vector at p0
    // is the normal, so the highlight's peak is at p0 and nowhere else.
    const Eigen::Vector3d p0(15.0 * (c - 1), -30.0, 0.0);
    const Eigen::Vector3d e0 = (camera.Center() - p0).normalized();
    RigRenderOptions options;
    options.lighting.lights = {
        {Eigen::Vector3d(-e0.x(), -e0.y(), e0.z()), Eigen::Vector3d(0.6, 0.6, 0.6)}};
    options.lighting.ambient = Eigen::Vector3d(0.1, 0.1, 0.1);
    const RigRenderer matte(rig, options);
    // A sharp lobe (the whole plane spans only a few degrees of viewing direction).
    options.specular = 0.002;
    options.specular_exponent = 2000.0;
    const RigRenderer shiny(rig, options);
    const RenderedFrame a = matte.Render(c, mesh, grey);
    const RenderedFrame b = shiny.Render(c, mesh, grey);
    const Eigen::Vector2d peak = camera.Project(p0);
    std::vector<std::array<double, 3>> added;  // x, y, added luminance
    double best = -1.0, far = 0.0;
    for (int y = 0; y < a.image.height; ++y) {
      for (int x = 0; x < a.image.width; ++x) {
        if (!std::isfinite(a.Depth(x, y))) continue;
        const double d = Luminance(b.image.At(x, y)) - Luminance(a.image.At(x, y));
        ASSERT_GE(d, -0.51) << x << " " << y;  // specular only adds light
        added.push_back({double(x), double(y), d});
        best = std::max(best, d);
        if ((Eigen::Vector2d(x, y) - peak).norm() > 150.0) far = std::max(far, d);
      }
    }
    ASSERT_GT(best, 10.0) << "camera " << c;
    // The centroid of the highlight (above half its peak) is at p0's projection.
    Eigen::Vector2d centroid(0, 0);
    double weight = 0.0;
    for (const auto& [x, y, d] : added) {
      if (d < 0.5 * best) continue;
      centroid += d * Eigen::Vector2d(x, y);
      weight += d;
    }
    centroid /= weight;
    EXPECT_LT((centroid - peak).norm(), 6.0) << "camera " << c << ": " << centroid.transpose()
                                             << " vs " << peak.transpose();
    EXPECT_LT(far, 0.15 * best) << "camera " << c;
  }
}

TEST(RigRendererOptionsTest, WhiteBalanceScalesEachChannelInLinearLight) {
  const RigRenderer renderer(MakeArcRig());
  const Texture grey(Image(2, 2, {100, 100, 100}));
  SensorOptions neutral;
  SensorOptions warm;
  warm.white_balance = Eigen::Vector3d(1.5, 1.0, 0.5);
  const RenderedFrame a = renderer.Render(1, Quad(true), grey, neutral);
  const RenderedFrame b = renderer.Render(1, Quad(true), grey, warm);
  const Eigen::Vector2d p = renderer.rig().cameras[1].Project(Eigen::Vector3d(0, -30, 0));
  const Rgb ca = a.image.At(static_cast<int>(p.x()), static_cast<int>(p.y()));
  const Rgb cb = b.image.At(static_cast<int>(p.x()), static_cast<int>(p.y()));
  EXPECT_EQ(ca[1], cb[1]);
  auto linear = [](uint8_t v) { return SrgbToLinear(v / 255.0); };
  EXPECT_NEAR(linear(cb[0]) / linear(ca[0]), 1.5, 0.03);
  EXPECT_NEAR(linear(cb[2]) / linear(ca[2]), 0.5, 0.03);
}

TEST(TextureTest, MipmapsAverageInLinearLight) {
  Image checker(64, 32);
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 64; ++x) {
      const uint8_t v = (x + y) % 2 ? 255 : 0;
      checker.Set(x, y, {v, v, v});
    }
  }
  const Texture texture(checker);
  EXPECT_EQ(texture.level_count(), 7);  // 64x32 ... 1x1
  EXPECT_EQ(texture.level(1).width, 32);
  EXPECT_EQ(texture.level(1).height, 16);
  EXPECT_EQ(texture.level(6).width, 1);
  // Half black, half white is 0.5 in linear light at every coarser level.
  EXPECT_NEAR(texture.Sample(0.3f, 0.6f, 3.0f)[0], 0.5f, 0.003f);
  EXPECT_NEAR(texture.Sample(0.3f, 0.6f, 20.0f)[0], 0.5f, 0.003f);
  // Full resolution: the texel itself at its centre.
  EXPECT_NEAR(texture.Sample(0.5f / 64, 0.5f / 32, 0.0f)[0], 0.0f, 1e-6f);
  EXPECT_NEAR(texture.Sample(1.5f / 64, 0.5f / 32, 0.0f)[0], 1.0f, 1e-6f);
  // Odd sizes round up.
  const Texture odd(Image(5, 3, {10, 20, 30}));
  EXPECT_EQ(odd.level_count(), 4);  // 5x3, 3x2, 2x1, 1x1
  EXPECT_NEAR(odd.Sample(0.5f, 0.5f, 1.5f)[2], SrgbToLinear(30 / 255.0), 0.002);
  EXPECT_THROW(Texture{Image()}, InvalidInput);
}

}  // namespace
}  // namespace facecap
