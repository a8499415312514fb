// The COLMAP driver against ground truth: the synthetic rig (canonical face refined to ~20 k
// vertices, textured, four 640x480 cameras on an arc) rendered with its true poses. Text models
// round-trip the rig exactly and project like Camera::Project; the rig check on the true rig gives
// sub-pixel reprojection errors and 3D points on the true face, and catches a camera turned by
// 10 degrees; rendered depth maps written as COLMAP depth/normal maps fuse (stereo_fusion) into
// points on the face, and poisson_mesher meshes them into a surface that follows the face.
//
// The tests that run COLMAP take a few seconds each (SIFT on four images, matching,
// triangulation, fusion, Poisson); the whole file runs in about a minute on two cores.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/rig_renderer.h"
#include "core/error.h"
#include "core/files.h"
#include "core/geometry.h"
#include "core/mesh_io.h"
#include "reconstruct/colmap_dense.h"
#include "reconstruct/colmap_model.h"
#include "reconstruct/colmap_runner.h"
#include "reconstruct/register.h"
#include "reconstruct/rig_check.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Distance from points to a triangle mesh: the exact closest point on its surface
// (reconstruct/register.h).
class SurfaceDistance {
 public:
  SurfaceDistance(const PositionsD& positions, const Triangles& triangles)
      : locator_(triangles, positions) {}
  double operator()(const Eigen::Vector3d& p) const { return locator_.Closest(p).distance; }

 private:
  SurfaceLocator locator_;
};

// Unit camera-frame normals of a depth map in `pinhole`'s grid, from the cross product of central
// differences of the back-projected pixels, facing the camera; NaN where a neighbour is missing
// or across a depth step of more than 2 mm.
ColmapNormalImage NormalsFromDepth(const Camera& pinhole, const ColmapDepthImage& depth) {
  const int W = pinhole.width, H = pinhole.height;
  ColmapNormalImage normals = ColmapNormalImage::Constant(int64_t(W) * H, 3, NAN);
  auto point = [&](int x, int y) {
    const double z = depth(y, x);
    return Eigen::Vector3d(z * (x - pinhole.K(0, 2)) / pinhole.K(0, 0),
                           z * (y - pinhole.K(1, 2)) / pinhole.K(1, 1), z);
  };
  for (int y = 1; y + 1 < H; ++y) {
    for (int x = 1; x + 1 < W; ++x) {
      const float z = depth(y, x);
      if (!std::isfinite(z)) continue;
      bool ok = true;
      for (const auto& [dx, dy] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        const float zn = depth(y + dy, x + dx);
        ok = ok && std::isfinite(zn) && std::abs(zn - z) < 2.0f;
      }
      if (!ok) continue;
      Eigen::Vector3d n =
          (point(x + 1, y) - point(x - 1, y)).cross(point(x, y + 1) - point(x, y - 1));
      n.normalize();
      if (n.dot(point(x, y)) > 0) n = -n;
      normals.row(int64_t(y) * W + x) = n.cast<float>().transpose();
    }
  }
  return normals;
}

// Rotates a camera about its own y axis (a pan) by `degrees`, keeping its centre.
Camera Panned(Camera camera, double degrees) {
  const Eigen::Vector3d center = camera.Center();
  camera.R =
      Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix() *
      camera.R;
  camera.t = -camera.R * center;
  return camera;
}

// ---------------------------------------------------------------------------------------------
// Without COLMAP: models, conventions, map files.

TEST(ColmapModelTest, WorkspaceRoundTripsPosesAndIntrinsicsExactly) {
  testing::TempDir dir;
  CameraRig rig = MakeArcRig();
  rig.cameras[1].distortion[4] = -0.003;  // k3: FULL_OPENCV
  // Names out of rig order: image ids follow the sorted file names, not the rig order.
  std::swap(rig.cameras[0], rig.cameras[3]);
  std::vector<Image> images;
  for (const Camera& c : rig.cameras) {
    Image image(c.width, c.height, {10, 20, 30});
    image.Set(7, 5, {200, 100, static_cast<uint8_t>(images.size())});
    images.push_back(image);
  }
  const ColmapWorkspace workspace = WriteColmapWorkspace(dir.File("ws"), rig, images);

  const ColmapModel model = ReadColmapTextModel(workspace.RigModelDir());
  ASSERT_EQ(model.images.size(), 4u);
  ASSERT_EQ(model.cameras.size(), 4u);
  EXPECT_TRUE(model.points3d.empty());
  for (size_t i = 0; i < model.images.size(); ++i) {
    EXPECT_EQ(model.images[i].image_id, static_cast<int>(i) + 1);
    EXPECT_EQ(model.images[i].camera_id, model.images[i].image_id);
    EXPECT_EQ(model.images[i].name, "cam0" + std::to_string(i) + ".png");
    EXPECT_TRUE(model.images[i].points2d.empty());
  }
  EXPECT_EQ(model.FindCamera(2)->model, "FULL_OPENCV");  // cam01
  EXPECT_EQ(model.FindCamera(2)->params.size(), 12u);
  EXPECT_EQ(model.FindCamera(1)->model, "OPENCV");

  // COLMAP's reader takes the line after each image's line as its points: it must be there,
  // empty.
  const std::string images_txt = ReadText(workspace.RigModelDir() + "/images.txt");
  int data_lines = 0, empty_after_image = 0;
  std::istringstream lines(images_txt);
  std::string line;
  bool after_image = false;
  while (std::getline(lines, line)) {
    if (after_image) {
      empty_after_image += line.empty();
      after_image = false;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    ++data_lines;
    after_image = true;
  }
  EXPECT_EQ(data_lines, 4);
  EXPECT_EQ(empty_after_image, 4);

  const CameraRig back = RigFromColmapModel(model);
  ASSERT_EQ(back.cameras.size(), 4u);
  for (const Camera& original : rig.cameras) {
    const auto it = std::find_if(back.cameras.begin(), back.cameras.end(),
                                 [&](const Camera& c) { return c.name == original.name; });
    ASSERT_NE(it, back.cameras.end()) << original.name;
    EXPECT_EQ(it->width, original.width);
    EXPECT_EQ(it->height, original.height);
    // %.17g round-trips doubles; only the +-0.5 of the principal point and the quaternion add
    // rounding.
    EXPECT_LT((it->K - original.K).cwiseAbs().maxCoeff(), 1e-12) << original.name;
    EXPECT_EQ(it->distortion, original.distortion) << original.name;
    EXPECT_LT((it->R - original.R).cwiseAbs().maxCoeff(), 1e-15) << original.name;
    EXPECT_EQ(it->t, original.t) << original.name;
  }
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Image read = ReadPng(workspace.ImagesDir() + "/" + rig.cameras[i].name + ".png");
    EXPECT_EQ(read.rgb, images[i].rgb);
  }

  // Writing again replaces the workspace, and an image of the wrong size is refused.
  EXPECT_NO_THROW(WriteColmapWorkspace(dir.File("ws"), rig, images));
  images[2] = Image(320, 240);
  EXPECT_THROW(WriteColmapWorkspace(dir.File("ws2"), rig, images), InvalidInput);
  images.pop_back();
  EXPECT_THROW(WriteColmapWorkspace(dir.File("ws2"), rig, images), InvalidInput);
}

TEST(ColmapModelTest, ModelWithPointsRoundTripsAndProjectsLikeTheCamera) {
  testing::TempDir dir;
  const CameraRig rig = MakeArcRig();
  ColmapModel model = ColmapModelFromRig(rig);
  // A few face-like points, observed where the cameras project them (COLMAP's convention: +0.5).
  std::vector<Eigen::Vector3d> points = {
      {0, -30, 20}, {25, 10, -5}, {-30, -60, 0}, {5, -90, 10}, {-12, 40, -20}};
  for (size_t k = 0; k < points.size(); ++k) {
    ColmapPoint3D p;
    p.point3d_id = static_cast<int64_t>(k) + 7;
    p.xyz = points[k];
    p.rgb = {1, 2, 3};
    p.error = 0.25;
    for (ColmapImage& image : model.images) {
      const Camera& camera = rig.cameras[image.image_id - 1];  // names are sorted already
      const Eigen::Vector2d px = camera.Project(points[k]) + Eigen::Vector2d(0.5, 0.5);
      p.track.push_back({image.image_id, static_cast<int>(image.points2d.size())});
      image.points2d.push_back({px, p.point3d_id});
    }
    model.points3d.push_back(p);
  }
  WriteColmapTextModel(dir.path(), model);
  const ColmapModel back = ReadColmapTextModel(dir.path());
  ASSERT_EQ(back.points3d.size(), points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    EXPECT_EQ(back.points3d[k].point3d_id, model.points3d[k].point3d_id);
    EXPECT_EQ(back.points3d[k].xyz, model.points3d[k].xyz);
    EXPECT_EQ(back.points3d[k].rgb, model.points3d[k].rgb);
    EXPECT_EQ(back.points3d[k].error, 0.25);
    ASSERT_EQ(back.points3d[k].track.size(), 4u);
  }
  for (size_t i = 0; i < model.images.size(); ++i) {
    ASSERT_EQ(back.images[i].points2d.size(), points.size());
    for (size_t k = 0; k < points.size(); ++k) {
      EXPECT_EQ(back.images[i].points2d[k].xy, model.images[i].points2d[k].xy);
      EXPECT_EQ(back.images[i].points2d[k].point3d_id, model.images[i].points2d[k].point3d_id);
    }
  }
  // ProjectColmap with the written cameras reproduces the observations: the conventions agree.
  const ReprojectionErrors errors = ComputeReprojectionErrors(back);
  EXPECT_EQ(errors.observations, 20);
  EXPECT_LT(errors.mean_px, 1e-9);

  // Malformed files name the file and line.
  WriteText(dir.File("points3D.txt"), "# comment\n1 0 0 0 1 2 3 0.5 1 0\n2 0 0 x\n");
  try {
    ReadColmapTextModel(dir.path());
    FAIL() << "a malformed points3D.txt was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("points3D.txt line 3"), std::string::npos) << e.what();
  }
  std::filesystem::remove(dir.File("cameras.txt"));
  EXPECT_THROW(ReadColmapTextModel(dir.path()), IoError);
}

TEST(ColmapModelTest, UnsupportedCameraModelsAreRefused) {
  ColmapCamera camera{1, "OPENCV_FISHEYE", 640, 480, {800, 800, 320, 240, 0, 0, 0, 0}};
  EXPECT_THROW(FromColmapCamera(camera, "cam"), InvalidInput);
  camera.model = "OPENCV";
  camera.params.pop_back();
  EXPECT_THROW(FromColmapCamera(camera, "cam"), InvalidInput);
  camera = {2, "FULL_OPENCV", 640, 480, {800, 800, 320, 240, 0, 0, 0, 0, 0, 0.1, 0, 0}};
  EXPECT_THROW(FromColmapCamera(camera, "cam"), InvalidInput);  // k4: a rational model
  camera = {3, "SIMPLE_RADIAL", 640, 480, {800, 320.5, 240.5, -0.02}};
  const Camera converted = FromColmapCamera(camera, "cam");
  EXPECT_EQ(converted.K(0, 2), 320.0);
  EXPECT_EQ(converted.distortion[0], -0.02);
}

TEST(ColmapMapTest, DepthAndNormalMapsHaveColmapsLayoutAndRoundTrip) {
  testing::TempDir dir;
  const int W = 5, H = 3;
  ColmapDepthImage depth(H, W);
  ColmapNormalImage normals(W * H, 3);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      depth(y, x) = 100.0f + 10.0f * y + x;
      normals.row(y * W + x) << 0.1f * x, 0.01f * y, -1.0f;
    }
  }
  depth(1, 2) = NAN;
  normals.row(4).setConstant(NAN);
  WriteColmapDepthMap(dir.File("d.bin"), depth);
  WriteColmapNormalMap(dir.File("n.bin"), normals, W, H);

  // The bytes: "5&3&1&" then float32 little-endian, row by row; normals channel by channel.
  const std::string d = ReadText(dir.File("d.bin"));
  ASSERT_EQ(d.substr(0, 6), "5&3&1&");
  ASSERT_EQ(d.size(), 6u + 4u * W * H);
  float value;
  std::memcpy(&value, d.data() + 6 + 4 * (1 * W + 3), 4);
  EXPECT_EQ(value, 113.0f);
  std::memcpy(&value, d.data() + 6 + 4 * (1 * W + 2), 4);
  EXPECT_EQ(value, 0.0f);  // NaN is COLMAP's 0
  const std::string n = ReadText(dir.File("n.bin"));
  ASSERT_EQ(n.substr(0, 6), "5&3&3&");
  ASSERT_EQ(n.size(), 6u + 4u * 3 * W * H);
  std::memcpy(&value, n.data() + 6 + 4 * (2 * W * H + 1 * W + 3), 4);  // channel 2 of (3, 1)
  EXPECT_EQ(value, -1.0f);
  std::memcpy(&value, n.data() + 6 + 4 * (0 * W * H + 2 * W + 4), 4);  // channel 0 of (4, 2)
  EXPECT_EQ(value, 0.4f);

  const ColmapDepthImage depth_back = ReadColmapDepthMap(dir.File("d.bin"));
  ASSERT_EQ(depth_back.rows(), H);
  ASSERT_EQ(depth_back.cols(), W);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      if (x == 2 && y == 1) {
        EXPECT_TRUE(std::isnan(depth_back(y, x)));
      } else {
        EXPECT_EQ(depth_back(y, x), depth(y, x));
      }
    }
  }
  int w = 0, h = 0;
  ColmapNormalImage normals_back = ReadColmapNormalMap(dir.File("n.bin"), &w, &h);
  EXPECT_EQ(w, W);
  EXPECT_EQ(h, H);
  EXPECT_TRUE(normals_back.row(4).array().isNaN().all());
  normals_back.row(4).setZero();
  normals.row(4).setZero();
  EXPECT_EQ(normals_back, normals);

  EXPECT_THROW(ReadColmapNormalMap(dir.File("d.bin"), &w, &h), InvalidInput);
  EXPECT_THROW(ReadColmapDepthMap(dir.File("n.bin")), InvalidInput);
  WriteText(dir.File("short.bin"), d.substr(0, d.size() - 4));
  EXPECT_THROW(ReadColmapDepthMap(dir.File("short.bin")), InvalidInput);
  WriteText(dir.File("text.bin"), "hello");
  EXPECT_THROW(ReadColmapDepthMap(dir.File("text.bin")), InvalidInput);
  EXPECT_THROW(ReadColmapDepthMap(dir.File("missing.bin")), IoError);
}

TEST(ColmapRunTest, MissingProgramNamesTheSetupScript) {
  testing::TempDir dir;
  ColmapRunOptions options;
  options.executable = "facecap-no-such-colmap";
  try {
    RunColmap("feature_extractor", {{"database_path", "x.db"}}, dir.File("log.txt"), options);
    FAIL() << "a missing program was not reported";
  } catch (const ExternalToolError& e) {
    EXPECT_NE(std::string(e.what()).find("scripts/setup.sh"), std::string::npos) << e.what();
  }
  // A log in a missing folder is an IoError before anything runs.
  EXPECT_THROW(RunColmap("help", {}, dir.File("no/such/folder/log.txt")), IoError);
}

TEST(ColmapRunTest, FailureCarriesCommandExitStatusAndLastLines) {
  testing::TempDir dir;
  const std::string log = dir.File("triangulator.log");
  try {
    RunColmap("point_triangulator",
              {{"database_path", dir.File("none.db")},
               {"image_path", dir.path()},
               {"input_path", dir.File("no model")},
               {"output_path", dir.path()}},
              log);
    FAIL() << "a failing COLMAP command was not reported";
  } catch (const ExternalToolError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("point_triangulator"), std::string::npos) << what;
    EXPECT_NE(what.find("exit status 1"), std::string::npos) << what;
    EXPECT_NE(what.find("'" + dir.File("no model") + "'"), std::string::npos) << what;  // quoted
    EXPECT_NE(what.find("input_path"), std::string::npos) << what;  // COLMAP's complaint
    EXPECT_NE(what.find(log), std::string::npos) << what;
  }
  // The log starts with the command line.
  EXPECT_EQ(ReadText(log).rfind("$ colmap point_triangulator --database_path", 0), 0u);
}

// ---------------------------------------------------------------------------------------------
// With COLMAP, on the rendered synthetic rig.

class ColmapRigTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      const CanonicalFace face = LoadCanonicalFace();
      refined_ = std::make_unique<RefinedFace>(RefineFace(face, 20000, 1));
      mesh_ = std::make_unique<TexturedMesh>();
      mesh_->positions_mm = MeshPositions(refined_->mesh);
      mesh_->triangles = MeshTriangles(refined_->mesh);
      mesh_->uv = refined_->uv;
      mesh_->normals = VertexNormals(mesh_->triangles, mesh_->positions_mm);
      texture_ = std::make_unique<Texture>(MakeFaceTexture(face));
      rig_ = std::make_unique<CameraRig>(MakeArcRig());
      const RigRenderer renderer(*rig_);
      frames_.clear();
      for (int c = 0; c < static_cast<int>(rig_->cameras.size()); ++c) {
        SensorOptions sensor;
        sensor.noise_sigma = 1.0;
        sensor.noise_seed = NoiseSeed(1, c, 0);
        frames_.push_back(renderer.Render(c, *mesh_, *texture_, sensor));
      }
      distance_ = std::make_unique<SurfaceDistance>(mesh_->positions_mm, mesh_->triangles);
    } catch (const Error& e) {
      error_ = e.what();
    }
  }
  static void TearDownTestSuite() {
    distance_.reset();
    frames_.clear();
    rig_.reset();
    texture_.reset();
    mesh_.reset();
    refined_.reset();
  }
  void SetUp() override { ASSERT_TRUE(error_.empty()) << error_; }

  static std::vector<Image> Images() {
    std::vector<Image> images;
    for (const RenderedFrame& f : frames_) images.push_back(f.image);
    return images;
  }

  static std::unique_ptr<RefinedFace> refined_;
  static std::unique_ptr<TexturedMesh> mesh_;
  static std::unique_ptr<Texture> texture_;
  static std::unique_ptr<CameraRig> rig_;
  static std::vector<RenderedFrame> frames_;
  static std::unique_ptr<SurfaceDistance> distance_;
  static std::string error_;
};

std::unique_ptr<RefinedFace> ColmapRigTest::refined_;
std::unique_ptr<TexturedMesh> ColmapRigTest::mesh_;
std::unique_ptr<Texture> ColmapRigTest::texture_;
std::unique_ptr<CameraRig> ColmapRigTest::rig_;
std::vector<RenderedFrame> ColmapRigTest::frames_;
std::unique_ptr<SurfaceDistance> ColmapRigTest::distance_;
std::string ColmapRigTest::error_;

TEST_F(ColmapRigTest, TrueRigFitsWithSubPixelErrorsAndPointsOnTheFace) {
  testing::TempDir dir;
  const ColmapWorkspace workspace = WriteColmapWorkspace(dir.File("ws"), *rig_, Images());
  const RigCheckReport report = CheckRigAgainstFootage(workspace);
  EXPECT_TRUE(report.fits);
  ASSERT_EQ(report.cameras.size(), 4u);

  // COLMAP's database got the rig's intrinsics and the model ids: the triangulated model still
  // holds the rig exactly (point_triangulator moves only points).
  const CameraRig triangulated_rig = RigFromColmapModel(report.triangulated);
  for (size_t i = 0; i < 4; ++i) {
    const Camera& truth = rig_->cameras[i];
    const Camera& got = triangulated_rig.cameras[i];
    EXPECT_EQ(got.name, truth.name);
    EXPECT_LT((got.K - truth.K).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((got.distortion - truth.distortion).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((got.R - truth.R).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((got.t - truth.t).cwiseAbs().maxCoeff(), 1e-9);
  }

  // SIFT on 640x480 renders with 1 grey level of noise: sub-pixel, in fact a few tenths.
  EXPECT_LT(report.mean_reprojection_error_px, 0.5);
  EXPECT_LT(report.median_reprojection_error_px, 0.4);
  // COLMAP's own figure agrees with the recomputed one.
  EXPECT_NEAR(report.colmap_mean_error_px, report.mean_reprojection_error_px, 0.1);
  EXPECT_GT(report.points3d, 300);
  for (const CameraCheck& c : report.cameras) {
    EXPECT_LT(c.check_median_error_px, 0.5) << c.name;
    EXPECT_GT(c.observations, 100) << c.name;
    // Bundle adjustment of four cameras on an arc over a face is weakly held in one direction:
    // it moves the true cameras by 1-2 mm and 0.1-0.3 degrees (measured) for a 1 % lower cost.
    // Twice that is the tolerance; a 10 degree error is thirty times more.
    EXPECT_LT(c.center_shift_mm, 5.0) << c.name;
    EXPECT_LT(c.rotation_change_deg, 0.6) << c.name;
  }
  EXPECT_NEAR(report.adjusted_scale, 1.0, 0.01);

  // The points lie on the true surface: a 0.3 px error at 500 mm is 0.2 mm across the rays and a
  // few times that along them (23 degrees between neighbouring cameras).
  std::vector<double> distances;
  for (const ColmapPoint3D& p : report.triangulated.points3d)
    distances.push_back((*distance_)(p.xyz));
  const double median = Median(distances), p90 = Percentile(distances, 0.9);
  EXPECT_LT(median, 0.5);
  EXPECT_LT(p90, 1.5);
  RecordProperty("points3d", report.points3d);
  RecordProperty("mean_reprojection_error_px", std::to_string(report.mean_reprojection_error_px));
  RecordProperty("median_distance_to_face_mm", std::to_string(median));
  RecordProperty("p90_distance_to_face_mm", std::to_string(p90));
  std::printf(
      "true rig: %d points, reprojection error mean %.3f / median %.3f px (COLMAP %.3f), "
      "distance to the face median %.3f / p90 %.3f mm\n",
      report.points3d, report.mean_reprojection_error_px, report.median_reprojection_error_px,
      report.colmap_mean_error_px, median, p90);
  for (const CameraCheck& c : report.cameras) {
    std::printf(
        "  %s: check %d obs median %.3f px; final %d obs mean %.3f px; BA moved %.3f mm "
        "%.4f deg\n",
        c.name.c_str(), c.check_observations, c.check_median_error_px, c.observations,
        c.mean_error_px, c.center_shift_mm, c.rotation_change_deg);
  }
}

// A camera panned by 10 degrees about its own vertical axis: the hardest way to be wrong for
// cameras side by side on an arc, because the error runs along the epipolar lines of its
// neighbours (two-view triangulation absorbs it as depth); only points seen by three cameras
// show it. Features do not depend on the poses: the footage is matched once, then the wrong rig
// is checked against it (CheckRigPoses alone).
TEST_F(ColmapRigTest, CameraTurnedByTenDegreesIsDetectedAndNamed) {
  testing::TempDir dir;
  const ColmapWorkspace workspace = WriteColmapWorkspace(dir.File("ws"), *rig_, Images());
  ExtractAndMatchFeatures(workspace);
  CameraRig wrong = *rig_;
  wrong.cameras[2] = Panned(wrong.cameras[2], 10.0);
  WriteColmapTextModel(workspace.RigModelDir(), ColmapModelFromRig(wrong));

  RigCheckOptions options;
  options.throw_on_misfit = false;
  const RigCheckReport report = CheckRigPoses(workspace, options);
  EXPECT_FALSE(report.fits);
  EXPECT_EQ(report.worst_camera, 2);
  for (const CameraCheck& c : report.cameras) {
    std::printf("  %s: check %d obs median %.3f px; final %d obs; BA moved %.3f mm %.3f deg\n",
                c.name.c_str(), c.check_observations, c.check_median_error_px, c.observations,
                c.center_shift_mm, c.rotation_change_deg);
  }
  // Least-squares triangulation spreads the error over the neighbours: a few pixels at cam01,
  // cam02 and cam03, far above the true rig's 0.08 px and the 1 px limit.
  EXPECT_GT(report.cameras[2].check_median_error_px, 1.0);
  // Bundle adjustment turns the wrong camera most of the way back (10 degrees) and leaves the
  // others within a degree of the rig.
  EXPECT_NEAR(report.cameras[2].rotation_change_deg, 10.0, 2.0);
  for (int c : {0, 1, 3}) EXPECT_LT(report.cameras[c].rotation_change_deg, 1.5);

  // By default the check throws, naming the camera and the figure.
  try {
    CheckRigPoses(workspace);
    FAIL() << "a rig with a camera turned by 10 degrees passed the check";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("camera cam02:"), std::string::npos) << what;
    EXPECT_NE(what.find(" px"), std::string::npos) << what;
    std::printf("%s\n", what.c_str());
  }
}

TEST_F(ColmapRigTest, RenderedDepthFusesAndMeshesOntoTheFace) {
  testing::TempDir dir;
  std::vector<DenseView> views;
  for (size_t c = 0; c < rig_->cameras.size(); ++c) {
    const Camera& camera = rig_->cameras[c];
    DenseView view;
    view.camera = camera;
    view.camera.distortion.setZero();
    view.image = UndistortFootage(camera, frames_[c].image);
    view.depth_mm = UndistortFootageDepth(camera, frames_[c].depth_mm);
    view.normals = NormalsFromDepth(view.camera, view.depth_mm);
    // The undistorted depth is the true surface along each pixel's ray.
    std::vector<double> depth_errors;
    for (int y = 0; y < camera.height; y += 7) {
      for (int x = 0; x < camera.width; x += 7) {
        const float z = view.depth_mm(y, x);
        if (!std::isfinite(z)) continue;
        const Eigen::Vector3d in_camera(z * (x - camera.K(0, 2)) / camera.K(0, 0),
                                        z * (y - camera.K(1, 2)) / camera.K(1, 1), z);
        depth_errors.push_back((*distance_)(camera.R.transpose() * (in_camera - camera.t)));
      }
    }
    ASSERT_GT(depth_errors.size(), 1000u);
    EXPECT_LT(Median(depth_errors), 0.01) << camera.name;
    views.push_back(std::move(view));
  }
  const std::string dense = dir.File("dense");
  WriteDenseWorkspace(dense, views);
  for (const Camera& c : rig_->cameras) {
    EXPECT_TRUE(FileExists(dense + "/stereo/depth_maps/" + c.name + ".png.geometric.bin"));
    EXPECT_TRUE(FileExists(dense + "/stereo/normal_maps/" + c.name + ".png.geometric.bin"));
    EXPECT_TRUE(FileExists(dense + "/images/" + c.name + ".png"));
  }
  // The depth map COLMAP reads back is the one written.
  const ColmapDepthImage read =
      ReadColmapDepthMap(dense + "/stereo/depth_maps/cam01.png.geometric.bin");
  EXPECT_TRUE(read.cwiseEqual(views[1].depth_mm).count() + read.array().isNaN().count() ==
              read.size());

  const std::string fused = RunStereoFusion(dense);
  const FusedPoints points = ReadFusedPly(fused);
  // About 90 000 face pixels per view, three to four of them per fused point where three or four
  // cameras see the face (min_num_pixels 3): some 26 000 points.
  ASSERT_GT(points.positions_mm.rows(), 20000);
  std::vector<double> distances;
  for (int64_t i = 0; i < points.positions_mm.rows(); i += 7) {
    distances.push_back((*distance_)(points.positions_mm.row(i).transpose()));
  }
  const double fused_median = Median(distances), fused_p99 = Percentile(distances, 0.99);
  // Fusion averages consistent pixels of exact depth maps: the points lie on the face to within
  // the depth maps' interpolation error (measured: median 0.007 mm, p99 0.09 mm). Half a pixel of
  // principal point (COLMAP's sparse convention instead of its dense one) gave 0.11 mm: the
  // tolerance tells the two apart.
  EXPECT_LT(fused_median, 0.03);
  EXPECT_LT(fused_p99, 0.3);
  // Normals written by fusion face the cameras (+z, out of the face).
  int facing = 0;
  for (int64_t i = 0; i < points.normals.rows(); ++i) facing += points.normals(i, 2) > 0.0;
  EXPECT_GT(facing, 0.95 * points.normals.rows());

  const std::string mesh_path = dir.File("dense/meshed-poisson.ply");
  RunPoissonMesher(fused, mesh_path);
  MeshReadOptions read_options;
  read_options.check = false;
  const Mesh mesh = ReadMesh(mesh_path, read_options);
  const PositionsD mesh_positions = MeshPositions(mesh);
  ASSERT_GT(mesh.n_faces(), 10000u);
  std::vector<double> mesh_distances;
  for (int64_t i = 0; i < mesh_positions.rows(); ++i) {
    mesh_distances.push_back((*distance_)(mesh_positions.row(i).transpose()));
  }
  const double mesh_median = Median(mesh_distances), mesh_p95 = Percentile(mesh_distances, 0.95);
  // Depth 9 over the ~250 mm the points span: ~0.5 mm cells, and Poisson smooths the 0.05-0.2 mm
  // relief (measured: median 0.03 mm, p95 0.3 mm; trim 4 leaves a little skirt at the border).
  EXPECT_LT(mesh_median, 0.1);
  EXPECT_LT(mesh_p95, 1.0);
  // The mesh covers the face the cameras see: true vertices facing the middle camera lie on it.
  const SurfaceDistance to_mesh(mesh_positions, MeshTriangles(mesh));
  const Eigen::Vector3d middle = 0.5 * (rig_->cameras[1].Center() + rig_->cameras[2].Center());
  int seen = 0, covered = 0;
  for (int64_t v = 0; v < mesh_->positions_mm.rows(); v += 5) {
    const Eigen::Vector3d p = mesh_->positions_mm.row(v).transpose();
    if (mesh_->normals.row(v).dot((middle - p).normalized()) < 0.5) continue;
    ++seen;
    covered += to_mesh(p) < 1.0;
  }
  EXPECT_GT(covered, 0.9 * seen);
  std::printf("fusion: %lld points, distance to the face median %.4f / p99 %.4f mm\n",
              static_cast<long long>(points.positions_mm.rows()), fused_median, fused_p99);
  std::printf(
      "poisson: %zu vertices %zu faces, distance median %.4f / p95 %.4f mm, covers "
      "%.1f %% of the front-facing face\n",
      mesh.n_vertices(), mesh.n_faces(), mesh_median, mesh_p95, 100.0 * covered / seen);
  RecordProperty("fused_points", static_cast<int>(points.positions_mm.rows()));
  RecordProperty("fused_median_distance_mm", std::to_string(fused_median));
  RecordProperty("mesh_median_distance_mm", std::to_string(mesh_median));
}

}  // namespace
}  // namespace facecap
