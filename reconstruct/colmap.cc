#include "reconstruct/colmap.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "core/stats.h"
#include "core/files.h"
#include "core/log.h"
#include "core/ply.h"
#include "core/process.h"
#include "reconstruct/feature_matching.h"

extern char** environ;

namespace facecap {
namespace fs = std::filesystem;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// %.17g: reading the text gives back the identical double.
std::string Exact(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

std::string Short(double value, int digits = 3) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

void MakeDirectories(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path)) {
    throw IoError("cannot create folder " + path + ": " + (ec ? ec.message() : "not a folder"));
  }
}

void RemovePath(const std::string& path) {
  std::error_code ec;
  fs::remove_all(path, ec);
  if (ec) throw IoError("cannot remove " + path + ": " + ec.message());
}

// Writes `text` to `path` atomically.
void WriteTextFile(const std::string& path, const std::string& text) {
  WriteTextAtomically(path, text);
}

std::string Trim(const std::string& s) {
  const size_t begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const size_t end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

// The last `count` non-empty lines of a file (at most its last 64 KiB are read).
std::vector<std::string> LastLines(const std::string& path, int count) {
  std::ifstream in(path, std::ios::binary);
  if (!in || count <= 0) return {};
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - 65536);
  in.seekg(start);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> lines;
  std::istringstream stream(text);
  std::string line;
  while (std::getline(stream, line)) {
    // Progress bars and carriage returns: keep what follows the last '\r'.
    const size_t cr = line.find_last_of('\r', line.size() >= 1 ? line.size() - 1 : 0);
    if (cr != std::string::npos && cr + 1 < line.size()) line = line.substr(cr + 1);
    line = Trim(line);
    if (!line.empty()) lines.push_back(line);
  }
  if (static_cast<int>(lines.size()) > count) lines.erase(lines.begin(), lines.end() - count);
  return lines;
}

bool NeedsQuoting(const std::string& s) {
  if (s.empty()) return true;
  for (const char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_-./=:,+@%", c))) return true;
  }
  return false;
}

std::string Quote(const std::string& s) {
  if (!NeedsQuoting(s)) return s;
  std::string quoted = "'";
  for (const char c : s) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Running COLMAP

void ColmapRunOptions::Check() const {
  if (executable.empty()) throw InvalidInput("ColmapRunOptions.executable is empty");
  if (error_log_lines < 0 || error_log_lines > 100) {
    throw InvalidInput("ColmapRunOptions.error_log_lines must be in [0, 100], got " +
                       std::to_string(error_log_lines));
  }
}

std::string ColmapCommandLine(const std::string& executable, const std::string& command,
                              const ColmapArguments& arguments) {
  std::string line = Quote(executable) + " " + Quote(command);
  for (const auto& [name, value] : arguments) line += " --" + name + " " + Quote(value);
  return line;
}

void RunColmap(const std::string& command, const ColmapArguments& arguments,
               const std::string& log_path, const ColmapRunOptions& options) {
  options.Check();
  if (command.empty()) throw InvalidInput("RunColmap: the COLMAP command is empty");
  std::vector<std::string> args = {options.executable, command};
  for (const auto& [name, value] : arguments) {
    if (name.empty()) throw InvalidInput("RunColmap: an option of `" + command + "` has no name");
    args.push_back("--" + name);
    args.push_back(value);
  }
  const std::string line = ColmapCommandLine(options.executable, command, arguments);
  LogInfo(line);

  const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw IoError("cannot write the COLMAP log " + log_path + ": " + std::strerror(errno));
  }
  const std::string header = "$ " + line + "\n";
  if (::write(fd, header.data(), header.size()) != static_cast<ssize_t>(header.size())) {
    ::close(fd);
    throw IoError("cannot write the COLMAP log " + log_path + ": " + std::strerror(errno));
  }

  // The environment: ours, with Qt told to need no display, and OpenMP threads that sleep
  // rather than spin while they wait (on two shared cores poisson_mesher took 98 s with two
  // spinning threads, 5 s with passive ones), unless the caller chose a policy.
  std::vector<std::string> env;
  bool wait_policy = false;
  for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
    if (std::strncmp(*e, "QT_QPA_PLATFORM=", 16) == 0) continue;
    wait_policy = wait_policy || std::strncmp(*e, "OMP_WAIT_POLICY=", 16) == 0;
    env.emplace_back(*e);
  }
  env.emplace_back("QT_QPA_PLATFORM=offscreen");
  if (!wait_policy) env.emplace_back("OMP_WAIT_POLICY=PASSIVE");
  const Stopwatch watch;
  ProcessResult result;
  try {
    result = RunProcess(args, env, fd,
                        "COLMAP is not installed: `" + options.executable +
                            "` was not found (run scripts/setup.sh, which installs the Debian "
                            "package colmap, or set the path of the COLMAP program)");
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  LogVerbose("colmap " + command + " finished in " + Short(watch.Seconds(), 2) + " s");
  if (result.exited && result.exit_code == 0) return;

  std::string what = result.Describe();
  if (result.exited && result.exit_code == 134) what += ", an abort";
  std::string tail;
  for (const std::string& l : LastLines(log_path, options.error_log_lines)) {
    tail += (tail.empty() ? "" : " | ") + l;
  }
  throw ExternalToolError("COLMAP failed (" + what + "): " + line + "; last output: " +
                          (tail.empty() ? "(none)" : tail) + "; full log: " + log_path);
}

// ---------------------------------------------------------------------------------------------
// Text model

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

Eigen::Vector4d QuaternionOf(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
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

namespace {

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (const double v : values) sum += v;
  return sum / values.size();
}

}  // namespace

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

// ---------------------------------------------------------------------------------------------
// Workspace

ColmapWorkspace WriteColmapWorkspace(const std::string& root, const CameraRig& rig,
                                     const std::vector<Image>& images) {
  rig.Check();
  if (images.size() != rig.cameras.size()) {
    throw InvalidInput("the COLMAP workspace needs one image per camera: the rig has " +
                       std::to_string(rig.cameras.size()) + " cameras, " +
                       std::to_string(images.size()) + " images were given");
  }
  for (size_t i = 0; i < images.size(); ++i) {
    const Camera& c = rig.cameras[i];
    if (images[i].width != c.width || images[i].height != c.height) {
      throw InvalidInput("the image of camera " + c.name + " is " +
                         std::to_string(images[i].width) + "x" + std::to_string(images[i].height) +
                         ", the camera's size is " + std::to_string(c.width) + "x" +
                         std::to_string(c.height));
    }
  }
  const ColmapModel model = ColmapModelFromRig(rig);
  ColmapWorkspace workspace{root};
  MakeDirectories(root);
  for (const std::string& old : {workspace.ImagesDir(), root + "/sparse", workspace.DatabasePath(),
                                 workspace.LogsDir(), workspace.DenseDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.ImagesDir());
  MakeDirectories(workspace.RigModelDir());
  for (size_t i = 0; i < images.size(); ++i) {
    WritePng(workspace.ImagesDir() + "/" + rig.cameras[i].name + ".png", images[i]);
  }
  WriteColmapTextModel(workspace.RigModelDir(), model);
  return workspace;
}

// ---------------------------------------------------------------------------------------------
// Rig check

void RigCheckOptions::Check() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw InvalidInput("RigCheckOptions." + field + " " + rule + ", got " + value);
  };
  if (num_threads == 0 || num_threads < -1) {
    fail("num_threads", std::to_string(num_threads), "must be -1 (all cores) or positive");
  }
  if (max_features < 100) fail("max_features", std::to_string(max_features), "must be >= 100");
  if (min_features < 0 || min_features > max_features) {
    fail("min_features", std::to_string(min_features), "must be in [0, max_features]");
  }
  if (!(max_median_error_px > 0.0) || !std::isfinite(max_median_error_px)) {
    fail("max_median_error_px", FormatNumber(max_median_error_px), "must be positive");
  }
  if (!(check_max_error_px >= max_median_error_px) || !std::isfinite(check_max_error_px)) {
    fail("check_max_error_px", FormatNumber(check_max_error_px),
         "must be finite and at least max_median_error_px");
  }
  if (!(check_max_angle_error_deg > 0.0 && check_max_angle_error_deg <= 90.0)) {
    fail("check_max_angle_error_deg", FormatNumber(check_max_angle_error_deg),
         "must be in (0, 90]");
  }
  if (!(max_reprojection_error_px > 0.0) || !std::isfinite(max_reprojection_error_px)) {
    fail("max_reprojection_error_px", FormatNumber(max_reprojection_error_px), "must be positive");
  }
  if (!(min_triangulation_angle_deg >= 0.0 && min_triangulation_angle_deg < 90.0)) {
    fail("min_triangulation_angle_deg", FormatNumber(min_triangulation_angle_deg),
         "must be in [0, 90)");
  }
  if (min_points < 0) fail("min_points", std::to_string(min_points), "must be >= 0");
  run.Check();
}

namespace {

// Numbered logs of the steps run in a workspace: logs/01-feature_extractor-cam00.log, ...;
// numbering continues after the logs already there (a later CheckRigPoses keeps the features').
class StepLogs {
 public:
  explicit StepLogs(std::string dir) : dir_(std::move(dir)) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir_, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.size() > 3 && std::isdigit(static_cast<unsigned char>(name[0])) &&
          std::isdigit(static_cast<unsigned char>(name[1])) && name[2] == '-') {
        count_ = std::max(count_, std::stoi(name.substr(0, 2)));
      }
    }
  }
  std::string Next(const std::string& label) {
    char prefix[16];
    std::snprintf(prefix, sizeof(prefix), "%02d-", ++count_);
    return dir_ + "/" + prefix + label + ".log";
  }

 private:
  std::string dir_;
  int count_ = 0;
};

std::string JoinParams(const std::vector<double>& params) {
  std::string s;
  for (size_t i = 0; i < params.size(); ++i) s += (i ? "," : "") + Exact(params[i]);
  return s;
}

std::string Num(double value) { return Exact(value); }

void ConvertToText(const std::string& folder, StepLogs& logs, const ColmapRunOptions& run) {
  RunColmap("model_converter",
            {{"input_path", folder}, {"output_path", folder}, {"output_type", "TXT"}},
            logs.Next("model_converter"), run);
}

// The rig model of a workspace, checked for what the database needs; its images in id order.
std::vector<ColmapImage> ReadRigImages(const ColmapWorkspace& workspace, ColmapModel* model) {
  *model = ReadColmapTextModel(workspace.RigModelDir());
  if (model->images.size() < 2) {
    throw InvalidInput("the rig model " + workspace.RigModelDir() + " has " +
                       std::to_string(model->images.size()) +
                       " images: checking a rig needs at least two cameras");
  }
  std::vector<ColmapImage> images = model->images;
  std::sort(images.begin(), images.end(),
            [](const ColmapImage& a, const ColmapImage& b) { return a.image_id < b.image_id; });
  for (size_t i = 0; i < images.size(); ++i) {
    if (i > 0 && images[i].name <= images[i - 1].name) {
      throw InvalidInput("the image ids of " + workspace.RigModelDir() +
                         " must follow the sorted file names (COLMAP's database numbers them in "
                         "that order): " +
                         images[i - 1].name + " has a lower id than " + images[i].name);
    }
    if (images[i].camera_id != images[i].image_id) {
      throw InvalidInput("the rig model " + workspace.RigModelDir() + " gives image " +
                         images[i].name + " camera id " + std::to_string(images[i].camera_id) +
                         ": with one camera per image the camera id must equal the image id " +
                         std::to_string(images[i].image_id));
    }
    if (!FileExists(workspace.ImagesDir() + "/" + images[i].name)) {
      throw InvalidInput("the footage " + workspace.ImagesDir() + "/" + images[i].name +
                         " of the rig's camera is missing (write the workspace first)");
    }
    IntrinsicsOf(*model->FindCamera(images[i].camera_id));  // a model facecap can project
  }
  return images;
}

ColmapArguments TriangulatorArguments(const ColmapWorkspace& w, const std::string& output,
                                      const RigCheckOptions& o, double max_error_px,
                                      double max_angle_error_deg) {
  return {{"database_path", w.DatabasePath()},
          {"image_path", w.ImagesDir()},
          {"input_path", w.RigModelDir()},
          {"output_path", output},
          {"Mapper.num_threads", std::to_string(o.num_threads)},
          // Two-view tracks are most of what four cameras on an arc share.
          {"Mapper.tri_ignore_two_view_tracks", "0"},
          {"Mapper.tri_min_angle", Num(o.min_triangulation_angle_deg)},
          {"Mapper.filter_min_tri_angle", Num(o.min_triangulation_angle_deg)},
          {"Mapper.filter_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_merge_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_complete_max_reproj_error", Num(max_error_px)},
          {"Mapper.tri_create_max_angle_error", Num(max_angle_error_deg)},
          {"Mapper.tri_continue_max_angle_error", Num(max_angle_error_deg)},
          {"Mapper.tri_re_max_angle_error", Num(std::max(5.0, max_angle_error_deg))}};
}

// The similarity X_to = scale * rotation * X_from + translation.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

Similarity FromMatrix(const Eigen::Matrix4d& T) {
  Similarity s;
  s.scale = T.block<3, 3>(0, 0).col(0).norm();
  s.rotation = T.block<3, 3>(0, 0) / s.scale;
  s.translation = T.block<3, 1>(0, 3);
  return s;
}

// The similarity that brings the adjusted scene back onto the triangulated one, so that camera
// motion is measured against the face the cameras look at. Bundle adjustment may move many points
// far (a wrong camera's two-view points change depth when it turns the camera back), so the fit
// is robust: it starts from the camera centres (Umeyama, when at least three are not on one line),
// then thrice fits Umeyama to the half of the 3D points (same ids in both models) that the current
// estimate maps closest.
Similarity AlignScene(const ColmapModel& adjusted, const ColmapModel& triangulated) {
  Similarity s;
  {
    std::unordered_map<int, const ColmapImage*> given;
    for (const ColmapImage& image : triangulated.images) given[image.image_id] = &image;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> centers;
    for (const ColmapImage& image : adjusted.images) {
      const auto it = given.find(image.image_id);
      if (it != given.end()) centers.emplace_back(image.Center(), it->second->Center());
    }
    Eigen::Matrix3Xd from(3, centers.size()), to(3, centers.size());
    for (size_t i = 0; i < centers.size(); ++i) {
      from.col(i) = centers[i].first;
      to.col(i) = centers[i].second;
    }
    if (centers.size() >= 3) {
      const Eigen::Matrix3Xd centred = from.colwise() - from.rowwise().mean();
      const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
      if (sv[1] > 1e-3 * sv[0]) s = FromMatrix(Eigen::umeyama(from, to, true));
    }
  }
  std::unordered_map<int64_t, const ColmapPoint3D*> before;
  for (const ColmapPoint3D& p : triangulated.points3d) before[p.point3d_id] = &p;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
  for (const ColmapPoint3D& p : adjusted.points3d) {
    const auto it = before.find(p.point3d_id);
    if (it != before.end()) pairs.emplace_back(p.xyz, it->second->xyz);
  }
  if (pairs.size() < 6) {
    throw ExternalToolError("bundle_adjuster kept " + std::to_string(pairs.size()) +
                            " of the triangulated points: its result cannot be compared with "
                            "the rig");
  }
  std::vector<std::pair<double, size_t>> residuals(pairs.size());
  for (int round = 0; round < 3; ++round) {
    for (size_t i = 0; i < pairs.size(); ++i) {
      residuals[i] = {
          (s.scale * s.rotation * pairs[i].first + s.translation - pairs[i].second).squaredNorm(),
          i};
    }
    const size_t half = pairs.size() / 2;
    std::nth_element(residuals.begin(), residuals.begin() + half, residuals.end());
    Eigen::Matrix3Xd from(3, half), to(3, half);
    for (size_t k = 0; k < half; ++k) {
      from.col(k) = pairs[residuals[k].second].first;
      to.col(k) = pairs[residuals[k].second].second;
    }
    s = FromMatrix(Eigen::umeyama(from, to, true));
  }
  return s;
}

// Moves a model by a similarity (points X -> s Q X + u; poses so that every projection stays).
void TransformModel(const Similarity& s, ColmapModel* model) {
  for (ColmapPoint3D& p : model->points3d) p.xyz = s.scale * s.rotation * p.xyz + s.translation;
  for (ColmapImage& image : model->images) {
    const Eigen::Matrix3d R = image.Rotation() * s.rotation.transpose();
    image.tvec = s.scale * image.tvec - R * s.translation;
    image.qvec = QuaternionOf(R);
  }
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a * b.transpose()).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

// The feature count COLMAP's feature_extractor logs for the one image it read ("Features: N");
// -1 when the log has no such line (another COLMAP version's wording).
int FeatureCountInLog(const std::string& log_path) {
  std::ifstream in(log_path);
  std::string line;
  int count = -1;
  while (std::getline(in, line)) {
    const auto at = line.find("Features:");
    if (at == std::string::npos) continue;
    try {
      count = std::stoi(line.substr(at + 9));
    } catch (const std::exception&) {
      count = -1;
    }
  }
  return count;
}

}  // namespace

void ExtractAndMatchFeatures(const ColmapWorkspace& workspace, const RigCheckOptions& options) {
  options.Check();
  ColmapModel rig_model;
  const std::vector<ColmapImage> images = ReadRigImages(workspace, &rig_model);
  // A fresh database: feature_extractor appends, and ids must follow the rig model's.
  for (const std::string& old :
       {workspace.DatabasePath(), workspace.CheckModelDir(), workspace.TriangulatedModelDir(),
        workspace.AdjustedModelDir(), workspace.LogsDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.LogsDir());
  StepLogs logs(workspace.LogsDir());
  const std::string threads = std::to_string(options.num_threads);
  // One feature_extractor per image, in id order: each adds the next image and a camera with
  // that camera's intrinsics, so that database ids equal the rig model's ids.
  for (const ColmapImage& image : images) {
    const ColmapCamera& camera = *rig_model.FindCamera(image.camera_id);
    const std::string stem = fs::path(image.name).stem().string();
    const std::string list = workspace.LogsDir() + "/image-list-" + stem + ".txt";
    WriteTextFile(list, image.name + "\n");
    const std::string log = logs.Next("feature_extractor-" + stem);
    RunColmap("feature_extractor",
              {{"database_path", workspace.DatabasePath()},
               {"image_path", workspace.ImagesDir()},
               {"image_list_path", list},
               {"ImageReader.camera_model", camera.model},
               {"ImageReader.camera_params", JoinParams(camera.params)},
               {"SiftExtraction.use_gpu", "0"},
               {"SiftExtraction.num_threads", threads},
               {"SiftExtraction.max_num_features", std::to_string(options.max_features)}},
              log, options.run);
    // Footage without a face (a lens cap, an empty or dark scene) leaves SIFT next to nothing,
    // and COLMAP's point_triangulator aborts on such a database: refuse it here, by name.
    const int features = FeatureCountInLog(log);
    if (features >= 0 && features < options.min_features) {
      throw InvalidInput("camera " + stem + ": SIFT found " + std::to_string(features) +
                         " features in its image of the reference frame (at least " +
                         std::to_string(options.min_features) +
                         " needed): is the face in view, lit and in focus?");
    }
  }
  // Matching: facecap's own brute force (reconstruct/feature_matching.h: exhaustive_matcher's
  // FLANN trees are randomly seeded), then COLMAP's geometric verification of those matches on
  // one thread (its RANSAC draws from per-thread generators).
  const std::string match_list = workspace.LogsDir() + "/matches.txt";
  WriteMatchList(match_list, MatchDatabaseFeatures(workspace.DatabasePath()));
  RunColmap("matches_importer",
            {{"database_path", workspace.DatabasePath()},
             {"match_list_path", match_list},
             {"match_type", "raw"},
             {"SiftMatching.use_gpu", "0"},
             {"SiftMatching.num_threads", "1"}},
            logs.Next("matches_importer"), options.run);
}

RigCheckReport CheckRigPoses(const ColmapWorkspace& workspace, const RigCheckOptions& options) {
  options.Check();
  ColmapModel rig_model;
  const std::vector<ColmapImage> images = ReadRigImages(workspace, &rig_model);
  if (!FileExists(workspace.DatabasePath())) {
    throw InvalidInput("the workspace " + workspace.root + " has no features yet (" +
                       workspace.DatabasePath() +
                       " is missing): run ExtractAndMatchFeatures "
                       "first");
  }
  for (const std::string& old : {workspace.CheckModelDir(), workspace.TriangulatedModelDir(),
                                 workspace.AdjustedModelDir()}) {
    RemovePath(old);
  }
  MakeDirectories(workspace.LogsDir());
  StepLogs logs(workspace.LogsDir());
  const ColmapRunOptions& run = options.run;

  RigCheckReport report;
  std::unordered_map<int, size_t> index;  // image id -> position in `images`
  report.cameras.resize(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    index[images[i].image_id] = i;
    report.cameras[i].name = fs::path(images[i].name).stem().string();
  }

  // The check: lenient thresholds, so that what does not fit the rig's poses stays in the model
  // with its error instead of being filtered out.
  MakeDirectories(workspace.CheckModelDir());
  RunColmap("point_triangulator",
            TriangulatorArguments(workspace, workspace.CheckModelDir(), options,
                                  options.check_max_error_px, options.check_max_angle_error_deg),
            logs.Next("point_triangulator-check"), run);
  ConvertToText(workspace.CheckModelDir(), logs, run);
  const ColmapModel check = ReadColmapTextModel(workspace.CheckModelDir());
  for (const auto& [image_id, errors] : ComputeReprojectionErrors(check).per_image) {
    const auto it = index.find(image_id);
    if (it == index.end()) continue;
    CameraCheck& c = report.cameras[it->second];
    c.check_observations = static_cast<int>(errors.size());
    c.check_median_error_px = Median(errors);
    c.check_mean_error_px = Mean(errors);
  }
  // A camera fails when its observations' median error is too large, or when hardly any of its
  // features triangulate at all with the rig's poses.
  constexpr int kMinCheckObservations = 10;
  report.fits = true;
  std::string figures;
  for (const CameraCheck& c : report.cameras) {
    if (c.check_observations < kMinCheckObservations ||
        c.check_median_error_px > options.max_median_error_px) {
      report.fits = false;
    }
    figures += (figures.empty() ? "" : ", ") + c.name + " " + Short(c.check_median_error_px, 2) +
               " px (" + std::to_string(c.check_observations) + " obs.)";
  }
  LogInfo("rig check, median reprojection error per camera with the rig's poses: " + figures);

  // The final triangulation with COLMAP's usual filters.
  MakeDirectories(workspace.TriangulatedModelDir());
  RunColmap("point_triangulator",
            TriangulatorArguments(workspace, workspace.TriangulatedModelDir(), options,
                                  options.max_reprojection_error_px, 2.0),
            logs.Next("point_triangulator"), run);
  ConvertToText(workspace.TriangulatedModelDir(), logs, run);
  report.triangulated = ReadColmapTextModel(workspace.TriangulatedModelDir());
  const ReprojectionErrors errors = ComputeReprojectionErrors(report.triangulated);
  report.points3d = static_cast<int>(report.triangulated.points3d.size());
  report.mean_reprojection_error_px = errors.mean_px;
  report.median_reprojection_error_px = errors.median_px;
  {
    std::vector<double> colmap_errors;
    for (const ColmapPoint3D& p : report.triangulated.points3d) colmap_errors.push_back(p.error);
    report.colmap_mean_error_px = Mean(colmap_errors);
  }
  for (const auto& [image_id, e] : errors.per_image) {
    const auto it = index.find(image_id);
    if (it == index.end()) continue;
    report.cameras[it->second].observations = static_cast<int>(e.size());
    report.cameras[it->second].mean_error_px = Mean(e);
  }
  LogInfo("triangulation with the rig's poses: " + std::to_string(report.points3d) +
          " points, mean reprojection error " + Short(errors.mean_px) + " px");
  const bool enough_points = report.points3d >= std::max(options.min_points, 3);

  // Bundle adjustment: how far the footage pulls each camera from the rig's pose. It also names
  // the wrong camera when the check fails: a least-squares triangulation spreads one camera's
  // error over its neighbours, bundle adjustment moves that camera back.
  const bool adjust = options.bundle_adjust && enough_points;
  if (adjust) {
    MakeDirectories(workspace.AdjustedModelDir());
    RunColmap("bundle_adjuster",
              {{"input_path", workspace.TriangulatedModelDir()},
               {"output_path", workspace.AdjustedModelDir()},
               {"BundleAdjustment.refine_focal_length", "0"},
               {"BundleAdjustment.refine_principal_point", "0"},
               {"BundleAdjustment.refine_extra_params", "0"},
               {"BundleAdjustment.refine_extrinsics", "1"}},
              logs.Next("bundle_adjuster"), run);
    ConvertToText(workspace.AdjustedModelDir(), logs, run);
    report.adjusted = ReadColmapTextModel(workspace.AdjustedModelDir());
    // bundle_adjuster holds the first image fixed (and would rescale in other COLMAP versions):
    // bring the result into the rig's frame before measuring how far the cameras moved.
    const Similarity similarity = AlignScene(report.adjusted, report.triangulated);
    TransformModel(similarity, &report.adjusted);
    report.adjusted_scale = similarity.scale;
    report.adjusted_mean_error_px = ComputeReprojectionErrors(report.adjusted).mean_px;
    for (const ColmapImage& image : report.adjusted.images) {
      const auto it = index.find(image.image_id);
      if (it == index.end()) continue;
      const ColmapImage& given = images[it->second];
      CameraCheck& c = report.cameras[it->second];
      c.center_shift_mm = (image.Center() - given.Center()).norm();
      c.rotation_change_deg = RotationAngleDeg(image.Rotation(), given.Rotation());
    }
  } else {
    report.adjusted = report.triangulated;
    report.adjusted_mean_error_px = report.mean_reprojection_error_px;
  }

  if (!report.fits) {
    // The worst camera: one without observations; else the one bundle adjustment moves most (its
    // turn plus the angle its shift subtends at the face); else the largest check error.
    Eigen::Vector3d scene = Eigen::Vector3d::Zero();
    for (const ColmapPoint3D& p : report.triangulated.points3d) scene += p.xyz;
    if (!report.triangulated.points3d.empty()) scene /= report.triangulated.points3d.size();
    auto badness = [&](size_t i) {
      const CameraCheck& c = report.cameras[i];
      if (c.check_observations < kMinCheckObservations) return std::numeric_limits<double>::max();
      if (!adjust) return c.check_median_error_px;
      const double distance = std::max(1.0, (images[i].Center() - scene).norm());
      return c.rotation_change_deg * M_PI / 180.0 + c.center_shift_mm / distance;
    };
    report.worst_camera = 0;
    for (size_t i = 1; i < report.cameras.size(); ++i) {
      if (badness(i) > badness(report.worst_camera)) report.worst_camera = static_cast<int>(i);
    }
    if (options.throw_on_misfit) {
      const CameraCheck& worst = report.cameras[report.worst_camera];
      std::string what;
      if (worst.check_observations == 0) {
        what = "none of its features triangulate with the rig's poses: it sees nothing the "
               "other cameras see (does it overlap its neighbours?), or its pose is wrong";
      } else if (worst.check_observations < kMinCheckObservations) {
        what = "only " + std::to_string(worst.check_observations) +
               " of its features triangulate with the rig's poses";
      } else {
        what = "its observations lie " + Short(worst.check_median_error_px, 2) +
               " px (median) from the points triangulated with the rig's poses (limit " +
               FormatNumber(options.max_median_error_px) + " px)";
        if (adjust) {
          double others = 0.0;
          for (size_t i = 0; i < report.cameras.size(); ++i) {
            if (static_cast<int>(i) != report.worst_camera) {
              others = std::max(others, report.cameras[i].rotation_change_deg);
            }
          }
          what += ", and to fit the footage bundle adjustment turns it by " +
                  Short(worst.rotation_change_deg, 2) + " degrees and moves it by " +
                  Short(worst.center_shift_mm, 1) + " mm (the other cameras by at most " +
                  Short(others, 2) + " degrees)";
        }
      }
      throw InvalidInput("the rig does not fit the footage: camera " + worst.name + ": " + what +
                         "; median errors of all cameras: " + figures +
                         ". Recalibrate the rig, or check that camera " + worst.name +
                         "'s video was recorded by that camera");
    }
  }
  if (!enough_points) {
    throw InvalidInput("triangulating the footage with the rig's poses gave " +
                       std::to_string(report.points3d) + " 3D points (at least " +
                       std::to_string(options.min_points) +
                       " needed): the images share too little texture, or the rig does not "
                       "match them; see " +
                       workspace.LogsDir());
  }
  return report;
}

RigCheckReport CheckRigAgainstFootage(const ColmapWorkspace& workspace,
                                      const RigCheckOptions& options) {
  ExtractAndMatchFeatures(workspace, options);
  return CheckRigPoses(workspace, options);
}

// ---------------------------------------------------------------------------------------------
// Depth and normal maps

namespace {

void PutFloatLE(std::string* out, float value) {
  uint32_t bits;
  std::memcpy(&bits, &value, 4);
  const char bytes[4] = {static_cast<char>(bits & 0xff), static_cast<char>((bits >> 8) & 0xff),
                         static_cast<char>((bits >> 16) & 0xff),
                         static_cast<char>((bits >> 24) & 0xff)};
  out->append(bytes, 4);
}

float GetFloatLE(const unsigned char* p) {
  const uint32_t bits =
      uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
  float value;
  std::memcpy(&value, &bits, 4);
  return value;
}

// Writes a mvs::Mat<float> file: header, then channel-major data; `value(x, y, c)`.
template <typename Value>
void WriteMat(const std::string& path, int width, int height, int channels, Value value) {
  std::string data =
      std::to_string(width) + "&" + std::to_string(height) + "&" + std::to_string(channels) + "&";
  data.reserve(data.size() + size_t(width) * height * channels * 4);
  for (int c = 0; c < channels; ++c) {
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) PutFloatLE(&data, value(x, y, c));
    }
  }
  WriteTextFile(path, data);
}

// Reads a mvs::Mat<float> file: (width, height, channels, channel-major values).
std::vector<float> ReadMat(const std::string& path, int* width, int* height, int* channels) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path + ": the file is missing or unreadable");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  int values[3];
  size_t pos = 0;
  for (int k = 0; k < 3; ++k) {
    const size_t amp = bytes.find('&', pos);
    if (amp == std::string::npos || amp == pos || amp - pos > 9) {
      throw InvalidInput(path + " is not a COLMAP depth or normal map (no W&H&C& header)");
    }
    const std::string field = bytes.substr(pos, amp - pos);
    if (field.find_first_not_of("0123456789") != std::string::npos) {
      throw InvalidInput(path + " is not a COLMAP depth or normal map (header field '" + field +
                         "')");
    }
    values[k] = std::stoi(field);
    pos = amp + 1;
  }
  *width = values[0];
  *height = values[1];
  *channels = values[2];
  const size_t count = size_t(*width) * size_t(*height) * size_t(*channels);
  if (count == 0 || bytes.size() - pos != count * 4) {
    throw InvalidInput(path + ": the header says " + std::to_string(*width) + "x" +
                       std::to_string(*height) + "x" + std::to_string(*channels) +
                       " floats, the "
                       "file holds " +
                       std::to_string(bytes.size() - pos) + " bytes of data");
  }
  std::vector<float> data(count);
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + pos);
  for (size_t i = 0; i < count; ++i) data[i] = GetFloatLE(p + 4 * i);
  return data;
}

}  // namespace

void WriteColmapDepthMap(const std::string& path, const ColmapDepthImage& depth_mm) {
  if (depth_mm.size() == 0) throw InvalidInput("cannot write an empty depth map to " + path);
  WriteMat(path, static_cast<int>(depth_mm.cols()), static_cast<int>(depth_mm.rows()), 1,
           [&](int x, int y, int) {
             const float d = depth_mm(y, x);
             return std::isfinite(d) && d > 0.0f ? d : 0.0f;
           });
}

ColmapDepthImage ReadColmapDepthMap(const std::string& path) {
  int width, height, channels;
  const std::vector<float> data = ReadMat(path, &width, &height, &channels);
  if (channels != 1) {
    throw InvalidInput(path + " has " + std::to_string(channels) +
                       " channels: a depth map has one");
  }
  ColmapDepthImage depth(height, width);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float d = data[size_t(y) * width + x];
      depth(y, x) = d > 0.0f ? d : kNaN;
    }
  }
  return depth;
}

void WriteColmapNormalMap(const std::string& path, const ColmapNormalImage& normals, int width,
                          int height) {
  if (width <= 0 || height <= 0 || normals.rows() != int64_t(width) * height) {
    throw InvalidInput("cannot write the normal map " + path + ": " +
                       std::to_string(normals.rows()) + " normals for " + std::to_string(width) +
                       "x" + std::to_string(height) + " pixels");
  }
  WriteMat(path, width, height, 3, [&](int x, int y, int c) {
    const auto n = normals.row(int64_t(y) * width + x);
    return n.allFinite() ? n(c) : 0.0f;
  });
}

ColmapNormalImage ReadColmapNormalMap(const std::string& path, int* width, int* height) {
  int channels;
  const std::vector<float> data = ReadMat(path, width, height, &channels);
  if (channels != 3) {
    throw InvalidInput(path + " has " + std::to_string(channels) +
                       " channels: a normal map has three");
  }
  const size_t plane = size_t(*width) * *height;
  ColmapNormalImage normals(plane, 3);
  for (size_t i = 0; i < plane; ++i) {
    const Eigen::Vector3f n(data[i], data[plane + i], data[2 * plane + i]);
    if (n.isZero(0.0f)) {
      normals.row(i).setConstant(kNaN);
    } else {
      normals.row(i) = n.transpose();
    }
  }
  return normals;
}

// ---------------------------------------------------------------------------------------------
// Undistortion

namespace {

// The distorted footage pixel (OpenCV convention) that undistorted pixel (x, y) looks at.
Eigen::Vector2d DistortedPixelOf(const Camera& camera, int x, int y) {
  const Eigen::Vector2d n((x - camera.K(0, 2)) / camera.K(0, 0),
                          (y - camera.K(1, 2)) / camera.K(1, 1));
  return camera.NormalizedToPixel(n);
}

}  // namespace

Image UndistortFootage(const Camera& camera, const Image& image) {
  camera.Check();
  if (image.width != camera.width || image.height != camera.height) {
    throw InvalidInput("the image of camera " + camera.name + " is " + std::to_string(image.width) +
                       "x" + std::to_string(image.height) + ", the camera's size is " +
                       std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  Image out(camera.width, camera.height);
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Eigen::Vector2d p = DistortedPixelOf(camera, x, y);
      if (!p.allFinite()) continue;
      const double fx = std::floor(p.x()), fy = std::floor(p.y());
      const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
      if (x0 < 0 || y0 < 0 || x0 + 1 >= image.width || y0 + 1 >= image.height) continue;
      const double a = p.x() - fx, b = p.y() - fy;
      const Rgb c00 = image.At(x0, y0), c10 = image.At(x0 + 1, y0);
      const Rgb c01 = image.At(x0, y0 + 1), c11 = image.At(x0 + 1, y0 + 1);
      Rgb c;
      for (int k = 0; k < 3; ++k) {
        const double v = (1 - a) * (1 - b) * c00[k] + a * (1 - b) * c10[k] + (1 - a) * b * c01[k] +
                         a * b * c11[k];
        c[k] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
      out.Set(x, y, c);
    }
  }
  return out;
}

ColmapDepthImage UndistortFootageDepth(const Camera& camera, const std::vector<float>& depth_mm,
                                       double max_step_mm) {
  camera.Check();
  const int W = camera.width, H = camera.height;
  if (depth_mm.size() != size_t(W) * H) {
    throw InvalidInput("the depth map of camera " + camera.name + " has " +
                       std::to_string(depth_mm.size()) + " pixels, the camera has " +
                       std::to_string(size_t(W) * H));
  }
  if (!(max_step_mm > 0.0)) {
    throw InvalidInput("UndistortFootageDepth: max_step_mm must be positive, got " +
                       FormatNumber(max_step_mm));
  }
  ColmapDepthImage out = ColmapDepthImage::Constant(H, W, kNaN);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector2d p = DistortedPixelOf(camera, x, y);
      if (!p.allFinite()) continue;
      const double fx = std::floor(p.x()), fy = std::floor(p.y());
      const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
      if (x0 < 0 || y0 < 0 || x0 + 1 >= W || y0 + 1 >= H) continue;
      const double a = p.x() - fx, b = p.y() - fy;
      const double d00 = depth_mm[size_t(y0) * W + x0], d10 = depth_mm[size_t(y0) * W + x0 + 1];
      const double d01 = depth_mm[size_t(y0 + 1) * W + x0];
      const double d11 = depth_mm[size_t(y0 + 1) * W + x0 + 1];
      const double lo = std::min({d00, d10, d01, d11}), hi = std::max({d00, d10, d01, d11});
      // NaN compares false: a missing neighbour leaves the pixel missing.
      if (!(hi - lo <= max_step_mm) || !std::isfinite(lo) || !std::isfinite(hi)) continue;
      out(y, x) = static_cast<float>((1 - a) * (1 - b) * d00 + a * (1 - b) * d10 +
                                     (1 - a) * b * d01 + a * b * d11);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Dense workspace

void DenseWorkspaceOptions::Check() const {
  if (overlap_step_px < 1 || overlap_step_px > 256) {
    throw InvalidInput("DenseWorkspaceOptions.overlap_step_px must be in [1, 256], got " +
                       std::to_string(overlap_step_px));
  }
  if (!(overlap_depth_tolerance > 0.0 && overlap_depth_tolerance < 1.0)) {
    throw InvalidInput("DenseWorkspaceOptions.overlap_depth_tolerance must be in (0, 1), got " +
                       FormatNumber(overlap_depth_tolerance));
  }
}

void WriteDenseWorkspace(const std::string& dense_dir, const std::vector<DenseView>& views,
                         const DenseWorkspaceOptions& options) {
  options.Check();
  if (views.size() < 2) {
    throw InvalidInput("a dense workspace needs at least two views, got " +
                       std::to_string(views.size()));
  }
  std::set<std::string> names;
  for (const DenseView& v : views) {
    const Camera& c = v.camera;
    c.Check();
    if (!c.distortion.isZero(0.0)) {
      throw InvalidInput("dense view " + c.name +
                         " has lens distortion: the dense workspace "
                         "holds undistorted views (UndistortFootage, UndistortFootageDepth)");
    }
    if (!names.insert(c.name).second) {
      throw InvalidInput("dense view name " + c.name + " is repeated");
    }
    if (v.image.width != c.width || v.image.height != c.height || v.depth_mm.cols() != c.width ||
        v.depth_mm.rows() != c.height || v.normals.rows() != int64_t(c.width) * c.height) {
      throw InvalidInput("dense view " + c.name +
                         ": the image, depth map and normal map must "
                         "all be " +
                         std::to_string(c.width) + "x" + std::to_string(c.height));
    }
  }

  // Overlap points: samples of each depth map that other views see at the same depth.
  ColmapModel model;
  const int n = static_cast<int>(views.size());
  for (int i = 0; i < n; ++i) {
    ColmapCamera camera;
    camera.camera_id = i + 1;
    camera.model = "PINHOLE";
    camera.width = views[i].camera.width;
    camera.height = views[i].camera.height;
    const Eigen::Matrix3d& K = views[i].camera.K;
    // OpenCV's principal point unchanged: COLMAP's dense stereo maps pixel (col, row) through
    // K^-1 (col, row, 1) (see the top of colmap.h).
    camera.params = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
    model.cameras.push_back(camera);
    ColmapImage image;
    image.image_id = i + 1;
    image.camera_id = i + 1;
    image.name = views[i].camera.name + ".png";
    image.qvec = QuaternionOf(views[i].camera.R);
    image.tvec = views[i].camera.t;
    model.images.push_back(std::move(image));
  }
  std::vector<std::vector<int>> shared(n, std::vector<int>(n, 0));
  for (int i = 0; i < n; ++i) {
    const Camera& ci = views[i].camera;
    for (int y = options.overlap_step_px / 2; y < ci.height; y += options.overlap_step_px) {
      for (int x = options.overlap_step_px / 2; x < ci.width; x += options.overlap_step_px) {
        const float z = views[i].depth_mm(y, x);
        if (!(z > 0.0f) || !std::isfinite(z)) continue;
        const Eigen::Vector3d in_camera(z * (x - ci.K(0, 2)) / ci.K(0, 0),
                                        z * (y - ci.K(1, 2)) / ci.K(1, 1), z);
        const Eigen::Vector3d world = ci.R.transpose() * (in_camera - ci.t);
        std::vector<std::pair<int, Eigen::Vector2d>> seen = {{i, Eigen::Vector2d(x, y)}};
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          const Camera& cj = views[j].camera;
          const Eigen::Vector3d pj = cj.PointInCamera(world);
          if (!(pj.z() > 0.0)) continue;
          const Eigen::Vector2d px(cj.K(0, 0) * pj.x() / pj.z() + cj.K(0, 2),
                                   cj.K(1, 1) * pj.y() / pj.z() + cj.K(1, 2));
          const int u = static_cast<int>(std::lround(px.x()));
          const int v = static_cast<int>(std::lround(px.y()));
          if (u < 0 || v < 0 || u >= cj.width || v >= cj.height) continue;
          const float zj = views[j].depth_mm(v, u);
          if (!std::isfinite(zj) || std::abs(zj - pj.z()) > options.overlap_depth_tolerance * zj) {
            continue;
          }
          seen.emplace_back(j, px);
        }
        if (seen.size() < 2) continue;
        ColmapPoint3D point;
        point.point3d_id = static_cast<int64_t>(model.points3d.size()) + 1;
        point.xyz = world;
        point.error = 0.0;
        for (const auto& [j, px] : seen) {
          ColmapImage& image = model.images[j];
          point.track.push_back({image.image_id, static_cast<int>(image.points2d.size())});
          image.points2d.push_back({px, point.point3d_id});
          for (const auto& other : seen) {
            if (other.first != j) ++shared[j][other.first];
          }
        }
        model.points3d.push_back(std::move(point));
      }
    }
  }
  bool any_overlap = false;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) any_overlap = any_overlap || shared[i][j] > 0;
  }
  if (!any_overlap) {
    throw InvalidInput(
        "the dense views do not overlap: no depth-map sample of one view is seen "
        "at the same depth by another (check the poses and depth maps)");
  }

  MakeDirectories(dense_dir);
  for (const char* old : {"images", "sparse", "stereo", "fused.ply", "fused.ply.vis"}) {
    RemovePath(dense_dir + "/" + old);
  }
  for (const char* sub : {"images", "sparse", "stereo/depth_maps", "stereo/normal_maps"}) {
    MakeDirectories(dense_dir + "/" + sub);
  }
  WriteColmapTextModel(dense_dir + "/sparse", model);
  std::string patch_match, fusion;
  for (int i = 0; i < n; ++i) {
    const std::string name = views[i].camera.name + ".png";
    WritePng(dense_dir + "/images/" + name, views[i].image);
    WriteColmapDepthMap(dense_dir + "/stereo/depth_maps/" + name + ".geometric.bin",
                        views[i].depth_mm);
    WriteColmapNormalMap(dense_dir + "/stereo/normal_maps/" + name + ".geometric.bin",
                         views[i].normals, views[i].camera.width, views[i].camera.height);
    // patch-match.cfg: the image, then its source images by decreasing overlap.
    std::vector<std::pair<int, int>> sources;
    for (int j = 0; j < n; ++j) {
      if (shared[i][j] > 0) sources.emplace_back(-shared[i][j], j);
    }
    std::sort(sources.begin(), sources.end());
    std::string list;
    for (const auto& [count, j] : sources) {
      list += (list.empty() ? "" : ", ") + views[j].camera.name + ".png";
    }
    patch_match += name + "\n" + (list.empty() ? "__auto__, 20" : list) + "\n";
    fusion += name + "\n";
  }
  WriteTextFile(dense_dir + "/stereo/patch-match.cfg", patch_match);
  WriteTextFile(dense_dir + "/stereo/fusion.cfg", fusion);
}

// ---------------------------------------------------------------------------------------------
// Fusion and meshing

void FusionOptions::Check() const {
  if (min_num_pixels < 1) {
    throw InvalidInput("FusionOptions.min_num_pixels must be >= 1, got " +
                       std::to_string(min_num_pixels));
  }
  if (!(max_reproj_error_px > 0.0) || !std::isfinite(max_reproj_error_px)) {
    throw InvalidInput("FusionOptions.max_reproj_error_px must be positive, got " +
                       FormatNumber(max_reproj_error_px));
  }
  if (!(max_depth_error > 0.0 && max_depth_error < 1.0)) {
    throw InvalidInput("FusionOptions.max_depth_error must be in (0, 1), got " +
                       FormatNumber(max_depth_error));
  }
  if (!(max_normal_error_deg > 0.0 && max_normal_error_deg <= 180.0)) {
    throw InvalidInput("FusionOptions.max_normal_error_deg must be in (0, 180], got " +
                       FormatNumber(max_normal_error_deg));
  }
  if (num_threads == 0 || num_threads < -1) {
    throw InvalidInput("FusionOptions.num_threads must be -1 (all cores) or positive, got " +
                       std::to_string(num_threads));
  }
  run.Check();
}

void PoissonOptions::Check() const {
  if (depth < 1 || depth > 16) {
    throw InvalidInput("PoissonOptions.depth must be in [1, 16], got " + std::to_string(depth));
  }
  if (!(trim >= 0.0) || !std::isfinite(trim)) {
    throw InvalidInput("PoissonOptions.trim must be >= 0, got " + FormatNumber(trim));
  }
  if (num_threads == 0 || num_threads < -1) {
    throw InvalidInput("PoissonOptions.num_threads must be -1 (all cores) or positive, got " +
                       std::to_string(num_threads));
  }
  run.Check();
}

namespace {

std::string ReadFileBytes(const std::string& path) {
  RequireRegularFile(path, "");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path + ": the file is missing or unreadable");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// Number of vertices and faces a PLY header declares (for checking COLMAP's outputs).
std::pair<int64_t, int64_t> PlyCounts(const std::string& path) {
  const std::string bytes = ReadFileBytes(path);
  const PlyHeader header = ParsePlyHeader(bytes.data(), bytes.size(), path);
  const PlyElement* vertex = header.Find("vertex");
  const PlyElement* face = header.Find("face");
  return {vertex ? vertex->count : 0, face ? face->count : 0};
}

// Rewrites a PLY without its header's comment lines: PoissonRecon writes its timings, memory and
// the (temporary) file names there, which would make the same mesh differ from run to run.
void RemovePlyComments(const std::string& path) {
  const std::string bytes = ReadFileBytes(path);
  const PlyHeader header = ParsePlyHeader(bytes.data(), bytes.size(), path);
  if (header.comments.empty()) return;
  std::string text;
  std::istringstream lines(bytes.substr(0, header.body_offset));
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("comment", 0) == 0 || line.rfind("obj_info", 0) == 0) continue;
    text += line + "\n";
  }
  WriteTextAtomically(path, text + bytes.substr(header.body_offset));
}

}  // namespace

FusedPoints ReadFusedPly(const std::string& path) {
  // core/ply.h checks the whole file against its header before anything is read.
  const std::string bytes = ReadFileBytes(path);
  const PlyHeader header = ParsePlyHeader(bytes.data(), bytes.size(), path);
  PlyMeshRequirements requirements;
  requirements.faces = false;
  CheckPlyBody(bytes.data(), bytes.size(), header, path, requirements);
  const PlyElement& element = *header.Find("vertex");
  const std::vector<double> values =
      ReadPlyScalars(bytes.data(), bytes.size(), header, "vertex", path);
  const size_t stride = element.properties.size();
  auto column = [&](const char* name) { return element.Find(name); };
  const int x = column("x"), y = column("y"), z = column("z");
  const bool has_normals = column("nx") >= 0 && column("ny") >= 0 && column("nz") >= 0;
  const bool has_colors = column("red") >= 0 && column("green") >= 0 && column("blue") >= 0;
  FusedPoints points;
  const int64_t n = element.count;
  points.positions_mm.resize(n, 3);
  points.normals = PositionsD::Zero(n, 3);
  points.colors.assign(static_cast<size_t>(n), Rgb{0, 0, 0});
  for (int64_t v = 0; v < n; ++v) {
    const double* row = values.data() + static_cast<size_t>(v) * stride;
    points.positions_mm.row(v) << row[x], row[y], row[z];
    if (has_normals) {
      points.normals.row(v) << row[column("nx")], row[column("ny")], row[column("nz")];
    }
    if (has_colors) {
      points.colors[static_cast<size_t>(v)] = {
          static_cast<uint8_t>(std::clamp(row[column("red")], 0.0, 255.0)),
          static_cast<uint8_t>(std::clamp(row[column("green")], 0.0, 255.0)),
          static_cast<uint8_t>(std::clamp(row[column("blue")], 0.0, 255.0))};
    }
  }
  return points;
}

std::string RunStereoFusion(const std::string& dense_dir, const FusionOptions& options) {
  options.Check();
  if (!FileExists(dense_dir + "/stereo/fusion.cfg")) {
    throw InvalidInput(dense_dir +
                       " is not a dense workspace (stereo/fusion.cfg is missing): "
                       "write it with WriteDenseWorkspace");
  }
  const std::string logs_dir = dense_dir + "/logs";
  MakeDirectories(logs_dir);
  const std::string output = dense_dir + "/fused.ply";
  // COLMAP writes the PLY and its .vis file in place: write under a temporary name, then rename.
  const std::string tmp = TemporaryPathFor(output);
  const std::string log = logs_dir + "/stereo_fusion.log";
  try {
    RunColmap("stereo_fusion",
              {{"workspace_path", dense_dir},
               {"workspace_format", "COLMAP"},
               {"input_type", "geometric"},
               {"output_type", "PLY"},
               {"output_path", tmp},
               {"StereoFusion.num_threads", std::to_string(options.num_threads)},
               {"StereoFusion.min_num_pixels", std::to_string(options.min_num_pixels)},
               {"StereoFusion.max_reproj_error", Num(options.max_reproj_error_px)},
               {"StereoFusion.max_depth_error", Num(options.max_depth_error)},
               {"StereoFusion.max_normal_error", Num(options.max_normal_error_deg)}},
              log, options.run);
    if (PlyCounts(tmp).first == 0) {
      throw ExternalToolError("stereo_fusion fused no point in " + dense_dir +
                              ": the depth maps of overlapping views disagree (check poses, "
                              "depth units and normals); see " +
                              log);
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fs::remove(tmp + ".vis", ignored);
    throw;
  }
  std::error_code ec;
  fs::rename(tmp, output, ec);
  if (!ec) fs::rename(tmp + ".vis", output + ".vis", ec);
  if (ec) throw IoError("cannot write " + output + ": " + ec.message());
  return output;
}

void RunPoissonMesher(const std::string& fused_ply, const std::string& mesh_ply,
                      const PoissonOptions& options) {
  options.Check();
  if (!FileExists(fused_ply)) throw IoError("cannot read " + fused_ply + ": the file is missing");
  const fs::path parent = fs::path(mesh_ply).parent_path();
  if (!parent.empty() && !fs::is_directory(parent)) {
    throw IoError("cannot write " + mesh_ply + ": folder " + parent.string() + " does not exist");
  }
  const fs::path input_parent = fs::path(fused_ply).parent_path();
  const std::string logs_dir = (input_parent.empty() ? fs::path("logs") : input_parent / "logs");
  MakeDirectories(logs_dir);
  const std::string log = logs_dir + "/poisson_mesher.log";
  WriteAtomicallyViaPath(mesh_ply, [&](const std::string& tmp) {
    RunColmap("poisson_mesher",
              {{"input_path", fused_ply},
               {"output_path", tmp},
               {"PoissonMeshing.depth", std::to_string(options.depth)},
               {"PoissonMeshing.trim", Num(options.trim)},
               {"PoissonMeshing.num_threads", std::to_string(options.num_threads)}},
              log, options.run);
    if (!FileExists(tmp)) {
      throw ExternalToolError("poisson_mesher wrote no mesh for " + fused_ply + "; see " + log);
    }
    if (PlyCounts(tmp).second == 0) {
      throw ExternalToolError("poisson_mesher gave a mesh without faces for " + fused_ply +
                              " (depth " + std::to_string(options.depth) + ", trim " +
                              FormatNumber(options.trim) + "): lower the depth or the trim; see " +
                              log);
    }
    RemovePlyComments(tmp);
  });
}

}  // namespace facecap
