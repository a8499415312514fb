// 2D facial landmarks in one image: dlib's HOG face detector (frontal_face_detector, a sliding
// window over a pyramid of HOG features) and its 68-point shape model (an ensemble of regression
// trees, Kazemi & Sullivan 2014, trained on iBUG 300-W; Debian libdlib-data's
// /usr/share/dlib/shape_predictor_68_face_landmarks.dat).
//
// The 68 points follow iBUG 300-W, 0-based, "left" and "right" the subject's own (a frontal image
// shows the subject's right on the viewer's left):
//   36 exocanthion_right   39 endocanthion_right   42 endocanthion_left   45 exocanthion_left
//   30 pronasale (nose tip)   48 cheilion_right   54 cheilion_left
//   51 labiale_superius   57 labiale_inferius (the lips' outer contour on the mid-line)
//   palpebrale superius / inferius (the middle of the upper / lower lid margin): the midpoint of
//   37-38 / 40-41 (right eye) and 43-44 / 46-47 (left eye)
// dlib's own predictor rounds its points to whole pixels; this one runs the same cascade of trees
// and keeps the sub-pixel result (within 0.5 px of dlib's, measured in the tests).
//
// Measured (tests/landmarks/face_detector_test.cc): the sub-pixel points are within 0.5 px of
// dlib's rounded ones (2924 points); on Debian's annotated photographs (43 faces 37-80 px wide,
// upsample 1) every face is found and the named points lie 0.53 px from the annotations on
// average; on a render of the canonical face (front camera of the synthetic rig, 640x480, 1 px =
// 0.6 mm at the face) the inner eye corners are 1.3 / 2.1 px from the true ones and the nose
// tip 5.9 px (dlib puts point 30 lower on the nose than MediaPipe's vertex 4); at 35 degrees
// the far eye's inner corner is off by about 6 px.
//
// Pixel coordinates follow OpenCV and Camera::Project (capture/camera_rig.h): x right, y down,
// the centre of pixel (i, j) at (i, j). dlib stays inside face_detector.cc: no header includes it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/option_table.h"

namespace facecap {

// The landmarks facecap uses out of the 68, with their anthropometric names.
struct Named68Point {
  int index;         // 0-based iBUG index
  int second;        // -1, or a second index: the landmark is the midpoint of the two
  const char* name;  // anthropometric name (landmarks.json)
};
inline constexpr std::array<Named68Point, 13> kNamed68Points = {{
    {39, -1, "endocanthion_right"},
    {42, -1, "endocanthion_left"},
    {36, -1, "exocanthion_right"},
    {45, -1, "exocanthion_left"},
    {30, -1, "pronasale"},
    {48, -1, "cheilion_right"},
    {54, -1, "cheilion_left"},
    {51, -1, "labiale_superius"},
    {57, -1, "labiale_inferius"},
    {37, 38, "palpebrale_superius_right"},
    {40, 41, "palpebrale_inferius_right"},
    {43, 44, "palpebrale_superius_left"},
    {46, 47, "palpebrale_inferius_left"},
}};
// The entry of kNamed68Points called `name`; nullptr when there is none.
const Named68Point* FindNamed68Point(const std::string& name);
// A named landmark among 68 points: the point, or the midpoint of its two.
inline Eigen::Vector2d NamedPosition(const std::array<Eigen::Vector2d, 68>& points,
                                     const Named68Point& p) {
  return p.second < 0 ? points[p.index] : 0.5 * (points[p.index] + points[p.second]);
}

// Where Debian's libdlib-data installs the 68-point model.
inline constexpr const char* kDefaultShapeModelPath =
    "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";

struct FaceDetectorOptions {
  // The 68-point model file (dlib's serialized shape_predictor); empty = kDefaultShapeModelPath.
  std::string model_path;
  // Times the image is doubled in size before detection. dlib's HOG window is 80x80 px, so a
  // face must span about 80 px at 0 (about 40 px at 1, at four times the cost).
  int upsample = 0;
  // Lowest detector score kept (dlib's own threshold is 0; the score is the HOG window's SVM
  // margin: clear frontal faces give about 0.5 to 2.5).
  double min_score = 0.0;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<FaceDetectorOptions>& Describe();
};

struct FaceDetection2d {
  // The detector's box, pixels: top-left corner and size.
  Eigen::Vector2d box_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d box_size = Eigen::Vector2d::Zero();
  // The detector's score (the confidence: larger is surer; see min_score).
  double score = 0.0;
  // The 68 points, sub-pixel, pixels (OpenCV convention).
  std::array<Eigen::Vector2d, 68> points;
  // A named point (kNamed68Points); throws InvalidInput for another name.
  Eigen::Vector2d Point(const std::string& name) const;
};

class FaceDetector {
 public:
  // Loads the model (0.6 s). Throws IoError naming the file (and scripts/setup.sh) when it is
  // missing or not a 68-point shape model, InvalidInput for invalid options.
  explicit FaceDetector(const FaceDetectorOptions& options = {});
  ~FaceDetector();
  FaceDetector(const FaceDetector&) = delete;
  FaceDetector& operator=(const FaceDetector&) = delete;

  // Every face found in `image`, best score first (an empty list when none is found). Not
  // thread-safe (dlib's detector keeps scratch buffers): one FaceDetector per thread.
  std::vector<FaceDetection2d> Detect(const Image& image) const;
  // The 68 points of a face whose box is given (pixels), without the detector; score 0.
  FaceDetection2d PredictShape(const Image& image, const Eigen::Vector2d& box_min,
                               const Eigen::Vector2d& box_size) const;

  const FaceDetectorOptions& options() const { return options_; }

 private:
  struct Impl;
  FaceDetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace facecap
