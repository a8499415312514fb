#include "reconstruct/colmap_model.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "core/stats.h"
#include "reconstruct/colmap_internal.h"

namespace facecap {
namespace fs = std::filesystem;

using colmap_internal::Exact;
using colmap_internal::Mean;
using colmap_internal::QuaternionOf;
using colmap_internal::Trim;
using colmap_internal::WriteTextFile;

Eigen::Matrix3d ColmapImage::Rotation() const {
  return Eigen::Quaterniond(qvec[0], qvec[1], qvec[2], qvec[3]).normalized().toRotationMatrix();
}

const ColmapCamera* ColmapModel::FindCamera(int camera_id) const {
  for (const ColmapCamera& c : cameras) {
    if (c.camera_id == camera_id) return &c;
  }
  return nullptr;
}

const ColmapImage* ColmapModel::FindImage(int image_id) const {
  for (const ColmapImage& i : images) {
    if (i.image_id == image_id) return &i;
  }
  return nullptr;
}

const ColmapImage* ColmapModel::FindImageByName(const std::string& name) const {
  for (const ColmapImage& i : images) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

namespace {

bool HasWhitespace(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); });
}

// Parameters per model; -1 for a model facecap does not know.
int ParamCount(const std::string& model) {
  static const std::map<std::string, int> counts = {{"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4},
                                                    {"SIMPLE_RADIAL", 4},  {"RADIAL", 5},
                                                    {"OPENCV", 8},         {"FULL_OPENCV", 12}};
  const auto it = counts.find(model);
  return it == counts.end() ? -1 : it->second;
}

void CheckCameraParams(const ColmapCamera& c) {
  const int count = ParamCount(c.model);
  if (count < 0) {
    throw InvalidInput("COLMAP camera " + std::to_string(c.camera_id) + " has model " + c.model +
                       ", which facecap does not convert (use PINHOLE, OPENCV or FULL_OPENCV)");
  }
  if (static_cast<int>(c.params.size()) != count) {
    throw InvalidInput("COLMAP camera " + std::to_string(c.camera_id) + " (" + c.model + ") has " +
                       std::to_string(c.params.size()) + " params, expected " +
                       std::to_string(count));
  }
}

// The camera's focal lengths, principal point (COLMAP convention) and distortion
// k1 k2 p1 p2 k3 k4 k5 k6 (rational radial model as in OpenCV).
struct Intrinsics {
  double fx, fy, cx, cy;
  std::array<double, 8> k{};  // k1 k2 p1 p2 k3 k4 k5 k6
};

Intrinsics IntrinsicsOf(const ColmapCamera& c) {
  CheckCameraParams(c);
  const std::vector<double>& p = c.params;
  Intrinsics in;
  if (c.model == "SIMPLE_PINHOLE" || c.model == "SIMPLE_RADIAL" || c.model == "RADIAL") {
    in.fx = in.fy = p[0];
    in.cx = p[1];
    in.cy = p[2];
    if (c.model == "SIMPLE_RADIAL") in.k[0] = p[3];
    if (c.model == "RADIAL") {
      in.k[0] = p[3];
      in.k[1] = p[4];
    }
  } else {
    in.fx = p[0];
    in.fy = p[1];
    in.cx = p[2];
    in.cy = p[3];
    for (size_t i = 4; i < p.size(); ++i) in.k[i - 4] = p[i];
  }
  return in;
}

Eigen::Vector2d Project(const Intrinsics& in, const Eigen::Vector3d& point_in_camera) {
  if (!(point_in_camera.z() > 0.0)) return Eigen::Vector2d::Constant(NAN);
  const double u = point_in_camera.x() / point_in_camera.z();
  const double v = point_in_camera.y() / point_in_camera.z();
  const auto& k = in.k;
  const double r2 = u * u + v * v, r4 = r2 * r2, r6 = r4 * r2;
  const double radial =
      (1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6) / (1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6);
  const double ud = u * radial + 2.0 * k[2] * u * v + k[3] * (r2 + 2.0 * u * u);
  const double vd = v * radial + k[2] * (r2 + 2.0 * v * v) + 2.0 * k[3] * u * v;
  return Eigen::Vector2d(in.fx * ud + in.cx, in.fy * vd + in.cy);
}

// Reads the data lines of a model file: (line number, text) of every line; comments dropped
// except where the caller needs every line (images.txt's second lines).
std::vector<std::pair<int, std::string>> ReadLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read " + path + ": the file is missing or unreadable");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.emplace_back(number, line);
  }
  if (in.bad()) throw IoError("cannot read " + path);
  return lines;
}

[[noreturn]] void BadLine(const std::string& path, int line, const std::string& what) {
  throw InvalidInput(path + " line " + std::to_string(line) + ": " + what);
}

}  // namespace

void WriteColmapTextModel(const std::string& folder, const ColmapModel& model) {
  std::set<int> camera_ids;
  std::ostringstream cameras;
  cameras << "# Camera list with one line of data per camera:\n"
          << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          << "# Number of cameras: " << model.cameras.size() << "\n";
  for (const ColmapCamera& c : model.cameras) {
    if (c.model.empty() || HasWhitespace(c.model)) {
      throw InvalidInput("COLMAP camera " + std::to_string(c.camera_id) + " has no valid model");
    }
    if (!camera_ids.insert(c.camera_id).second) {
      throw InvalidInput("COLMAP camera id " + std::to_string(c.camera_id) + " is repeated");
    }
    cameras << c.camera_id << " " << c.model << " " << c.width << " " << c.height;
    for (const double p : c.params) cameras << " " << Exact(p);
    cameras << "\n";
  }

  std::map<int, const ColmapImage*> images_by_id;
  size_t observations = 0;
  for (const ColmapImage& image : model.images) {
    if (image.name.empty() || HasWhitespace(image.name)) {
      throw InvalidInput("COLMAP image " + std::to_string(image.image_id) + " has the name '" +
                         image.name + "': names must be non-empty and without whitespace");
    }
    if (!camera_ids.count(image.camera_id)) {
      throw InvalidInput("COLMAP image " + image.name + " refers to camera " +
                         std::to_string(image.camera_id) + ", which the model does not have");
    }
    if (!images_by_id.emplace(image.image_id, &image).second) {
      throw InvalidInput("COLMAP image id " + std::to_string(image.image_id) + " is repeated");
    }
    observations += image.points2d.size();
  }
  std::ostringstream images;
  images << "# Image list with two lines of data per image:\n"
         << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
         << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
         << "# Number of images: " << model.images.size() << ", mean observations per image: "
         << (model.images.empty() ? 0.0 : double(observations) / model.images.size()) << "\n";
  for (const ColmapImage& image : model.images) {
    images << image.image_id;
    for (int i = 0; i < 4; ++i) images << " " << Exact(image.qvec[i]);
    for (int i = 0; i < 3; ++i) images << " " << Exact(image.tvec[i]);
    images << " " << image.camera_id << " " << image.name << "\n";
    // The second line is written even when empty: COLMAP's reader takes the line after an
    // image's line as its points, whatever it holds.
    for (size_t k = 0; k < image.points2d.size(); ++k) {
      const ColmapPoint2D& p = image.points2d[k];
      images << (k ? " " : "") << Exact(p.xy.x()) << " " << Exact(p.xy.y()) << " " << p.point3d_id;
    }
    images << "\n";
  }

  std::ostringstream points;
  double track_sum = 0.0;
  for (const ColmapPoint3D& p : model.points3d) track_sum += p.track.size();
  points << "# 3D point list with one line of data per point:\n"
         << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
         << "# Number of points: " << model.points3d.size() << ", mean track length: "
         << (model.points3d.empty() ? 0.0 : track_sum / model.points3d.size()) << "\n";
  for (const ColmapPoint3D& p : model.points3d) {
    points << p.point3d_id << " " << Exact(p.xyz.x()) << " " << Exact(p.xyz.y()) << " "
           << Exact(p.xyz.z()) << " " << int(p.rgb[0]) << " " << int(p.rgb[1]) << " "
           << int(p.rgb[2]) << " " << Exact(p.error);
    for (const ColmapTrackElement& e : p.track) {
      const auto it = images_by_id.find(e.image_id);
      if (it == images_by_id.end() || e.point2d_index < 0 ||
          e.point2d_index >= static_cast<int>(it->second->points2d.size())) {
        throw InvalidInput("COLMAP point " + std::to_string(p.point3d_id) +
                           " is observed by image " + std::to_string(e.image_id) + " point " +
                           std::to_string(e.point2d_index) + ", which the model does not have");
      }
      points << " " << e.image_id << " " << e.point2d_index;
    }
    points << "\n";
  }
  WriteTextFile(folder + "/cameras.txt", cameras.str());
  WriteTextFile(folder + "/images.txt", images.str());
  WriteTextFile(folder + "/points3D.txt", points.str());
}

ColmapModel ReadColmapTextModel(const std::string& folder) {
  ColmapModel model;
  {
    const std::string path = folder + "/cameras.txt";
    std::set<int> ids;
    for (const auto& [number, text] : ReadLines(path)) {
      const std::string line = Trim(text);
      if (line.empty() || line[0] == '#') continue;
      std::istringstream in(line);
      ColmapCamera c;
      if (!(in >> c.camera_id >> c.model >> c.width >> c.height)) {
        BadLine(path, number, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...");
      }
      double p;
      while (in >> p) c.params.push_back(p);
      if (!in.eof()) BadLine(path, number, "a camera parameter is not a number");
      if (!ids.insert(c.camera_id).second) BadLine(path, number, "camera id repeated");
      model.cameras.push_back(std::move(c));
    }
  }
  {
    const std::string path = folder + "/images.txt";
    const auto lines = ReadLines(path);
    std::set<int> ids;
    for (size_t i = 0; i < lines.size(); ++i) {
      const std::string line = Trim(lines[i].second);
      if (line.empty() || line[0] == '#') continue;
      const int number = lines[i].first;
      std::istringstream in(line);
      ColmapImage image;
      if (!(in >> image.image_id >> image.qvec[0] >> image.qvec[1] >> image.qvec[2] >>
            image.qvec[3] >> image.tvec[0] >> image.tvec[1] >> image.tvec[2] >> image.camera_id >>
            image.name)) {
        BadLine(path, number, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
      }
      if (!ids.insert(image.image_id).second) BadLine(path, number, "image id repeated");
      if (!model.FindCamera(image.camera_id)) {
        BadLine(path, number,
                "image " + image.name + " refers to camera " + std::to_string(image.camera_id) +
                    ", which cameras.txt does not have");
      }
      // The next line holds the image's 2D points (possibly none).
      if (i + 1 < lines.size()) {
        ++i;
        std::istringstream points(lines[i].second);
        ColmapPoint2D p;
        while (points >> p.xy.x()) {
          if (!(points >> p.xy.y() >> p.point3d_id)) {
            BadLine(path, lines[i].first, "expected X Y POINT3D_ID triples");
          }
          image.points2d.push_back(p);
        }
        if (!points.eof()) BadLine(path, lines[i].first, "a 2D point is not a number");
      }
      model.images.push_back(std::move(image));
    }
  }
  {
    const std::string path = folder + "/points3D.txt";
    std::set<int64_t> ids;
    for (const auto& [number, text] : ReadLines(path)) {
      const std::string line = Trim(text);
      if (line.empty() || line[0] == '#') continue;
      std::istringstream in(line);
      ColmapPoint3D p;
      int r, g, b;
      if (!(in >> p.point3d_id >> p.xyz.x() >> p.xyz.y() >> p.xyz.z() >> r >> g >> b >> p.error)) {
        BadLine(path, number, "expected POINT3D_ID X Y Z R G B ERROR TRACK...");
      }
      p.rgb = {static_cast<uint8_t>(r), static_cast<uint8_t>(g), static_cast<uint8_t>(b)};
      ColmapTrackElement e;
      while (in >> e.image_id) {
        if (!(in >> e.point2d_index)) BadLine(path, number, "expected IMAGE_ID POINT2D_IDX pairs");
        p.track.push_back(e);
      }
      if (!in.eof()) BadLine(path, number, "a track element is not a number");
      if (!ids.insert(p.point3d_id).second) BadLine(path, number, "point id repeated");
      model.points3d.push_back(std::move(p));
    }
  }
  return model;
}

ColmapCamera ToColmapCamera(const Camera& camera, int camera_id) {
  camera.Check();
  ColmapCamera c;
  c.camera_id = camera_id;
  c.width = camera.width;
  c.height = camera.height;
  const auto& d = camera.distortion;
  c.model = d[4] == 0.0 ? "OPENCV" : "FULL_OPENCV";
  c.params = {camera.K(0, 0),
              camera.K(1, 1),
              camera.K(0, 2) + 0.5,
              camera.K(1, 2) + 0.5,
              d[0],
              d[1],
              d[2],
              d[3]};
  if (d[4] != 0.0) c.params.insert(c.params.end(), {d[4], 0.0, 0.0, 0.0});
  return c;
}

Camera FromColmapCamera(const ColmapCamera& colmap_camera, const std::string& name) {
  const Intrinsics in = IntrinsicsOf(colmap_camera);
  if (in.k[5] != 0.0 || in.k[6] != 0.0 || in.k[7] != 0.0) {
    throw InvalidInput("COLMAP camera " + std::to_string(colmap_camera.camera_id) +
                       " (FULL_OPENCV) has k4, k5 or k6, which facecap's camera model lacks");
  }
  Camera camera;
  camera.name = name;
  camera.width = colmap_camera.width;
  camera.height = colmap_camera.height;
  camera.K << in.fx, 0.0, in.cx - 0.5, 0.0, in.fy, in.cy - 0.5, 0.0, 0.0, 1.0;
  camera.distortion << in.k[0], in.k[1], in.k[2], in.k[3], in.k[4];
  try {
    camera.Check();
  } catch (const InvalidInput& e) {
    throw InvalidInput("COLMAP camera " + std::to_string(colmap_camera.camera_id) + ": " +
                       e.what());
  }
  return camera;
}

ColmapModel ColmapModelFromRig(const CameraRig& rig, const std::string& extension) {
  rig.Check();
  std::vector<std::pair<std::string, int>> names;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const std::string name = rig.cameras[i].name + extension;
    if (HasWhitespace(name) || name.find('/') != std::string::npos) {
      throw InvalidInput("camera name '" + rig.cameras[i].name +
                         "' cannot name an image file (no whitespace or '/')");
    }
    names.emplace_back(name, static_cast<int>(i));
  }
  std::sort(names.begin(), names.end());
  ColmapModel model;
  for (size_t k = 0; k < names.size(); ++k) {
    const Camera& camera = rig.cameras[names[k].second];
    const int id = static_cast<int>(k) + 1;
    model.cameras.push_back(ToColmapCamera(camera, id));
    ColmapImage image;
    image.image_id = id;
    image.camera_id = id;
    image.name = names[k].first;
    image.qvec = QuaternionOf(camera.R);
    image.tvec = camera.t;
    model.images.push_back(std::move(image));
  }
  return model;
}

CameraRig RigFromColmapModel(const ColmapModel& model) {
  std::vector<const ColmapImage*> images;
  for (const ColmapImage& image : model.images) images.push_back(&image);
  std::sort(images.begin(), images.end(),
            [](const ColmapImage* a, const ColmapImage* b) { return a->image_id < b->image_id; });
  CameraRig rig;
  for (const ColmapImage* image : images) {
    const ColmapCamera* c = model.FindCamera(image->camera_id);
    if (!c) {
      throw InvalidInput("COLMAP image " + image->name + " refers to the missing camera " +
                         std::to_string(image->camera_id));
    }
    Camera camera = FromColmapCamera(*c, fs::path(image->name).stem().string());
    camera.R = image->Rotation();
    camera.t = image->tvec;
    rig.cameras.push_back(std::move(camera));
  }
  rig.Check();
  return rig;
}

Eigen::Vector2d ProjectColmap(const ColmapCamera& camera, const Eigen::Vector3d& point_in_camera) {
  return Project(IntrinsicsOf(camera), point_in_camera);
}

ReprojectionErrors ComputeReprojectionErrors(const ColmapModel& model) {
  struct View {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    Intrinsics intrinsics;
    const ColmapImage* image;
    size_t index;
  };
  ReprojectionErrors result;
  std::unordered_map<int, View> views;
  for (size_t i = 0; i < model.images.size(); ++i) {
    const ColmapImage& image = model.images[i];
    const ColmapCamera* camera = model.FindCamera(image.camera_id);
    if (!camera) {
      throw InvalidInput("COLMAP image " + image.name + " refers to the missing camera " +
                         std::to_string(image.camera_id));
    }
    views[image.image_id] = View{image.Rotation(), image.tvec, IntrinsicsOf(*camera), &image, i};
    result.per_image.emplace_back(image.image_id, std::vector<double>());
  }
  std::vector<double> all;
  for (const ColmapPoint3D& point : model.points3d) {
    for (const ColmapTrackElement& e : point.track) {
      const auto it = views.find(e.image_id);
      if (it == views.end() || e.point2d_index < 0 ||
          e.point2d_index >= static_cast<int>(it->second.image->points2d.size())) {
        throw InvalidInput("COLMAP point " + std::to_string(point.point3d_id) +
                           " is observed by a missing image or 2D point");
      }
      const View& view = it->second;
      const Eigen::Vector2d projected = Project(view.intrinsics, view.R * point.xyz + view.t);
      const double error = (projected - view.image->points2d[e.point2d_index].xy).norm();
      // A point behind the camera counts as infinitely wrong.
      const double e_px = std::isfinite(error) ? error : std::numeric_limits<double>::infinity();
      result.per_image[view.index].second.push_back(e_px);
      all.push_back(e_px);
    }
  }
  result.observations = static_cast<int64_t>(all.size());
  result.mean_px = Mean(all);
  result.median_px = all.empty() ? 0.0 : Median(all);  // 0 like the mean: no observations
  return result;
}

}  // namespace facecap
