// The COLMAP driver (COLMAP 3.8, command line only): running `colmap` as a child process,
// COLMAP's text model (cameras.txt, images.txt, points3D.txt) and a workspace written from a
// calibrated rig, checking the rig against its footage (SIFT features, matching, triangulation
// with the rig's poses, bundle adjustment with the intrinsics fixed), and the dense helpers:
// COLMAP's depth and normal map files, the dense workspace, stereo_fusion and poisson_mesher.
//
// Conventions. Lengths are millimetres throughout (COLMAP itself has no unit; it gets ours).
// Poses are cam_from_world as in capture/camera_rig.h: x_cam = R x_world + t; COLMAP's qvec
// (qw qx qy qz) is the quaternion of that R and its tvec that t.
// Pixel coordinates differ between COLMAP's sparse models and OpenCV: COLMAP puts the centre of
// pixel (i, j) at (i + 0.5, j + 0.5), OpenCV (and facecap's Camera) at (i, j). So a sparse
// model's principal point is OpenCV's plus 0.5 and its 2D points are OpenCV's plus 0.5; the
// conversions below do this. COLMAP's dense stereo (patch_match_stereo, stereo_fusion) instead
// maps pixel (col, row) of a depth map through K^-1 (col, row, 1), i.e. with OpenCV's convention:
// the dense workspace written here therefore carries OpenCV's K unchanged, and a depth-map pixel
// (x, y) lies on the ray K^-1 (x, y, 1) exactly as in reconstruct/stereo.h. (Measured: exact
// rendered depth maps fuse to within 0.007 mm of the face this way, 0.11 mm with K + 0.5.)
//
// Facts about COLMAP 3.8 without CUDA that this code relies on (DESIGN.md, "Facts measured on
// this kind of machine", and checked by tests/reconstruct/colmap_test.cc): SIFT needs use_gpu 0;
// point_triangulator needs image ids that follow the database's and an empty second line per
// image in images.txt, and its bundle adjustment moves only the points; bundle_adjuster fixes the
// first image's pose; patch_match_stereo is missing, so depth maps come from facecap
// (reconstruct/stereo.h, or a renderer) and go through stereo_fusion; poisson_mesher needs depth
// 9 (its default 13 gives no faces on a face-sized point cloud).
//
// No OpenCV: undistortion uses Camera's own lens model (capture/camera_rig.h).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "capture/camera_rig.h"
#include "core/image.h"
#include "core/mesh.h"

namespace facecap {

// ---------------------------------------------------------------------------------------------
// Running COLMAP

struct ColmapRunOptions {
  // The COLMAP program: a name looked up in PATH, or a path.
  std::string executable = "colmap";
  // How many lines of COLMAP's output an error message quotes (0 to 100).
  int error_log_lines = 6;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// Options of one COLMAP command, each passed as `--name value`, in order.
using ColmapArguments = std::vector<std::pair<std::string, std::string>>;

// Runs `colmap <command> --name value ...` as a child process (posix_spawn, no shell) with the
// environment of this process plus QT_QPA_PLATFORM=offscreen and OMP_WAIT_POLICY=PASSIVE (unless
// already set: spinning OpenMP threads made poisson_mesher 20x slower on two busy cores), and
// stdin from /dev/null. Logs the full command line (LogInfo) and its duration (LogVerbose), and
// writes the command line as the first line of `log_path`, followed by everything COLMAP prints
// (stdout and stderr). Throws ExternalToolError when the program is not
// found (naming scripts/setup.sh, which installs it), cannot be started, exits with a non-zero
// status or is killed by a signal (COLMAP's glog checks abort: exit 134); the message carries the
// command line, the exit status, the log's path and its last lines. Throws IoError when the log
// cannot be created (e.g. its folder is missing), InvalidInput for an empty command.
void RunColmap(const std::string& command, const ColmapArguments& arguments,
               const std::string& log_path, const ColmapRunOptions& options = {});

// The command line RunColmap runs, for messages: `colmap command --name value ...`, with
// arguments containing spaces or quotes single-quoted.
std::string ColmapCommandLine(const std::string& executable, const std::string& command,
                              const ColmapArguments& arguments);

// ---------------------------------------------------------------------------------------------
// COLMAP's text model

// One line of cameras.txt. Models and their params (COLMAP's order and pixel convention):
//   SIMPLE_PINHOLE f cx cy          PINHOLE fx fy cx cy
//   SIMPLE_RADIAL  f cx cy k        RADIAL  f cx cy k1 k2
//   OPENCV         fx fy cx cy k1 k2 p1 p2
//   FULL_OPENCV    fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6
// Other models are read and written as they are but cannot be converted to a Camera.
struct ColmapCamera {
  int camera_id = 0;
  std::string model;
  int width = 0;
  int height = 0;
  std::vector<double> params;
};

// One observation of an image (the second line of an image in images.txt), COLMAP's pixel
// convention; point3d_id -1 when it belongs to no 3D point.
struct ColmapPoint2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  int64_t point3d_id = -1;
};

struct ColmapImage {
  int image_id = 0;
  // cam_from_world rotation as a unit quaternion (qw, qx, qy, qz) and translation (mm).
  Eigen::Vector4d qvec = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);
  Eigen::Vector3d tvec = Eigen::Vector3d::Zero();
  int camera_id = 0;
  // File name relative to the images folder.
  std::string name;
  std::vector<ColmapPoint2D> points2d;

  // The rotation matrix of qvec (normalised first).
  Eigen::Matrix3d Rotation() const;
  // The camera centre in the world, -R^T t.
  Eigen::Vector3d Center() const { return -Rotation().transpose() * tvec; }
};

// One observation of a 3D point: image id and index into that image's points2d.
struct ColmapTrackElement {
  int image_id = 0;
  int point2d_index = 0;
};

struct ColmapPoint3D {
  int64_t point3d_id = 0;
  // World frame, mm.
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Rgb rgb = {0, 0, 0};
  // COLMAP's mean reprojection error of the track, pixels, as it wrote it (-1 if unknown).
  double error = -1.0;
  std::vector<ColmapTrackElement> track;
};

struct ColmapModel {
  std::vector<ColmapCamera> cameras;  // in file order
  std::vector<ColmapImage> images;    // in file order
  std::vector<ColmapPoint3D> points3d;

  // nullptr when absent.
  const ColmapCamera* FindCamera(int camera_id) const;
  const ColmapImage* FindImage(int image_id) const;
  const ColmapImage* FindImageByName(const std::string& name) const;
};

// Writes cameras.txt, images.txt (every image's line followed by its 2D points line, empty when
// it has none) and points3D.txt into `folder` (which must exist), each atomically, numbers with
// 17 significant digits so that reading gives the identical values. Throws IoError when a file
// cannot be written, InvalidInput for a name with whitespace, an image whose camera is missing or
// a track element naming a missing image or 2D point.
void WriteColmapTextModel(const std::string& folder, const ColmapModel& model);
// Reads the three files of a text model. Throws IoError when a file is missing or unreadable and
// InvalidInput naming the file and line when a line cannot be parsed, ids repeat, or an image
// names a missing camera.
ColmapModel ReadColmapTextModel(const std::string& folder);

// The COLMAP camera of a facecap Camera: OPENCV when k3 is 0, else FULL_OPENCV (k4 = k5 = k6 = 0),
// principal point moved by +0.5 to COLMAP's pixel convention. Throws InvalidInput for an invalid
// camera.
ColmapCamera ToColmapCamera(const Camera& camera, int camera_id);
// The inverse for the models listed at ColmapCamera (FULL_OPENCV only with k4 = k5 = k6 = 0);
// `name` becomes the camera's name, the pose is left at the identity. Throws InvalidInput naming
// the camera for any other model, a wrong number of params or invalid intrinsics.
Camera FromColmapCamera(const ColmapCamera& colmap_camera, const std::string& name);

// The model of a rig with one image per camera, no 3D points: image file names are the camera
// names plus `extension` (".png"), image ids 1..N follow the sorted file names (as COLMAP's
// database assigns them when images are added in that order), camera ids equal image ids.
// Throws InvalidInput for an invalid rig.
ColmapModel ColmapModelFromRig(const CameraRig& rig, const std::string& extension = ".png");
// The rig of a model: one camera per image, in image id order, named after the image file name
// without its extension, with the image's pose. Throws InvalidInput when an image's camera cannot
// be converted (FromColmapCamera).
CameraRig RigFromColmapModel(const ColmapModel& model);

// The pixel (COLMAP's convention) where `camera` (a model of ColmapCamera) sees the camera-frame
// point `point_in_camera`; NaN when the point is not in front of the camera. Throws InvalidInput
// for a model FromColmapCamera does not convert.
Eigen::Vector2d ProjectColmap(const ColmapCamera& camera, const Eigen::Vector3d& point_in_camera);

// Reprojection errors of a model, pixels: every observation of every 3D point, the point
// projected with its image's pose and camera (COLMAP's ERROR column recomputed).
struct ReprojectionErrors {
  // Per image, in model order: the image id and the errors of its observations.
  std::vector<std::pair<int, std::vector<double>>> per_image;
  double mean_px = 0.0;
  double median_px = 0.0;
  int64_t observations = 0;
};
// Throws InvalidInput when a track names a missing image, 2D point or camera.
ReprojectionErrors ComputeReprojectionErrors(const ColmapModel& model);

// ---------------------------------------------------------------------------------------------
// A workspace from a calibrated rig

// The folders and files of a COLMAP workspace (all under `root`):
//   images/NAME.png          the footage, one image per camera (NAME = camera name)
//   sparse/rig/              the rig as a text model (known poses and intrinsics, no points)
//   database.db              COLMAP's database (features, matches)
//   sparse/check/            triangulation with the rig's poses and lenient thresholds (the check)
//   sparse/triangulated/     triangulation with the rig's poses, COLMAP's usual filters
//   sparse/adjusted/         after bundle adjustment (intrinsics fixed)
//   logs/NN-command.log      COLMAP's output of every command run here
//   dense/                   the dense workspace (WriteDenseWorkspace)
struct ColmapWorkspace {
  std::string root;

  std::string ImagesDir() const { return root + "/images"; }
  std::string RigModelDir() const { return root + "/sparse/rig"; }
  std::string DatabasePath() const { return root + "/database.db"; }
  std::string CheckModelDir() const { return root + "/sparse/check"; }
  std::string TriangulatedModelDir() const { return root + "/sparse/triangulated"; }
  std::string AdjustedModelDir() const { return root + "/sparse/adjusted"; }
  std::string LogsDir() const { return root + "/logs"; }
  std::string DenseDir() const { return root + "/dense"; }
};

// Writes images/NAME.png (images[i] recorded by rig.cameras[i], 8-bit sRGB) and sparse/rig/
// (ColmapModelFromRig) under `root`, creating the folders. An existing workspace there is
// replaced: its images, models, database and logs are removed first. Throws InvalidInput for an
// invalid rig, a wrong number of images or an image whose size is not its camera's, IoError when
// a folder or file cannot be written.
ColmapWorkspace WriteColmapWorkspace(const std::string& root, const CameraRig& rig,
                                     const std::vector<Image>& images);

// ---------------------------------------------------------------------------------------------
// Checking a rig against its footage

struct RigCheckOptions {
  // Threads for SIFT extraction, matching and triangulation (-1 = all cores).
  int num_threads = -1;
  // SIFT features per image at most (COLMAP's default 8192).
  int max_features = 8192;
  // A camera whose image gives SIFT fewer features than this is refused before matching, as
  // footage without a face in view (the synthetic face at 640x480 gives 1,100-1,600; a dark,
  // empty scene next to none).
  int min_features = 50;
  // The check: every camera's median reprojection error, with the rig's poses and intrinsics
  // held fixed and the points triangulated with lenient thresholds (so that a wrong pose shows
  // as large errors rather than as observations silently dropped), must stay below this. The
  // true synthetic rig (640x480) gives 0.08 px; with one camera panned by 10 degrees, that camera
  // and its neighbours give 2.5 to 8 px.
  double max_median_error_px = 1.0;
  // The lenient thresholds of the check's triangulation: reprojection error (merge, complete,
  // filter) and angular error of creating and continuing a track.
  double check_max_error_px = 200.0;
  double check_max_angle_error_deg = 20.0;
  // The final triangulation keeps observations within this reprojection error (COLMAP's
  // Mapper.filter_max_reproj_error, default 4).
  double max_reprojection_error_px = 4.0;
  // Minimum triangulation angle of a point, degrees (COLMAP's default 1.5).
  double min_triangulation_angle_deg = 1.5;
  // Fewer 3D points than this in the final triangulation is an error (too little texture, or
  // the footage does not show what the rig claims).
  int min_points = 50;
  // Throw when a camera fails the check (InvalidInput, with the figures); when false, the report
  // carries the figures and `fits`.
  bool throw_on_misfit = true;
  // Bundle-adjust the final triangulation (poses and points; intrinsics fixed) and report how
  // far the cameras moved; when the check fails, this is also what names the wrong camera.
  bool bundle_adjust = true;
  ColmapRunOptions run;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

struct CameraCheck {
  std::string name;
  // The check (rig poses, lenient triangulation): observations of this camera and their
  // median / mean reprojection error, pixels.
  int check_observations = 0;
  double check_median_error_px = 0.0;
  double check_mean_error_px = 0.0;
  // The final triangulation: observations and mean reprojection error.
  int observations = 0;
  double mean_error_px = 0.0;
  // After bundle adjustment, brought back into the rig's frame by the similarity that best maps
  // the adjusted 3D points onto the triangulated ones (so measured against the face the cameras
  // look at): how far the camera centre moved (mm) and by how much the camera turned (degrees).
  // Zero without bundle adjustment. Four cameras on an arc over a face leave bundle adjustment
  // a weakly held direction: on the true synthetic rig it moves them by 1-2 mm and 0.1-0.3
  // degrees for a 1 % lower cost; a camera panned by 10 degrees it turns back by about 9.
  double center_shift_mm = 0.0;
  double rotation_change_deg = 0.0;
};

struct RigCheckReport {
  // True when every camera passed the check.
  bool fits = false;
  // When the rig does not fit: the camera to blame, an index into `cameras` (-1 when it fits).
  // A least-squares triangulation spreads one wrong camera's error over its neighbours, so the
  // check's errors do not tell which camera is wrong; bundle adjustment does, by moving that
  // camera back: the worst camera is one without observations, else the one bundle adjustment
  // moves most (its turn plus the angle its shift subtends at the face), else (no bundle
  // adjustment) the one with the largest check error.
  int worst_camera = -1;
  // One per rig camera, in image id order (sorted names).
  std::vector<CameraCheck> cameras;
  // The final triangulation with the rig's poses: number of 3D points and the mean / median
  // reprojection error over all observations (recomputed, pixels), and COLMAP's own figure (the
  // mean of its ERROR column).
  int points3d = 0;
  double mean_reprojection_error_px = 0.0;
  double median_reprojection_error_px = 0.0;
  double colmap_mean_error_px = 0.0;
  // After bundle adjustment: the mean reprojection error and the scale of the alignment
  // (adjusted to rig frame; 1 when the adjustment kept the scale).
  double adjusted_mean_error_px = 0.0;
  double adjusted_scale = 1.0;
  // The models (world frame of the rig, mm; the adjusted one aligned to it as described above).
  ColmapModel triangulated;
  ColmapModel adjusted;
};

// The first half of the check: SIFT features and exhaustive matching into a fresh database.db
// (feature_extractor once per image with that camera's intrinsics, so that the database holds
// the rig's cameras and image ids in sorted name order; exhaustive_matcher). Features and matches
// do not depend on the rig's poses: a rig recalibrated later can be checked again with
// CheckRigPoses alone. Throws ExternalToolError when COLMAP fails, InvalidInput for invalid
// options or a workspace without a rig model or its images.
void ExtractAndMatchFeatures(const ColmapWorkspace& workspace, const RigCheckOptions& options = {});

// The second half: point_triangulator with the poses and intrinsics of sparse/rig (whose image
// ids and names must be the database's) twice, the lenient check into sparse/check and COLMAP's
// usual filters into sparse/triangulated, then bundle_adjuster with the intrinsics fixed into
// sparse/adjusted, each model also converted to text. All steps run before a misfit is reported,
// so that the workspace holds every model for inspection. Throws ExternalToolError when COLMAP
// fails, InvalidInput for invalid options, a workspace without a database, a camera that does not
// fit the footage (when throw_on_misfit: naming the worst camera, its error, how far bundle
// adjustment moves it and every camera's figure) and too few 3D points.
RigCheckReport CheckRigPoses(const ColmapWorkspace& workspace, const RigCheckOptions& options = {});

// Both halves: checks `workspace` (WriteColmapWorkspace) against its footage.
RigCheckReport CheckRigAgainstFootage(const ColmapWorkspace& workspace,
                                      const RigCheckOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Dense helpers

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
};

// Runs `colmap stereo_fusion` (input_type geometric) on `dense_dir` and writes dense_dir/fused.ply;
// the log goes to dense_dir/logs/. Returns the PLY's path. Throws ExternalToolError when COLMAP
// fails or fuses no point, InvalidInput for invalid options or a folder without fusion.cfg.
std::string RunStereoFusion(const std::string& dense_dir, const FusionOptions& options = {});

struct PoissonOptions {
  // Octree depth (DESIGN.md: 9 gives a good face mesh in seconds; COLMAP's default 13 gave no
  // faces), 1 to 16.
  int depth = 9;
  // Trimming of low-density (unsupported) surface, COLMAP's PoissonMeshing.trim; 0 = none.
  double trim = 4.0;
  // Threads (-1 = all cores). One by default: on two busy cores two threads took 5-14 s
  // against one thread's 4 s for the same 26 000 points.
  int num_threads = 1;
  ColmapRunOptions run;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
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
