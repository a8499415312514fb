// The camera model against OpenCV (cv::projectPoints, cv::undistortPoints), rig.yaml round trips
// and its errors, and the geometry of the synthetic arc rig.
#include "capture/camera_rig.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/support/temp_dir.h"

namespace facecap {
namespace {

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

// A camera with strong distortion (all five coefficients), so that every term is exercised.
Camera StrongCamera() {
  ArcRigOptions options;
  options.camera_count = 1;
  Camera camera = MakeArcRig(options).cameras[0];
  camera.distortion << -0.21, 0.08, 0.0031, -0.0022, -0.015;
  camera.R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() * camera.R;
  camera.t = Eigen::Vector3d(12.0, -7.0, 480.0);
  return camera;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// Replaces the first occurrence of `from` in `text`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(CameraTest, ProjectMatchesOpenCvProjectPoints) {
  const Camera camera = StrongCamera();
  std::mt19937 random(3);
  std::uniform_real_distribution<double> lateral(-150.0, 150.0), depth(-100.0, 100.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 500; ++i) {
    // Points around the face, in front of the camera.
    points.emplace_back(lateral(random), lateral(random), depth(random));
  }
  cv::Mat rvec;
  cv::Rodrigues(ToMat(camera.R), rvec);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, rvec, ToMat(camera.t), ToMat(camera.K), ToMat(camera.distortion),
                    expected);
  double worst = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d p =
        camera.Project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z));
    worst = std::max(worst, (p - Eigen::Vector2d(expected[i].x, expected[i].y)).norm());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(CameraTest, PixelToNormalizedInvertsTheDistortionAndAgreesWithOpenCv) {
  const Camera camera = StrongCamera();
  std::vector<cv::Point2d> pixels;
  for (int y = 0; y <= camera.height; y += 24) {
    for (int x = 0; x <= camera.width; x += 32) pixels.emplace_back(x - 0.5, y - 0.5);
  }
  std::vector<cv::Point2d> opencv;
  cv::undistortPoints(
      pixels, opencv, ToMat(camera.K), ToMat(camera.distortion), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-14));
  double worst_round_trip = 0.0, worst_opencv = 0.0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d pixel(pixels[i].x, pixels[i].y);
    const Eigen::Vector2d n = camera.PixelToNormalized(pixel);
    ASSERT_TRUE(n.allFinite()) << pixel.transpose();
    worst_round_trip = std::max(worst_round_trip, (camera.NormalizedToPixel(n) - pixel).norm());
    worst_opencv = std::max(worst_opencv, (n - Eigen::Vector2d(opencv[i].x, opencv[i].y)).norm());
  }
  EXPECT_LT(worst_round_trip, 1e-8);
  EXPECT_LT(worst_opencv, 1e-7);
}

TEST(CameraTest, PointsBehindTheCameraProjectToNaN) {
  const Camera camera = StrongCamera();
  const Eigen::Vector3d behind = camera.Center() - 10.0 * camera.ViewDirection();
  EXPECT_FALSE(camera.Project(behind).allFinite());
  EXPECT_FALSE(camera.Project(camera.Center()).allFinite());
  EXPECT_TRUE(camera.Project(camera.Center() + 10.0 * camera.ViewDirection()).allFinite());
}

TEST(CameraTest, CenterAndViewDirectionAreInTheWorldFrame) {
  const Camera camera = StrongCamera();
  EXPECT_LT(camera.PointInCamera(camera.Center()).norm(), 1e-9);
  const Eigen::Vector3d ahead = camera.PointInCamera(camera.Center() + camera.ViewDirection());
  EXPECT_TRUE(ahead.isApprox(Eigen::Vector3d(0, 0, 1), 1e-12));
}

TEST(CameraTest, CheckNamesTheCameraAndTheField) {
  Camera camera = StrongCamera();
  camera.name = "cam07";
  camera.K(0, 1) = 0.5;
  try {
    camera.Check();
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("cam07"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("K"), std::string::npos) << e.what();
  }
  camera = StrongCamera();
  camera.R(0, 0) += 0.01;
  EXPECT_THROW(camera.Check(), InvalidInput);
  camera = StrongCamera();
  camera.R = -camera.R;  // a reflection
  EXPECT_THROW(camera.Check(), InvalidInput);
  camera = StrongCamera();
  camera.width = 0;
  EXPECT_THROW(camera.Check(), InvalidInput);
  CameraRig rig;
  rig.cameras = {StrongCamera(), StrongCamera()};
  EXPECT_THROW(rig.Check(), InvalidInput);  // duplicate names
}

TEST(RigYamlTest, RoundTripsExactly) {
  testing::TempDir dir;
  ArcRigOptions options;
  options.camera_count = 6;
  CameraRig rig = MakeArcRig(options);
  rig.cameras[2] = StrongCamera();
  rig.cameras[2].name = "side_left";
  const std::string path = dir.File("rig.yaml");
  WriteRigYaml(path, rig);
  const CameraRig read = ReadRigYaml(path);
  ASSERT_EQ(read.cameras.size(), rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& a = rig.cameras[i];
    const Camera& b = read.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    // FileStorage writes 17 significant digits: doubles come back exactly.
    EXPECT_EQ(a.K, b.K);
    EXPECT_EQ(a.distortion, b.distortion);
    EXPECT_EQ(a.R, b.R);
    EXPECT_EQ(a.t, b.t);
  }
}

TEST(RigYamlTest, IsPlainOpenCvFileStorageWithTheDocumentedKeys) {
  testing::TempDir dir;
  const CameraRig rig = MakeArcRig();
  const std::string path = dir.File("rig.yaml");
  WriteRigYaml(path, rig);
  cv::FileStorage fs(path, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["length_unit"]), "mm");
  EXPECT_EQ(static_cast<int>(fs["camera_count"]), 4);
  const cv::FileNode camera = fs["cameras"][1];
  EXPECT_EQ(static_cast<std::string>(camera["name"]), "cam01");
  EXPECT_EQ(static_cast<int>(camera["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(camera["image_height"]), 480);
  cv::Mat K, distortion, R, t;
  camera["K"] >> K;
  camera["distortion"] >> distortion;
  camera["R"] >> R;
  camera["t"] >> t;
  EXPECT_EQ(K.size(), cv::Size(3, 3));
  EXPECT_EQ(distortion.size(), cv::Size(5, 1));
  EXPECT_EQ(R.size(), cv::Size(3, 3));
  EXPECT_EQ(t.size(), cv::Size(1, 3));
  EXPECT_EQ(K.at<double>(0, 0), rig.cameras[1].K(0, 0));
  EXPECT_EQ(t.at<double>(2, 0), rig.cameras[1].t.z());
}

TEST(RigYamlTest, ErrorsNameTheFileCameraAndKey) {
  testing::TempDir dir;
  EXPECT_THROW(ReadRigYaml(dir.File("missing.yaml")), IoError);
  EXPECT_THROW(WriteRigYaml(dir.File("no/such/folder/rig.yaml"), MakeArcRig()), IoError);

  const std::string good = dir.File("good.yaml");
  WriteRigYaml(good, MakeArcRig());
  const std::string text = ReadText(good);

  auto expect_invalid = [&](const std::string& content, const std::vector<std::string>& words) {
    const std::string path = dir.File("bad.yaml");
    WriteText(path, content);
    try {
      ReadRigYaml(path);
      ADD_FAILURE() << "expected InvalidInput for:\n" << content;
    } catch (const InvalidInput& e) {
      for (const std::string& word : words) {
        EXPECT_NE(std::string(e.what()).find(word), std::string::npos)
            << "'" << word << "' not in: " << e.what();
      }
    }
  };
  // A missing key of the second camera.
  const size_t second = text.find("cam01");
  ASSERT_NE(second, std::string::npos);
  std::string no_k = text;
  no_k.replace(no_k.find("K:", second), 2, "Q:");
  expect_invalid(no_k, {"bad.yaml", "cam01", "key K"});
  // A wrong shape.
  std::string wrong_shape = text;
  const size_t t_at = wrong_shape.find("t: !!opencv-matrix", second);
  ASSERT_NE(t_at, std::string::npos);
  wrong_shape.replace(wrong_shape.find("rows: 3", t_at), 7, "rows: 2");
  expect_invalid(wrong_shape, {"cam01", "key t"});
  // A count that disagrees.
  expect_invalid(Replace(text, "camera_count: 4", "camera_count: 5"), {"camera_count"});
  // A unit other than mm.
  expect_invalid(Replace(text, "length_unit: mm", "length_unit: m"), {"length_unit"});
  // Not a rotation: R's first entry becomes 2.
  std::string not_rotation = text;
  const size_t r_at = not_rotation.find("R: !!opencv-matrix", second);
  ASSERT_NE(r_at, std::string::npos);
  const size_t first = not_rotation.find("data: [ ", r_at) + 8;
  not_rotation.replace(first, not_rotation.find(',', first) - first, "2.");
  expect_invalid(not_rotation, {"cam01", "R"});
  // Not YAML at all.
  expect_invalid("this is : not [ a rig", {"bad.yaml"});
  // nested 40 000 deep, OpenCV's YAML reader recursed until it crashed.
  expect_invalid("%YAML:1.0\ncameras: " + std::string(40000, '[') + std::string(40000, ']') + "\n",
                 {"bad.yaml", "nested deeper than"});
  std::string block = "%YAML:1.0\n";
  for (int i = 0; i < 100; ++i) block += std::string(i, ' ') + "k" + std::to_string(i) + ":\n";
  block += std::string(100, ' ') + "x: 1\n";
  expect_invalid(block, {"bad.yaml", "nested deeper than"});
  std::string dashes = "%YAML:1.0\na:\n";
  for (int i = 0; i < 200; ++i) dashes += "- ";
  dashes += "x\n";
  expect_invalid(dashes, {"bad.yaml", "nested deeper than"});
  // Found by fuzzing: a damaged "rows:" made OpenCV allocate 48 GB; data that do not fill the
  // matrix; a matrix header with a key as a list.
  std::string bad_rows = text;
  bad_rows.replace(bad_rows.find("rows: 3", second), 7, "rows: =");
  expect_invalid(bad_rows, {"bad.yaml", "rows must be a whole number"});
  std::string huge_rows = text;
  huge_rows.replace(huge_rows.find("rows: 3", second), 7, "rows: 99999");
  expect_invalid(huge_rows, {"bad.yaml", "rows must be a whole number from 0 to 64"});
  std::string short_data = text;
  const size_t data_at = short_data.find("data: [ ", short_data.find("K: !!opencv-matrix", second));
  short_data.replace(data_at, 8, "data: [ 1., ");
  expect_invalid(short_data, {"bad.yaml", "rows x cols = 9 numbers"});
  expect_invalid("%YAML:1.0\n? [a, b]\n: 1\n", {"bad.yaml", "a key must be a name"});
  // A key given twice (OpenCV keeps both; refused, naming the file).
  expect_invalid(Replace(text, "camera_count: 4", "camera_count: 4\ncamera_count: 4"), {"bad.yaml"});
}

TEST(ArcRigTest, CamerasSitOnTheArcAndAimAtTheFace) {
  const ArcRigOptions options;
  const CameraRig rig = MakeArcRig(options);
  ASSERT_EQ(rig.cameras.size(), 4u);
  std::vector<double> azimuths;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& camera = rig.cameras[i];
    EXPECT_EQ(camera.name, "cam0" + std::to_string(i));
    EXPECT_EQ(camera.width, 640);
    EXPECT_EQ(camera.height, 480);
    EXPECT_NO_THROW(camera.Check());
    const Eigen::Vector3d center = camera.Center();
    EXPECT_NEAR((center - options.target_in_world).norm(), 500.0, 1e-9);
    EXPECT_NEAR(center.norm(), 500.0, 5.0);  // ~500 mm from the face frame's origin too
    EXPECT_NEAR(center.y(), options.target_in_world.y(), 1e-9);  // on the horizontal arc
    EXPECT_GT(center.z(), 350.0);                                // in front of the face
    azimuths.push_back(std::atan2(center.x(), center.z()) * 180.0 / M_PI);
    // The face centre lands near the middle of the image (principal point jitter 1 %, aim 0.5
    // degrees).
    const Eigen::Vector2d centre = camera.Project(options.target_in_world);
    EXPECT_NEAR(centre.x(), 319.5, 0.025 * 640) << camera.name;
    EXPECT_NEAR(centre.y(), 239.5, 0.025 * 480) << camera.name;
    // The optical axis points at the face within the aim jitter.
    const double miss = std::acos(
        std::min(1.0, camera.ViewDirection().dot((options.target_in_world - center).normalized())));
    EXPECT_LT(miss * 180.0 / M_PI, 0.75);
    // The image's up is the world's up (small roll).
    EXPECT_LT(camera.R.row(1).dot(Eigen::Vector3d::UnitY()), -0.99);
    // Realistic intrinsics: f from the face fill, near-square pixels, small distortion.
    EXPECT_NEAR(camera.K(0, 0), 0.7 * 480 * 500 / 200, 0.011 * 840);
    EXPECT_NEAR(camera.K(1, 1) / camera.K(0, 0), 1.0, 0.0025);
    EXPECT_LE(std::abs(camera.distortion[0]), 0.05);
    EXPECT_LE(std::abs(camera.distortion[1]), 0.01);
    EXPECT_EQ(camera.distortion[4], 0.0);
    // The whole face (x +-77 mm, y from -120 to 57 mm) is inside the image.
    for (const Eigen::Vector3d& p : {Eigen::Vector3d(-77, -30, -20), Eigen::Vector3d(77, -30, -20),
                                     Eigen::Vector3d(0, 57, 7), Eigen::Vector3d(0, -120, 5)}) {
      const Eigen::Vector2d pixel = camera.Project(p);
      EXPECT_GT(pixel.x(), 0);
      EXPECT_LT(pixel.x(), 639);
      EXPECT_GT(pixel.y(), 0);
      EXPECT_LT(pixel.y(), 479);
    }
  }
  EXPECT_NEAR(azimuths.front(), -35.0, 1e-9);
  EXPECT_NEAR(azimuths.back(), 35.0, 1e-9);
  EXPECT_NEAR(azimuths[1] - azimuths[0], 70.0 / 3, 1e-9);
  // The cameras differ from each other.
  EXPECT_NE(rig.cameras[0].K, rig.cameras[1].K);
  EXPECT_NE(rig.cameras[0].distortion, rig.cameras[1].distortion);
}

TEST(ArcRigTest, ManyCamerasFormTwoRowsAndScaleWithTheImage) {
  ArcRigOptions options;
  options.camera_count = 16;
  options.width = 2048;
  options.height = 1536;
  const CameraRig rig = MakeArcRig(options);
  ASSERT_EQ(rig.cameras.size(), 16u);
  int above = 0, below = 0;
  for (const Camera& camera : rig.cameras) {
    const Eigen::Vector3d offset = camera.Center() - options.target_in_world;
    const double elevation = std::asin(offset.y() / offset.norm()) * 180.0 / M_PI;
    EXPECT_NEAR(std::abs(elevation), 8.0, 1e-9);
    (elevation > 0 ? above : below)++;
    EXPECT_NEAR(camera.K(0, 0), 0.7 * 1536 * 500 / 200, 0.011 * 2688);
    const Eigen::Vector2d centre = camera.Project(options.target_in_world);
    EXPECT_NEAR(centre.x(), 1023.5, 0.025 * 2048);
    EXPECT_NEAR(centre.y(), 767.5, 0.025 * 1536);
  }
  EXPECT_EQ(above, 8);
  EXPECT_EQ(below, 8);
}

TEST(ArcRigTest, IsDeterministicInTheSeed) {
  ArcRigOptions options;
  const CameraRig a = MakeArcRig(options), b = MakeArcRig(options);
  options.seed = 2;
  const CameraRig c = MakeArcRig(options);
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    EXPECT_EQ(a.cameras[i].K, b.cameras[i].K);
    EXPECT_EQ(a.cameras[i].distortion, b.cameras[i].distortion);
    EXPECT_EQ(a.cameras[i].R, b.cameras[i].R);
    EXPECT_EQ(a.cameras[i].t, b.cameras[i].t);
    EXPECT_NE(a.cameras[i].K, c.cameras[i].K);
  }
}

TEST(ArcRigTest, RejectsInvalidOptions) {
  for (int count : {0, 17}) {
    ArcRigOptions options;
    options.camera_count = count;
    EXPECT_THROW(MakeArcRig(options), InvalidInput) << count;
  }
  ArcRigOptions options;
  options.width = 8;
  EXPECT_THROW(MakeArcRig(options), InvalidInput);
  options = ArcRigOptions();
  options.distance_mm = -1;
  EXPECT_THROW(MakeArcRig(options), InvalidInput);
  options = ArcRigOptions();
  options.k1_max = std::nan("");
  EXPECT_THROW(MakeArcRig(options), InvalidInput);
}

}  // namespace
}  // namespace facecap
