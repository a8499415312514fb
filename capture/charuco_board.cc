#include "capture/charuco_board.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/error.h"

namespace facecap {
namespace {

const std::map<std::string, int>& Dictionaries() {
  static const std::map<std::string, int> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
  };
  return names;
}

// Texels per square (whole) and the resulting texels per mm.
int SquareTexels(const CharucoBoardOptions& o) {
  return std::max(1, static_cast<int>(std::lround(o.square_mm * o.texels_per_mm)));
}

}  // namespace

int ArucoDictionaryId(const std::string& name) {
  const auto it = Dictionaries().find(name);
  if (it == Dictionaries().end()) throw InvalidInput("unknown ArUco dictionary " + name);
  return it->second;
}

void CharucoBoardOptions::Check() const {
  auto fail = [](const std::string& what) { throw InvalidInput("ChArUco board option " + what); };
  if (squares_x < 3 || squares_x > 30 || squares_y < 3 || squares_y > 30) {
    fail("squares_x/squares_y must be in 3..30, got " + std::to_string(squares_x) + "x" +
         std::to_string(squares_y));
  }
  if (!(square_mm > 0.0) || !std::isfinite(square_mm)) {
    fail("square_mm must be positive, got " + FormatNumber(square_mm));
  }
  if (!(marker_mm > 0.0 && marker_mm < square_mm)) {
    fail("marker_mm must be positive and below square_mm (" + FormatNumber(square_mm) + "), got " +
         FormatNumber(marker_mm));
  }
  if (!(margin_mm >= 0.0 && margin_mm <= 10.0 * square_mm)) {
    fail("margin_mm must be in [0, 10 * square_mm], got " + FormatNumber(margin_mm));
  }
  if (!(texels_per_mm >= 1.0 && texels_per_mm <= 64.0)) {
    fail("texels_per_mm must be in [1, 64], got " + FormatNumber(texels_per_mm));
  }
  const double texels = (squares_x * square_mm + 2 * margin_mm) * texels_per_mm *
                        ((squares_y * square_mm + 2 * margin_mm) * texels_per_mm);
  if (texels > 1.2e8) fail("texels_per_mm gives a texture of more than 120 M texels");
  if (ink_grey < 0 || paper_grey > 255 || ink_grey >= paper_grey) {
    fail("ink_grey and paper_grey must satisfy 0 <= ink_grey < paper_grey <= 255, got " +
         std::to_string(ink_grey) + " and " + std::to_string(paper_grey));
  }
  const auto it = Dictionaries().find(dictionary);
  if (it == Dictionaries().end()) {
    fail("dictionary " + dictionary +
         " is not an OpenCV predefined dictionary (DICT_4X4_50 ... "
         "DICT_7X7_1000, DICT_ARUCO_ORIGINAL)");
  }
  const int markers = squares_x * squares_y / 2;
  const int available = cv::aruco::getPredefinedDictionary(it->second)->bytesList.rows;
  if (markers > available) {
    fail("dictionary " + dictionary + " has " + std::to_string(available) +
         " markers, the board needs " + std::to_string(markers));
  }
}

CharucoBoard::CharucoBoard(const CharucoBoardOptions& options) : options_(options) {
  options_.Check();
  const int square_px = SquareTexels(options_);
  const double px_per_mm = square_px / options_.square_mm;
  const int margin_px = static_cast<int>(std::lround(options_.margin_mm * px_per_mm));
  const int width = options_.squares_x * square_px + 2 * margin_px;
  const int height = options_.squares_y * square_px + 2 * margin_px;

  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(Dictionaries().at(options_.dictionary));
  const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      options_.squares_x, options_.squares_y, static_cast<float>(options_.square_mm),
      static_cast<float>(options_.marker_mm), dictionary);
  cv::Mat drawing;
  board->draw(cv::Size(width, height), drawing, margin_px, 1);
  if (drawing.rows != height || drawing.cols != width || drawing.type() != CV_8UC1) {
    throw InvalidInput("OpenCV drew the ChArUco board as " + std::to_string(drawing.cols) + "x" +
                       std::to_string(drawing.rows) + ", expected " + std::to_string(width) + "x" +
                       std::to_string(height) + " grey");
  }
  image_ = Image(width, height);
  const double ink = options_.ink_grey, paper = options_.paper_grey;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const uint8_t g = static_cast<uint8_t>(
          std::lround(ink + (paper - ink) * drawing.at<uint8_t>(y, x) / 255.0));
      image_.Set(x, y, {g, g, g});
    }
  }
  texture_ = Texture(image_);
  for (const cv::Point3f& p : board->chessboardCorners) {
    corners_in_board_.emplace_back(p.x, p.y, p.z);
  }
}

Eigen::Vector3d CharucoBoard::CenterInBoard() const {
  return Eigen::Vector3d(0.5 * options_.squares_x * options_.square_mm,
                         0.5 * options_.squares_y * options_.square_mm, 0.0);
}

TexturedMesh CharucoBoard::Mesh(const RigidTransform& world_from_board) const {
  const int square_px = SquareTexels(options_);
  const double mm_per_px = options_.square_mm / square_px;
  // The sheet's extent from the texture's size, so that texels map exactly onto the board.
  const double margin = (image_.width - options_.squares_x * square_px) / 2 * mm_per_px;
  const double x0 = -margin, y0 = -margin;
  const double x1 = x0 + image_.width * mm_per_px, y1 = y0 + image_.height * mm_per_px;
  TexturedMesh mesh;
  mesh.positions_mm.resize(4, 3);
  const Eigen::Vector3d corners[4] = {{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}};
  for (int i = 0; i < 4; ++i) {
    mesh.positions_mm.row(i) = world_from_board.Apply(corners[i]).transpose();
  }
  mesh.uv.resize(4, 2);
  mesh.uv << 0, 0, 1, 0, 1, 1, 0, 1;
  // Counter-clockwise seen from the printed side (-z of the board frame).
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 2, 1, 0, 3, 2;
  const Eigen::Vector3d normal = world_from_board.rotation * Eigen::Vector3d(0, 0, -1);
  mesh.normals.resize(4, 3);
  for (int i = 0; i < 4; ++i) mesh.normals.row(i) = normal.transpose();
  return mesh;
}

}  // namespace facecap
