// COLMAP's sparse model in its text form (cameras.txt, images.txt, points3D.txt): the model in
// memory, reading and writing its files, converting its cameras and images to and from a
// calibrated rig (capture/camera_rig.h), and its reprojection errors recomputed. Only files and
// arithmetic: nothing here runs COLMAP.
//
// Conventions. Lengths are millimetres throughout (COLMAP itself has no unit; it gets ours).
// Poses are cam_from_world as in capture/camera_rig.h: x_cam = R x_world + t; COLMAP's qvec
// (qw qx qy qz) is the quaternion of that R and its tvec that t.
// Pixel coordinates differ between COLMAP's sparse models and OpenCV: COLMAP puts the centre of
// pixel (i, j) at (i + 0.5, j + 0.5), OpenCV (and facecap's Camera) at (i, j). So a sparse
// model's principal point is OpenCV's plus 0.5 and its 2D points are OpenCV's plus 0.5; the
// conversions below do this. COLMAP's dense stereo instead keeps OpenCV's convention
// (reconstruct/colmap_dense.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "capture/camera_rig.h"
#include "core/image.h"

namespace facecap {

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

}  // namespace facecap
