#include "reconstruct/tracking.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"

namespace facecap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kEmptyDepth = std::numeric_limits<float>::infinity();

void Require(bool condition, const std::string& field, double value, const std::string& rule) {
  if (!condition) {
    throw InvalidInput("tracking option " + field + " = " + FormatNumber(value) + ": " + rule);
  }
}

// ---------------------------------------------------------------------------------------------
// Rasterisation: per pixel of a camera, the nearest triangle, its barycentric coordinates and its
// camera-frame depth. Triangles are drawn two-sided (any surface occludes).

struct Raster {
  int width = 0, height = 0;
  std::vector<float> depth;         // camera z (mm), kEmptyDepth where nothing is drawn
  std::vector<int> triangle;        // -1 where nothing is drawn
  std::vector<float> bary1, bary2;  // barycentric weights of the triangle's vertices 1 and 2

  float Depth(int x, int y) const { return depth[static_cast<size_t>(y) * width + x]; }
};

// `pixels` #V projections (NaN where a vertex is behind the camera), `depth` #V camera z.
void Rasterize(const std::vector<Eigen::Vector2d>& pixels, const std::vector<double>& depth,
               const Triangles& triangles, int width, int height, Raster* raster) {
  raster->width = width;
  raster->height = height;
  const size_t n = static_cast<size_t>(width) * height;
  raster->depth.assign(n, kEmptyDepth);
  raster->triangle.assign(n, -1);
  raster->bary1.assign(n, 0.0f);
  raster->bary2.assign(n, 0.0f);
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const int i0 = triangles(f, 0), i1 = triangles(f, 1), i2 = triangles(f, 2);
    const Eigen::Vector2d& a = pixels[i0];
    const Eigen::Vector2d& b = pixels[i1];
    const Eigen::Vector2d& c = pixels[i2];
    if (!a.allFinite() || !b.allFinite() || !c.allFinite()) continue;
    const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 =
        std::min(width - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 =
        std::min(height - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    if (x0 > x1 || y0 > y1) continue;
    // Perspective-correct depth: 1/z is linear in the image.
    const double iz0 = 1.0 / depth[i0], iz1 = 1.0 / depth[i1], iz2 = 1.0 / depth[i2];
    const double inv_area = 1.0 / area;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double w1 =
            ((x - a.x()) * (c.y() - a.y()) - (y - a.y()) * (c.x() - a.x())) * inv_area;
        const double w2 =
            ((b.x() - a.x()) * (y - a.y()) - (b.y() - a.y()) * (x - a.x())) * inv_area;
        const double w0 = 1.0 - w1 - w2;
        constexpr double kEdge = -1e-9;
        if (w0 < kEdge || w1 < kEdge || w2 < kEdge) continue;
        const double z = 1.0 / (w0 * iz0 + w1 * iz1 + w2 * iz2);
        const size_t k = static_cast<size_t>(y) * width + x;
        if (z < raster->depth[k]) {
          raster->depth[k] = static_cast<float>(z);
          raster->triangle[k] = static_cast<int>(f);
          raster->bary1[k] = static_cast<float>(w1);
          raster->bary2[k] = static_cast<float>(w2);
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// One camera's view of the mesh in its current pose.

struct View {
  std::vector<Eigen::Vector2d> pixels;  // #V distorted projections
  std::vector<double> depth;            // #V camera-frame z
  std::vector<uint8_t> visible;         // #V
  Raster raster;
};

// Projects the mesh, rasterises it and decides visibility (see TrackingOptions).
void ComputeView(const Camera& camera, const PositionsD& positions, const PositionsD& normals,
                 const Triangles& triangles, const TrackingOptions& options, View* view) {
  const int n = static_cast<int>(positions.rows());
  view->pixels.resize(n);
  view->depth.resize(n);
  view->visible.assign(n, 0);
  for (int v = 0; v < n; ++v) {
    const Eigen::Vector3d p_cam = camera.PointInCamera(positions.row(v).transpose());
    view->depth[v] = p_cam.z();
    view->pixels[v] = camera.Project(positions.row(v).transpose());
  }
  Rasterize(view->pixels, view->depth, triangles, camera.width, camera.height, &view->raster);
  const Raster& raster = view->raster;
  const Eigen::Vector3d center = camera.Center();
  const double margin = options.image_margin_px;
  for (int v = 0; v < n; ++v) {
    const Eigen::Vector2d& u = view->pixels[v];
    if (!u.allFinite() || u.x() < margin || u.y() < margin || u.x() > camera.width - 1 - margin ||
        u.y() > camera.height - 1 - margin) {
      continue;
    }
    const Eigen::Vector3d p = positions.row(v).transpose();
    const Eigen::Vector3d normal = normals.row(v).transpose();
    if (normal.dot((center - p).normalized()) < options.min_facing_cosine) continue;
    const double z = view->depth[v];
    // At the vertex's pixel: the farthest of the four pixel centres around it must not be nearer
    // than the vertex (the farthest, because on a slope a neighbouring centre is legitimately
    // nearer; an occluder covers all four).
    const int x0 = std::clamp(static_cast<int>(std::floor(u.x())), 0, camera.width - 2);
    const int y0 = std::clamp(static_cast<int>(std::floor(u.y())), 0, camera.height - 2);
    const float farthest = std::max({raster.Depth(x0, y0), raster.Depth(x0 + 1, y0),
                                     raster.Depth(x0, y0 + 1), raster.Depth(x0 + 1, y0 + 1)});
    if (farthest < z - options.depth_tolerance_mm) continue;
    view->visible[v] = 1;
  }
}

// ---------------------------------------------------------------------------------------------
// Optical flow.

cv::Mat Grey(const Image& image) {
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  return grey;
}

cv::Ptr<cv::DISOpticalFlow> MakeFlow(FlowPreset preset) {
  cv::Ptr<cv::DISOpticalFlow> flow = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
  if (preset == FlowPreset::kFine) flow->setFinestScale(0);
  return flow;
}

// The bounding box of the projections (in the image) of the given views, grown by the margin.
cv::Rect FlowRegion(const std::vector<const std::vector<Eigen::Vector2d>*>& pixel_sets, int width,
                    int height, int margin) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const auto* pixels : pixel_sets) {
    for (const Eigen::Vector2d& u : *pixels) {
      if (!u.allFinite() || u.x() < -1 || u.y() < -1 || u.x() > width || u.y() > height) continue;
      x0 = std::min(x0, u.x());
      y0 = std::min(y0, u.y());
      x1 = std::max(x1, u.x());
      y1 = std::max(y1, u.y());
    }
  }
  if (!(x1 >= x0)) return cv::Rect(0, 0, width, height);
  // DIS needs a few patches per side for its pyramid: at least 64 pixels (or the whole image).
  const int grow = std::max(0, 64 - static_cast<int>(std::max(x1 - x0, y1 - y0))) / 2;
  const int left = std::max(0, static_cast<int>(std::floor(x0)) - margin - grow);
  const int top = std::max(0, static_cast<int>(std::floor(y0)) - margin - grow);
  const int right = std::min(width, static_cast<int>(std::ceil(x1)) + margin + grow + 1);
  const int bottom = std::min(height, static_cast<int>(std::ceil(y1)) + margin + grow + 1);
  return cv::Rect(left, top, right - left, bottom - top);
}

// Dense flow from `from` to `to` over `region`; `initial` (region-sized CV_32FC2, or empty) is
// DIS's initial candidate.
//
// One DIS object must be called either always with an initial flow or never: OpenCV 4.6's
// DISOpticalFlowImpl keeps the pyramid of the last initial flow it was given (initial_Ux/Uy,
// cleared only by collectGarbage) and, when a later call has none, still tries it as a
// temporal candidate, indexed with the new region's width. So a call without an initial flow
// after one with a smaller region reads past that pyramid: stale candidates at wrong pixels,
// or a segfault (seen on a 1280x1024 session with the large-window tracking). The tracker
// therefore keeps one DIS object per camera for each pass, each always called the same way.
cv::Mat ComputeFlow(cv::DISOpticalFlow& dis, const cv::Mat& from, const cv::Mat& to,
                    const cv::Rect& region, const cv::Mat& initial) {
  const cv::Mat a = from(region).clone(), b = to(region).clone();
  cv::Mat flow;
  if (!initial.empty()) {
    if (initial.size() != a.size() || initial.type() != CV_32FC2) {
      throw Error("internal: the tracker's initial flow is not region-sized CV_32FC2");
    }
    flow = initial.clone();
  }
  dis.calc(a, b, flow);
  return flow;
}

// The flow at a pixel (full-image coordinates), bilinear; NaN outside the region.
Eigen::Vector2d SampleFlow(const cv::Mat& flow, const cv::Rect& region, const Eigen::Vector2d& u) {
  const double x = u.x() - region.x, y = u.y() - region.y;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= flow.cols || y0 + 1 >= flow.rows) {
    return Eigen::Vector2d(kNaN, kNaN);
  }
  const double a = x - x0, b = y - y0;
  const cv::Vec2f f00 = flow.at<cv::Vec2f>(y0, x0), f10 = flow.at<cv::Vec2f>(y0, x0 + 1);
  const cv::Vec2f f01 = flow.at<cv::Vec2f>(y0 + 1, x0), f11 = flow.at<cv::Vec2f>(y0 + 1, x0 + 1);
  Eigen::Vector2d result;
  for (int k = 0; k < 2; ++k) {
    result[k] =
        (1 - a) * (1 - b) * f00[k] + a * (1 - b) * f10[k] + (1 - a) * b * f01[k] + a * b * f11[k];
  }
  return result;
}

float SampleGrey(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) return NAN;
  const float a = static_cast<float>(x - x0), b = static_cast<float>(y - y0);
  const uint8_t* row0 = image.ptr<uint8_t>(y0) + x0;
  const uint8_t* row1 = image.ptr<uint8_t>(y0 + 1) + x0;
  return (1 - a) * (1 - b) * row0[0] + a * (1 - b) * row0[1] + (1 - a) * b * row1[0] +
         a * b * row1[1];
}

float SampleFloat(const cv::Mat& image, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) return NAN;
  const float a = static_cast<float>(x - x0), b = static_cast<float>(y - y0);
  const float* row0 = image.ptr<float>(y0) + x0;
  const float* row1 = image.ptr<float>(y0 + 1) + x0;
  return (1 - a) * (1 - b) * row0[0] + a * (1 - b) * row0[1] + (1 - a) * b * row1[0] +
         a * b * row1[1];
}

// A grey frame and its gradients (grey levels per pixel).
struct GreyFrame {
  cv::Mat grey;    // CV_8U
  cv::Mat dx, dy;  // CV_32F
};

GreyFrame MakeGreyFrame(cv::Mat grey) {
  GreyFrame frame;
  frame.grey = std::move(grey);
  cv::Scharr(frame.grey, frame.dx, CV_32F, 1, 0, 1.0 / 32.0);
  cv::Scharr(frame.grey, frame.dy, CV_32F, 0, 1, 1.0 / 32.0);
  return frame;
}

// Sums over a patch of `from` and its match in `to`: the structure tensor of `from` (texture in
// every direction) and the zero-mean normalised cross-correlation of the two.
struct PatchSums {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0, gxx = 0, gxy = 0, gyy = 0;
  int count = 0;

  void Add(double a, double b, double ix, double iy) {
    sa += a;
    sb += b;
    saa += a * a;
    sbb += b * b;
    sab += a * b;
    gxx += ix * ix;
    gxy += ix * iy;
    gyy += iy * iy;
    ++count;
  }
  // The smaller eigenvalue of the tensor, as a gradient RMS, reaches min_gradient, and the
  // correlation min_correlation.
  bool Passes(double min_gradient, double min_correlation) const {
    const double xx = gxx / count, xy = gxy / count, yy = gyy / count;
    const double weakest = 0.5 * (xx + yy) - std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
    if (!(weakest >= min_gradient * min_gradient)) return false;
    const double var_a = saa / count - (sa / count) * (sa / count);
    const double var_b = sbb / count - (sb / count) * (sb / count);
    const double cov = sab / count - (sa / count) * (sb / count);
    return var_a > 0 && var_b > 0 && cov / std::sqrt(var_a * var_b) >= min_correlation;
  }
};

// The flow at a vertex's pixel `u` of `from`, checked against the images: NaN unless the patch of
// `from` around u has texture in every direction (the smaller eigenvalue of its structure tensor,
// as a gradient RMS, >= min_gradient grey levels per pixel: in uniform regions and along streaks
// flow is only the flow field's interpolation, the aperture problem), and unless the patch warped
// by the flow matches `to` (zero-mean normalised cross-correlation >= min_correlation), which
// catches flow that is smooth where the motion is not.
Eigen::Vector2d CheckedFlow(const GreyFrame& from, const cv::Mat& to, const cv::Mat& flow,
                            const cv::Rect& region, const Eigen::Vector2d& u, int radius,
                            double min_gradient, double min_correlation) {
  const Eigen::Vector2d nan(kNaN, kNaN);
  const Eigen::Vector2d f = SampleFlow(flow, region, u);
  if (!f.allFinite() || radius <= 0) return f;
  PatchSums sums;
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const Eigen::Vector2d q = u + Eigen::Vector2d(dx, dy);
      const Eigen::Vector2d g = SampleFlow(flow, region, q);
      if (!g.allFinite()) return nan;
      const double a = SampleGrey(from.grey, q.x(), q.y());
      const double b = SampleGrey(to, q.x() + g.x(), q.y() + g.y());
      if (!std::isfinite(a) || !std::isfinite(b)) return nan;
      sums.Add(a, b, SampleFloat(from.dx, q.x(), q.y()), SampleFloat(from.dy, q.x(), q.y()));
    }
  }
  return sums.Passes(min_gradient, min_correlation) ? f : nan;
}

// Whether the (2 radius + 1)^2 window of `from` around u, moved by the translation f, supports
// that flow vector: texture in every direction (as in CheckedFlow, the smaller eigenvalue of the
// structure tensor as a gradient RMS, >= min_gradient) and a zero-mean normalised
// cross-correlation with `to` of at least min_correlation.
bool WindowSupportsFlow(const GreyFrame& from, const cv::Mat& to, const Eigen::Vector2d& u,
                        const Eigen::Vector2d& f, int radius, double min_gradient,
                        double min_correlation) {
  PatchSums sums;
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const double x = u.x() + dx, y = u.y() + dy;
      const double a = SampleGrey(from.grey, x, y);
      const double b = SampleGrey(to, x + f.x(), y + f.y());
      if (!std::isfinite(a) || !std::isfinite(b)) return false;
      sums.Add(a, b, SampleFloat(from.dx, x, y), SampleFloat(from.dy, x, y));
    }
  }
  return sums.Passes(min_gradient, min_correlation);
}

// Flow vectors for the pixels `points` of `from` into `to` where the small patch of the dense
// flow's test has too little texture (TrackingOptions::large_patch_radius_px): pyramidal
// Lucas-Kanade (cv::calcOpticalFlowPyrLK) over (2 R + 1)^2 windows started at `starts`, each
// result checked by WindowSupportsFlow on that window with the gradient threshold lowered as the
// window grows (a translation's standard error falls with the square root of the pixel count:
// min_gradient (2 r + 1) / (2 R + 1)), and dropped when it ends farther than R from its start.
// NaN where it fails.
std::vector<Eigen::Vector2d> LargeWindowFlow(const GreyFrame& from, const cv::Mat& to,
                                             const std::vector<Eigen::Vector2d>& points,
                                             const std::vector<Eigen::Vector2d>& starts,
                                             const TrackingOptions& options) {
  std::vector<Eigen::Vector2d> result(points.size(), Eigen::Vector2d(kNaN, kNaN));
  if (points.empty()) return result;
  const int radius = options.large_patch_radius_px;
  std::vector<cv::Point2f> from_points(points.size()), to_points(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    from_points[i] = cv::Point2f(static_cast<float>(points[i].x()), static_cast<float>(points[i].y()));
    to_points[i] = cv::Point2f(static_cast<float>(starts[i].x()), static_cast<float>(starts[i].y()));
  }
  std::vector<uint8_t> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(
      from.grey, to, from_points, to_points, status, error,
      cv::Size(2 * radius + 1, 2 * radius + 1), 2,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
      cv::OPTFLOW_USE_INITIAL_FLOW);
  const double min_gradient =
      options.min_gradient * (2.0 * options.patch_radius_px + 1.0) / (2.0 * radius + 1.0);
  for (size_t i = 0; i < points.size(); ++i) {
    if (!status[i]) continue;
    const Eigen::Vector2d f(to_points[i].x - points[i].x(), to_points[i].y - points[i].y());
    if (!f.allFinite()) continue;
    // Lucas-Kanade refines a start; a result farther from it than the window's half side went
    // down another slope of smooth shading, not after the skin.
    if ((points[i] + f - starts[i]).norm() > radius) continue;
    if (WindowSupportsFlow(from, to, points[i], f, radius, min_gradient,
                           options.min_correlation)) {
      result[i] = points[i] + f;
    }
  }
  return result;
}

// Zero-mean normalised cross-correlation of the (2 r + 1)^2 patch of `from` around `a` with
// the patch of `to` around `b` (translation only); NaN where a patch leaves the image or is
// uniform.
double PatchCorrelation(const cv::Mat& from, const Eigen::Vector2d& a, const cv::Mat& to,
                        const Eigen::Vector2d& b, int radius) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int count = 0;
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      const double p = SampleGrey(from, a.x() + dx, a.y() + dy);
      const double q = SampleGrey(to, b.x() + dx, b.y() + dy);
      if (!std::isfinite(p) || !std::isfinite(q)) return kNaN;
      sa += p;
      sb += q;
      saa += p * p;
      sbb += q * q;
      sab += p * q;
      ++count;
    }
  }
  const double var_a = saa / count - (sa / count) * (sa / count);
  const double var_b = sbb / count - (sb / count) * (sb / count);
  if (!(var_a > 0 && var_b > 0)) return kNaN;
  return (sab / count - (sa / count) * (sb / count)) / std::sqrt(var_a * var_b);
}

// The flow a mesh motion implies in a camera: for every pixel where the frame-0 raster sees the
// mesh, the interpolated displacement of the projections from `from_pixels` to `to_pixels`
// (zero elsewhere: the backdrop does not move). Region-sized CV_32FC2.
cv::Mat PredictedFlow(const Raster& raster, const Triangles& triangles,
                      const std::vector<Eigen::Vector2d>& from_pixels,
                      const std::vector<Eigen::Vector2d>& to_pixels, const cv::Rect& region) {
  cv::Mat flow(region.height, region.width, CV_32FC2, cv::Scalar(0, 0));
  const double max_step = 0.5 * std::min(region.width, region.height);
  for (int y = 0; y < region.height; ++y) {
    for (int x = 0; x < region.width; ++x) {
      const size_t k = static_cast<size_t>(y + region.y) * raster.width + (x + region.x);
      const int f = raster.triangle[k];
      if (f < 0) continue;
      const float w1 = raster.bary1[k], w2 = raster.bary2[k], w0 = 1.0f - w1 - w2;
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      bool finite = true;
      const float w[3] = {w0, w1, w2};
      for (int c = 0; c < 3; ++c) {
        const int v = triangles(f, c);
        const Eigen::Vector2d step = to_pixels[v] - from_pixels[v];
        if (!step.allFinite()) finite = false;
        d += w[c] * step;
      }
      // A displacement beyond the region's size is a vertex gone astray (or behind a camera),
      // not motion: no candidate there (DIS reads out of bounds on such initial flow).
      if (finite && d.norm() <= max_step) {
        flow.at<cv::Vec2f>(y, x) = cv::Vec2f(float(d.x()), float(d.y()));
      }
    }
  }
  return flow;
}

// ---------------------------------------------------------------------------------------------
// The regularised least-squares solve (header, step 6).

// Per triangle, the largest principal stretch of `current` against `reference` (the larger
// singular value of the deformation gradient in the triangle's plane).
double LargestStretch(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                      const Eigen::Vector3d& a2, const Eigen::Vector3d& b2,
                      const Eigen::Vector3d& c2) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d normal = e1.cross(e2);
  if (normal.norm() <= 0 || e1.norm() <= 0) return 1.0;
  const Eigen::Vector3d u = e1.normalized(), w = normal.normalized().cross(u);
  Eigen::Matrix2d rest;
  rest << e1.dot(u), e2.dot(u), e1.dot(w), e2.dot(w);
  Eigen::Matrix<double, 3, 2> posed;
  posed.col(0) = b2 - a2;
  posed.col(1) = c2 - a2;
  const Eigen::Matrix<double, 3, 2> gradient = posed * rest.inverse();
  const Eigen::Matrix2d metric = gradient.transpose() * gradient;
  const double half_trace = 0.5 * metric.trace();
  const double det = metric.determinant();
  return std::sqrt(half_trace + std::sqrt(std::max(0.0, half_trace * half_trace - det)));
}

class SmoothSolver {
 public:
  SmoothSolver(const Mesh& mesh, const PositionsD& reference, const Triangles& triangles,
               const TrackingOptions& options)
      : options_(options), reference_(reference), triangles_(triangles) {
    const int n = static_cast<int>(reference.rows());
    areas_ = VertexAreas(triangles, reference);
    const double mean_area = areas_.sum() / std::max(1, n);
    // Isolated vertices have no area; a floor keeps the system definite.
    for (int v = 0; v < n; ++v) areas_[v] = std::max(areas_[v], 1e-3 * mean_area);
    const VertexAdjacency adjacency = BuildAdjacency(mesh);

    // Each triangle contributes to the operator through its three edges: the cotangent of the
    // opposite angle over 2 (cotangent Laplacian, whose rows divided by the vertex area
    // approximate the Laplace-Beltrami operator, 1 / mm^2), or 1/2 (uniform weights).
    edge_weights_.resize(triangles.rows(), 3);
    for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int i = triangles(f, k), j = triangles(f, (k + 1) % 3), o = triangles(f, (k + 2) % 3);
        if (options.laplacian == LaplacianWeights::kCotangent) {
          const Eigen::Vector3d a = reference.row(i) - reference.row(o);
          const Eigen::Vector3d b = reference.row(j) - reference.row(o);
          const double sine = a.cross(b).norm();
          // Bounded so that a sliver cannot dominate.
          edge_weights_(f, k) = sine > 0 ? 0.5 * std::clamp(a.dot(b) / sine, -1e3, 1e3) : 0.0;
        } else {
          edge_weights_(f, k) = 0.5;
        }
      }
    }
    // Row scales: 1 for the cotangent operator; for uniform weights 4 / h^2 times the vertex
    // area over the weight sum (the umbrella operator is about h^2 / 4 times the Laplacian on a
    // regular mesh of edge length h), so both are used alike below.
    Eigen::VectorXd row_scale = Eigen::VectorXd::Ones(n);
    if (options.laplacian == LaplacianWeights::kUniform) {
      Eigen::VectorXd weight_sum = Eigen::VectorXd::Zero(n), length_sq = Eigen::VectorXd::Zero(n);
      for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
        for (int k = 0; k < 3; ++k) {
          const int i = triangles(f, k), j = triangles(f, (k + 1) % 3);
          const double l2 = (reference.row(i) - reference.row(j)).squaredNorm();
          for (int end : {i, j}) {
            weight_sum[end] += edge_weights_(f, k);
            length_sq[end] += edge_weights_(f, k) * l2;
          }
        }
      }
      for (int v = 0; v < n; ++v) {
        if (weight_sum[v] > 0 && length_sq[v] > 0) {
          row_scale[v] = 4.0 * areas_[v] / length_sq[v];  // = 4 a / (mean h^2 * weight sum)
        }
      }
    }
    // Boundary vertices' rows enter with boundary_smoothness: there the discrete operator (a
    // one-sided average) does not vanish on linear fields, so it resists rigid and affine motion
    // a little; without it, a boundary vertex whose neighbours are boundary vertices too (the rim
    // of a hole) is held by nothing but its own target.
    row_weight_.resize(n);
    for (int v = 0; v < n; ++v) {
      row_weight_[v] = (adjacency.is_boundary[v] ? options.boundary_smoothness : 1.0) *
                       row_scale[v] * row_scale[v] / areas_[v];
    }
    SetTriangleWeights(Eigen::VectorXd::Ones(triangles.rows()));
  }

  // Scales each triangle's contribution to the smoothness (weights in (0, 1]).
  void SetTriangleWeights(const Eigen::VectorXd& weights) {
    const int n = static_cast<int>(reference_.rows());
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<size_t>(triangles_.rows()) * 12);
    for (Eigen::Index f = 0; f < triangles_.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int i = triangles_(f, k), j = triangles_(f, (k + 1) % 3);
        const double w = weights[f] * edge_weights_(f, k);
        entries.emplace_back(i, j, -w);
        entries.emplace_back(j, i, -w);
        entries.emplace_back(i, i, w);
        entries.emplace_back(j, j, w);
      }
    }
    Eigen::SparseMatrix<double> c(n, n);
    c.setFromTriplets(entries.begin(), entries.end());
    smoothness_ = Eigen::SparseMatrix<double>(c.transpose()) * row_weight_.asDiagonal() * c;
    smoothness_ *= std::pow(options_.smoothing_length_mm, 4);
  }

  // Solves for the positions given per-vertex targets (#V by 3) and weights (#V, 0 = no data),
  // the previous frame's positions and the smoothness reference. With `start` (#V by 3, a nearby
  // solution) and a factorisation from an earlier solve, by conjugate gradients preconditioned
  // with that factorisation, from `start`, to a relative residual of kTolerance per coordinate;
  // where that takes more than kMaxIterations, or without them, the system is factorised afresh
  // and solved directly.
  PositionsD Solve(const PositionsD& targets, const Eigen::VectorXd& weights,
                   const PositionsD& previous, const PositionsD& smoothness_reference,
                   const PositionsD* start = nullptr) {
    const int n = static_cast<int>(areas_.size());
    Eigen::VectorXd diagonal(n);
    Eigen::MatrixXd rhs = smoothness_ * Eigen::MatrixXd(smoothness_reference);
    for (int v = 0; v < n; ++v) {
      const double data = areas_[v] * weights[v];
      const double temporal = areas_[v] * options_.temporal_weight;
      diagonal[v] = data + temporal;
      if (data > 0) rhs.row(v) += data * targets.row(v);
      rhs.row(v) += temporal * previous.row(v);
    }
    Eigen::SparseMatrix<double> d(n, n);
    d.reserve(Eigen::VectorXi::Constant(n, 1));
    for (int v = 0; v < n; ++v) d.insert(v, v) = diagonal[v];
    Eigen::SparseMatrix<double> system = smoothness_ + d;
    system.makeCompressed();
    const bool same_pattern = SamePattern(system);
    if (start != nullptr && factorised_ && same_pattern) {
      Eigen::MatrixXd x(*start);
      int iterations = 0;
      const bool converged = ConjugateGradients(system, rhs, &x, &iterations);
      ++work_.iterative_solves;
      work_.iterations += iterations;
      if (converged) return PositionsD(x);
    }
    // The pattern is the same every frame: its analysis (the fill-reducing ordering and the
    // elimination tree) is done once and only the numeric factorisation repeats.
    if (!same_pattern) {
      cholesky_.analyzePattern(system);
      pattern_outer_.assign(system.outerIndexPtr(), system.outerIndexPtr() + n + 1);
      pattern_inner_.assign(system.innerIndexPtr(), system.innerIndexPtr() + system.nonZeros());
    }
    cholesky_.factorize(system);
    ++work_.factorisations;
    if (cholesky_.info() != Eigen::Success) {
      factorised_ = false;
      throw InvalidInput(
          "tracking: the smoothness system could not be factorised; increase temporal_weight");
    }
    factorised_ = true;
    return PositionsD(ApplyFactor(rhs));
  }

  // The work since the last call.
  TrackingWork TakeWork() {
    const TrackingWork work = work_;
    work_ = TrackingWork();
    return work;
  }

  // Relative residual |A x - b| / |b| at which conjugate gradients stop, and their iteration cap.
  static constexpr double kTolerance = 1e-10;
  static constexpr int kMaxIterations = 20;

 private:
  // The last factorisation's solution for the columns of b.
  Eigen::MatrixXd ApplyFactor(const Eigen::MatrixXd& b) {
    Eigen::MatrixXd x(b.rows(), b.cols());
    tbb::parallel_for(0, static_cast<int>(b.cols()),
                      [&](int k) { x.col(k) = cholesky_.solve(b.col(k)); });
    return x;
  }

  // Preconditioned conjugate gradients on the three coordinates at once (each its own
  // iteration), the last factorisation as the preconditioner; false when kMaxIterations do not
  // bring every coordinate's residual to kTolerance times its right-hand side.
  bool ConjugateGradients(const Eigen::SparseMatrix<double>& a, const Eigen::MatrixXd& b,
                          Eigen::MatrixXd* x, int* iterations) {
    const Eigen::ArrayXd limit = kTolerance * b.colwise().norm().transpose().array();
    Eigen::MatrixXd r = b - a * *x;
    *iterations = 0;
    auto converged = [&]() {
      return (r.colwise().norm().transpose().array() <= limit).all();
    };
    if (converged()) return true;
    Eigen::MatrixXd z = ApplyFactor(r);
    Eigen::MatrixXd p = z;
    Eigen::ArrayXd rz = r.cwiseProduct(z).colwise().sum().transpose().array();
    for (int i = 0; i < kMaxIterations; ++i) {
      const Eigen::MatrixXd q = a * p;
      const Eigen::ArrayXd pq = p.cwiseProduct(q).colwise().sum().transpose().array();
      // A coordinate that has converged keeps its solution (alpha 0).
      const Eigen::ArrayXd norms = r.colwise().norm().transpose().array();
      Eigen::ArrayXd alpha = (norms > limit && pq > 0).select(rz / pq, 0.0);
      *x += p * alpha.matrix().asDiagonal();
      r -= q * alpha.matrix().asDiagonal();
      *iterations = i + 1;
      if (converged()) return true;
      z = ApplyFactor(r);
      const Eigen::ArrayXd rz_next = r.cwiseProduct(z).colwise().sum().transpose().array();
      const Eigen::ArrayXd beta = (rz > 0).select(rz_next / rz, 0.0);
      p = z + p * beta.matrix().asDiagonal();
      rz = rz_next;
    }
    return false;
  }

  bool SamePattern(const Eigen::SparseMatrix<double>& m) const {
    return !pattern_outer_.empty() &&
           std::equal(pattern_outer_.begin(), pattern_outer_.end(), m.outerIndexPtr()) &&
           static_cast<Eigen::Index>(pattern_inner_.size()) == m.nonZeros() &&
           std::equal(pattern_inner_.begin(), pattern_inner_.end(), m.innerIndexPtr());
  }

  TrackingOptions options_;
  PositionsD reference_;
  Triangles triangles_;
  Eigen::VectorXd areas_;
  Eigen::Matrix<double, Eigen::Dynamic, 3> edge_weights_;
  Eigen::VectorXd row_weight_;  // per row of the operator: 1 / area (0 on the boundary)
  Eigen::SparseMatrix<double> smoothness_;
  std::vector<Eigen::Index> pattern_outer_;
  std::vector<Eigen::Index> pattern_inner_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> cholesky_;
  bool factorised_ = false;
  TrackingWork work_;
};

// Smoothness weights per triangle: 1, or (membrane_stretch / s)^2 for a triangle whose largest
// principal stretch s against the reference exceeds membrane_stretch (at least 0.05).
Eigen::VectorXd MembraneWeights(const PositionsD& reference, const PositionsD& current,
                                const Triangles& triangles, double membrane_stretch) {
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(triangles.rows());
  if (membrane_stretch <= 0) return weights;
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const int i = triangles(f, 0), j = triangles(f, 1), k = triangles(f, 2);
    const double stretch = LargestStretch(reference.row(i), reference.row(j), reference.row(k),
                                          current.row(i), current.row(j), current.row(k));
    if (stretch > membrane_stretch) {
      weights[f] = std::max(0.05, std::pow(membrane_stretch / stretch, 2));
    }
  }
  return weights;
}

// ---------------------------------------------------------------------------------------------

struct Targets {
  PositionsD points;
  Eigen::VectorXd weights;
  int with_data = 0;
  double residual_sum = 0.0;
  int rejected_views = 0;
};

// Triangulates every vertex from its observations: observed[c][v] (NaN = not observed).
Targets TriangulateAll(const CameraRig& rig,
                       const std::vector<std::vector<Eigen::Vector2d>>& observed,
                       const TrackingOptions& options, int num_vertices) {
  Targets targets;
  targets.points = PositionsD::Zero(num_vertices, 3);
  targets.weights = Eigen::VectorXd::Zero(num_vertices);
  const int cameras = static_cast<int>(rig.cameras.size());
  std::vector<int> views(num_vertices, 0), rejected(num_vertices, 0);
  std::vector<double> residual(num_vertices, 0.0);
  tbb::parallel_for(
      tbb::blocked_range<int>(0, num_vertices, 256), [&](const tbb::blocked_range<int>& range) {
        std::vector<PointObservation> observations;
        for (int v = range.begin(); v < range.end(); ++v) {
          observations.clear();
          for (int c = 0; c < cameras; ++c) {
            if (observed[c][v].allFinite()) observations.push_back({c, observed[c][v]});
          }
          views[v] = static_cast<int>(observations.size());
          if (views[v] < options.triangulation.min_views) continue;
          const TriangulatedPoint point =
              TriangulatePoint(rig, observations, options.triangulation);
          rejected[v] = views[v] - point.views_used;
          if (!point.valid) continue;
          const double s2 = options.residual_scale_px * options.residual_scale_px;
          const double rms2 = point.rms_residual_px * point.rms_residual_px;
          targets.points.row(v) = point.point_in_world.transpose();
          targets.weights[v] =
              double(point.views_used) / options.triangulation.min_views * s2 / (s2 + rms2);
          residual[v] = point.rms_residual_px;
        }
      });
  for (int v = 0; v < num_vertices; ++v) {
    if (targets.weights[v] > 0) {
      ++targets.with_data;
      targets.residual_sum += residual[v];
    }
    targets.rejected_views += rejected[v];
  }
  return targets;
}

void CheckReference(const Mesh& reference) {
  if (reference.n_vertices() == 0) throw InvalidInput("tracking: the reference mesh is empty");
  if (reference.n_faces() == 0) {
    throw InvalidInput(
        "tracking: the reference mesh has no triangles (a point cloud cannot be "
        "tracked; mesh it first)");
  }
  for (const auto vh : reference.vertices()) {
    if (!reference.point(vh).allFinite()) {
      throw InvalidInput("tracking: vertex " + std::to_string(vh.idx()) +
                         " of the reference mesh has a non-finite coordinate");
    }
  }
}

}  // namespace

const OptionTable<TrackingOptions>& TrackingOptions::Describe() {
  using O = TrackingOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Choice("flow_preset", &O::flow_preset,
                  {{"fine", FlowPreset::kFine}, {"medium", FlowPreset::kMedium}},
                  "optical flow: fine (full resolution) or medium (faster)")
          .Add("flow_margin_px", &O::flow_margin_px, Between(0, 1000),
               "flow box: the face's projection grown by this, px")
          .Add("min_facing_cosine", &O::min_facing_cosine, OptionRange{0, 1, false, true},
               "visibility: normal against line of sight, lowest cosine")
          .Add("depth_tolerance_mm", &O::depth_tolerance_mm, Above(0, 1e4),
               "visibility: occlusion tolerance, mm")
          .Add("image_margin_px", &O::image_margin_px, Between(0, 1e4),
               "projections closer to the image border are not used, px")
          .Add("large_patch_radius_px", &O::large_patch_radius_px, Between(0, 30),
               "where the flow's patch has too little texture: Lucas-Kanade over windows of this "
               "radius, px (0 = off)")
          .Add("velocity_seed", &O::velocity_seed,
               "seed the frame-to-frame flow with the last frame's motion")
          .Add("patch_radius_px", &O::patch_radius_px, Between(0, 20),
               "flow check patch radius, px (0 = no test)")
          .Add("min_gradient", &O::min_gradient, Between(0, 255),
               "flow check: lowest texture (RMS gradient, grey levels per px)")
          .Add("min_correlation", &O::min_correlation, Between(-1, 1),
               "flow check: lowest normalised cross-correlation")
          .Add("anchor_weight", &O::anchor_weight, Between(0, 1),
               "weight of the flow from the reference frame in the blend")
          .Add("anchor_agreement_px", &O::anchor_agreement_px, Above(0, 1e4),
               "largest disagreement at which the anchor flow is used, px")
          .Add("reanchor_margin", &O::reanchor_margin, Between(-1, 2),
               "beyond it, the anchor alone where it matches frame 0 better by this (-1 off)")
          .Nest("triangulation", &O::triangulation, TriangulationOptions::Describe())
          .Add("residual_scale_px", &O::residual_scale_px, Above(0, 1e4),
               "confidence weight's residual scale, px")
          .Add("smoothing_length_mm", &O::smoothing_length_mm, Between(0, 1e4),
               "length over which the displacement is smoothed, mm")
          .Choice("laplacian", &O::laplacian,
                  {{"cotangent", LaplacianWeights::kCotangent},
                   {"uniform", LaplacianWeights::kUniform}},
                  "Laplacian weights of the smoothness")
          .Choice("smoothness_reference", &O::smoothness_reference,
                  {{"previous_frame", SmoothnessReference::kPreviousFrame},
                   {"reference_frame", SmoothnessReference::kReferenceFrame}},
                  "smooth each frame's motion or the displacement from the reference")
          .Add("membrane_stretch", &O::membrane_stretch, Between(0, 100),
               "triangles stretched beyond this are membranes (0 = off)")
          .Add("boundary_smoothness", &O::boundary_smoothness, Between(0, 1),
               "weight of the boundary vertices' smoothness rows")
          .Add("temporal_weight", &O::temporal_weight, Above(0, 1e6),
               "pull towards the previous frame's positions")
          .Add("robust_scale_mm", &O::robust_scale_mm, Above(0, 1e4),
               "robust solve: Cauchy scale, mm")
          .Add("robust_iterations", &O::robust_iterations, Between(0, 10),
               "robust solve: reweighting iterations (0 = plain least squares)");
  return table;
}

void TrackingOptions::Check() const {
  Describe().CheckRanges(*this, "tracking");
  Require(membrane_stretch == 0 || membrane_stretch > 1, "membrane_stretch", membrane_stretch,
          "must be 0 (off) or above 1");
  triangulation.Check();
}


TrackingResult TrackMesh(const CameraRig& rig, TrackingFrameSource& frames,
                         const Mesh& reference_mm, const TrackingOptions& options) {
  options.Check();
  rig.Check();
  const int cameras = static_cast<int>(rig.cameras.size());
  if (cameras < 2) {
    throw InvalidInput("tracking needs at least 2 cameras; the rig has " + std::to_string(cameras));
  }
  if (frames.NumCameras() != cameras) {
    throw InvalidInput("tracking: the frame source has " + std::to_string(frames.NumCameras()) +
                       " cameras, the rig " + std::to_string(cameras));
  }
  const int num_frames = frames.NumFrames(0);
  for (int c = 0; c < cameras; ++c) {
    if (frames.NumFrames(c) != num_frames) {
      auto count = [](int frames) {
        return std::to_string(frames) + (frames == 1 ? " frame" : " frames");
      };
      throw InvalidInput("tracking: camera " + rig.cameras[c].name + " has " +
                         count(frames.NumFrames(c)) + ", " + rig.cameras[0].name + " has " +
                         count(num_frames) +
                         ": synchronize the videos to a common frame range first");
    }
  }
  if (num_frames < 1) {
    throw InvalidInput("tracking: camera " + rig.cameras[0].name + " has no frames");
  }
  CheckReference(reference_mm);

  const PositionsD reference = MeshPositions(reference_mm);
  const Triangles triangles = MeshTriangles(reference_mm);
  const int n = static_cast<int>(reference.rows());

  auto fetch = [&](int c, int f) {
    const Image image = frames.Frame(c, f);
    const Camera& camera = rig.cameras[c];
    if (image.width != camera.width || image.height != camera.height ||
        image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
      throw InvalidInput("tracking: frame " + std::to_string(f) + " of camera " + camera.name +
                         " is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                         ", the rig says " + std::to_string(camera.width) + "x" +
                         std::to_string(camera.height));
    }
    return Grey(image);
  };

  TrackingResult result;
  result.sequence = MeshSequence(reference_mm);
  if (num_frames == 1) return result;

  SmoothSolver solver(reference_mm, reference, triangles, options);

  // Frame 0: the anchor images, views and projections.
  // Frame 0 is kept for the anchor flow, frame t-1 for the sequential flow.
  std::vector<GreyFrame> anchor_frames(cameras), previous_frames(cameras);
  std::vector<cv::Mat> current_images(cameras);
  for (int c = 0; c < cameras; ++c) anchor_frames[c] = MakeGreyFrame(fetch(c, 0));
  previous_frames = anchor_frames;
  std::vector<View> anchor_views(cameras);
  {
    const PositionsD normals = VertexNormals(triangles, reference);
    tbb::parallel_for(0, cameras, [&](int c) {
      ComputeView(rig.cameras[c], reference, normals, triangles, options, &anchor_views[c]);
    });
  }
  // One DIS object per camera and pass (see ComputeFlow): the anchor pass always gives an
  // initial flow, the sequential pass always or never (TrackingOptions::velocity_seed).
  std::vector<cv::Ptr<cv::DISOpticalFlow>> sequential_dis(cameras), anchor_dis(cameras);
  for (int c = 0; c < cameras; ++c) {
    sequential_dis[c] = MakeFlow(options.flow_preset);
    anchor_dis[c] = MakeFlow(options.flow_preset);
  }

  PositionsD previous = reference, before_previous = reference;
  std::vector<View> previous_views = anchor_views;
  std::vector<View> predicted_views(cameras);
  std::vector<std::vector<Eigen::Vector2d>> sequential(cameras), observed(cameras);
  std::vector<std::vector<uint8_t>> seen(cameras);
  std::vector<cv::Mat> sequential_flow(cameras);
  std::vector<cv::Rect> sequential_region(cameras);
  const Eigen::Vector2d missing(kNaN, kNaN);

  Progress progress("tracking", num_frames - 1);
  for (int t = 1; t < num_frames; ++t) {
    for (int c = 0; c < cameras; ++c) current_images[c] = fetch(c, t);

    // Pass 1: sequential flow t-1 -> t from the previous mesh's projections.
    // Where the time goes (reported at verbose level): flow, triangulation, smoothness, solve,
    // views.
    double seconds[5] = {0, 0, 0, 0, 0};
    Stopwatch step;
    auto lap = [&](int slot) {
      seconds[slot] += step.Seconds();
      step = Stopwatch();
    };
    tbb::parallel_for(0, cameras, [&](int c) {
      const Camera& camera = rig.cameras[c];
      const View& view = previous_views[c];
      sequential_region[c] =
          FlowRegion({&view.pixels}, camera.width, camera.height, options.flow_margin_px);
      // Seeded (TrackingOptions::velocity_seed) with the flow the last frame's motion implies
      // if it went on: zero at the first frame, so every call of this object has a seed.
      cv::Mat seed;
      if (options.velocity_seed) {
        std::vector<Eigen::Vector2d> ahead(n);
        for (int v = 0; v < n; ++v) {
          const Eigen::Vector3d x = 2.0 * previous.row(v).transpose() -
                                    before_previous.row(v).transpose();
          ahead[v] = camera.Project(x);
        }
        seed = PredictedFlow(view.raster, triangles, view.pixels, ahead, sequential_region[c]);
      }
      sequential_flow[c] = ComputeFlow(*sequential_dis[c], previous_frames[c].grey,
                                       current_images[c], sequential_region[c], seed);
      sequential[c].assign(n, missing);
      std::vector<int> retry;
      std::vector<Eigen::Vector2d> retry_points, retry_starts;
      for (int v = 0; v < n; ++v) {
        if (!view.visible[v]) continue;
        const Eigen::Vector2d f = CheckedFlow(
            previous_frames[c], current_images[c], sequential_flow[c], sequential_region[c],
            view.pixels[v], options.patch_radius_px, options.min_gradient, options.min_correlation);
        if (f.allFinite()) {
          sequential[c][v] = view.pixels[v] + f;
        } else if (options.large_patch_radius_px > 0) {
          // Started where the dense flow points (its interpolation), else where the vertex was.
          const Eigen::Vector2d g =
              SampleFlow(sequential_flow[c], sequential_region[c], view.pixels[v]);
          retry.push_back(v);
          retry_points.push_back(view.pixels[v]);
          retry_starts.push_back(view.pixels[v] + (g.allFinite() ? g : Eigen::Vector2d::Zero()));
        }
      }
      const std::vector<Eigen::Vector2d> found = LargeWindowFlow(
          previous_frames[c], current_images[c], retry_points, retry_starts, options);
      for (size_t i = 0; i < retry.size(); ++i) sequential[c][retry[i]] = found[i];
    });
    const PositionsD& smoothness_reference =
        options.smoothness_reference == SmoothnessReference::kReferenceFrame ? reference : previous;
    lap(0);
    Targets first = TriangulateAll(rig, sequential, options, n);
    lap(1);
    solver.SetTriangleWeights(
        MembraneWeights(reference, previous, triangles, options.membrane_stretch));
    lap(2);
    // Solves with the targets' weights, then reweights them by their distance from the solution
    // (Cauchy) and solves again; counts the targets left far from the solution. The first solve
    // of a pass factorises (the triangle weights changed); the re-solves change only the diagonal
    // and run conjugate gradients from the last solution, preconditioned by that factorisation.
    const auto robust_solve = [&](const Targets& targets, int* outliers) {
      PositionsD x = solver.Solve(targets.points, targets.weights, previous, smoothness_reference);
      const double s2 = options.robust_scale_mm * options.robust_scale_mm;
      Eigen::VectorXd weights = targets.weights;
      for (int iteration = 0; iteration < options.robust_iterations; ++iteration) {
        for (int v = 0; v < n; ++v) {
          if (targets.weights[v] <= 0) continue;
          const double r2 = (x.row(v) - targets.points.row(v)).squaredNorm();
          weights[v] = targets.weights[v] * s2 / (s2 + r2);
        }
        const PositionsD last = x;
        x = solver.Solve(targets.points, weights, previous, smoothness_reference, &last);
      }
      *outliers = 0;
      for (int v = 0; v < n; ++v) {
        if (targets.weights[v] > 0 && (x.row(v) - targets.points.row(v)).squaredNorm() > s2) {
          ++*outliers;
        }
      }
      return x;
    };
    int outliers = 0;
    const PositionsD predicted = robust_solve(first, &outliers);
    lap(3);
    // Pass 2: anchor flow 0 -> t initialised with the flow the prediction implies; observations
    // only where the vertex is visible at t-1 and in the prediction.
    const PositionsD predicted_normals = VertexNormals(triangles, predicted);
    std::vector<int> anchored(cameras, 0), reanchored(cameras, 0), observations(cameras, 0);
    tbb::parallel_for(0, cameras, [&](int c) {
      const Camera& camera = rig.cameras[c];
      ComputeView(camera, predicted, predicted_normals, triangles, options, &predicted_views[c]);
      const View& anchor = anchor_views[c];
      const View& predicted_view = predicted_views[c];
      const cv::Rect region = FlowRegion({&anchor.pixels, &predicted_view.pixels}, camera.width,
                                         camera.height, options.flow_margin_px);
      cv::Mat anchor_flow;
      if (options.anchor_weight > 0) {
        const cv::Mat initial =
            PredictedFlow(anchor.raster, triangles, anchor.pixels, predicted_view.pixels, region);
        anchor_flow =
            ComputeFlow(*anchor_dis[c], anchor_frames[c].grey, current_images[c], region, initial);
      }
      observed[c].assign(n, missing);
      seen[c].assign(n, 0);
      for (int v = 0; v < n; ++v) {
        seen[c][v] = previous_views[c].visible[v] && predicted_view.visible[v];
      }
      // The anchor observations: the dense flow's where its patch test passes, else (with
      // large_patch_radius_px) the large window's, started at the sequential observation.
      std::vector<Eigen::Vector2d> anchor_pixel(n, missing);
      if (options.anchor_weight > 0) {
        std::vector<int> retry;
        std::vector<Eigen::Vector2d> retry_points, retry_starts;
        for (int v = 0; v < n; ++v) {
          if (!seen[c][v] || !sequential[c][v].allFinite() || !anchor.visible[v]) continue;
          const Eigen::Vector2d f = CheckedFlow(anchor_frames[c], current_images[c], anchor_flow,
                                                region, anchor.pixels[v], options.patch_radius_px,
                                                options.min_gradient, options.min_correlation);
          if (f.allFinite()) {
            anchor_pixel[v] = anchor.pixels[v] + f;
          } else if (options.large_patch_radius_px > 0) {
            retry.push_back(v);
            retry_points.push_back(anchor.pixels[v]);
            retry_starts.push_back(sequential[c][v]);
          }
        }
        const std::vector<Eigen::Vector2d> found = LargeWindowFlow(
            anchor_frames[c], current_images[c], retry_points, retry_starts, options);
        for (size_t i = 0; i < retry.size(); ++i) anchor_pixel[retry[i]] = found[i];
      }
      for (int v = 0; v < n; ++v) {
        if (!seen[c][v] || !sequential[c][v].allFinite()) continue;
        Eigen::Vector2d u = sequential[c][v];
        if (options.anchor_weight > 0 && anchor.visible[v]) {
          const Eigen::Vector2d u_anchor = anchor_pixel[v];
          const Eigen::Vector2d f = u_anchor - anchor.pixels[v];
          if (f.allFinite() && (u_anchor - u).norm() <= options.anchor_agreement_px) {
            u = (1.0 - options.anchor_weight) * u + options.anchor_weight * u_anchor;
            ++anchored[c];
          } else if (f.allFinite() && options.reanchor_margin >= 0 && options.patch_radius_px > 0) {
            const cv::Mat& grey0 = anchor_frames[c].grey;
            const double with_anchor = PatchCorrelation(grey0, anchor.pixels[v], current_images[c],
                                                        u_anchor, options.patch_radius_px);
            const double with_sequential = PatchCorrelation(
                grey0, anchor.pixels[v], current_images[c], u, options.patch_radius_px);
            if (with_anchor >= options.min_correlation &&
                !(with_sequential > with_anchor - options.reanchor_margin)) {
              u = u_anchor;
              ++reanchored[c];
            }
          }
        }
        observed[c][v] = u;
        ++observations[c];
      }
    });
    lap(0);
    Targets second = TriangulateAll(rig, observed, options, n);
    lap(1);
    solver.SetTriangleWeights(
        MembraneWeights(reference, predicted, triangles, options.membrane_stretch));
    lap(2);
    PositionsD current = robust_solve(second, &outliers);
    if (!current.allFinite()) {
      throw InvalidInput("tracking: frame " + std::to_string(t) +
                         " gave non-finite positions; check the rig calibration and the frames");
    }

    lap(3);
    TrackingFrameQuality quality;
    quality.frame = t;
    quality.coverage = double(second.with_data) / n;
    quality.mean_residual_px = second.with_data > 0 ? second.residual_sum / second.with_data : 0.0;
    int seen_enough = 0, seen_without_data = 0;
    for (int v = 0; v < n; ++v) {
      int cameras_seeing = 0;
      for (int c = 0; c < cameras; ++c) cameras_seeing += seen[c][v];
      if (cameras_seeing < options.triangulation.min_views) continue;
      ++seen_enough;
      seen_without_data += second.weights[v] <= 0;
    }
    quality.visible_fraction = double(seen_enough) / n;
    quality.smoothness_only_fraction =
        seen_enough > 0 ? double(seen_without_data) / seen_enough : 0.0;
    int anchored_total = 0, reanchored_total = 0, observation_total = 0;
    for (int c = 0; c < cameras; ++c) {
      anchored_total += anchored[c];
      reanchored_total += reanchored[c];
      observation_total += observations[c];
    }
    quality.anchored_fraction =
        observation_total > 0 ? double(anchored_total) / observation_total : 0.0;
    quality.reanchored_fraction =
        observation_total > 0 ? double(reanchored_total) / observation_total : 0.0;
    quality.rejected_views = second.rejected_views;
    quality.outlier_fraction = second.with_data > 0 ? double(outliers) / second.with_data : 0.0;
    result.quality.push_back(quality);
    result.sequence.AddFrame(current.cast<float>());
    // The next frame starts from this one.
    const PositionsD current_normals = VertexNormals(triangles, current);
    tbb::parallel_for(0, cameras, [&](int c) {
      ComputeView(rig.cameras[c], current, current_normals, triangles, options, &previous_views[c]);
    });
    before_previous = previous;
    previous = current;
    tbb::parallel_for(0, cameras, [&](int c) {
      previous_frames[c] = MakeGreyFrame(std::move(current_images[c]));
    });
    lap(4);
    TrackingFrameTiming timing;
    timing.frame = t;
    timing.flow_seconds = seconds[0];
    timing.triangulation_seconds = seconds[1];
    timing.smoothness_seconds = seconds[2];
    timing.solve_seconds = seconds[3];
    timing.views_seconds = seconds[4];
    timing.work = solver.TakeWork();
    result.timing.push_back(timing);
    LogVerbose(
        "tracking frame " + std::to_string(t) + ": coverage " + FormatNumber(quality.coverage) +
        ", residual " + FormatNumber(quality.mean_residual_px) + " px, anchored " +
        FormatNumber(quality.anchored_fraction) + ", re-anchored " +
        FormatNumber(quality.reanchored_fraction) + "; seconds: flow " + FormatNumber(seconds[0]) +
        ", triangulation " + FormatNumber(seconds[1]) + ", smoothness " + FormatNumber(seconds[2]) +
        ", solve " + FormatNumber(seconds[3]) + ", views " + FormatNumber(seconds[4]));
    progress.Advance();
  }
  progress.Finish();
  return result;
}

}  // namespace facecap
