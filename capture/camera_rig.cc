#include "capture/camera_rig.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "core/seeded_random.h"
#include "core/yaml_config.h"

namespace facecap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxImageSide = 16384;


// Uniform in [-limit, limit].
double Symmetric(std::mt19937& random, double limit) {
  return (2.0 * Uniform01(random) - 1.0) * limit;
}

// Distorted normalised coordinates of undistorted normalised (x, y), and optionally the 2 x 2
// Jacobian.
Eigen::Vector2d Distort(const Eigen::Matrix<double, 5, 1>& d, const Eigen::Vector2d& xy,
                        Eigen::Matrix2d* jacobian = nullptr) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3], k3 = d[4];
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const Eigen::Vector2d out(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  if (jacobian) {
    const double dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);  // d radial / d r^2
    (*jacobian)(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
    (*jacobian)(0, 1) = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 0) = (*jacobian)(0, 1);
    (*jacobian)(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return out;
}

// Reads a matrix under `key` of `node` with one of the accepted shapes (rows x cols), as doubles.
// Readers of rig.yaml's nodes (yaml-cpp; the document's shape was checked by CheckRigDocument).
Eigen::MatrixXd ReadMatrix(const YAML::Node& node, const std::string& key,
                           const std::vector<std::pair<int, int>>& shapes,
                           const std::string& where) {
  const YAML::Node entry = node[key];
  if (!entry) throw InvalidInput(where + ": key " + key + " is missing");
  if (!entry.IsMap() || entry.Tag().find("opencv-matrix") == std::string::npos) {
    throw InvalidInput(where + ": key " + key + " is not an OpenCV matrix (!!opencv-matrix)");
  }
  const int rows = entry["rows"].as<int>(), cols = entry["cols"].as<int>();
  bool shape_ok = false;
  std::string expected;
  for (const auto& [r, c] : shapes) {
    shape_ok = shape_ok || (rows == r && cols == c);
    expected += (expected.empty() ? "" : " or ") + std::to_string(r) + "x" + std::to_string(c);
  }
  if (!shape_ok) {
    throw InvalidInput(where + ": key " + key + " must be a " + expected + " matrix, got " +
                       std::to_string(rows) + "x" + std::to_string(cols));
  }
  Eigen::MatrixXd out(rows, cols);
  const YAML::Node data = entry["data"];
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) out(r, c) = std::strtod(data[r * cols + c].Scalar().c_str(), nullptr);
  }
  return out;
}

int ReadInt(const YAML::Node& node, const std::string& key, const std::string& where) {
  const YAML::Node entry = node[key];
  if (!entry) throw InvalidInput(where + ": key " + key + " is missing");
  const std::string text = entry.IsScalar() ? entry.Scalar() : std::string();
  const size_t sign = !text.empty() && text[0] == '-' ? 1 : 0;
  if (text.size() == sign || text.size() > 9 + sign ||
      text.find_first_not_of("0123456789", sign) != std::string::npos) {
    throw InvalidInput(where + ": key " + key + " must be an integer");
  }
  return std::stoi(text);
}

std::string ReadString(const YAML::Node& node, const std::string& key, const std::string& where) {
  const YAML::Node entry = node[key];
  if (!entry) throw InvalidInput(where + ": key " + key + " is missing");
  if (!entry.IsScalar()) throw InvalidInput(where + ": key " + key + " must be a string");
  return entry.Scalar();
}

template <typename Derived>
cv::Mat ToMat(const Eigen::MatrixBase<Derived>& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

// cam_from_world rotation of a camera at `center` whose optical axis points along `forward`,
// with the image's down direction as close as possible to the world's -y.
Eigen::Matrix3d LookRotation(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

}  // namespace

Eigen::Vector2d Camera::NormalizedToPixel(const Eigen::Vector2d& normalized) const {
  const Eigen::Vector2d d = Distort(distortion, normalized);
  return Eigen::Vector2d(K(0, 0) * d.x() + K(0, 2), K(1, 1) * d.y() + K(1, 2));
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& point_in_world) const {
  const Eigen::Vector3d p = PointInCamera(point_in_world);
  if (!(p.z() > 0.0)) return Eigen::Vector2d(kNaN, kNaN);
  return NormalizedToPixel(Eigen::Vector2d(p.x() / p.z(), p.y() / p.z()));
}

Eigen::Vector2d Camera::PixelToNormalized(const Eigen::Vector2d& pixel) const {
  // The distorted normalised coordinates are the natural first guess.
  return PixelToNormalized(
      pixel, Eigen::Vector2d((pixel.x() - K(0, 2)) / K(0, 0), (pixel.y() - K(1, 2)) / K(1, 1)));
}

Eigen::Vector2d Camera::PixelToNormalized(const Eigen::Vector2d& pixel,
                                          const Eigen::Vector2d& initial_guess) const {
  const Eigen::Vector2d target((pixel.x() - K(0, 2)) / K(0, 0), (pixel.y() - K(1, 2)) / K(1, 1));
  Eigen::Vector2d xy = initial_guess.allFinite() ? initial_guess : target;
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d residual = Distort(distortion, xy, &jacobian) - target;
    const double det = jacobian.determinant();
    if (!(det > 1e-9)) break;  // folded or degenerate: no unique inverse here
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    xy -= step;
    if (!xy.allFinite()) break;
    if (step.norm() < 1e-14 * (1.0 + xy.norm())) {
      if ((Distort(distortion, xy) - target).norm() < 1e-10) return xy;
      break;
    }
  }
  if ((Distort(distortion, xy) - target).norm() < 1e-10) return xy;
  return Eigen::Vector2d(kNaN, kNaN);
}

void Camera::Check() const {
  const std::string where = "camera " + (name.empty() ? std::string("(unnamed)") : name) + ": ";
  if (name.empty()) throw InvalidInput("camera name must not be empty");
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide) {
    throw InvalidInput(where + "image size must be within 1.." + std::to_string(kMaxImageSide) +
                       ", got " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (!K.allFinite() || !(K(0, 0) > 0.0) || !(K(1, 1) > 0.0) || K(0, 1) != 0.0 || K(1, 0) != 0.0 ||
      K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0) {
    std::ostringstream k;
    k << K.format(Eigen::IOFormat(10, Eigen::DontAlignCols, " ", "; ", "", "", "[", "]"));
    throw InvalidInput(where + "K must be [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0, got " +
                       k.str());
  }
  if (!distortion.allFinite()) throw InvalidInput(where + "distortion is not finite");
  if (!t.allFinite()) throw InvalidInput(where + "t is not finite");
  if (!R.allFinite() || (R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      R.determinant() < 0.0) {
    throw InvalidInput(where + "R is not a rotation (orthonormal with determinant +1)");
  }
}

void CameraRig::Check() const {
  std::set<std::string> names;
  for (const Camera& camera : cameras) {
    camera.Check();
    if (!names.insert(camera.name).second) {
      throw InvalidInput("camera name " + camera.name + " appears twice in the rig");
    }
  }
}

void WriteRigYaml(const std::string& path, const CameraRig& rig) {
  rig.Check();
  std::string text;
  {
    cv::FileStorage fs(
        ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "length_unit"
       << "mm";
    fs << "camera_count" << static_cast<int>(rig.cameras.size());
    fs << "cameras"
       << "[";
    for (const Camera& camera : rig.cameras) {
      fs << "{";
      fs << "name" << camera.name;
      fs << "image_width" << camera.width;
      fs << "image_height" << camera.height;
      fs << "K" << ToMat(camera.K);
      fs << "distortion" << ToMat(camera.distortion.transpose());
      fs << "R" << ToMat(camera.R);
      fs << "t" << ToMat(camera.t);
      if (camera.reprojection_rms_px >= 0) fs << "reprojection_rms_px" << camera.reprojection_rms_px;
      fs << "}";
    }
    fs << "]";
    text = fs.releaseAndGetString();
  }
  WriteTextAtomically(path, text);
}

namespace {

// The document's shape checked with yaml-cpp before OpenCV's FileStorage reads it: OpenCV
// allocates whatever a matrix's rows x cols say (a damaged "rows:" asked for 48 GB) and
// terminates the process on some malformed documents (found by tests/fuzz/fuzz_rig_yaml.cc).
// Every "!!opencv-matrix" must have whole rows and cols in 0..64, a one-letter dt and exactly
// rows x cols numbers.
YAML::Node CheckRigDocument(const std::string& text, const std::string& path) {
  std::string body = text;
  // OpenCV writes the directive "%YAML:1.0", which is not YAML's "%YAML 1.x": dropped, the line
  // kept so that line numbers stay right.
  if (body.rfind("%YAML:", 0) == 0) body.erase(0, std::min(body.find('\n'), body.size()));
  const YAML::Node root = LoadYamlStrict(path, body);
  if (!root.IsMap()) throw InvalidInput(path + ": expected a map of keys (an OpenCV rig.yaml)");
  // `where` names the node as ReadRigYaml's errors do: "camera 1 (cam01): key t".
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& node,
                                                                       const std::string& where) {
    const std::string line =
        path + ":" + std::to_string(node.Mark().line + 1) + (where.empty() ? "" : ": " + where);
    if (node.IsMap() && node.Tag().find("opencv-matrix") != std::string::npos) {
      auto whole = [&](const char* key) {
        const YAML::Node n = node[key];
        long value = -1;
        if (n && n.IsScalar()) {
          const std::string v = n.Scalar();
          if (!v.empty() && v.size() <= 3 && v.find_first_not_of("0123456789") == std::string::npos) {
            value = std::stol(v);
          }
        }
        if (value < 0 || value > 64) {
          throw InvalidInput(line + ": a matrix's " + key + " must be a whole number from 0 to 64");
        }
        return value;
      };
      const long rows = whole("rows"), cols = whole("cols");
      const YAML::Node dt = node["dt"];
      if (!dt || !dt.IsScalar() || dt.Scalar().size() != 1 ||
          std::string("ucwsifd").find(dt.Scalar()[0]) == std::string::npos) {
        throw InvalidInput(line + ": a matrix's dt must be one of u c w s i f d");
      }
      const YAML::Node data = node["data"];
      if (!data || !data.IsSequence() || static_cast<long>(data.size()) != rows * cols) {
        throw InvalidInput(line + ": a matrix's data must list rows x cols = " +
                           std::to_string(rows * cols) + " numbers");
      }
      for (const YAML::Node& v : data) {
        char* end = nullptr;
        const std::string number = v.IsScalar() ? v.Scalar() : std::string();
        std::strtod(number.c_str(), &end);
        if (number.empty() || end == number.c_str() || *end != '\0') {
          throw InvalidInput(line + ": a matrix's data holds '" + number.substr(0, 20) +
                             "', not a number");
        }
      }
      return;
    }
    if (node.IsMap()) {
      for (const auto& item : node) {
        walk(item.second, (where.empty() ? "" : where + ": ") + "key " + item.first.Scalar());
      }
    } else if (node.IsSequence()) {
      int index = 0;
      for (const auto& item : node) {
        std::string name = "camera " + std::to_string(index++);
        if (item.IsMap() && item["name"] && item["name"].IsScalar()) {
          name += " (" + item["name"].Scalar() + ")";
        }
        walk(item, name);
      }
    }
  };
  walk(root, "");
  return root;
}


}  // namespace

CameraRig ReadRigYaml(const std::string& path) {
  RequireRegularFile(path, "rig file");
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError("cannot open rig file " + path);
    std::ostringstream content;
    content << in.rdbuf();
    text = content.str();
  }
  // Read with yaml-cpp after a strict check of the whole document (CheckRigDocument): OpenCV's
  // FileStorage parser, which wrote the file, loops for ever, terminates the process or
  // allocates gigabytes on some damaged documents (tests/fuzz/fuzz_rig_yaml.cc found them).
  const YAML::Node root = CheckRigDocument(text, path);
  CameraRig rig;
  try {
    const YAML::Node unit = root["length_unit"];
    if (unit && (!unit.IsScalar() || unit.Scalar() != "mm")) {
      throw InvalidInput(path + ": length_unit must be mm");
    }
    const int count = ReadInt(root, "camera_count", path);
    const YAML::Node cameras = root["cameras"];
    if (!cameras || !cameras.IsSequence()) {
      throw InvalidInput(path + ": key cameras is missing or not a sequence");
    }
    if (static_cast<int>(cameras.size()) != count) {
      throw InvalidInput(path + ": camera_count is " + std::to_string(count) + " but " +
                         std::to_string(cameras.size()) + " cameras are listed");
    }
    int index = 0;
    for (const YAML::Node& node : cameras) {
      std::string where = path + ": camera " + std::to_string(index);
      if (!node.IsMap()) throw InvalidInput(where + " is not a map");
      Camera camera;
      camera.name = ReadString(node, "name", where);
      where += " (" + camera.name + ")";
      camera.width = ReadInt(node, "image_width", where);
      camera.height = ReadInt(node, "image_height", where);
      camera.K = ReadMatrix(node, "K", {{3, 3}}, where);
      const Eigen::MatrixXd d = ReadMatrix(node, "distortion", {{1, 5}, {5, 1}}, where);
      for (int i = 0; i < 5; ++i) {
        camera.distortion[i] = d(d.rows() == 1 ? 0 : i, d.rows() == 1 ? i : 0);
      }
      camera.R = ReadMatrix(node, "R", {{3, 3}}, where);
      const Eigen::MatrixXd t = ReadMatrix(node, "t", {{3, 1}, {1, 3}}, where);
      for (int i = 0; i < 3; ++i) camera.t[i] = t(t.rows() == 1 ? 0 : i, t.rows() == 1 ? i : 0);
      const YAML::Node rms = node["reprojection_rms_px"];
      if (rms) {
        char* end = nullptr;
        const std::string text_rms = rms.IsScalar() ? rms.Scalar() : std::string();
        const double value = std::strtod(text_rms.c_str(), &end);
        if (text_rms.empty() || *end != '\0') {
          throw InvalidInput(where + ": reprojection_rms_px must be a number");
        }
        camera.reprojection_rms_px = value;
      }
      try {
        camera.Check();
      } catch (const InvalidInput& e) {
        throw InvalidInput(path + ": " + e.what());
      }
      rig.cameras.push_back(camera);
      ++index;
    }
    rig.Check();
  } catch (const YAML::Exception& e) {
    throw InvalidInput(path + ": " + e.what());
  }
  return rig;
}

void ArcRigOptions::Check() const {
  auto fail = [](const std::string& what) { throw InvalidInput("arc rig option " + what); };
  if (camera_count < 1 || camera_count > 16) {
    fail("camera_count must be in 1..16, got " + std::to_string(camera_count));
  }
  if (width < 32 || height < 32 || width > 4096 || height > 4096) {
    fail("width/height must be in 32..4096, got " + std::to_string(width) + "x" +
         std::to_string(height));
  }
  if (!target_in_world.allFinite()) fail("target_in_world must be finite");
  auto positive = [&](const char* field, double value) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      fail(std::string(field) + " must be positive and finite, got " + FormatNumber(value));
    }
  };
  auto in_range = [&](const char* field, double value, double lo, double hi) {
    if (!(value >= lo && value <= hi)) {
      fail(std::string(field) + " must be in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "], got " +
           FormatNumber(value));
    }
  };
  positive("distance_mm", distance_mm);
  positive("face_height_mm", face_height_mm);
  in_range("face_fill", face_fill, 0.05, 2.0);
  in_range("arc_degrees", arc_degrees, 0.0, 180.0);
  in_range("elevation_degrees", elevation_degrees, -60.0, 60.0);
  in_range("focal_jitter", focal_jitter, 0.0, 0.2);
  in_range("principal_point_jitter", principal_point_jitter, 0.0, 0.2);
  in_range("k1_max", k1_max, 0.0, 0.5);
  in_range("k2_max", k2_max, 0.0, 0.5);
  in_range("tangential_max", tangential_max, 0.0, 0.05);
  in_range("aim_jitter_degrees", aim_jitter_degrees, 0.0, 10.0);
  in_range("roll_jitter_degrees", roll_jitter_degrees, 0.0, 45.0);
}

CameraRig MakeArcRig(const ArcRigOptions& options) {
  options.Check();
  std::mt19937 random(options.seed);
  const double deg = kPi / 180.0;
  const double focal =
      options.face_fill * options.height * options.distance_mm / options.face_height_mm;
  CameraRig rig;
  const int n = options.camera_count;
  for (int i = 0; i < n; ++i) {
    Camera camera;
    char name[16];
    std::snprintf(name, sizeof(name), "cam%02d", i);
    camera.name = name;
    camera.width = options.width;
    camera.height = options.height;

    const double azimuth =
        n == 1 ? 0.0 : (-0.5 + static_cast<double>(i) / (n - 1)) * options.arc_degrees * deg;
    const double elevation =
        n > 4 ? (i % 2 == 0 ? 1.0 : -1.0) * options.elevation_degrees * deg : 0.0;
    const Eigen::Vector3d direction(std::sin(azimuth) * std::cos(elevation), std::sin(elevation),
                                    std::cos(azimuth) * std::cos(elevation));
    const Eigen::Vector3d center = options.target_in_world + options.distance_mm * direction;
    Eigen::Matrix3d R = LookRotation(-direction);
    // Imperfect aim and roll, as a real rig has: small rotations in the camera frame.
    const double aim_x = Symmetric(random, options.aim_jitter_degrees) * deg;
    const double aim_y = Symmetric(random, options.aim_jitter_degrees) * deg;
    const double roll = Symmetric(random, options.roll_jitter_degrees) * deg;
    const Eigen::Matrix3d jitter = (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(aim_y, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(aim_x, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
    R = jitter * R;
    camera.R = R;
    camera.t = -R * center;

    const double fx = focal * (1.0 + Symmetric(random, options.focal_jitter));
    const double fy = fx * (1.0 + Symmetric(random, 0.002));
    const double cx = 0.5 * (options.width - 1) +
                      Symmetric(random, options.principal_point_jitter) * options.width;
    const double cy = 0.5 * (options.height - 1) +
                      Symmetric(random, options.principal_point_jitter) * options.height;
    camera.K << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
    camera.distortion << Symmetric(random, options.k1_max), Symmetric(random, options.k2_max),
        Symmetric(random, options.tangential_max), Symmetric(random, options.tangential_max), 0.0;
    rig.cameras.push_back(camera);
  }
  return rig;
}

}  // namespace facecap
