// COLMAP's dense steps fed with depth maps that facecap makes: COLMAP's depth and normal map
// files, footage and depth resampled into the undistorted pinhole grid, the dense workspace,
// `colmap stereo_fusion` and `colmap poisson_mesher`, and the fused point cloud read back.
// Lengths in millimetres, poses cam_from_world (reconstruct/colmap_model.h).
//
// Pixel coordinates: unlike its sparse models (reconstruct/colmap_model.h), COLMAP's dense stereo
// (patch_match_stereo, stereo_fusion) maps pixel (col, row) of a depth map through
// K^-1 (col, row, 1), i.e. with OpenCV's convention: the dense workspace written here therefore
// carries OpenCV's K unchanged, and a depth-map pixel (x, y) lies on the ray K^-1 (x, y, 1)
// exactly as in reconstruct/stereo.h. (Measured: exact rendered depth maps fuse to within
// 0.007 mm of the face this way, 0.11 mm with K + 0.5.)
//
// Facts about COLMAP 3.8 without CUDA that this relies on (measured with Debian's COLMAP on 2
// cores without a GPU, and checked by tests/reconstruct/colmap_test.cc): patch_match_stereo is
// missing, so depth maps come from facecap (reconstruct/stereo.h, or a renderer) and go through
// stereo_fusion; poisson_mesher needs depth 9 (its default 13 gives no faces on a face-sized
// point cloud).
//
// No OpenCV: undistortion uses Camera's own lens model (capture/camera_rig.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "reconstruct/colmap_runner.h"

namespace facecap {

// ---------------------------------------------------------------------------------------------
// Depth and normal maps

// COLMAP's depth and normal map files (mvs::Mat<float>): the ASCII header "W&H&C&" then
// W * H * C little-endian float32, channel-major (all of channel 0 row by row, then channel 1,
// ...). COLMAP marks missing depth with 0 and missing normals with (0, 0, 0); facecap with NaN.

// height x width, row-major: element (y, x) is pixel (x, y) (the type of DepthImage in
// reconstruct/stereo.h).
using ColmapDepthImage = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// (width * height) x 3, row y * width + x (the type of NormalImage in reconstruct/stereo.h).
using ColmapNormalImage = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Writes a depth map (camera-frame z, mm; NaN or <= 0 written as 0), atomically. Throws IoError
// when the file cannot be written, InvalidInput for an empty map.
void WriteColmapDepthMap(const std::string& path, const ColmapDepthImage& depth_mm);
// Reads a one-channel map; values <= 0 become NaN. Throws IoError when the file is missing,
// InvalidInput when the header is malformed, has more than one channel or the size disagrees with
// the file's length.
ColmapDepthImage ReadColmapDepthMap(const std::string& path);
// Writes a normal map of width x height pixels (rows of NaN written as 0 0 0). Throws InvalidInput
// when normals has not width * height rows.
void WriteColmapNormalMap(const std::string& path, const ColmapNormalImage& normals, int width,
                          int height);
// Reads a three-channel map; (0, 0, 0) rows become NaN. width and height receive the size.
ColmapNormalImage ReadColmapNormalMap(const std::string& path, int* width, int* height);

// ---------------------------------------------------------------------------------------------
// Undistortion

// The footage of `camera` resampled into its undistorted pinhole grid (the same K and size, no
// distortion: pixel (x, y) looks along K^-1 (x, y, 1)), bilinearly; pixels the lens did not see
// are black. Throws InvalidInput when the image's size is not the camera's.
Image UndistortFootage(const Camera& camera, const Image& image);
// A depth map of the footage's (distorted) grid (width * height row-major camera-frame z in mm,
// NaN = none, as RenderedFrame::depth_mm) resampled into the undistorted grid: bilinear where the
// four pixels around the sample lie on one surface (within max_step_mm of each other), else NaN.
// Throws InvalidInput for a size mismatch or a non-positive max_step_mm.
ColmapDepthImage UndistortFootageDepth(const Camera& camera, const std::vector<float>& depth_mm,
                                       double max_step_mm = 5.0);

// ---------------------------------------------------------------------------------------------
// Dense workspace

// One view of the dense workspace.
struct DenseView {
  // The view's pinhole camera (its distortion must be zero: the grid of the maps), name, pose.
  Camera camera;
  // camera.width x camera.height, 8-bit sRGB, in that grid (colours of the fused points).
  Image image;
  // camera.height x camera.width camera-frame z in mm, NaN where unknown.
  ColmapDepthImage depth_mm;
  // camera.width * camera.height unit camera-frame normals facing the camera, NaN rows where
  // unknown.
  ColmapNormalImage normals;
};

struct DenseWorkspaceOptions {
  // stereo_fusion fuses pixels of the images that share the most 3D points of dense/sparse. The
  // points written there come from the depth maps: every `overlap_step_px`-th pixel of each view,
  // seen by another view where that view's depth agrees within overlap_depth_tolerance (relative).
  int overlap_step_px = 8;
  double overlap_depth_tolerance = 0.01;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<DenseWorkspaceOptions>& Describe();
};

// Lays out COLMAP's dense workspace in `dense_dir` (created; replaced if present):
//   images/NAME.png, sparse/{cameras,images,points3D}.txt (PINHOLE, OpenCV's K: see the top of
//   this file), stereo/depth_maps/NAME.png.geometric.bin,
//   stereo/normal_maps/NAME.png.geometric.bin, stereo/patch-match.cfg (each image with its
//   overlapping images) and stereo/fusion.cfg.
// NAME is the camera name. Throws InvalidInput for fewer than two views, a camera with
// distortion, repeated names, sizes that disagree, no overlap between any two views; IoError when
// a file cannot be written.
void WriteDenseWorkspace(const std::string& dense_dir, const std::vector<DenseView>& views,
                         const DenseWorkspaceOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Fusion and meshing

struct FusionOptions {
  // A fused point needs at least this many consistent pixels (COLMAP's default 5; with four
  // cameras on an arc most of the face is seen by two or three).
  int min_num_pixels = 3;
  // Consistency of a pixel with the point being fused: reprojection error (pixels), relative
  // depth error and normal angle (degrees), COLMAP's defaults.
  double max_reproj_error_px = 2.0;
  double max_depth_error = 0.01;
  double max_normal_error_deg = 10.0;
  // Threads (-1 = all cores). One by default: with more, COLMAP 3.8 fuses the pixels in an order
  // that depends on thread timing, so fused.ply (its point count too) and everything after it
  // changed from run to run; one thread was as fast here (0.4-0.5 s for 4 x 640x480, 3.5-4.3 s
  // for 8 x 1280x1024, either way).
  int num_threads = 1;
  ColmapRunOptions run;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<FusionOptions>& Describe();
};

// Runs `colmap stereo_fusion` (input_type geometric) on `dense_dir` and writes dense_dir/fused.ply;
// the log goes to dense_dir/logs/. Returns the PLY's path. Throws ExternalToolError when COLMAP
// fails or fuses no point, InvalidInput for invalid options or a folder without fusion.cfg.
std::string RunStereoFusion(const std::string& dense_dir, const FusionOptions& options = {});

struct PoissonOptions {
  // Octree depth (measured: 9 with trim 4 gives a good face mesh in 4 s; COLMAP's default 13 ran
  // 51 s and gave no faces), 1 to 16.
  int depth = 9;
  // Trimming of low-density (unsupported) surface, COLMAP's PoissonMeshing.trim; 0 = none.
  double trim = 4.0;
  // Threads (-1 = all cores). One by default: on two busy cores two threads took 5-14 s
  // against one thread's 4 s for the same 26 000 points.
  int num_threads = 1;
  ColmapRunOptions run;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<PoissonOptions>& Describe();
};

// Runs `colmap poisson_mesher` on a fused point cloud (a PLY with normals), writing `mesh_ply`;
// the log goes beside the input in logs/. Throws ExternalToolError when COLMAP fails or writes a
// mesh without faces, IoError when the input is missing.
void RunPoissonMesher(const std::string& fused_ply, const std::string& mesh_ply,
                      const PoissonOptions& options = {});

// A point cloud as stereo_fusion writes it.
struct FusedPoints {
  PositionsD positions_mm;  // #P by 3, world frame
  PositionsD normals;       // #P by 3 (zero rows if the file has none)
  std::vector<Rgb> colors;  // #P (black if the file has none)
};
// Reads the vertices of a PLY (binary little-endian or ASCII; float or double x y z, optional
// nx ny nz and red green blue). Throws IoError when the file is missing or truncated,
// InvalidInput for another format.
FusedPoints ReadFusedPly(const std::string& path);

}  // namespace facecap
