// The camera model of facecap (OpenCV's pinhole camera with k1 k2 p1 p2 k3 lens distortion), a
// rig of such cameras, its file format (rig.yaml, OpenCV FileStorage YAML) and the synthetic
// capture rig's arc of cameras in front of the face.
//
// Frames and units: the world frame is the face frame of synth/canonical_face.h (millimetres,
// +x the face's left, +y up, +z out of the face towards the cameras). A camera's frame follows
// OpenCV: x to the image's right, y down, z forward along the optical axis, millimetres.
// Pixel coordinates follow OpenCV too: x right, y down, the centre of pixel (i, j) at (i, j), so
// the image covers [-0.5, width - 0.5] x [-0.5, height - 0.5]. (core/image.h puts the centre of
// pixel (i, j) at (i + 0.5, j + 0.5): add 0.5 to a projection before drawing it there.)
//
// rig.yaml (written with cv::FileStorage, so OpenCV-based tools read it directly; read with
// yaml-cpp, strictly: every key, type and shape checked before a value is used):
//
//   %YAML:1.0
//   ---
//   length_unit: mm              lengths (t) are millimetres; the only accepted value
//   camera_count: 4              the number of entries of `cameras`
//   cameras:                     a sequence of maps, one per camera, in rig order
//     - name: cam00              unique, non-empty
//       image_width: 640         pixels
//       image_height: 480
//       K: !!opencv-matrix       3 x 3 doubles, [fx 0 cx; 0 fy cy; 0 0 1], pixels
//       distortion: !!opencv-matrix   1 x 5 doubles (5 x 1 accepted), k1 k2 p1 p2 k3
//       R: !!opencv-matrix       3 x 3 doubles, rotation of cam_from_world
//       t: !!opencv-matrix       3 x 1 doubles (1 x 3 accepted), translation of cam_from_world, mm
//       reprojection_rms_px: 0.1 optional: the calibration's reprojection RMS of this camera
//
// x_cam = R x_world + t; the camera centre in the world is -R^T t.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace facecap {

struct Camera {
  std::string name;
  // Image size in pixels.
  int width = 640;
  int height = 480;
  // Intrinsics [fx 0 cx; 0 fy cy; 0 0 1] in pixels (no skew, as in OpenCV's model).
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  // Lens distortion k1 k2 p1 p2 k3, OpenCV's order and model: for normalised pinhole coordinates
  // (x, y) = (X / Z, Y / Z) and r^2 = x^2 + y^2,
  //   x' = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
  //   y' = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
  // and the pixel is (fx x' + cx, fy y' + cy).
  Eigen::Matrix<double, 5, 1> distortion = Eigen::Matrix<double, 5, 1>::Zero();
  // cam_from_world: x_cam = R x_world + t (R a rotation, t in millimetres).
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  // The reprojection RMS of the calibration that produced the camera, px (rig.yaml's optional
  // reprojection_rms_px; negative = not calibrated here, e.g. the synthetic truth).
  double reprojection_rms_px = -1.0;

  // A world point in the camera frame (millimetres).
  Eigen::Vector3d PointInCamera(const Eigen::Vector3d& point_in_world) const {
    return R * point_in_world + t;
  }
  // The camera centre in the world frame, -R^T t.
  Eigen::Vector3d Center() const { return -R.transpose() * t; }
  // The optical axis (the camera's +z) in the world frame, unit length.
  Eigen::Vector3d ViewDirection() const { return R.row(2).transpose(); }

  // The distorted pixel of a world point, as cv::projectPoints computes it. A point at or behind
  // the camera's centre plane (z <= 0 in the camera frame) gives NaN.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_world) const;
  // The distorted pixel of normalised pinhole coordinates (X / Z, Y / Z).
  Eigen::Vector2d NormalizedToPixel(const Eigen::Vector2d& normalized) const;
  // The inverse of NormalizedToPixel: the normalised pinhole coordinates whose distorted pixel is
  // `pixel` (Newton's method, converged to 1e-12; like cv::undistortPoints, but exact). Gives NaN
  // where the distortion cannot be inverted (far outside the image, where the polynomial folds).
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& pixel) const;
  // The same, starting Newton's method from `initial_guess` (normalised coordinates), e.g. the
  // solution at a neighbouring pixel: fewer iterations, the same result.
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& pixel,
                                    const Eigen::Vector2d& initial_guess) const;

  // Throws InvalidInput naming the camera and the field: an empty name, a size outside
  // [1, 16384], K not of the form above (fx, fy > 0, finite), non-finite distortion or t, R not a
  // rotation (orthonormal within 1e-6, determinant +1).
  void Check() const;
};

struct CameraRig {
  std::vector<Camera> cameras;

  // Checks every camera and that names are unique; throws InvalidInput.
  void Check() const;
};

// Writes rig.yaml (the format above) atomically. Throws InvalidInput for an invalid rig (see
// CameraRig::Check) and IoError when the file cannot be written (e.g. the folder is missing).
void WriteRigYaml(const std::string& path, const CameraRig& rig);
// Reads rig.yaml. Throws IoError when the file cannot be opened, InvalidInput (naming the file,
// the camera and the key) when it is not such YAML, a key is missing or has the wrong type
// or shape, camera_count disagrees with the cameras listed, or a camera is invalid.
CameraRig ReadRigYaml(const std::string& path);

// The synthetic capture rig: cameras on an arc in front of the face, all aimed at the face.
struct ArcRigOptions {
  // Number of cameras, 1 to 16.
  int camera_count = 4;
  // Image size in pixels (each 32 to 4096; the project's range is 640x480 to 2048x1536).
  int width = 640;
  int height = 480;
  // The point every camera aims at (world frame, mm): the middle of the canonical face, whose
  // vertices span y from -120 (chin) to +57 (forehead) and whose eye corners lie at y = 0.
  Eigen::Vector3d target_in_world = Eigen::Vector3d(0.0, -30.0, 0.0);
  // Distance of every camera centre from the target, mm.
  double distance_mm = 500.0;
  // Azimuths (about the world's y axis, 0 = straight in front of the face on +z) are spread
  // evenly over [-arc_degrees / 2, +arc_degrees / 2]; camera 0 is on the face's right (-x).
  double arc_degrees = 70.0;
  // With more than 4 cameras, cameras alternate between +elevation_degrees and
  // -elevation_degrees above and below the horizontal plane through the target (two rows, as
  // in studio rigs); with 4 or fewer all sit on the horizontal arc.
  double elevation_degrees = 8.0;
  // The focal length makes a face of face_height_mm at distance_mm span face_fill of the image
  // height: f = face_fill * height * distance_mm / face_height_mm (the default gives f = 840 px
  // at 640x480, a 42 degree horizontal field of view, in which the canonical face, 177 mm tall,
  // spans about 63 % of the image height).
  double face_height_mm = 200.0;
  double face_fill = 0.7;
  // Per-camera deterministic variation, uniform in +-the value:
  double focal_jitter = 0.01;            // relative change of fx; fy = fx * (1 +- 0.002)
  double principal_point_jitter = 0.01;  // offset of (cx, cy) from the centre, fraction of size
  double k1_max = 0.05;                  // radial k1 in [-k1_max, k1_max]
  double k2_max = 0.01;                  // radial k2
  double tangential_max = 0.0005;        // p1, p2 (k3 is 0)
  double aim_jitter_degrees = 0.5;       // the optical axis misses the target by up to this
  double roll_jitter_degrees = 1.0;      // rotation about the optical axis
  // Seed of the variation: the same options give the identical rig.
  uint32_t seed = 1;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// Cameras named cam00, cam01, ... on the arc described above, each with its own intrinsics.
// Throws InvalidInput for invalid options.
CameraRig MakeArcRig(const ArcRigOptions& options = {});

}  // namespace facecap
