#include "core/render.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/geometry.h"

namespace facecap {
namespace {

constexpr Rgb kGrey = {200, 200, 200};
// Vertices are snapped to 1/256 of a sample so that edge functions are exact integers: the
// samples on an edge shared by two triangles are then covered by at least one of them (no
// cracks), whatever the rounding.
constexpr int kSubpixelBits = 8;
constexpr int64_t kSubpixel = int64_t{1} << kSubpixelBits;
constexpr int64_t kHalfSubpixel = kSubpixel / 2;
// Rasterisation runs in parallel over bands of this many sample rows.
constexpr int kBandRows = 16;
// Largest supersampled image side (keeps fixed-point products far inside int64).
constexpr int kMaxSamples = 1 << 15;

std::string Format(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return out.str();
}

int64_t FloorDiv(int64_t a, int64_t b) {
  const int64_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}
int64_t CeilDiv(int64_t a, int64_t b) { return -FloorDiv(-a, b); }

// Twice the signed area of triangle (a, b, p) in fixed-point sample coordinates; with y pointing
// down, it is positive when a, b, p run clockwise on screen.
inline int64_t Edge(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t px, int64_t py) {
  return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

// The supersampled frame: fixed-point vertex positions and the z-buffer with the triangle that
// won each sample (-1 = background).
struct Frame {
  int supersample = 1;
  int width = 0, height = 0;  // in samples
  std::vector<int64_t> x, y;  // per vertex, fixed point
  std::vector<float> depth_of_vertex;
  std::vector<float> depth;  // per sample
  std::vector<int32_t> triangle;
};

// Sample rows and columns whose centres fall inside the bounding box of triangle t; false when
// there are none or the triangle has no area.
bool SampleBox(const Frame& frame, const Triangles& triangles, Eigen::Index t, int* i_lo, int* i_hi,
               int* j_lo, int* j_hi) {
  const int a = triangles(t, 0), b = triangles(t, 1), c = triangles(t, 2);
  const int64_t x_min = std::min({frame.x[a], frame.x[b], frame.x[c]});
  const int64_t x_max = std::max({frame.x[a], frame.x[b], frame.x[c]});
  const int64_t y_min = std::min({frame.y[a], frame.y[b], frame.y[c]});
  const int64_t y_max = std::max({frame.y[a], frame.y[b], frame.y[c]});
  // Sample i's centre is at i * kSubpixel + kHalfSubpixel.
  *i_lo = static_cast<int>(std::max<int64_t>(0, CeilDiv(x_min - kHalfSubpixel, kSubpixel)));
  *i_hi = static_cast<int>(
      std::min<int64_t>(frame.width - 1, FloorDiv(x_max - kHalfSubpixel, kSubpixel)));
  *j_lo = static_cast<int>(std::max<int64_t>(0, CeilDiv(y_min - kHalfSubpixel, kSubpixel)));
  *j_hi = static_cast<int>(
      std::min<int64_t>(frame.height - 1, FloorDiv(y_max - kHalfSubpixel, kSubpixel)));
  if (*i_lo > *i_hi || *j_lo > *j_hi) return false;
  return Edge(frame.x[a], frame.y[a], frame.x[b], frame.y[b], frame.x[c], frame.y[c]) != 0;
}

// Rasterises triangle t into sample rows [row_begin, row_end) with a depth test (strictly
// nearer wins, so the lower triangle index wins ties, whatever the banding).
void RasteriseTriangle(const Triangles& triangles, Eigen::Index t, int row_begin, int row_end,
                       Frame* frame) {
  int i_lo, i_hi, j_lo, j_hi;
  if (!SampleBox(*frame, triangles, t, &i_lo, &i_hi, &j_lo, &j_hi)) return;
  j_lo = std::max(j_lo, row_begin);
  j_hi = std::min(j_hi, row_end - 1);
  int a = triangles(t, 0), b = triangles(t, 1), c = triangles(t, 2);
  const std::vector<int64_t>& X = frame->x;
  const std::vector<int64_t>& Y = frame->y;
  int64_t area2 = Edge(X[a], Y[a], X[b], Y[b], X[c], Y[c]);
  if (area2 < 0) {
    std::swap(b, c);
    area2 = -area2;
  }
  const double inv_area2 = 1.0 / static_cast<double>(area2);
  const double za = frame->depth_of_vertex[a], zb = frame->depth_of_vertex[b],
               zc = frame->depth_of_vertex[c];
  // Edge function increments per sample step in x.
  const int64_t step_a = -(Y[c] - Y[b]) * kSubpixel;  // weight of a: edge b->c
  const int64_t step_b = -(Y[a] - Y[c]) * kSubpixel;  // weight of b: edge c->a
  const int64_t step_c = -(Y[b] - Y[a]) * kSubpixel;  // weight of c: edge a->b
  for (int j = j_lo; j <= j_hi; ++j) {
    const int64_t py = int64_t{j} * kSubpixel + kHalfSubpixel;
    const int64_t px = int64_t{i_lo} * kSubpixel + kHalfSubpixel;
    int64_t wa = Edge(X[b], Y[b], X[c], Y[c], px, py);
    int64_t wb = Edge(X[c], Y[c], X[a], Y[a], px, py);
    int64_t wc = Edge(X[a], Y[a], X[b], Y[b], px, py);
    const size_t row = static_cast<size_t>(j) * frame->width;
    for (int i = i_lo; i <= i_hi; ++i, wa += step_a, wb += step_b, wc += step_c) {
      if ((wa | wb | wc) < 0) continue;  // some weight is negative: outside
      const float depth =
          static_cast<float>((static_cast<double>(wa) * za + static_cast<double>(wb) * zb +
                              static_cast<double>(wc) * zc) *
                             inv_area2);
      const size_t s = row + i;
      if (depth < frame->depth[s]) {
        frame->depth[s] = depth;
        frame->triangle[s] = static_cast<int32_t>(t);
      }
    }
  }
}

Frame ProjectVertices(const PositionsD& positions, const RenderView& view, int supersample) {
  Frame frame;
  frame.supersample = supersample;
  frame.width = view.width * supersample;
  frame.height = view.height * supersample;
  const Eigen::Index n = positions.rows();
  frame.x.resize(n);
  frame.y.resize(n);
  frame.depth_of_vertex.resize(n);
  auto project = [&](const tbb::blocked_range<Eigen::Index>& range) {
    for (Eigen::Index v = range.begin(); v != range.end(); ++v) {
      const Eigen::Vector3d p = positions.row(v);
      const Eigen::Vector2d q = ProjectToImage(view, p) * supersample;
      frame.x[v] = std::llround(q.x() * kSubpixel);
      frame.y[v] = std::llround(q.y() * kSubpixel);
      frame.depth_of_vertex[v] = static_cast<float>(view.Depth(p));
    }
  };
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n), project);
  const size_t num_samples = static_cast<size_t>(frame.width) * frame.height;
  frame.depth.assign(num_samples, std::numeric_limits<float>::infinity());
  frame.triangle.assign(num_samples, -1);
  return frame;
}

// Bins triangles into bands of sample rows (in triangle order, which keeps depth ties
// deterministic) and rasterises the bands in parallel.
void Rasterise(const Triangles& triangles, Frame* frame) {
  const int num_bands = (frame->height + kBandRows - 1) / kBandRows;
  auto for_each_band = [&](auto&& visit) {
    for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
      int i_lo, i_hi, j_lo, j_hi;
      if (!SampleBox(*frame, triangles, t, &i_lo, &i_hi, &j_lo, &j_hi)) continue;
      for (int b = j_lo / kBandRows; b <= j_hi / kBandRows; ++b) visit(b, t);
    }
  };
  std::vector<int64_t> band_offsets(num_bands + 1, 0);
  for_each_band([&](int b, Eigen::Index) { ++band_offsets[b + 1]; });
  for (int b = 0; b < num_bands; ++b) band_offsets[b + 1] += band_offsets[b];
  std::vector<int32_t> band_triangles(band_offsets[num_bands]);
  std::vector<int64_t> fill(band_offsets.begin(), band_offsets.end() - 1);
  for_each_band(
      [&](int b, Eigen::Index t) { band_triangles[fill[b]++] = static_cast<int32_t>(t); });
  auto rasterise_bands = [&](const tbb::blocked_range<int>& range) {
    for (int b = range.begin(); b != range.end(); ++b) {
      const int row_begin = b * kBandRows;
      const int row_end = std::min(frame->height, row_begin + kBandRows);
      for (int64_t k = band_offsets[b]; k < band_offsets[b + 1]; ++k) {
        RasteriseTriangle(triangles, band_triangles[k], row_begin, row_end, frame);
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, num_bands), rasterise_bands);
}

// Deferred shading: each sample is shaded once, from the triangle that won it (interpolated
// colour, Lambert on the interpolated normal), and each output pixel averages its
// supersample x supersample block.
Image Resolve(const Frame& frame, const Triangles& triangles, const PositionsD& positions,
              const std::vector<Rgb>& vertex_colours, const RenderView& view,
              const RenderOptions& options) {
  const PositionsD normals = VertexNormals(triangles, positions);
  const Eigen::Vector3d& light = options.light_direction;
  const Eigen::Vector3d towards_light =
      -(light.x() * view.right + light.y() * view.up + light.z() * view.forward).normalized();
  const Eigen::Vector3d background(options.background[0], options.background[1],
                                   options.background[2]);
  const double ambient = options.ambient;
  const std::vector<int64_t>& X = frame.x;
  const std::vector<int64_t>& Y = frame.y;
  auto shade = [&](int i, int j) -> Eigen::Vector3d {
    const int32_t t = frame.triangle[static_cast<size_t>(j) * frame.width + i];
    if (t < 0) return background;
    const int a = triangles(t, 0), b = triangles(t, 1), c = triangles(t, 2);
    const int64_t px = int64_t{i} * kSubpixel + kHalfSubpixel;
    const int64_t py = int64_t{j} * kSubpixel + kHalfSubpixel;
    const double area2 = static_cast<double>(Edge(X[a], Y[a], X[b], Y[b], X[c], Y[c]));
    const double la = static_cast<double>(Edge(X[b], Y[b], X[c], Y[c], px, py)) / area2;
    const double lb = static_cast<double>(Edge(X[c], Y[c], X[a], Y[a], px, py)) / area2;
    const double lc = 1.0 - la - lb;
    Eigen::Vector3d normal = la * normals.row(a) + lb * normals.row(b) + lc * normals.row(c);
    if (normal.norm() < 1e-12) {  // vertices of zero area: the triangle's own normal
      const Eigen::Vector3d pa = positions.row(a), pb = positions.row(b), pc = positions.row(c);
      normal = (pb - pa).cross(pc - pa);
    }
    normal.normalize();
    // On screen (y down) a triangle that faces the camera winds clockwise, i.e. area2 < 0;
    // one seen from its back is lit from its back (two-sided lighting).
    if (area2 > 0) normal = -normal;
    const double intensity = ambient + (1 - ambient) * std::max(0.0, normal.dot(towards_light));
    if (vertex_colours.empty()) return Eigen::Vector3d(kGrey[0], kGrey[1], kGrey[2]) * intensity;
    Eigen::Vector3d colour;
    for (int k = 0; k < 3; ++k) {
      colour[k] = la * vertex_colours[a][k] + lb * vertex_colours[b][k] + lc * vertex_colours[c][k];
    }
    return colour * intensity;
  };
  const int ss = frame.supersample;
  const double inv_block = 1.0 / (ss * ss);
  Image image(view.width, view.height);
  auto resolve_rows = [&](const tbb::blocked_range<int>& range) {
    for (int y = range.begin(); y != range.end(); ++y) {
      for (int x = 0; x < view.width; ++x) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int dj = 0; dj < ss; ++dj) {
          for (int di = 0; di < ss; ++di) sum += shade(x * ss + di, y * ss + dj);
        }
        Rgb pixel;
        for (int k = 0; k < 3; ++k) {
          pixel[k] =
              static_cast<uint8_t>(std::clamp(std::lround(sum[k] * inv_block), long{0}, long{255}));
        }
        image.Set(x, y, pixel);
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, view.height), resolve_rows);
  return image;
}

// Whether a world point at `depth` projecting to `image_point` is in front of the surface (up to
// `tolerance`) at any sample next to it: lenient at silhouettes, where the nearest sample may
// already belong to a surface behind or in front.
bool Visible(const Frame& frame, const Eigen::Vector2d& image_point, double depth,
             double tolerance) {
  const int si = static_cast<int>(std::floor(image_point.x() * frame.supersample));
  const int sj = static_cast<int>(std::floor(image_point.y() * frame.supersample));
  if (si < 0 || sj < 0 || si >= frame.width || sj >= frame.height) return false;
  for (int j = std::max(0, sj - 1); j <= std::min(frame.height - 1, sj + 1); ++j) {
    for (int i = std::max(0, si - 1); i <= std::min(frame.width - 1, si + 1); ++i) {
      const size_t s = static_cast<size_t>(j) * frame.width + i;
      if (frame.triangle[s] < 0 || depth <= frame.depth[s] + tolerance) return true;
    }
  }
  return false;
}

// Draws the visible markers, farthest first so that nearer ones cover farther ones.
void DrawMarkers(const Frame& frame, const RenderView& view, const RenderOptions& options,
                 Image* image) {
  std::vector<size_t> order(options.markers.size());
  for (size_t m = 0; m < order.size(); ++m) order[m] = m;
  std::stable_sort(order.begin(), order.end(), [&](size_t l, size_t r) {
    return view.Depth(options.markers[l].position) > view.Depth(options.markers[r].position);
  });
  const double tolerance = options.marker_depth_tolerance * view.diagonal;
  for (const size_t m : order) {
    const Marker& marker = options.markers[m];
    const Eigen::Vector2d p = ProjectToImage(view, marker.position);
    if (!Visible(frame, p, view.Depth(marker.position), tolerance)) continue;
    FillDisc(*image, p.x(), p.y(), marker.radius_px, marker.colour, options.marker_outline,
             options.marker_outline_px);
  }
}

}  // namespace

void RenderOptions::Check() const {
  auto fail = [](const std::string& what) { throw InvalidInput("render option " + what); };
  if (width < 1 || height < 1) {
    fail("width/height must be positive, got " + std::to_string(width) + " x " +
         std::to_string(height));
  }
  if (supersample < 1 || supersample > 8) {
    fail("supersample must be in 1..8, got " + std::to_string(supersample));
  }
  if (static_cast<int64_t>(std::max(width, height)) * supersample > kMaxSamples) {
    fail("width/height times supersample must be at most " + std::to_string(kMaxSamples) +
         ", got " + std::to_string(std::max(width, height)) + " x " + std::to_string(supersample));
  }
  if (!view_direction.allFinite() || view_direction.norm() == 0) {
    fail("view_direction must be a finite non-zero vector, got " + Format(view_direction));
  }
  if (!up.allFinite() || view_direction.normalized().cross(up).norm() < 1e-9 * up.norm() ||
      up.norm() == 0) {
    fail("up must be a finite vector not parallel to view_direction, got " + Format(up) +
         " with view_direction " + Format(view_direction));
  }
  if (!(margin >= 0 && margin < 0.5)) {
    fail("margin must be in [0, 0.5), got " + std::to_string(margin));
  }
  if (!light_direction.allFinite() || light_direction.norm() == 0) {
    fail("light_direction must be a finite non-zero vector, got " + Format(light_direction));
  }
  if (!(ambient >= 0 && ambient <= 1)) {
    fail("ambient must be in [0, 1], got " + std::to_string(ambient));
  }
  if (!(marker_outline_px >= 0)) {
    fail("marker_outline_px must be non-negative, got " + std::to_string(marker_outline_px));
  }
  if (!(marker_depth_tolerance >= 0)) {
    fail("marker_depth_tolerance must be non-negative, got " +
         std::to_string(marker_depth_tolerance));
  }
  for (size_t m = 0; m < markers.size(); ++m) {
    if (!markers[m].position.allFinite()) {
      fail("markers[" + std::to_string(m) + "].position must be finite, got " +
           Format(markers[m].position));
    }
    if (!(markers[m].radius_px > 0)) {
      fail("markers[" + std::to_string(m) + "].radius_px must be positive, got " +
           std::to_string(markers[m].radius_px));
    }
  }
}

RenderView FitView(const PositionsD& positions, const RenderOptions& options) {
  options.Check();
  if (positions.rows() == 0) throw InvalidInput("nothing to render: the mesh has no vertices");
  RenderView view;
  view.width = options.width;
  view.height = options.height;
  view.forward = options.view_direction.normalized();
  view.right = view.forward.cross(options.up).normalized();
  view.up = view.right.cross(view.forward);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    const Eigen::Vector3d p = positions.row(v);
    if (!p.allFinite()) {
      throw InvalidInput("cannot render: vertex " + std::to_string(v) + " has position " +
                         Format(p));
    }
    const Eigen::Vector3d q(view.right.dot(p), view.up.dot(p), view.forward.dot(p));
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const Eigen::Vector3d extent = hi - lo;
  view.center = Eigen::Vector2d(lo.x() + hi.x(), lo.y() + hi.y()) / 2;
  view.diagonal = extent.norm();
  const double usable_x = options.width * (1 - 2 * options.margin);
  const double usable_y = options.height * (1 - 2 * options.margin);
  double scale = std::numeric_limits<double>::infinity();
  if (extent.x() > 0) scale = std::min(scale, usable_x / extent.x());
  if (extent.y() > 0) scale = std::min(scale, usable_y / extent.y());
  view.pixels_per_unit = std::isfinite(scale) ? scale : 1.0;  // a single point: any scale fits
  return view;
}

Eigen::Vector2d ProjectToImage(const RenderView& view, const Eigen::Vector3d& point_in_world) {
  return Eigen::Vector2d(
      view.width / 2.0 + view.pixels_per_unit * (view.right.dot(point_in_world) - view.center.x()),
      view.height / 2.0 - view.pixels_per_unit * (view.up.dot(point_in_world) - view.center.y()));
}

Image RenderMesh(const Triangles& triangles, const PositionsD& positions,
                 const std::vector<Rgb>& vertex_colours, const RenderOptions& options,
                 RenderView* view_out) {
  const RenderView view = FitView(positions, options);
  const Eigen::Index n = positions.rows();
  if (!vertex_colours.empty() && static_cast<Eigen::Index>(vertex_colours.size()) != n) {
    throw InvalidInput("cannot render: " + std::to_string(vertex_colours.size()) +
                       " vertex colours for " + std::to_string(n) +
                       " vertices (give one per vertex, or none for grey)");
  }
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (triangles(t, k) < 0 || triangles(t, k) >= n) {
        throw InvalidInput("cannot render: triangle " + std::to_string(t) + " refers to vertex " +
                           std::to_string(triangles(t, k)) + " of a mesh with " +
                           std::to_string(n) + " vertices");
      }
    }
  }
  Frame frame = ProjectVertices(positions, view, options.supersample);
  Rasterise(triangles, &frame);
  Image image = Resolve(frame, triangles, positions, vertex_colours, view, options);
  DrawMarkers(frame, view, options, &image);
  if (view_out != nullptr) *view_out = view;
  return image;
}

Image RenderMesh(const Mesh& mesh, const std::vector<Rgb>& vertex_colours,
                 const RenderOptions& options, RenderView* view) {
  return RenderMesh(MeshTriangles(mesh), MeshPositions(mesh), vertex_colours, options, view);
}

Rgb CategoricalColour(int index) {
  if (index < 0) return {160, 160, 160};
  // Golden-angle hue steps spread any number of consecutive indices around the circle. Indices
  // 8, 13 and 21 apart get nearly the same hue, so saturation (period 2) and value (period 3)
  // vary too: such pairs always differ in one of them.
  const double hue = std::fmod(index * 137.50776405003785, 360.0) / 60.0;
  static constexpr double kSaturation[2] = {0.75, 0.50};
  static constexpr double kValue[3] = {0.95, 0.80, 0.65};
  const double saturation = kSaturation[index % 2];
  const double value = kValue[index % 3];
  const double chroma = value * saturation;
  const double x = chroma * (1 - std::fabs(std::fmod(hue, 2.0) - 1));
  const double m = value - chroma;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(hue) % 6) {
    case 0:
      r = chroma, g = x;
      break;
    case 1:
      r = x, g = chroma;
      break;
    case 2:
      g = chroma, b = x;
      break;
    case 3:
      g = x, b = chroma;
      break;
    case 4:
      r = x, b = chroma;
      break;
    default:
      r = chroma, b = x;
      break;
  }
  auto byte = [m](double c) { return static_cast<uint8_t>(std::lround((c + m) * 255)); };
  return {byte(r), byte(g), byte(b)};
}

Rgb DivergingColour(double value, double limit) {
  if (!(limit > 0) || !std::isfinite(limit)) {
    throw InvalidInput("diverging colour limit must be positive and finite, got " +
                       std::to_string(limit));
  }
  if (std::isnan(value)) return {128, 128, 128};
  // ColorBrewer RdBu stops, from -limit to +limit.
  static constexpr double kStops[5][3] = {
      {33, 102, 172}, {103, 169, 207}, {247, 247, 247}, {239, 138, 98}, {178, 24, 43}};
  const double t = (std::clamp(value / limit, -1.0, 1.0) + 1) * 2;  // 0..4
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  Rgb out;
  for (int c = 0; c < 3; ++c) {
    out[c] =
        static_cast<uint8_t>(std::lround(kStops[k][c] + (kStops[k + 1][c] - kStops[k][c]) * f));
  }
  return out;
}

}  // namespace facecap
