// Checking a calibrated rig against its footage with COLMAP: the workspace written from the rig
// (one image per camera, the rig's poses and intrinsics as a text model), SIFT features and
// matching, triangulation with the rig's poses, bundle adjustment with the intrinsics fixed, and
// a report per camera that names the camera that does not fit. Units and poses as in
// reconstruct/colmap_model.h (millimetres, cam_from_world).
//
// Facts about COLMAP 3.8 without CUDA that the check relies on (measured with Debian's COLMAP on
// 2 cores without a GPU, and checked by tests/reconstruct/colmap_test.cc): SIFT needs use_gpu 0;
// point_triangulator needs image ids that follow the database's and an empty second line per
// image in images.txt, and its bundle adjustment moves only the points; bundle_adjuster fixes the
// first image's pose.
#pragma once

#include <string>
#include <vector>

#include "capture/camera_rig.h"
#include "core/image.h"
#include "core/option_table.h"
#include "reconstruct/colmap_model.h"
#include "reconstruct/colmap_runner.h"

namespace facecap {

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
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<RigCheckOptions>& Describe();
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

}  // namespace facecap
