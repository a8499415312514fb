#include "reconstruct/colmap_dense.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

#include "core/error.h"
#include "core/files.h"
#include "core/ply.h"
#include "reconstruct/colmap_internal.h"
#include "reconstruct/colmap_model.h"

namespace facecap {
namespace fs = std::filesystem;

using colmap_internal::MakeDirectories;
using colmap_internal::Num;
using colmap_internal::QuaternionOf;
using colmap_internal::RemovePath;
using colmap_internal::WriteTextFile;

// ---------------------------------------------------------------------------------------------
// Depth and normal maps

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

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

const OptionTable<DenseWorkspaceOptions>& DenseWorkspaceOptions::Describe() {
  using O = DenseWorkspaceOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("overlap_step_px", &O::overlap_step_px, Between(1, 256),
               "fusion's image overlap: every n-th pixel of each view")
          .Add("overlap_depth_tolerance", &O::overlap_depth_tolerance,
               OptionRange{0, 1, true, true}, "fusion's image overlap: relative depth agreement");
  return table;
}

void DenseWorkspaceOptions::Check() const {
  Describe().CheckRanges(*this, "DenseWorkspaceOptions");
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
    // K^-1 (col, row, 1) (see the top of colmap_dense.h).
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

const OptionTable<FusionOptions>& FusionOptions::Describe() {
  using O = FusionOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_num_pixels", &O::min_num_pixels, Between(1, 1000),
               "a fused point needs this many consistent pixels")
          .Add("max_reproj_error_px", &O::max_reproj_error_px, Above(0, 1000),
               "fusion consistency: reprojection error, px")
          .Add("max_depth_error", &O::max_depth_error, OptionRange{0, 1, true, true},
               "fusion consistency: relative depth error")
          .Add("max_normal_error_deg", &O::max_normal_error_deg, Above(0, 180),
               "fusion consistency: normal angle, degrees")
          .Add("num_threads", &O::num_threads, Between(-1, 1024),
               "fusion threads (-1 = all cores)");
  return table;
}

void FusionOptions::Check() const {
  Describe().CheckRanges(*this, "FusionOptions");
  if (num_threads == 0) {
    throw InvalidInput("FusionOptions.num_threads must be -1 (all cores) or positive, got 0");
  }
  run.Check();
}

const OptionTable<PoissonOptions>& PoissonOptions::Describe() {
  using O = PoissonOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("depth", &O::depth, Between(1, 16), "Poisson octree depth")
          .Add("trim", &O::trim, Between(0, 100), "trimming of low-density surface (0 = none)")
          .Add("num_threads", &O::num_threads, Between(-1, 1024),
               "Poisson threads (-1 = all cores)");
  return table;
}

void PoissonOptions::Check() const {
  Describe().CheckRanges(*this, "PoissonOptions");
  if (num_threads == 0) {
    throw InvalidInput("PoissonOptions.num_threads must be -1 (all cores) or positive, got 0");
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
