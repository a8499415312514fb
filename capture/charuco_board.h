// The calibration target: an OpenCV ChArUco board (a chessboard whose white squares hold ArUco
// markers), printed on a white sheet: its geometry (what capture/calibration.h detects and
// calibrates against), the printed sheet as an image, and the sheet as a textured quad for
// capture/rig_renderer.h. Where the synthetic rig moves it is synth/calibration_trajectory.h.
//
// Board frame (OpenCV's, millimetres): origin at the outer top-left corner of the squares as the
// board is drawn, x along the rows of squares (to the right in the drawing), y down the drawing,
// z = x cross y into the board, so the printed side faces -z. Chessboard corner k (OpenCV's
// ChArUco corner id) is at ((k % (squares_x - 1) + 1) * square_mm,
// (k / (squares_x - 1) + 1) * square_mm, 0).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "capture/rig_renderer.h"
#include "core/image.h"
#include "core/rigid.h"

namespace facecap {

struct CharucoBoardOptions {
  // Squares of the chessboard along x and y (each 3 to 30).
  int squares_x = 7;
  int squares_y = 5;
  // Side of a chessboard square and of a marker, mm (marker < square).
  double square_mm = 30.0;
  double marker_mm = 22.0;
  // The ArUco dictionary: one of OpenCV's predefined names, DICT_4X4_50 ... DICT_7X7_1000,
  // DICT_ARUCO_ORIGINAL; it must hold at least as many markers as the board's white squares.
  std::string dictionary = "DICT_5X5_100";
  // White border of the printed sheet around the squares, mm (detection needs a quiet zone).
  double margin_mm = 12.0;
  // Resolution of the board's texture, texels per mm (a whole number of texels per square is
  // used: square_mm * texels_per_mm is rounded).
  double texels_per_mm = 8.0;
  // sRGB grey levels of the printed black and the white paper (a matte print: never 0 and 255).
  int ink_grey = 28;
  int paper_grey = 228;

  // Throws InvalidInput naming the field and the bad value (including an unknown dictionary or
  // one too small for the board).
  void Check() const;
};

// OpenCV's id (cv::aruco::PREDEFINED_DICTIONARY_NAME) of a dictionary named as in
// CharucoBoardOptions::dictionary; throws InvalidInput for an unknown name.
int ArucoDictionaryId(const std::string& name);

// The board, its texture and its geometry.
class CharucoBoard {
 public:
  // Draws the board with OpenCV (cv::aruco::CharucoBoard::draw). Throws InvalidInput for
  // invalid options.
  explicit CharucoBoard(const CharucoBoardOptions& options = {});

  const CharucoBoardOptions& options() const { return options_; }
  // The printed sheet (squares plus margin) as an 8-bit image, the texture of the board's quad.
  const Image& image() const { return image_; }
  const Texture& texture() const { return texture_; }
  // The (squares_x - 1) * (squares_y - 1) chessboard corners in the board frame, mm, in
  // OpenCV's id order (the ids interpolateCornersCharuco reports).
  const std::vector<Eigen::Vector3d>& corners_in_board() const { return corners_in_board_; }
  // The middle of the squares in the board frame.
  Eigen::Vector3d CenterInBoard() const;
  // The sheet as a textured quad (4 vertices, 2 triangles) posed in the world; its normals
  // point out of the printed side.
  TexturedMesh Mesh(const RigidTransform& world_from_board) const;

 private:
  CharucoBoardOptions options_;
  Image image_;
  Texture texture_;
  std::vector<Eigen::Vector3d> corners_in_board_;
};

}  // namespace facecap
