// The only file of facecap that includes dlib (its headers cost seconds of compilation each).
#include "landmarks/face_detector.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"

namespace facecap {

const Named68Point* FindNamed68Point(const std::string& name) {
  for (const Named68Point& p : kNamed68Points) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

Eigen::Vector2d FaceDetection2d::Point(const std::string& name) const {
  const Named68Point* p = FindNamed68Point(name);
  if (!p) throw InvalidInput("'" + name + "' is not one of the named 68-point landmarks");
  return NamedPosition(points, *p);
}

const OptionTable<FaceDetectorOptions>& FaceDetectorOptions::Describe() {
  using O = FaceDetectorOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("model_path", &O::model_path,
               "dlib 68-point model file (\"\" = the libdlib-data default)")
          .Add("upsample", &O::upsample, Between(0, 3),
               "double the images this many times before face detection")
          .Add("min_score", &O::min_score, Between(-10, 10), "lowest face detector score kept");
  return table;
}

void FaceDetectorOptions::Check() const { Describe().CheckRanges(*this, "detector"); }

namespace {

// dlib's shape_predictor with its members in reach: the same serialized layout (version 1,
// initial shape, forests, anchor indices, deltas), the same cascade, but the result is kept in
// floating point instead of being rounded to dlib::point.
struct ShapeModel {
  dlib::matrix<float, 0, 1> initial_shape;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;
  std::vector<std::vector<unsigned long>> anchor_idx;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;

  template <typename ImageT>
  std::array<Eigen::Vector2d, 68> Predict(const ImageT& image, const dlib::rectangle& rect) const {
    using namespace dlib::impl;
    dlib::matrix<float, 0, 1> shape = initial_shape;
    std::vector<float> pixel_values;
    for (size_t level = 0; level < forests.size(); ++level) {
      extract_feature_pixel_values(image, rect, shape, initial_shape, anchor_idx[level],
                                   deltas[level], pixel_values);
      unsigned long leaf = 0;
      for (const auto& tree : forests[level]) shape += tree(pixel_values, leaf);
    }
    const dlib::point_transform_affine to_image = unnormalizing_tform(rect);
    std::array<Eigen::Vector2d, 68> points;
    for (int i = 0; i < 68; ++i) {
      const dlib::dpoint p = to_image(location(shape, i));
      points[i] = Eigen::Vector2d(p.x(), p.y());
    }
    return points;
  }
};

dlib::matrix<dlib::rgb_pixel> ToDlib(const Image& image) {
  dlib::matrix<dlib::rgb_pixel> out(image.height, image.width);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const uint8_t* p = &image.rgb[(static_cast<size_t>(y) * image.width + x) * 3];
      out(y, x) = dlib::rgb_pixel(p[0], p[1], p[2]);
    }
  }
  return out;
}

}  // namespace

struct FaceDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  ShapeModel model;
};

FaceDetector::FaceDetector(const FaceDetectorOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  options_.Check();
  const std::string path =
      options_.model_path.empty() ? std::string(kDefaultShapeModelPath) : options_.model_path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError("the 68-point face model " + path +
                  " is missing (Debian package libdlib-data; scripts/setup.sh installs it)");
  }
  std::ifstream in(path, std::ios::binary);
  try {
    int version = 0;
    dlib::deserialize(version, in);
    if (version != 1) throw dlib::serialization_error("version " + std::to_string(version));
    dlib::deserialize(impl_->model.initial_shape, in);
    dlib::deserialize(impl_->model.forests, in);
    dlib::deserialize(impl_->model.anchor_idx, in);
    dlib::deserialize(impl_->model.deltas, in);
  } catch (const dlib::serialization_error& e) {
    throw IoError(path + " is not a dlib shape_predictor file (" + e.what() + ")");
  }
  const ShapeModel& m = impl_->model;
  if (m.initial_shape.size() != 136 || m.anchor_idx.size() != m.forests.size() ||
      m.deltas.size() != m.forests.size()) {
    throw IoError(path + " is not a 68-point shape model (it has " +
                  std::to_string(m.initial_shape.size() / 2) + " points)");
  }
}

FaceDetector::~FaceDetector() = default;

std::vector<FaceDetection2d> FaceDetector::Detect(const Image& image) const {
  if (image.width <= 0 || image.height <= 0) return {};
  dlib::matrix<dlib::rgb_pixel> picture = ToDlib(image);
  dlib::matrix<dlib::rgb_pixel> scaled = picture;
  dlib::pyramid_down<2> pyramid;
  for (int i = 0; i < options_.upsample; ++i) dlib::pyramid_up(scaled, pyramid);
  std::vector<dlib::rect_detection> found;
  impl_->detector(scaled, found, options_.min_score);
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.detection_confidence > b.detection_confidence;
  });
  std::vector<FaceDetection2d> out;
  for (const dlib::rect_detection& d : found) {
    // The box in the original image: undo the doublings (the shape model then runs on the
    // original pixels, so the points need no conversion).
    dlib::drectangle box = d.rect;
    for (int i = 0; i < options_.upsample; ++i) box = pyramid.rect_down(box);
    const dlib::rectangle rect(std::lround(box.left()), std::lround(box.top()),
                               std::lround(box.right()), std::lround(box.bottom()));
    FaceDetection2d detection;
    detection.box_min = Eigen::Vector2d(rect.left(), rect.top());
    detection.box_size = Eigen::Vector2d(rect.width(), rect.height());
    detection.score = d.detection_confidence;
    detection.points = impl_->model.Predict(picture, rect);
    out.push_back(detection);
  }
  return out;
}

FaceDetection2d FaceDetector::PredictShape(const Image& image, const Eigen::Vector2d& box_min,
                                           const Eigen::Vector2d& box_size) const {
  if (!(box_size.x() > 0 && box_size.y() > 0)) {
    throw InvalidInput("face box of size " + FormatNumber(box_size.x()) + "x" +
                       FormatNumber(box_size.y()) + ": both must be positive");
  }
  const dlib::matrix<dlib::rgb_pixel> picture = ToDlib(image);
  const dlib::rectangle rect(std::lround(box_min.x()), std::lround(box_min.y()),
                             std::lround(box_min.x() + box_size.x()) - 1,
                             std::lround(box_min.y() + box_size.y()) - 1);
  FaceDetection2d detection;
  detection.box_min = Eigen::Vector2d(rect.left(), rect.top());
  detection.box_size = Eigen::Vector2d(rect.width(), rect.height());
  detection.points = impl_->model.Predict(picture, rect);
  return detection;
}

}  // namespace facecap
