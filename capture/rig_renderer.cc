#include "capture/rig_renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"

namespace facecap {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
// Rows of the canvas per rasterisation task.
constexpr int kBandRows = 16;
// Fixed-point subpixel bits of the rasteriser (exact, watertight edge functions in int64).
constexpr int kSubpixelBits = 8;
constexpr double kSubpixel = 1 << kSubpixelBits;
// Vertices farther than this from the canvas (in samples) are not rasterised: keeps the fixed-
// point edge functions far from int64 overflow.
constexpr double kGuardBand = 1 << 22;
// Depth samples farther apart than this lie on different surfaces (no interpolation across).
constexpr float kDepthJumpMm = 5.0f;
// Pixels between evaluations of the (smooth) backdrop.
constexpr int kBackdropStep = 4;


// sRGB 8-bit -> linear light.
const std::array<float, 256>& SrgbToLinearTable() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(SrgbToLinear(i / 255.0));
    return t;
  }();
  return table;
}

// Linear light in [0, 1] -> sRGB 8-bit, tabulated finely enough for 8-bit output.
constexpr int kEncodeSteps = 16384;
const std::vector<uint8_t>& LinearToSrgbTable() {
  static const std::vector<uint8_t> table = [] {
    std::vector<uint8_t> t(kEncodeSteps + 1);
    for (int i = 0; i <= kEncodeSteps; ++i) {
      t[i] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(i / double(kEncodeSteps))));
    }
    return t;
  }();
  return table;
}

inline uint8_t Encode(float linear, const std::vector<uint8_t>& table) {
  if (!(linear > 0.0f)) return 0;
  if (linear >= 1.0f) return 255;
  return table[static_cast<int>(linear * kEncodeSteps + 0.5f)];
}

uint32_t Hash32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// Smooth value noise in 3D, in [-1, 1]: hashed lattice values, trilinear with smoothstep.
double ValueNoise(const Eigen::Vector3d& p, uint32_t seed) {
  const Eigen::Vector3d f = p.array().floor();
  const Eigen::Vector3d t = p - f;
  const Eigen::Vector3d s = t.array() * t.array() * (3.0 - 2.0 * t.array());
  const int x0 = static_cast<int>(f.x()), y0 = static_cast<int>(f.y()),
            z0 = static_cast<int>(f.z());
  auto lattice = [&](int x, int y, int z) {
    const uint32_t h =
        Hash32(static_cast<uint32_t>(x) * 73856093U ^ static_cast<uint32_t>(y) * 19349663U ^
               static_cast<uint32_t>(z) * 83492791U ^ Hash32(seed));
    return h / 2147483647.5 - 1.0;
  };
  double sum = 0.0;
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      for (int dx = 0; dx < 2; ++dx) {
        const double w =
            (dx ? s.x() : 1 - s.x()) * (dy ? s.y() : 1 - s.y()) * (dz ? s.z() : 1 - s.z());
        sum += w * lattice(x0 + dx, y0 + dy, z0 + dz);
      }
    }
  }
  return sum;
}

// The backdrop's sRGB grey-level offset seen along a world direction (unit).
double BackdropOffset(const Eigen::Vector3d& direction, uint32_t seed) {
  // Lattice spacings of about 6, 2.3 and 1 degrees.
  return 0.5 * ValueNoise(direction * 10.0, seed) + 0.3 * ValueNoise(direction * 25.0, seed + 1) +
         0.2 * ValueNoise(direction * 60.0, seed + 2);
}

// Per-vertex data of a render in canvas coordinates.
struct ProjectedVertex {
  double x, y;     // canvas sample coordinates
  int64_t fx, fy;  // fixed point
  float w;         // 1 / z
  float uw, vw;    // u / z, v / z
  float front[3];  // irradiance of the front side / z
  float back[3];   // irradiance of the back side / z
  float spec[3];   // specular radiance (front side) / z
  bool valid;
};

// Per vertex, the visibility in [0, 1] of a directional light (towards `to_light`): a shadow map
// of the mesh seen from the light (orthographic, cells of `cell` mm, each holding the height
// along the light of the nearest surface), a vertex counted lit in a cell when it lies within
// `bias` of that surface, averaged over its 3 x 3 cells.
std::vector<float> ShadowMapVisibility(const PositionsD& positions, const Triangles& triangles,
                                   const Eigen::Vector3d& to_light, double cell, double bias) {
  const Eigen::Vector3d d = to_light.normalized();
  const Eigen::Vector3d helper =
      std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d a = d.cross(helper).normalized();
  const Eigen::Vector3d b = d.cross(a);
  const Eigen::Index V = positions.rows();
  Eigen::Matrix<double, Eigen::Dynamic, 3> q(V, 3);  // (grid x, grid y, height towards the light)
  Eigen::Vector2d lo(kInf, kInf), hi(-kInf, -kInf);
  for (Eigen::Index v = 0; v < V; ++v) {
    const Eigen::Vector3d p = positions.row(v).transpose();
    q(v, 0) = p.dot(a) / cell;
    q(v, 1) = p.dot(b) / cell;
    q(v, 2) = p.dot(d);
    lo = lo.cwiseMin(q.row(v).head<2>().transpose());
    hi = hi.cwiseMax(q.row(v).head<2>().transpose());
  }
  std::vector<float> visibility(V, 1.0f);
  if (V == 0 || !(hi - lo).allFinite()) return visibility;
  const int width = static_cast<int>(std::ceil(hi.x() - lo.x())) + 3;
  const int height = static_cast<int>(std::ceil(hi.y() - lo.y())) + 3;
  if (static_cast<double>(width) * height > 64e6) return visibility;  // a mesh far too large
  for (Eigen::Index v = 0; v < V; ++v) {
    q(v, 0) -= lo.x() - 1.0;
    q(v, 1) -= lo.y() - 1.0;
  }
  std::vector<float> map(static_cast<size_t>(width) * height, -kInf);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const Eigen::Vector3d p0 = q.row(triangles(f, 0)).transpose();
    const Eigen::Vector3d p1 = q.row(triangles(f, 1)).transpose();
    const Eigen::Vector3d p2 = q.row(triangles(f, 2)).transpose();
    const double det = (p1.x() - p0.x()) * (p2.y() - p0.y()) - (p2.x() - p0.x()) * (p1.y() - p0.y());
    if (std::abs(det) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.x(), p1.x(), p2.x()}))));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({p0.x(), p1.x(), p2.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.y(), p1.y(), p2.y()}))));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({p0.y(), p1.y(), p2.y()}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        // The cell's centre, with a margin so that thin triangles still mark the cells they cross.
        const double cx = x + 0.5, cy = y + 0.5;
        const double l1 = ((cx - p0.x()) * (p2.y() - p0.y()) - (p2.x() - p0.x()) * (cy - p0.y())) / det;
        const double l2 = ((p1.x() - p0.x()) * (cy - p0.y()) - (cx - p0.x()) * (p1.y() - p0.y())) / det;
        const double l0 = 1.0 - l1 - l2;
        constexpr double kMargin = -0.05;
        if (l0 < kMargin || l1 < kMargin || l2 < kMargin) continue;
        const float h = static_cast<float>(l0 * p0.z() + l1 * p1.z() + l2 * p2.z());
        float& m = map[static_cast<size_t>(y) * width + x];
        if (h > m) m = h;
      }
    }
  }
  for (Eigen::Index v = 0; v < V; ++v) {
    const int cx = static_cast<int>(q(v, 0)), cy = static_cast<int>(q(v, 1));
    int lit = 0, total = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= width || y >= height) continue;
        const float m = map[static_cast<size_t>(y) * width + x];
        ++total;
        if (!(m > q(v, 2) + bias)) ++lit;  // nothing (or only the vertex's own surface) above
      }
    }
    visibility[v] = total > 0 ? static_cast<float>(lit) / static_cast<float>(total) : 1.0f;
  }
  return visibility;
}

// The canvas and work buffers of one render, reused between renders (see CanvasPool).
struct Canvas {
  int width = 0;
  int height = 0;
  std::vector<float> depth;  // camera z in mm; +inf = nothing drawn
  std::vector<float> rgb;    // linear light, valid where depth is finite
  std::vector<ProjectedVertex> vertices;
  std::vector<std::array<int, 2>> spans;  // first and last band of each triangle
  std::vector<int> band_start, band_triangles, fill;

  void Reset(int w, int h) {
    width = w;
    height = h;
    const size_t n = static_cast<size_t>(w) * h;
    depth.assign(n, kInf);
    if (rgb.size() < n * 3) rgb.resize(n * 3);
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Texture

Texture::Texture(const Image& srgb) {
  if (srgb.width < 1 || srgb.height < 1 ||
      srgb.rgb.size() != static_cast<size_t>(srgb.width) * srgb.height * 3) {
    throw InvalidInput("texture image is empty or its pixel buffer does not match " +
                       std::to_string(srgb.width) + "x" + std::to_string(srgb.height));
  }
  const auto& to_linear = SrgbToLinearTable();
  const auto& encode = LinearToSrgbTable();
  levels_.push_back(srgb);
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const Image& fine = levels_.back();
    Image coarse((fine.width + 1) / 2, (fine.height + 1) / 2);
    tbb::parallel_for(0, coarse.height, [&](int y) {
      for (int x = 0; x < coarse.width; ++x) {
        const int xa = 2 * x, xb = std::min(2 * x + 1, fine.width - 1);
        const int ya = 2 * y, yb = std::min(2 * y + 1, fine.height - 1);
        Rgb out;
        for (int c = 0; c < 3; ++c) {
          const float sum = to_linear[fine.At(xa, ya)[c]] + to_linear[fine.At(xb, ya)[c]] +
                            to_linear[fine.At(xa, yb)[c]] + to_linear[fine.At(xb, yb)[c]];
          out[c] = Encode(0.25f * sum, encode);
        }
        coarse.Set(x, y, out);
      }
    });
    levels_.push_back(std::move(coarse));
  }
}

void Texture::SampleLevel(int level, float u, float v, float* rgb) const {
  const auto& to_linear = SrgbToLinearTable();
  const Image& image = levels_[level];
  const float s = u * image.width - 0.5f;
  const float t = v * image.height - 0.5f;
  const float sf = std::floor(s), tf = std::floor(t);
  const float a = s - sf, b = t - tf;
  const int x0 = std::clamp(static_cast<int>(sf), 0, image.width - 1);
  const int x1 = std::clamp(static_cast<int>(sf) + 1, 0, image.width - 1);
  const int y0 = std::clamp(static_cast<int>(tf), 0, image.height - 1);
  const int y1 = std::clamp(static_cast<int>(tf) + 1, 0, image.height - 1);
  const uint8_t* p00 = &image.rgb[(static_cast<size_t>(y0) * image.width + x0) * 3];
  const uint8_t* p10 = &image.rgb[(static_cast<size_t>(y0) * image.width + x1) * 3];
  const uint8_t* p01 = &image.rgb[(static_cast<size_t>(y1) * image.width + x0) * 3];
  const uint8_t* p11 = &image.rgb[(static_cast<size_t>(y1) * image.width + x1) * 3];
  for (int c = 0; c < 3; ++c) {
    const float top = to_linear[p00[c]] + a * (to_linear[p10[c]] - to_linear[p00[c]]);
    const float bottom = to_linear[p01[c]] + a * (to_linear[p11[c]] - to_linear[p01[c]]);
    rgb[c] = top + b * (bottom - top);
  }
}

Eigen::Vector3f Texture::Sample(float u, float v, float lod) const {
  float rgb[3] = {0, 0, 0};
  if (levels_.empty()) return Eigen::Vector3f::Zero();
  const int last = static_cast<int>(levels_.size()) - 1;
  if (!(lod > 0.0f)) {
    SampleLevel(0, u, v, rgb);
  } else if (lod >= static_cast<float>(last)) {
    SampleLevel(last, u, v, rgb);
  } else {
    const int l0 = static_cast<int>(lod);
    const float f = lod - l0;
    float fine[3], coarse[3];
    SampleLevel(l0, u, v, fine);
    SampleLevel(l0 + 1, u, v, coarse);
    for (int c = 0; c < 3; ++c) rgb[c] = fine[c] + f * (coarse[c] - fine[c]);
  }
  return Eigen::Vector3f(rgb[0], rgb[1], rgb[2]);
}

// ---------------------------------------------------------------------------------------------
// Options and inputs

void TexturedMesh::Check() const {
  const Eigen::Index v = positions_mm.rows();
  if (uv.rows() != v) {
    throw InvalidInput("textured mesh: " + std::to_string(uv.rows()) + " UVs for " +
                       std::to_string(v) + " vertices");
  }
  if (normals.rows() != 0 && normals.rows() != v) {
    throw InvalidInput("textured mesh: " + std::to_string(normals.rows()) + " normals for " +
                       std::to_string(v) + " vertices");
  }
  if (!positions_mm.allFinite()) throw InvalidInput("textured mesh: positions are not finite");
  if (!uv.allFinite()) throw InvalidInput("textured mesh: UVs are not finite");
  if (normals.rows() != 0 && !normals.allFinite()) {
    throw InvalidInput("textured mesh: normals are not finite");
  }
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (triangles(f, k) < 0 || triangles(f, k) >= v) {
        throw InvalidInput("textured mesh: triangle " + std::to_string(f) + " has vertex index " +
                           std::to_string(triangles(f, k)) + ", outside 0.." +
                           std::to_string(v - 1));
      }
    }
  }
}

void RigRenderOptions::Check() const {
  auto fail = [](const std::string& what) { throw InvalidInput("rig render option " + what); };
  if (supersample < 1 || supersample > 4) {
    fail("supersample must be in 1..4, got " + std::to_string(supersample));
  }
  if (!(near_mm > 0.0) || !std::isfinite(near_mm)) {
    fail("near_mm must be positive and finite, got " + FormatNumber(near_mm));
  }
  if (!(backdrop_variation >= 0.0 && backdrop_variation <= 100.0)) {
    fail("backdrop_variation must be in [0, 100], got " + FormatNumber(backdrop_variation));
  }
  if (!(specular >= 0.0 && specular <= 1.0)) {
    fail("specular must be in [0, 1], got " + FormatNumber(specular));
  }
  if (!(specular_exponent >= 1.0 && specular_exponent <= 10000.0)) {
    fail("specular_exponent must be in [1, 10000], got " + FormatNumber(specular_exponent));
  }
  if (!(shadow_cell_mm >= 0.05 && shadow_cell_mm <= 10.0)) {
    fail("shadow_cell_mm must be in [0.05, 10], got " + FormatNumber(shadow_cell_mm));
  }
  if (!(shadow_bias_mm >= 0.0 && shadow_bias_mm <= 20.0)) {
    fail("shadow_bias_mm must be in [0, 20], got " + FormatNumber(shadow_bias_mm));
  }
  lighting.Check();
}

// ---------------------------------------------------------------------------------------------
// Renderer

struct RigRenderer::CameraTables {
  // The supersampled pinhole canvas: sample (i, j) sits at canvas coordinates (i, j), i.e. at
  // pinhole pixel coordinates origin + (i + 0.5) / S - 0.5.
  int canvas_width = 0;
  int canvas_height = 0;
  // The pinhole intrinsics in canvas coordinates.
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // Canvas coordinates of the undistorted output pixel corners (i - 0.5, j - 0.5), i in 0..W,
  // j in 0..H, row-major: (W + 1) * (H + 1) entries.
  std::vector<Eigen::Vector2f> corner_map;
  // The backdrop per output pixel, linear light, W * H * 3.
  std::vector<float> backdrop;
};

// Canvases are large (16 bytes per sample); reusing them saves allocating and faulting in
// ~20 MB per render. A pool, not thread_local storage: a thread waiting inside a TBB loop may
// run another render.
struct RigRenderer::CanvasPool {
  std::mutex mutex;
  std::vector<std::unique_ptr<Canvas>> free;

  std::unique_ptr<Canvas> Acquire() {
    std::lock_guard<std::mutex> lock(mutex);
    if (free.empty()) return std::make_unique<Canvas>();
    std::unique_ptr<Canvas> canvas = std::move(free.back());
    free.pop_back();
    return canvas;
  }
  void Release(std::unique_ptr<Canvas> canvas) {
    std::lock_guard<std::mutex> lock(mutex);
    free.push_back(std::move(canvas));
  }
};

RigRenderer::~RigRenderer() = default;
RigRenderer::RigRenderer(RigRenderer&&) noexcept = default;
RigRenderer& RigRenderer::operator=(RigRenderer&&) noexcept = default;

RigRenderer::RigRenderer(CameraRig rig, const RigRenderOptions& options)
    : rig_(std::move(rig)), options_(options), pool_(std::make_unique<CanvasPool>()) {
  rig_.Check();
  options_.Check();
  const int S = options_.supersample;
  const auto& to_linear = SrgbToLinearTable();
  for (const Camera& camera : rig_.cameras) {
    CameraTables tables;
    const int W = camera.width, H = camera.height;
    std::vector<Eigen::Vector2d> pinhole(static_cast<size_t>(W + 1) * (H + 1));
    tbb::parallel_for(0, H + 1, [&](int j) {
      Eigen::Vector2d n = camera.PixelToNormalized(Eigen::Vector2d(-0.5, j - 0.5));
      for (int i = 0; i <= W; ++i) {
        // Newton starts from the left neighbour's solution: two iterations instead of five.
        n = camera.PixelToNormalized(Eigen::Vector2d(i - 0.5, j - 0.5), n);
        pinhole[static_cast<size_t>(j) * (W + 1) + i] = Eigen::Vector2d(
            camera.K(0, 0) * n.x() + camera.K(0, 2), camera.K(1, 1) * n.y() + camera.K(1, 2));
      }
    });
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    for (const Eigen::Vector2d& p : pinhole) {
      if (!p.allFinite()) {
        throw InvalidInput("camera " + camera.name +
                           ": the lens distortion cannot be inverted over the image (the "
                           "distortion polynomial folds); distortion too strong");
      }
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    // Canvas: pinhole pixels from origin (integer) on, with a sample of margin on each side.
    const Eigen::Vector2d origin = (lo.array() - 1.0).floor();
    tables.canvas_width = static_cast<int>(std::ceil((hi.x() - origin.x() + 1.5) * S));
    tables.canvas_height = static_cast<int>(std::ceil((hi.y() - origin.y() + 1.5) * S));
    if (static_cast<int64_t>(tables.canvas_width) * tables.canvas_height > (int64_t(1) << 28)) {
      throw InvalidInput("camera " + camera.name + ": the undistorted image is too large (" +
                         std::to_string(tables.canvas_width) + "x" +
                         std::to_string(tables.canvas_height) + " samples); distortion too strong");
    }
    tables.fx = camera.K(0, 0) * S;
    tables.fy = camera.K(1, 1) * S;
    tables.cx = (camera.K(0, 2) - origin.x() + 0.5) * S - 0.5;
    tables.cy = (camera.K(1, 2) - origin.y() + 0.5) * S - 0.5;
    tables.corner_map.resize(pinhole.size());
    for (size_t k = 0; k < pinhole.size(); ++k) {
      tables.corner_map[k] = (((pinhole[k] - origin).array() + 0.5) * S - 0.5).cast<float>();
    }
    // The backdrop seen through each output pixel's centre. Its finest detail spans a degree
    // (14 pixels at 640x480), so its offset is evaluated every kBackdropStep pixels and
    // interpolated bilinearly.
    const Eigen::Matrix3d world_from_cam = camera.R.transpose();
    const int gw = (W - 1) / kBackdropStep + 2, gh = (H - 1) / kBackdropStep + 2;
    std::vector<double> grid(static_cast<size_t>(gw) * gh);
    tbb::parallel_for(0, gh, [&](int gy) {
      const int j = std::min(gy * kBackdropStep, H - 1);
      for (int gx = 0; gx < gw; ++gx) {
        const int i = std::min(gx * kBackdropStep, W - 1);
        // The pixel centre's pinhole position: the mean of its corners' (the map is smooth).
        const size_t corner = static_cast<size_t>(j) * (W + 1) + i;
        const Eigen::Vector2d p = 0.25 * (pinhole[corner] + pinhole[corner + 1] +
                                          pinhole[corner + W + 1] + pinhole[corner + W + 2]);
        const Eigen::Vector3d direction =
            (world_from_cam * Eigen::Vector3d((p.x() - camera.K(0, 2)) / camera.K(0, 0),
                                              (p.y() - camera.K(1, 2)) / camera.K(1, 1), 1.0))
                .normalized();
        grid[static_cast<size_t>(gy) * gw + gx] =
            options_.backdrop_variation * BackdropOffset(direction, options_.backdrop_seed) +
            3.0 * direction.y();
      }
    });
    tables.backdrop.resize(static_cast<size_t>(W) * H * 3);
    const Rgb base = options_.backdrop;
    tbb::parallel_for(0, H, [&](int j) {
      const int gy = j / kBackdropStep;
      const double b = static_cast<double>(j - gy * kBackdropStep) / kBackdropStep;
      for (int i = 0; i < W; ++i) {
        const int gx = i / kBackdropStep;
        const double a = static_cast<double>(i - gx * kBackdropStep) / kBackdropStep;
        const double* g = &grid[static_cast<size_t>(gy) * gw + gx];
        const double offset =
            (1 - a) * (1 - b) * g[0] + a * (1 - b) * g[1] + (1 - a) * b * g[gw] + a * b * g[gw + 1];
        for (int c = 0; c < 3; ++c) {
          const double grey = std::clamp(base[c] + offset, 0.0, 255.0);
          const double lo_level = std::floor(grey);
          const int l0 = static_cast<int>(lo_level), l1 = std::min(255, l0 + 1);
          tables.backdrop[(static_cast<size_t>(j) * W + i) * 3 + c] = static_cast<float>(
              to_linear[l0] + (grey - lo_level) * (to_linear[l1] - to_linear[l0]));
        }
      }
    });
    tables_.push_back(std::move(tables));
  }
}

std::vector<std::vector<float>> RigRenderer::LightVisibility(const TexturedMesh& mesh) const {
  std::vector<std::vector<float>> visibility;
  if (!options_.shadows) return visibility;
  for (const DirectionalLight& light : options_.lighting.lights) {
    visibility.push_back(ShadowMapVisibility(mesh.positions_mm, mesh.triangles,
                                             light.direction_to_light, options_.shadow_cell_mm,
                                             options_.shadow_bias_mm));
  }
  return visibility;
}

RenderedFrame RigRenderer::Render(int camera_index, const TexturedMesh& mesh,
                                  const Texture& texture, const SensorOptions& sensor) const {
  if (camera_index < 0 || camera_index >= static_cast<int>(rig_.cameras.size())) {
    throw InvalidInput("camera index " + std::to_string(camera_index) + " is outside the rig (" +
                       std::to_string(rig_.cameras.size()) + " cameras)");
  }
  mesh.Check();
  sensor.Check();
  if (texture.level_count() == 0) throw InvalidInput("render: the texture is empty");
  const Camera& camera = rig_.cameras[camera_index];
  const CameraTables& tables = tables_[camera_index];
  const int S = options_.supersample;
  const int W = camera.width, H = camera.height;

  PositionsD computed_normals;
  if (mesh.normals.rows() == 0) computed_normals = VertexNormals(mesh.triangles, mesh.positions_mm);
  const PositionsD& normals = mesh.normals.rows() == 0 ? computed_normals : mesh.normals;

  // 1. Vertices into the canvas, with their irradiance.
  const Eigen::Index V = mesh.positions_mm.rows();
  const std::vector<DirectionalLight>& lights = options_.lighting.lights;
  // Shadows: the mesh's own visibilities when it carries them, else computed here (empty when
  // shadows are off).
  const std::vector<std::vector<float>> computed_visibility =
      mesh.light_visibility.empty() ? LightVisibility(mesh) : std::vector<std::vector<float>>{};
  const std::vector<std::vector<float>>& visibility =
      options_.shadows && !mesh.light_visibility.empty() ? mesh.light_visibility
                                                          : computed_visibility;
  if (options_.shadows) {
    bool fits = visibility.size() == lights.size();
    for (const std::vector<float>& v : visibility) fits = fits && static_cast<Eigen::Index>(v.size()) == V;
    if (!fits) {
      throw InvalidInput("textured mesh: light_visibility must hold one value per vertex for each of "
                         "the " + std::to_string(lights.size()) + " lights");
    }
  }
  const double specular = options_.specular, exponent = options_.specular_exponent;
  const double lobe = specular * (exponent + 8.0) / (8.0 * 3.14159265358979323846);
  const Eigen::Vector3d eye = camera.Center();
  std::unique_ptr<Canvas> canvas_holder = pool_->Acquire();
  Canvas& canvas = *canvas_holder;
  std::vector<ProjectedVertex>& vertices = canvas.vertices;
  vertices.resize(V);
  const bool two_sided = options_.two_sided;
  tbb::parallel_for(
      tbb::blocked_range<Eigen::Index>(0, V, 1024),
      [&](const tbb::blocked_range<Eigen::Index>& range) {
        for (Eigen::Index v = range.begin(); v < range.end(); ++v) {
          ProjectedVertex& out = vertices[v];
          const Eigen::Vector3d p = camera.PointInCamera(mesh.positions_mm.row(v).transpose());
          out.valid = p.z() >= options_.near_mm;
          if (!out.valid) continue;
          const double w = 1.0 / p.z();
          out.x = tables.fx * p.x() * w + tables.cx;
          out.y = tables.fy * p.y() * w + tables.cy;
          if (std::abs(out.x) > kGuardBand || std::abs(out.y) > kGuardBand) {
            out.valid = false;
            continue;
          }
          out.fx = std::llround(out.x * kSubpixel);
          out.fy = std::llround(out.y * kSubpixel);
          out.w = static_cast<float>(w);
          out.uw = static_cast<float>(mesh.uv(v, 0) * w);
          out.vw = static_cast<float>(mesh.uv(v, 1) * w);
          const Eigen::Vector3d n = normals.row(v).transpose();
          Eigen::Vector3d front, spec = Eigen::Vector3d::Zero();
          if (visibility.empty() && specular == 0.0) {
            front = options_.lighting.Irradiance(n);
          } else {
            front = options_.lighting.ambient;
            const Eigen::Vector3d to_eye =
                (eye - mesh.positions_mm.row(v).transpose()).normalized();
            for (size_t l = 0; l < lights.size(); ++l) {
              const Eigen::Vector3d to_light = lights[l].direction_to_light.normalized();
              const double cosine = n.dot(to_light);
              if (!(cosine > 0.0)) continue;
              const double seen = visibility.empty() ? 1.0 : visibility[l][v];
              front += seen * cosine * lights[l].irradiance;
              if (specular > 0.0 && n.dot(to_eye) > 0.0) {
                const double nh = std::max(0.0, n.dot((to_light + to_eye).normalized()));
                spec += seen * lobe * std::pow(nh, exponent) * cosine * lights[l].irradiance;
              }
            }
          }
          const Eigen::Vector3d back = two_sided ? options_.lighting.Irradiance(-n) : front;
          for (int c = 0; c < 3; ++c) {
            out.front[c] = static_cast<float>(front[c] * w);
            out.back[c] = static_cast<float>(back[c] * w);
            out.spec[c] = static_cast<float>(spec[c] * w);
          }
        }
      });

  // 2. Bin triangles by bands of canvas rows (in triangle order, so that every sample sees the
  // triangles in the same order whatever the threading: ties in depth resolve identically).
  const int CW = tables.canvas_width, CH = tables.canvas_height;
  const int band_count = (CH + kBandRows - 1) / kBandRows;
  const Eigen::Index F = mesh.triangles.rows();
  std::vector<int>& band_start = canvas.band_start;
  band_start.assign(band_count + 1, 0);
  std::vector<std::array<int, 2>>& spans = canvas.spans;
  spans.assign(F, {1, 0});
  for (Eigen::Index f = 0; f < F; ++f) {
    const ProjectedVertex& a = vertices[mesh.triangles(f, 0)];
    const ProjectedVertex& b = vertices[mesh.triangles(f, 1)];
    const ProjectedVertex& c = vertices[mesh.triangles(f, 2)];
    if (!a.valid || !b.valid || !c.valid) continue;
    const double ymin = std::min({a.y, b.y, c.y}), ymax = std::max({a.y, b.y, c.y});
    const double xmin = std::min({a.x, b.x, c.x}), xmax = std::max({a.x, b.x, c.x});
    if (ymax < 0 || ymin > CH - 1 || xmax < 0 || xmin > CW - 1) continue;
    const int r0 = std::max(0, static_cast<int>(std::ceil(ymin)));
    const int r1 = std::min(CH - 1, static_cast<int>(std::floor(ymax)));
    if (r0 > r1) continue;
    spans[f] = {r0 / kBandRows, r1 / kBandRows};
    for (int band = spans[f][0]; band <= spans[f][1]; ++band) ++band_start[band + 1];
  }
  for (int band = 0; band < band_count; ++band) band_start[band + 1] += band_start[band];
  std::vector<int>& band_triangles = canvas.band_triangles;
  band_triangles.resize(band_start[band_count]);
  {
    std::vector<int>& fill = canvas.fill;
    fill.assign(band_start.begin(), band_start.end() - 1);
    for (Eigen::Index f = 0; f < F; ++f) {
      for (int band = spans[f][0]; band <= spans[f][1]; ++band) {
        band_triangles[fill[band]++] = static_cast<int>(f);
      }
    }
  }

  // 3. Rasterise each band.
  canvas.Reset(CW, CH);
  float* const depth = canvas.depth.data();
  float* const colour = canvas.rgb.data();
  const float texture_width = static_cast<float>(texture.width());
  const float texture_height = static_cast<float>(texture.height());
  tbb::parallel_for(0, band_count, [&](int band) {
    const int band_r0 = band * kBandRows;
    const int band_r1 = std::min(CH - 1, band_r0 + kBandRows - 1);
    for (int k = band_start[band]; k < band_start[band + 1]; ++k) {
      const int f = band_triangles[k];
      const ProjectedVertex* v[3] = {&vertices[mesh.triangles(f, 0)],
                                     &vertices[mesh.triangles(f, 1)],
                                     &vertices[mesh.triangles(f, 2)]};
      // Twice the signed area in fixed point (positive = clockwise on the canvas, whose y axis
      // points down: the triangle is seen from its back, as facecap's meshes wind
      // counter-clockwise seen from outside).
      int64_t area = (v[1]->fx - v[0]->fx) * (v[2]->fy - v[0]->fy) -
                     (v[1]->fy - v[0]->fy) * (v[2]->fx - v[0]->fx);
      if (area == 0) continue;
      const bool back_facing = area > 0;
      if (back_facing && !two_sided) continue;
      if (area < 0) {
        std::swap(v[1], v[2]);
        area = -area;
      }
      // Edge functions E_i (opposite vertex i) = A_i x + B_i y + C_i in fixed point; a sample is
      // inside when all are positive, or zero on a "top-left" edge (one of two triangles sharing
      // an edge owns it).
      int64_t A[3], B[3], C[3];
      bool owns_zero[3];
      for (int i = 0; i < 3; ++i) {
        const ProjectedVertex* a = v[(i + 1) % 3];
        const ProjectedVertex* b = v[(i + 2) % 3];
        A[i] = -(b->fy - a->fy);
        B[i] = b->fx - a->fx;
        C[i] = -(A[i] * a->fx + B[i] * a->fy);
        const int64_t dy = b->fy - a->fy, dx = b->fx - a->fx;
        owns_zero[i] = dy > 0 || (dy == 0 && dx < 0);
      }
      const double xmin = std::min({v[0]->x, v[1]->x, v[2]->x});
      const double xmax = std::max({v[0]->x, v[1]->x, v[2]->x});
      const double ymin = std::min({v[0]->y, v[1]->y, v[2]->y});
      const double ymax = std::max({v[0]->y, v[1]->y, v[2]->y});
      const int c0 = std::max(0, static_cast<int>(std::ceil(xmin - 1.0 / kSubpixel)));
      const int c1 = std::min(CW - 1, static_cast<int>(std::floor(xmax + 1.0 / kSubpixel)));
      const int r0 = std::max(band_r0, static_cast<int>(std::ceil(ymin - 1.0 / kSubpixel)));
      const int r1 = std::min(band_r1, static_cast<int>(std::floor(ymax + 1.0 / kSubpixel)));
      if (c0 > c1 || r0 > r1) continue;
      // Gradients of the barycentrics per canvas sample, for the texture's level of detail.
      const double inv_area = 1.0 / static_cast<double>(area);
      double dl_dx[3], dl_dy[3];
      for (int i = 0; i < 3; ++i) {
        dl_dx[i] = static_cast<double>(A[i]) * kSubpixel * inv_area;
        dl_dy[i] = static_cast<double>(B[i]) * kSubpixel * inv_area;
      }
      auto gradient = [&](auto value) {
        return std::array<double, 2>{
            dl_dx[0] * value(v[0]) + dl_dx[1] * value(v[1]) + dl_dx[2] * value(v[2]),
            dl_dy[0] * value(v[0]) + dl_dy[1] * value(v[1]) + dl_dy[2] * value(v[2])};
      };
      const auto gw = gradient([](const ProjectedVertex* p) { return double(p->w); });
      const auto gu = gradient([](const ProjectedVertex* p) { return double(p->uw); });
      const auto gv = gradient([](const ProjectedVertex* p) { return double(p->vw); });
      const float* irr[3];
      for (int i = 0; i < 3; ++i) irr[i] = back_facing ? v[i]->back : v[i]->front;
      const bool shiny = specular > 0.0 && !back_facing;

      for (int row = r0; row <= r1; ++row) {
        // Multiplying by 2^kSubpixelBits, not shifting: a left shift of a negative value is
        // undefined behaviour (UBSan flagged it); the result is the same.
        constexpr int64_t kScale = int64_t{1} << kSubpixelBits;
        const int64_t py = static_cast<int64_t>(row) * kScale;
        const int64_t px0 = static_cast<int64_t>(c0) * kScale;
        int64_t e[3];
        for (int i = 0; i < 3; ++i) e[i] = A[i] * px0 + B[i] * py + C[i];
        const int64_t step[3] = {A[0] * kScale, A[1] * kScale, A[2] * kScale};
        for (int col = c0; col <= c1; ++col, e[0] += step[0], e[1] += step[1], e[2] += step[2]) {
          if (e[0] < 0 || e[1] < 0 || e[2] < 0) continue;
          if ((e[0] == 0 && !owns_zero[0]) || (e[1] == 0 && !owns_zero[1]) ||
              (e[2] == 0 && !owns_zero[2])) {
            continue;
          }
          const double l0 = static_cast<double>(e[0]) * inv_area;
          const double l1 = static_cast<double>(e[1]) * inv_area;
          const double l2 = 1.0 - l0 - l1;
          const double w = l0 * v[0]->w + l1 * v[1]->w + l2 * v[2]->w;
          const float z = static_cast<float>(1.0 / w);
          const size_t index = static_cast<size_t>(row) * CW + col;
          if (!(z < depth[index])) continue;
          const double inv_w = 1.0 / w;
          const double u = (l0 * v[0]->uw + l1 * v[1]->uw + l2 * v[2]->uw) * inv_w;
          const double t = (l0 * v[0]->vw + l1 * v[1]->vw + l2 * v[2]->vw) * inv_w;
          // Texel footprint of the sample: derivatives of the perspective-correct UV.
          const double du_dx = (gu[0] - u * gw[0]) * inv_w * texture_width;
          const double du_dy = (gu[1] - u * gw[1]) * inv_w * texture_width;
          const double dv_dx = (gv[0] - t * gw[0]) * inv_w * texture_height;
          const double dv_dy = (gv[1] - t * gw[1]) * inv_w * texture_height;
          const double rho2 =
              std::max(du_dx * du_dx + dv_dx * dv_dx, du_dy * du_dy + dv_dy * dv_dy);
          const float lod = rho2 > 1.0 ? 0.5f * std::log2(static_cast<float>(rho2)) : 0.0f;
          const Eigen::Vector3f albedo =
              texture.Sample(static_cast<float>(u), static_cast<float>(t), lod);
          depth[index] = z;
          float* out = colour + index * 3;
          for (int c = 0; c < 3; ++c) {
            const double e_c = (l0 * irr[0][c] + l1 * irr[1][c] + l2 * irr[2][c]) * inv_w;
            out[c] = static_cast<float>(albedo[c] * e_c);
            if (shiny) {
              out[c] += static_cast<float>(
                  (l0 * v[0]->spec[c] + l1 * v[1]->spec[c] + l2 * v[2]->spec[c]) * inv_w);
            }
          }
        }
      }
    }
  });

  // 4. Resample through the lens distortion into the output image: each output pixel averages
  // S x S subpixel samples, each read bilinearly from the canvas at its undistorted position
  // (interpolated from the pixel's four corners in the table), the backdrop where nothing is
  // drawn.
  RenderedFrame frame;
  frame.image = Image(W, H);
  frame.depth_mm.assign(static_cast<size_t>(W) * H, kNaNf);
  const auto& encode = LinearToSrgbTable();
  const float scale = static_cast<float>(sensor.exposure) / static_cast<float>(S * S);
  const float balance[3] = {static_cast<float>(sensor.white_balance[0]),
                            static_cast<float>(sensor.white_balance[1]),
                            static_cast<float>(sensor.white_balance[2])};
  // Bilinear weights of the subpixel positions between the pixel's corners, and of its centre.
  std::vector<std::array<float, 4>> subpixels;
  for (int sb = 0; sb < S; ++sb) {
    for (int sa = 0; sa < S; ++sa) {
      const float a = (sa + 0.5f) / S, b = (sb + 0.5f) / S;
      subpixels.push_back({(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b});
    }
  }
  tbb::parallel_for(0, H, [&](int j) {
    const Eigen::Vector2f* top = &tables.corner_map[static_cast<size_t>(j) * (W + 1)];
    const Eigen::Vector2f* bottom = top + (W + 1);
    for (int i = 0; i < W; ++i) {
      const float* bg = &tables.backdrop[(static_cast<size_t>(j) * W + i) * 3];
      const Eigen::Vector2f m00 = top[i], m10 = top[i + 1], m01 = bottom[i], m11 = bottom[i + 1];
      float sum[3] = {0, 0, 0};
      for (const auto& w : subpixels) {
        const float cx = w[0] * m00.x() + w[1] * m10.x() + w[2] * m01.x() + w[3] * m11.x();
        const float cy = w[0] * m00.y() + w[1] * m10.y() + w[2] * m01.y() + w[3] * m11.y();
        const float xf = std::floor(cx), yf = std::floor(cy);
        const float a = cx - xf, b = cy - yf;
        const int x0 = static_cast<int>(xf), y0 = static_cast<int>(yf);
        const float weights[4] = {(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b};
        if (x0 >= 0 && y0 >= 0 && x0 + 1 < CW && y0 + 1 < CH) {
          const size_t index = static_cast<size_t>(y0) * CW + x0;
          const size_t taps[4] = {index, index + 1, index + CW, index + CW + 1};
          for (int k = 0; k < 4; ++k) {
            const float* value = depth[taps[k]] < kInf ? colour + taps[k] * 3 : bg;
            sum[0] += weights[k] * value[0];
            sum[1] += weights[k] * value[1];
            sum[2] += weights[k] * value[2];
          }
        } else {
          // At the canvas border (never inside the image, which the canvas covers): backdrop.
          for (int ch = 0; ch < 3; ++ch) sum[ch] += bg[ch];
        }
      }
      uint8_t* pixel = &frame.image.rgb[(static_cast<size_t>(j) * W + i) * 3];
      for (int ch = 0; ch < 3; ++ch) pixel[ch] = Encode(sum[ch] * scale * balance[ch], encode);

      // Depth at the pixel's centre.
      const Eigen::Vector2f c = 0.25f * (m00 + m10 + m01 + m11);
      const float xf = std::floor(c.x()), yf = std::floor(c.y());
      const int x0 = static_cast<int>(xf), y0 = static_cast<int>(yf);
      if (x0 < 0 || y0 < 0 || x0 + 1 >= CW || y0 + 1 >= CH) continue;
      const float a = c.x() - xf, b = c.y() - yf;
      const size_t index = static_cast<size_t>(y0) * CW + x0;
      const float d00 = depth[index], d10 = depth[index + 1];
      const float d01 = depth[index + CW], d11 = depth[index + CW + 1];
      const float lo = std::min({d00, d10, d01, d11}), hi = std::max({d00, d10, d01, d11});
      float d;
      if (hi < kInf && hi - lo <= kDepthJumpMm) {
        d = (1 - a) * (1 - b) * d00 + a * (1 - b) * d10 + (1 - a) * b * d01 + a * b * d11;
      } else {
        d = a < 0.5f ? (b < 0.5f ? d00 : d01) : (b < 0.5f ? d10 : d11);
      }
      if (d < kInf) frame.depth_mm[static_cast<size_t>(j) * W + i] = d;
    }
  });
  pool_->Release(std::move(canvas_holder));
  AddSensorNoise(frame.image, sensor.noise_sigma, sensor.noise_seed);
  return frame;
}

}  // namespace facecap
