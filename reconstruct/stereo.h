// Dense two-view stereo of one instant of a calibrated rig: per pair of neighbouring cameras,
// rectification (cv::stereoRectify + cv::initUndistortRectifyMap), semi-global matching
// (cv::StereoSGBM with uniqueness and speckle filtering, a disparity range derived from a depth
// range in millimetres) in both directions, rejection of untextured pixels, a sub-pixel
// refinement of each disparity (slanted-window Gauss-Newton on the images: SGBM's parabola fit
// clusters at whole pixels), a left-right consistency check, and conversion into a depth and a
// normal map for both cameras; the maps a camera gets from its (up to two) pairs are combined.
// Where the full-resolution blocks find too little texture (natural skin at 640x480: pores of a
// tenth of a pixel, a few percent of pigment variation), a coarse-to-fine matching fills in
// (StereoOptions::pyramid_levels): on the natural-skin face of tests/reconstruct/stereo_test.cc
// it raises the face's coverage from 0.10-0.13 to 0.52-0.60 at a median error of 0.26-0.30 mm.
//
// Measured on the synthetic rig (4 cameras on a 70 degree arc at 500 mm, 640x480, baselines of
// 202 mm, speckled skin, 1 grey level of noise; tests/reconstruct/stereo_test.cc): median depth
// error 0.055 mm, 90th percentile 0.17-0.19 mm, 77-85 % of the face pixels covered, about
// 0.9 CPU-seconds per pair (matching 304 disparities both ways, refinement about half of it).
//
// Where the maps live: each camera's UNDISTORTED pinhole grid (UndistortedCamera): the same
// K, image size, name and pose as the rig camera, but no lens distortion. Pixel (x, y) of a map
// (OpenCV's convention, as in capture/camera_rig.h: the centre of pixel (i, j) at (i, j)) looks
// along the ray K^-1 (x, y, 1) of the camera frame. Because the lens is removed, a few pixels near
// the corners of that grid lie outside what the real camera saw; they are NaN. Units: depth is the
// camera-frame z in millimetres (not the distance along the ray); normals are unit vectors in the
// camera frame pointing towards the camera (n . point < 0), as COLMAP's normal maps. Invalid
// pixels (no match, rejected by a check, outside the depth range, not seen) are NaN in both.
//
// OpenCV stays inside stereo.cc: the interface is Eigen and facecap's own types.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "core/image.h"
#include "core/option_table.h"

namespace facecap {

// height x width, row-major, float: a depth map (mm). Element (y, x) is pixel (x, y).
using DepthImage = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// (width * height) x 3, float: one unit normal per pixel, row y * width + x.
using NormalImage = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

enum class SgbmMode {
  kThreeWay,  // cv::StereoSGBM::MODE_SGBM_3WAY: three directions per pass, parallel, fastest
  kHH,        // MODE_HH: the full eight-direction two-pass algorithm (single thread, more memory)
  kFivePath,  // MODE_SGBM: five directions, single pass
};

struct StereoOptions {
  // The depth range of the scene, camera-frame z in millimetres: the disparity search of every
  // pair covers exactly the disparities of points in this range seen by either camera, and depths
  // outside it are rejected. (A face 500 mm from the cameras: 350 to 650.)
  double min_depth_mm = 350.0;
  double max_depth_mm = 650.0;
  // The pairs to match, as indices into the rig; empty = SideBySidePairs(rig) (for the
  // synthetic arc rig 0-1, 1-2, ...; for two rows, the neighbours within each row). The two
  // cameras of a pair must stand side by side (their baseline mostly along the image rows).
  std::vector<std::array<int, 2>> pairs;
  // Size of the rectified images relative to the cameras' (focal length and image size scale
  // together): 1 = about the cameras' own pixel size; 2 = matching at twice the resolution
  // (slower, finer sub-pixel disparities).
  double rectified_scale = 1.0;

  // Semi-global matching (cv::StereoSGBM).
  SgbmMode mode = SgbmMode::kThreeWay;
  // Side of the matching block, odd, 1 to 11 pixels. Small blocks follow slanted, curved skin
  // better; large blocks are more robust on weak texture.
  int block_size = 5;
  // Smoothness penalties per unit of block area: P1 = penalty_small * block_size^2 for a
  // disparity change of one pixel, P2 = penalty_large * block_size^2 for larger jumps
  // (OpenCV's suggestion for one channel is 8 and 32). penalty_large > penalty_small.
  double penalty_small = 8.0;
  double penalty_large = 32.0;
  // Clip of the prefiltered (x-derivative) image, 1 to 63.
  int prefilter_cap = 63;
  // The best match must beat the second best (beyond the neighbouring disparities) by this
  // percentage, 0 to 100 (0 = off).
  int uniqueness_ratio = 10;
  // Speckle filter: connected regions of at most speckle_window_px pixels whose disparity varies
  // by at most speckle_range_px inside are removed as noise (window 0 = off).
  int speckle_window_px = 100;
  int speckle_range_px = 2;
  // Pixels whose rectified grey levels (0 to 255) have a standard deviation below this over the
  // block (at least 3 x 3) get no depth: a uniform region (a plain backdrop, deep shadow) matches
  // anywhere, and semi-global smoothing makes such wrong matches pass the left-right check.
  // 0 = off. (The synthetic rig's backdrop with 1 grey level of noise: about 1; speckled skin:
  // tens.)
  double min_texture_grey = 2.5;
  // Sub-pixel refinement of every disparity by Gauss-Newton on the photometric error (with gain
  // and offset between the views) over a (2 r + 1)^2 window; StereoSGBM's own parabola fit clusters
  // at whole pixels. 0 = off (SGBM's estimate).
  int subpixel_radius_px = 3;
  // Left-right check: a pixel is kept when the disparity of its match in the other view, found
  // by a second matching from that view, agrees within this many pixels.
  double left_right_tolerance_px = 1.0;
  // Disparities within this many pixels of a pixel without one are removed: at silhouettes the
  // matching spreads the foreground's disparity onto the background by about a block radius.
  // 0 = off.
  int edge_erosion_px = 1;

  // Coarse-to-fine matching for skin with little texture at the cameras' resolution (no
  // make-up speckle): pixels the full-resolution matching leaves without a disparity get one
  // from semi-global matching at pyramid level pyramid_levels (each level half the size of the
  // one below: cv::pyrDown), where the skin's low-frequency pigment and shading fill a block of
  // coarse_block_size, with the strong smoothness coarse_penalty_large (P2 per block area) and
  // blocks of at least coarse_min_texture_grey of contrast; then, level by level, that disparity
  // doubled and refined by the slanted-window Gauss-Newton over (2 coarse_refine_radius_px + 1)^2
  // pixels, dropped where its standard error exceeds coarse_max_sigma_px (too little texture to
  // measure it) or where the two views disagree by more than a pixel. 0 = off.
  int pyramid_levels = 2;
  int coarse_block_size = 5;
  double coarse_penalty_large = 128.0;
  double coarse_min_texture_grey = 1.0;
  int coarse_refine_radius_px = 6;
  double coarse_max_sigma_px = 0.25;

  // Combining a camera's maps from its two pairs: where both pairs give a depth, depths agreeing
  // within agreement_mm are averaged and disagreeing ones rejected; where only one pair gives a
  // depth (seen by one neighbour only, e.g. beside the nose) it is kept when keep_single_pair.
  double agreement_mm = 1.0;
  bool keep_single_pair = true;

  // Normals: a plane fitted (least squares) to the back-projected points in a window of
  // (2 normal_radius_px + 1)^2 pixels, leaving out points whose depth differs from the centre's by
  // more than normal_depth_gap_mm (across a depth edge); at least half of the window's pixels
  // inside the image must remain.
  int normal_radius_px = 3;
  double normal_depth_gap_mm = 3.0;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<StereoOptions>& Describe();
};

// A depth and normal map in a camera's undistorted pinhole grid.
struct CameraDepth {
  // The grid's camera: UndistortedCamera of the rig camera.
  Camera camera;
  // camera.height x camera.width, camera-frame z in mm, NaN where invalid.
  DepthImage depth_mm;
  // camera.width * camera.height rows, unit camera-frame normals towards the camera, NaN rows
  // where invalid (wherever depth is NaN, and where too few neighbours support a plane).
  NormalImage normals;
  // The number of stereo pairs the camera took part in (0, 1 or 2 for neighbour pairs).
  int pair_count = 0;

  float Depth(int x, int y) const { return depth_mm(y, x); }
  // Number of pixels with a finite depth.
  int ValidCount() const;
};

// What matching one pair did, for logs and reports.
struct StereoPairReport {
  // Rig indices of the pair's cameras (for MatchStereoPair: 0 = `first`, 1 = `second`), `left`
  // being the one whose rectified view is on the left (the other camera's centre lies towards
  // its image's +x).
  int left = -1;
  int right = -1;
  double baseline_mm = 0.0;
  // The rectified views: focal length and size in pixels.
  double rectified_focal_px = 0.0;
  int rectified_width = 0;
  int rectified_height = 0;
  // The disparity search, pixels: [min_disparity, min_disparity + disparity_count).
  int min_disparity = 0;
  int disparity_count = 0;
  // Rectified pixels with a disparity before and after the left-right check, per view.
  int matched_left = 0;
  int matched_right = 0;
  int consistent_left = 0;
  int consistent_right = 0;
  // Wall time in seconds: rectifying both images, the two matchings, the sub-pixel refinement of
  // both views, the checks and the conversion to depth in both cameras (normals not included),
  // and all of it.
  double rectify_seconds = 0.0;
  double match_seconds = 0.0;
  double refine_seconds = 0.0;
  double convert_seconds = 0.0;
  double total_seconds = 0.0;
};

// The two maps of one pair.
struct StereoPairDepth {
  // [0] for the pair's first camera as given, [1] for the second.
  std::array<CameraDepth, 2> views;
  StereoPairReport report;
};

struct StereoDepth {
  // One per rig camera, in rig order; a camera in no pair has all-NaN maps and pair_count 0.
  std::vector<CameraDepth> cameras;
  // One per matched pair, in the order of StereoOptions::pairs (or 0-1, 1-2, ...).
  std::vector<StereoPairReport> pairs;
};

// The pairs to match when none are given: each camera with its nearest neighbour on either side
// among the cameras whose centre lies along its image rows (|x| > 2 |y| in its frame) and whose
// optical axis is within 60 degrees of its own; each pair once, sorted.
std::vector<std::array<int, 2>> SideBySidePairs(const CameraRig& rig);

// The camera whose pixels the depth maps use: `camera` with its distortion set to zero (same
// name, size, K, R, t).
Camera UndistortedCamera(const Camera& camera);

// Matches one pair: `image_first` was recorded by `first`, `image_second` by `second` (8-bit
// sRGB, the cameras' sizes). The order does not matter; the report says which one is the left
// view. Throws InvalidInput for invalid options or cameras, an image whose size is not its
// camera's, two cameras at the same place, cameras stacked vertically rather than side by side,
// or a depth range whose disparities do not fit the rectified image.
StereoPairDepth MatchStereoPair(const Camera& first, const Camera& second, const Image& image_first,
                                const Image& image_second, const StereoOptions& options = {});

// Dense depth for every camera of `rig` from `images` (one per camera, the same instant, rig
// order): every pair matched, each camera's maps from its pairs combined (StereoOptions), normals
// estimated from the combined depth. Throws InvalidInput for an invalid rig or options, a wrong
// number of images, a pair index out of range or repeated, and everything MatchStereoPair throws.
StereoDepth ComputeStereoDepth(const CameraRig& rig, const std::vector<Image>& images,
                               const StereoOptions& options = {});

// Normals of a depth map in the undistorted grid of `pinhole` (whose distortion is ignored), by
// the plane fit described in StereoOptions (radius, depth gap). Throws InvalidInput when the
// map's size is not the camera's or radius_px is outside [1, 10].
NormalImage EstimateDepthNormals(const Camera& pinhole, const DepthImage& depth_mm, int radius_px,
                                 double depth_gap_mm);

}  // namespace facecap
