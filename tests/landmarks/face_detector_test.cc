// The 2D landmark detector: on the real photographs with 68-point annotations that Debian ships
// with libdlib (PASCAL VOC images, /usr/share/doc/libdlib19.1/examples/faces/, annotated by
// dlib's 68-point model itself), the sub-pixel cascade agrees with dlib's own shape_predictor
// within its rounding, and the detector's boxes give the annotated named points within a few
// pixels; on a synthetic render of the canonical face, the inner eye corners lie
// near the projections of the true endocanthia; an image without a face gives no detection.
#include "landmarks/face_detector.h"

#include <dlib/image_processing.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>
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

const char kFacesDir[] = "/usr/share/doc/libdlib19.1/examples/faces";

struct AnnotatedFace {
  Eigen::Vector2d box_min, box_size;
  std::vector<Eigen::Vector2d> parts;  // 68, annotation order 00..67
};
struct AnnotatedImage {
  std::string file;
  std::vector<AnnotatedFace> faces;
};

// The few elements of dlib's imglab XML used here: <image file=...>, <box top left width
// height>, <part name x y>.
std::vector<AnnotatedImage> ReadAnnotations(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string xml = text.str();
  std::vector<AnnotatedImage> images;
  const std::regex tag(R"(<(image|box|part)\s([^>]*)>)");
  const std::regex attribute(R"((\w+)='([^']*)')");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), tag); it != std::sregex_iterator();
       ++it) {
    const std::string kind = (*it)[1];
    const std::string attributes = (*it)[2];
    std::map<std::string, std::string> a;
    for (auto at = std::sregex_iterator(attributes.begin(), attributes.end(), attribute);
         at != std::sregex_iterator(); ++at) {
      a[(*at)[1]] = (*at)[2];
    }
    if (kind == "image") {
      images.push_back({a["file"], {}});
    } else if (kind == "box" && !images.empty()) {
      AnnotatedFace face;
      face.box_min = {std::stod(a["left"]), std::stod(a["top"])};
      face.box_size = {std::stod(a["width"]), std::stod(a["height"])};
      images.back().faces.push_back(face);
    } else if (kind == "part" && !images.empty() && !images.back().faces.empty()) {
      images.back().faces.back().parts.emplace_back(std::stod(a["x"]), std::stod(a["y"]));
    }
  }
  return images;
}

Image ReadJpeg(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw IoError("cannot read " + path);
  Image image(bgr.cols, bgr.rows);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      image.Set(x, y, {c[2], c[1], c[0]});
    }
  }
  return image;
}

std::vector<AnnotatedImage> PhotoAnnotations() {
  std::vector<AnnotatedImage> all;
  for (const char* file : {"training_with_face_landmarks.xml", "testing_with_face_landmarks.xml"}) {
    const std::string path = std::string(kFacesDir) + "/" + file;
    if (!std::filesystem::exists(path)) continue;
    for (AnnotatedImage& image : ReadAnnotations(path)) all.push_back(std::move(image));
  }
  return all;
}

TEST(FaceDetectorTest, SubPixelCascadeIsDlibsShapePredictorUnrounded) {
  // dlib's shape_predictor rounds each point to whole pixels; FaceDetector runs the same cascade
  // and keeps the fraction: on the same boxes every point is within 0.5 px of dlib's per
  // coordinate. (The annotations' points are not reproduced to the pixel from their boxes, hence
  // this comparison with dlib itself.)
  const std::vector<AnnotatedImage> images = PhotoAnnotations();
  ASSERT_FALSE(images.empty()) << kFacesDir << " missing: the Debian package libdlib19.1 ships it";
  const FaceDetector detector;
  dlib::shape_predictor predictor;
  dlib::deserialize(kDefaultShapeModelPath) >> predictor;
  int points = 0;
  double worst = 0, sum = 0;
  for (const AnnotatedImage& annotated : images) {
    const Image image = ReadJpeg(std::string(kFacesDir) + "/" + annotated.file);
    dlib::matrix<dlib::rgb_pixel> picture(image.height, image.width);
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        const Rgb c = image.At(x, y);
        picture(y, x) = dlib::rgb_pixel(c[0], c[1], c[2]);
      }
    }
    for (const AnnotatedFace& face : annotated.faces) {
      const FaceDetection2d ours = detector.PredictShape(image, face.box_min, face.box_size);
      const dlib::rectangle box(long(face.box_min.x()), long(face.box_min.y()),
                                long(face.box_min.x() + face.box_size.x()) - 1,
                                long(face.box_min.y() + face.box_size.y()) - 1);
      const dlib::full_object_detection theirs = predictor(picture, box);
      ASSERT_EQ(theirs.num_parts(), 68u);
      for (int i = 0; i < 68; ++i) {
        const Eigen::Vector2d d =
            ours.points[i] - Eigen::Vector2d(theirs.part(i).x(), theirs.part(i).y());
        worst = std::max(worst, d.cwiseAbs().maxCoeff());
        sum += d.norm();
        ++points;
      }
    }
  }
  std::printf(
      "%d points: |sub-pixel - dlib| per coordinate at most %.3f px, mean distance %.3f "
      "px\n",
      points, worst, sum / std::max(1, points));
  EXPECT_GE(points, 40 * 68);
  EXPECT_LE(worst, 0.5 + 1e-3);
}

TEST(FaceDetectorTest, DetectorFindsTheAnnotatedFacesAndTheirNamedPoints) {
  const std::vector<AnnotatedImage> images = PhotoAnnotations();
  ASSERT_FALSE(images.empty());
  FaceDetectorOptions options;
  options.upsample = 1;  // the photographs' faces are 35 to 80 px wide
  const FaceDetector detector(options);
  int annotated_faces = 0, found = 0;
  double sum = 0, worst = 0;
  int points = 0;
  for (const AnnotatedImage& annotated : images) {
    const Image image = ReadJpeg(std::string(kFacesDir) + "/" + annotated.file);
    const std::vector<FaceDetection2d> detections = detector.Detect(image);
    for (const AnnotatedFace& face : annotated.faces) {
      ++annotated_faces;
      // The detection whose box centre is nearest the annotated box's, within half its size.
      const Eigen::Vector2d centre = face.box_min + 0.5 * face.box_size;
      const FaceDetection2d* match = nullptr;
      for (const FaceDetection2d& d : detections) {
        if ((d.box_min + 0.5 * d.box_size - centre).norm() < 0.5 * face.box_size.x()) {
          if (!match || d.score > match->score) match = &d;
        }
      }
      if (!match) continue;
      ++found;
      EXPECT_GT(match->score, 0.0);
      // Errors relative to the face's size: the eye corners, lids, nose tip, mouth corners and
      // lips of a face 37-80 px wide.
      for (const Named68Point& p : kNamed68Points) {
        const Eigen::Vector2d annotated_point =
            p.second < 0 ? face.parts[p.index] : 0.5 * (face.parts[p.index] + face.parts[p.second]);
        const double error_px = (NamedPosition(match->points, p) - annotated_point).norm();
        const double relative = error_px / face.box_size.x();
        sum += error_px;
        worst = std::max(worst, relative);
        ++points;
        // Measured: at most 0.099 of the width (one point of one face); mean 0.53 px.
        EXPECT_LT(error_px, 0.15 * face.box_size.x())
            << annotated.file << " point " << p.name << ": " << error_px << " px";
      }
    }
  }
  std::printf(
      "detector: %d of %d annotated faces found; named points: mean error %.2f px, "
      "worst %.3f of the face's width\n",
      found, annotated_faces, sum / std::max(1, points), worst);
  EXPECT_GE(found, annotated_faces - 2);
  EXPECT_LT(sum / std::max(1, points), 1.5);
}

TEST(FaceDetectorTest, InnerEyeCornersOfARenderedCanonicalFace) {
  const CanonicalFace canonical = LoadCanonicalFace();
  const RefinedFace face = RefineFace(canonical, 20000);
  FaceTextureOptions texture_options;
  texture_options.size = 1024;
  const Texture texture(MakeFaceTexture(canonical, texture_options));
  ArcRigOptions rig_options;
  rig_options.camera_count = 3;
  const RigRenderer renderer(MakeArcRig(rig_options));
  TexturedMesh mesh;
  mesh.positions_mm = MeshPositions(face.mesh);
  mesh.triangles = MeshTriangles(face.mesh);
  mesh.uv = face.uv;
  mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);
  const FaceDetector detector;
  const Camera& camera = renderer.rig().cameras[1];  // the front view
  const std::vector<FaceDetection2d> detections =
      detector.Detect(renderer.Render(1, mesh, texture).image);
  ASSERT_FALSE(detections.empty()) << "no face found in the front view";
  const FaceDetection2d& d = detections[0];
  auto project = [&](int canonical_id) {
    return camera.Project(
        mesh.positions_mm.row(face.canonical_to_refined[canonical_id]).transpose());
  };
  const double left_px =
      (d.Point("endocanthion_left") - project(kCanonicalEndocanthionLeft)).norm();
  const double right_px =
      (d.Point("endocanthion_right") - project(kCanonicalEndocanthionRight)).norm();
  const double nose_px = (d.Point("pronasale") - project(kCanonicalPronasale)).norm();
  std::printf("front view: score %.2f, endocanthion L %.2f R %.2f px, pronasale %.2f px\n", d.score,
              left_px, right_px, nose_px);
  // The eye opening is about 45 px wide at this scale (1 px = 0.6 mm at the face).
  EXPECT_LT(left_px, 4.0);
  EXPECT_LT(right_px, 4.0);
  EXPECT_LT(nose_px, 8.0);
  EXPECT_GT(d.score, 0.0);
}

TEST(FaceDetectorTest, NoFaceInAnEmptyImage) {
  const FaceDetector detector;
  Image grey(320, 240, {128, 128, 128});
  EXPECT_TRUE(detector.Detect(grey).empty());
}

TEST(FaceDetectorTest, MissingModelIsAnIoErrorNamingTheFile) {
  FaceDetectorOptions options;
  options.model_path = "/nonexistent/model.dat";
  try {
    FaceDetector detector(options);
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.dat"), std::string::npos);
  }
}

}  // namespace
}  // namespace facecap
