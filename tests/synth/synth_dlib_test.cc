// dlib's HOG face detector finds the synthetic face in a rendered front view, and its 68-point
// model puts the inner eye corners near the projections of the true endocanthia: what makes the
// landmark stage's tests on synthetic sessions meaningful.
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "capture/camera_rig.h"
#include "capture/rig_renderer.h"
#include "core/geometry.h"
#include "synth/appearance.h"
#include "synth/canonical_face.h"

namespace facecap {
namespace {

dlib::matrix<dlib::rgb_pixel> ToDlib(const Image& image) {
  dlib::matrix<dlib::rgb_pixel> out(image.height, image.width);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const Rgb c = image.At(x, y);
      out(y, x) = dlib::rgb_pixel(c[0], c[1], c[2]);
    }
  }
  return out;
}

TEST(SynthDlibTest, HogDetectorFindsTheRenderedFaceAndItsInnerEyeCorners) {
  const CanonicalFace canonical = LoadCanonicalFace();
  const RefinedFace face = RefineFace(canonical, 50000);
  FaceTextureOptions texture_options;
  texture_options.size = 1024;
  const Texture texture(MakeFaceTexture(canonical, texture_options));
  // Three cameras: the middle one looks at the face from the front; the outer ones from 35
  // degrees either side (the default rig's outermost cameras).
  ArcRigOptions rig_options;
  rig_options.camera_count = 3;
  const RigRenderer renderer(MakeArcRig(rig_options));
  TexturedMesh mesh;
  mesh.positions_mm = MeshPositions(face.mesh);
  mesh.triangles = MeshTriangles(face.mesh);
  mesh.uv = face.uv;
  mesh.normals = VertexNormals(mesh.triangles, mesh.positions_mm);

  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  const std::string model = "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
  ASSERT_TRUE(std::filesystem::exists(model)) << model << " missing: run scripts/setup.sh";
  dlib::shape_predictor predictor;
  dlib::deserialize(model) >> predictor;

  int found = 0;
  for (int c = 0; c < 3; ++c) {
    const Camera& camera = renderer.rig().cameras[c];
    const Image image = renderer.Render(c, mesh, texture).image;
    const dlib::matrix<dlib::rgb_pixel> picture = ToDlib(image);
    const std::vector<dlib::rectangle> faces = detector(picture);
    const Eigen::Vector2d nose = camera.Project(
        mesh.positions_mm.row(face.canonical_to_refined[kCanonicalPronasale]).transpose());
    bool here = false;
    for (const auto& box : faces) {
      if (!box.contains(dlib::point(static_cast<long>(nose.x()), static_cast<long>(nose.y())))) {
        continue;
      }
      here = true;
      // Inner eye corners: dlib's points 39 (the subject's right) and 42 (left), 0-based.
      const dlib::full_object_detection shape = predictor(picture, box);
      const Eigen::Vector2d right = camera.Project(
          mesh.positions_mm.row(face.canonical_to_refined[kCanonicalEndocanthionRight])
              .transpose());
      const Eigen::Vector2d left = camera.Project(
          mesh.positions_mm.row(face.canonical_to_refined[kCanonicalEndocanthionLeft]).transpose());
      const double right_px =
          (Eigen::Vector2d(shape.part(39).x(), shape.part(39).y()) - right).norm();
      const double left_px =
          (Eigen::Vector2d(shape.part(42).x(), shape.part(42).y()) - left).norm();
      RecordProperty(camera.name + "_endocanthion_right_px", std::to_string(right_px));
      RecordProperty(camera.name + "_endocanthion_left_px", std::to_string(left_px));
      // Measured 1.5-1.6 px in the front view (5.7 px at 35 degrees, the model's far corner);
      // the eye opening is about 45 px wide at this scale.
      if (c == 1) {
        EXPECT_LT(right_px, 4.0) << camera.name;
        EXPECT_LT(left_px, 4.0) << camera.name;
      }
    }
    if (c == 1) {
      EXPECT_TRUE(here) << "no face found around the nose tip in the front view";
    }
    found += here;
  }
  RecordProperty("views_with_face", found);
}

}  // namespace
}  // namespace facecap
