#include "reconstruct/stereo.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <utility>

#include "core/error.h"
#include "core/log.h"

namespace facecap {
namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
// Disparities of the four rectified pixels around a sample are interpolated only when they lie
// within this many pixels of each other: a larger spread is a depth edge, not a slope (a face
// surface at 60 degrees to the view changes by under one pixel of disparity per pixel).
constexpr float kMaxInterpolationSpreadPx = 2.0f;

std::string Field(const char* name) { return std::string("StereoOptions.") + name; }

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

Eigen::Matrix3d ToEigen3(const cv::Mat& m) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out(r, c) = m.at<double>(r, c);
  }
  return out;
}

cv::Mat DistortionToCv(const Camera& camera) {
  cv::Mat out(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) out.at<double>(0, i) = camera.distortion[i];
  return out;
}

cv::Mat Grey(const Image& image) {
  // The Image's buffer is RGB, row-major: wrap it without copying, then convert.
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.rgb.data()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  return grey;
}

void CheckImage(const Camera& camera, const Image& image) {
  if (image.width != camera.width || image.height != camera.height ||
      image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw InvalidInput("the image of camera " + camera.name + " is " + std::to_string(image.width) +
                       "x" + std::to_string(image.height) + " pixels, the camera's is " +
                       std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                       ": give each camera its own image");
  }
}

int SgbmModeToCv(SgbmMode mode) {
  switch (mode) {
    case SgbmMode::kThreeWay:
      return cv::StereoSGBM::MODE_SGBM_3WAY;
    case SgbmMode::kHH:
      return cv::StereoSGBM::MODE_HH;
    case SgbmMode::kFivePath:
      return cv::StereoSGBM::MODE_SGBM;
  }
  return cv::StereoSGBM::MODE_SGBM_3WAY;
}

// The geometry of a rectified pair. Index 0 is the left view, 1 the right view. A point p in
// the rectified frame of the left view is p - (baseline, 0, 0) in the right view's (the two
// rectified frames are parallel); a pixel (x, y) of view k looks along
// ((x - cx[k]) / focal, (y - cy) / focal, 1), and disparity d = x_left - x_right gives the
// rectified depth Z = focal * baseline / (d - (cx[0] - cx[1])).
struct Rectification {
  // Rotation from each view's camera frame into its rectified frame (stereoRectify's R1, R2).
  Eigen::Matrix3d rect_from_cam[2];
  double focal = 0.0;
  double cx[2] = {0.0, 0.0};
  double cy = 0.0;
  double baseline = 0.0;
  int width = 0;
  int height = 0;
  int min_disparity = 0;
  int disparity_count = 0;

  Eigen::Matrix3d K(int view) const {
    Eigen::Matrix3d k;
    k << focal, 0.0, cx[view], 0.0, focal, cy, 0.0, 0.0, 1.0;
    return k;
  }
  double DisparityOffset() const { return cx[0] - cx[1]; }
  // The disparity of a point given in the left view's rectified frame.
  double DisparityOf(const Eigen::Vector3d& point_in_rect_left) const {
    return focal * baseline / point_in_rect_left.z() + DisparityOffset();
  }
};

Rectification Rectify(const Camera& left, const Camera& right, const StereoOptions& options) {
  // right_from_left: x_right = R x_left + T.
  const Eigen::Matrix3d R = right.R * left.R.transpose();
  const Eigen::Vector3d T = right.t - R * left.t;
  if (T.norm() < 1e-6) {
    throw InvalidInput("cameras " + left.name + " and " + right.name +
                       " are at the same place: stereo needs a baseline");
  }
  cv::Mat R1, R2, P1, P2, Q;
  const cv::Size size(left.width, left.height);
  cv::stereoRectify(ToCv(left.K), DistortionToCv(left), ToCv(right.K), DistortionToCv(right), size,
                    ToCv(R), cv::Mat(cv::Vec3d(T.x(), T.y(), T.z())), R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, -1, size);
  Rectification rect;
  rect.rect_from_cam[0] = ToEigen3(R1);
  rect.rect_from_cam[1] = ToEigen3(R2);
  // The baseline in the rectified frames: stereoRectify turns it onto the x axis (rows) when it
  // is mostly horizontal, onto the y axis (columns) otherwise; only rows are matched here.
  const Eigen::Vector3d t_rect = rect.rect_from_cam[1] * T;
  if (std::abs(t_rect.x()) < 0.99 * t_rect.norm() || t_rect.x() > 0.0) {
    throw InvalidInput("cameras " + left.name + " and " + right.name +
                       " are not side by side (their baseline runs along the image columns): "
                       "pair cameras that stand next to each other horizontally");
  }
  rect.baseline = -t_rect.x();

  // The rectified views keep about the cameras' pixel size; the principal points are chosen so
  // that the middle of the depth range in front of both cameras lands in the middle of both views
  // (stereoRectify's own choice keeps the two views' optical centres, which for converging
  // cameras pushes the face towards opposite borders).
  rect.focal = options.rectified_scale * 0.25 *
               (left.K(0, 0) + left.K(1, 1) + right.K(0, 0) + right.K(1, 1));
  rect.width = std::max(16, static_cast<int>(std::lround(options.rectified_scale * left.width)));
  rect.height = std::max(16, static_cast<int>(std::lround(options.rectified_scale * left.height)));
  // Harmonic mean: the middle of the range of disparities.
  const double middle_depth = 2.0 / (1.0 / options.min_depth_mm + 1.0 / options.max_depth_mm);
  const Eigen::Vector3d bisector = (left.ViewDirection() + right.ViewDirection()).normalized();
  const Eigen::Vector3d middle_in_world =
      0.5 * (left.Center() + right.Center()) + middle_depth * bisector;
  const Eigen::Vector3d middle = rect.rect_from_cam[0] * left.PointInCamera(middle_in_world);
  if (!(middle.z() > 0.0)) {
    throw InvalidInput("cameras " + left.name + " and " + right.name +
                       " do not look the same way: stereo needs overlapping views");
  }
  rect.cy = 0.5 * (rect.height - 1) - rect.focal * middle.y() / middle.z();
  rect.cx[0] = 0.5 * (rect.width - 1) - rect.focal * middle.x() / middle.z();
  rect.cx[1] = 0.5 * (rect.width - 1) - rect.focal * (middle.x() - rect.baseline) / middle.z();

  // The disparity search covers every point of the depth range seen by either camera: sample each
  // camera's image on a grid of rays, at both ends of the range.
  double d_min = std::numeric_limits<double>::infinity(), d_max = -d_min;
  const int steps = 10;
  for (int view = 0; view < 2; ++view) {
    const Camera& camera = view == 0 ? left : right;
    const Eigen::Matrix3d K_inv = camera.K.inverse();
    for (int i = 0; i <= steps; ++i) {
      for (int j = 0; j <= steps; ++j) {
        const Eigen::Vector3d ray = K_inv * Eigen::Vector3d((camera.width - 1.0) * i / steps,
                                                            (camera.height - 1.0) * j / steps, 1.0);
        for (double z : {options.min_depth_mm, options.max_depth_mm}) {
          Eigen::Vector3d p = rect.rect_from_cam[view] * (z * ray);
          if (view == 1) p.x() += rect.baseline;
          if (p.z() <= 0.0) continue;
          const double d = rect.DisparityOf(p);
          d_min = std::min(d_min, d);
          d_max = std::max(d_max, d);
        }
      }
    }
  }
  rect.min_disparity = static_cast<int>(std::floor(d_min)) - 1;
  const int span = static_cast<int>(std::ceil(d_max)) + 1 - rect.min_disparity;
  rect.disparity_count = (span + 15) / 16 * 16;  // StereoSGBM's step
  const int content_width = rect.width;
  if (rect.disparity_count > content_width / 2) {
    throw InvalidInput("the depth range " + FormatNumber(options.min_depth_mm) + " to " +
                       FormatNumber(options.max_depth_mm) + " mm spans " +
                       std::to_string(rect.disparity_count) + " disparities between cameras " +
                       left.name + " and " + right.name + ", more than half the rectified width (" +
                       std::to_string(rect.width) +
                       " px): narrow StereoOptions.min_depth_mm / max_depth_mm");
  }
  // StereoSGBM gives no disparity to left-view pixels x < max_disparity and x >= width +
  // min_disparity (their matches could leave the right view), and mirrored for the right view.
  // Both views get `pad` extra columns on each side, so that every rectified pixel of the
  // camera's image lies where matching is possible; disparities do not change.
  const int max_disparity = rect.min_disparity + rect.disparity_count;
  const int pad = std::max({0, max_disparity, -rect.min_disparity});
  rect.width = content_width + 2 * pad;
  rect.cx[0] += pad;
  rect.cx[1] += pad;
  return rect;
}

struct RectifiedView {
  cv::Mat grey;
  // 255 where matching may give a disparity: the whole matching window lies inside what the
  // camera saw (no black border) and its contrast reaches StereoOptions::min_texture_grey.
  cv::Mat usable;
  // 255 where the pixel itself lies inside what the camera saw.
  cv::Mat seen;
};

// 255 where a (window x window) block around the pixel lies inside what the camera saw (`seen`,
// 255 where the pixel was) and its grey levels have a standard deviation of at least min_grey.
cv::Mat UsableBlocks(const cv::Mat& grey, const cv::Mat& seen, int window, double min_grey) {
  cv::Mat f, mean, mean_sq;
  grey.convertTo(f, CV_32F);
  cv::boxFilter(f, mean, CV_32F, cv::Size(window, window));
  cv::boxFilter(f.mul(f), mean_sq, CV_32F, cv::Size(window, window));
  const double min_variance = min_grey * min_grey;
  cv::Mat textured(grey.size(), CV_8U);
  for (int y = 0; y < grey.rows; ++y) {
    const float* m = mean.ptr<float>(y);
    const float* m2 = mean_sq.ptr<float>(y);
    uint8_t* t = textured.ptr<uint8_t>(y);
    for (int x = 0; x < grey.cols; ++x) t[x] = m2[x] - m[x] * m[x] >= min_variance ? 255 : 0;
  }
  // Every pixel of the window was seen (the erosion of `seen`), and the window has contrast.
  cv::Mat eroded;
  cv::erode(seen, eroded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(window, window)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  return eroded & textured;
}

RectifiedView RectifyImage(const Camera& camera, const cv::Mat& grey, const Rectification& rect,
                           int view, const StereoOptions& options) {
  cv::Mat map_x, map_y;
  cv::initUndistortRectifyMap(ToCv(camera.K), DistortionToCv(camera),
                              ToCv(rect.rect_from_cam[view]), ToCv(rect.K(view)),
                              cv::Size(rect.width, rect.height), CV_32FC1, map_x, map_y);
  RectifiedView out;
  cv::remap(grey, out.grey, map_x, map_y, cv::INTER_CUBIC, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat seen(out.grey.size(), CV_8U);
  for (int y = 0; y < out.grey.rows; ++y) {
    const float* mx = map_x.ptr<float>(y);
    const float* my = map_y.ptr<float>(y);
    uint8_t* s = seen.ptr<uint8_t>(y);
    for (int x = 0; x < out.grey.cols; ++x) {
      s[x] = mx[x] >= 0.0f && my[x] >= 0.0f && mx[x] <= camera.width - 1.0f &&
                     my[x] <= camera.height - 1.0f
                 ? 255
                 : 0;
    }
  }
  out.usable =
      UsableBlocks(out.grey, seen, std::max(3, options.block_size), options.min_texture_grey);
  out.seen = seen;
  return out;
}

// StereoSGBM's fixed-point output as float pixels, NaN where there is no match or the view is
// not usable there.
cv::Mat DisparityToFloat(const cv::Mat& fixed, int min_disparity, const cv::Mat& usable,
                         int* matched) {
  cv::Mat out(fixed.size(), CV_32F);
  *matched = 0;
  for (int y = 0; y < fixed.rows; ++y) {
    const int16_t* in = fixed.ptr<int16_t>(y);
    const uint8_t* u = usable.ptr<uint8_t>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < fixed.cols; ++x) {
      if (in[x] < min_disparity * 16 || !u[x]) {
        o[x] = kNaNf;
      } else {
        o[x] = in[x] / 16.0f;
        ++*matched;
      }
    }
  }
  return out;
}

// Keys' cubic convolution (a = -0.5) along a row: the value and the slope at x. False when the
// four taps leave the row.
inline bool SampleRow(const float* row, int cols, double x, double* value, double* slope) {
  const int i = static_cast<int>(std::floor(x));
  if (i < 1 || i + 2 >= cols) return false;
  const double t = x - i;
  const double p0 = row[i - 1], p1 = row[i], p2 = row[i + 1], p3 = row[i + 2];
  // Catmull-Rom form of the same kernel.
  const double a = -0.5 * p0 + 1.5 * p1 - 1.5 * p2 + 0.5 * p3;
  const double b = p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3;
  const double c = -0.5 * p0 + 0.5 * p2;
  *value = ((a * t + b) * t + c) * t + p1;
  *slope = (3.0 * a * t + 2.0 * b) * t + c;
  return true;
}

// Sub-pixel refinement of semi-global matching's disparities. SGBM interpolates its integer
// costs with a parabola, whose estimates cluster at whole disparities ("pixel locking": on the
// synthetic rig a plane facing both cameras came out 0.28 mm too far at 500 mm), and its
// smoothness term turns slanted surfaces into staircases. Here each disparity is refined by
// Gauss-Newton on the photometric error over a (2 radius + 1)^2 window with a slanted disparity
// d + gx dx + gy dy (skin is rarely parallel to the image), the other view sampled by cubic
// interpolation along the row, and a gain and an offset between the views (cameras expose
// differently): minimise sum (self(x) - gain other(x + sign (d + gx dx + gy dy)) - offset)^2.
// The slant starts from the SGBM disparities around the pixel. A refinement that moves more than
// a pixel from SGBM's disparity, or whose window leaves the image, is rejected: the window does
// not see one surface there.
//
// `max_move_px` bounds the distance from the starting disparity. With `max_sigma_px` finite, a
// refinement is also rejected when the disparity's standard error (the residual variance times
// the disparity's entry of the inverse normal matrix) exceeds it: the window has too little
// texture for the disparity to be measured, however well the images happen to agree.
void RefineSubpixel(const cv::Mat& self, const cv::Mat& other, int sign, int radius,
                    cv::Mat& disparity, double max_move_px = 1.0,
                    double max_sigma_px = std::numeric_limits<double>::infinity()) {
  using Vector5d = Eigen::Matrix<double, 5, 1>;
  using Matrix5d = Eigen::Matrix<double, 5, 5>;
  const cv::Mat start = disparity.clone();
  // The SGBM slant at a pixel: central differences over +-2 pixels where both ends matched.
  auto slope = [&](int x, int y, int ux, int uy) {
    const int x0 = x - 2 * ux, y0 = y - 2 * uy, x1 = x + 2 * ux, y1 = y + 2 * uy;
    if (x0 < 0 || y0 < 0 || x1 >= start.cols || y1 >= start.rows) return 0.0;
    const float a = start.at<float>(y0, x0), b = start.at<float>(y1, x1);
    if (!std::isfinite(a) || !std::isfinite(b) || std::abs(b - a) > 2.0f) return 0.0;
    return (b - a) / 4.0;
  };
  cv::parallel_for_(cv::Range(0, disparity.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      float* out = disparity.ptr<float>(y);
      const float* in = start.ptr<float>(y);
      for (int x = 0; x < disparity.cols; ++x) {
        if (!std::isfinite(in[x])) continue;
        if (y < radius || y + radius >= self.rows || x < radius || x + radius >= self.cols) {
          out[x] = kNaNf;
          continue;
        }
        // Parameters: disparity, its x and y slant, gain, offset.
        Vector5d p;
        p << in[x], slope(x, y, 1, 0), slope(x, y, 0, 1), 1.0, 0.0;
        bool ok = true;
        double sigma = 0.0;
        for (int iteration = 0; iteration < 8 && ok; ++iteration) {
          // The normal equations J^T J step = -J^T r with J's row (a, a dx, a dy, -v, -1),
          // a = dr/dd, accumulated as the 15 distinct sums of the symmetric matrix.
          double saa = 0, saax = 0, saay = 0, saaxx = 0, saaxy = 0, saayy = 0;
          double sav = 0, savx = 0, savy = 0, sa = 0, sax = 0, say = 0, svv = 0, sv = 0;
          double sar = 0, sarx = 0, sary = 0, svr = 0, sr = 0, srr = 0;
          for (int dy = -radius; dy <= radius && ok; ++dy) {
            const float* s = self.ptr<float>(y + dy);
            const float* o = other.ptr<float>(y + dy);
            for (int dx = -radius; dx <= radius; ++dx) {
              const double d = p[0] + p[1] * dx + p[2] * dy;
              double value, grad;
              if (!SampleRow(o, other.cols, x + dx + sign * d, &value, &grad)) {
                ok = false;
                break;
              }
              const double r = s[x + dx] - p[3] * value - p[4];
              const double a = -p[3] * grad * sign;
              const double aa = a * a, av = a * value;
              saa += aa;
              saax += aa * dx;
              saay += aa * dy;
              saaxx += aa * dx * dx;
              saaxy += aa * dx * dy;
              saayy += aa * dy * dy;
              sav += av;
              savx += av * dx;
              savy += av * dy;
              sa += a;
              sax += a * dx;
              say += a * dy;
              svv += value * value;
              sv += value;
              sar += a * r;
              sarx += a * r * dx;
              sary += a * r * dy;
              svr += value * r;
              sr += r;
              srr += r * r;
            }
          }
          if (!ok) break;
          const double n1 = (2 * radius + 1) * (2 * radius + 1);
          Matrix5d normal;
          normal << saa, saax, saay, -sav, -sa,  //
              saax, saaxx, saaxy, -savx, -sax,   //
              saay, saaxy, saayy, -savy, -say,   //
              -sav, -savx, -savy, svv, sv,       //
              -sa, -sax, -say, sv, n1;
          Vector5d rhs;
          rhs << -sar, -sarx, -sary, svr, sr;
          const auto ldlt = normal.ldlt();
          const Vector5d step = ldlt.solve(rhs);
          if (!step.allFinite()) {
            ok = false;
            break;
          }
          p += step;
          if (std::abs(p[0] - in[x]) > max_move_px) ok = false;
          if (std::isfinite(max_sigma_px)) {
            // The residual variance at the current parameters, times (N^-1)_00.
            const Vector5d e0 = ldlt.solve(Vector5d::Unit(0));
            const double variance = std::max(0.0, srr) / std::max(1.0, n1 - 5.0);
            sigma = std::sqrt(std::max(0.0, variance * e0[0]));
            if (!std::isfinite(sigma)) ok = false;
          }
          if (std::abs(step[0]) < 0.005) break;
        }
        if (ok && std::isfinite(max_sigma_px) && sigma > max_sigma_px) ok = false;
        out[x] = ok ? static_cast<float>(p[0]) : kNaNf;
      }
    }
  });
}

// Keeps the disparities of `self` whose match in `other` has a disparity within `tolerance`.
// `sign` is -1 for the left view (its match is at x - d), +1 for the right view (at x + d).
cv::Mat LeftRightCheck(const cv::Mat& self, const cv::Mat& other, int sign, double tolerance,
                       int* kept) {
  cv::Mat out = self.clone();
  *kept = 0;
  for (int y = 0; y < self.rows; ++y) {
    const float* s = self.ptr<float>(y);
    const float* o = other.ptr<float>(y);
    float* r = out.ptr<float>(y);
    for (int x = 0; x < self.cols; ++x) {
      if (!std::isfinite(s[x])) continue;
      const long match = std::lround(x + sign * s[x]);
      if (match < 0 || match >= self.cols || !(std::abs(o[match] - s[x]) <= tolerance)) {
        r[x] = kNaNf;
      } else {
        ++*kept;
      }
    }
  }
  return out;
}

// Semi-global matching of a rectified pair in both directions: the left view's disparities,
// and the right view's from matching the mirrored right view against the mirrored left view with
// the same search (at mirrored right pixel x' it gives the disparity x_left - x_right).
// StereoSGBM's fixed-point output.
void MatchBothWays(cv::StereoSGBM& sgbm, const cv::Mat& left, const cv::Mat& right,
                   cv::Mat* fixed_left, cv::Mat* fixed_right) {
  cv::Mat flipped_left, flipped_right, fixed_right_flipped;
  sgbm.compute(left, right, *fixed_left);
  cv::flip(left, flipped_left, 1);
  cv::flip(right, flipped_right, 1);
  sgbm.compute(flipped_right, flipped_left, fixed_right_flipped);
  cv::flip(fixed_right_flipped, *fixed_right, 1);
}

// The left-right check of both views' disparities against each other (LeftRightCheck); `kept`
// (optional) gets each view's count.
std::array<cv::Mat, 2> CheckBothViews(const std::array<cv::Mat, 2>& disparity, double tolerance,
                                      int* kept_left = nullptr, int* kept_right = nullptr) {
  int ignored = 0;
  return {LeftRightCheck(disparity[0], disparity[1], -1, tolerance, kept_left ? kept_left : &ignored),
          LeftRightCheck(disparity[1], disparity[0], +1, tolerance,
                         kept_right ? kept_right : &ignored)};
}

// Removes the disparities within `radius` pixels of a pixel without one: at the silhouette,
// semi-global matching spreads the face's disparity a little onto the backdrop.
void ErodeDisparity(cv::Mat& disparity, int radius, int* kept) {
  if (radius <= 0) return;
  const cv::Mat valid = disparity == disparity;  // NaN != NaN
  // Holes of a few pixels inside the matched area (a rejected refinement, a failed check) are
  // closed first: they are not silhouettes, and eroding around each would thin the map out.
  cv::Mat closed, eroded;
  cv::morphologyEx(valid, closed, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)), cv::Point(-1, -1), 1,
                   cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::erode(closed, eroded,
            cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius + 1, 2 * radius + 1)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  eroded &= valid;
  disparity.setTo(kNaNf, eroded == 0);
  *kept = cv::countNonZero(eroded);
}

// A disparity map of one pyramid level brought to the next finer level (twice the size, given
// as `size`): pyrDown's pixel i lies at the finer level's pixel 2 i, so the finer pixel x looks
// up x / 2; bilinear where the four coarse neighbours have disparities within a pixel of each
// other, else the nearest one; doubled. NaN where the nearest coarse pixel has none.
cv::Mat UpsampleDisparity(const cv::Mat& coarse, cv::Size size) {
  cv::Mat out(size, CV_32F, cv::Scalar(kNaNf));
  for (int y = 0; y < size.height; ++y) {
    float* o = out.ptr<float>(y);
    const double cy = 0.5 * y;
    const int y0 = std::min(static_cast<int>(cy), coarse.rows - 1);
    const int y1 = std::min(y0 + 1, coarse.rows - 1);
    const double fy = cy - y0;
    const int yn = std::min(static_cast<int>(std::lround(cy)), coarse.rows - 1);
    for (int x = 0; x < size.width; ++x) {
      const double cx = 0.5 * x;
      const int x0 = std::min(static_cast<int>(cx), coarse.cols - 1);
      const int x1 = std::min(x0 + 1, coarse.cols - 1);
      const double fx = cx - x0;
      const int xn = std::min(static_cast<int>(std::lround(cx)), coarse.cols - 1);
      const float nearest = coarse.at<float>(yn, xn);
      if (!std::isfinite(nearest)) continue;
      const float a = coarse.at<float>(y0, x0), b = coarse.at<float>(y0, x1);
      const float c = coarse.at<float>(y1, x0), d = coarse.at<float>(y1, x1);
      double value = nearest;
      if (std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(d) &&
          std::max({a, b, c, d}) - std::min({a, b, c, d}) <= 1.0f) {
        value = (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
      }
      o[x] = static_cast<float>(2.0 * value);
    }
  }
  return out;
}

// The coarse-to-fine disparities of a rectified pair (StereoOptions::pyramid_levels): semi-global
// matching at the coarsest level of both views' image pyramids, where the low-frequency
// variation of smooth skin (pigment, shading) spans a matching block, checked left against right;
// then at each finer level the disparities doubled, refined by the slanted-window Gauss-Newton
// (with its texture test: a disparity the window cannot measure is dropped) and checked again.
// Returns the level-0 maps of both views (index 0 left, 1 right), NaN where no disparity
// survived.
std::array<cv::Mat, 2> CoarseToFineDisparities(const cv::Mat& left, const cv::Mat& right,
                                               const cv::Mat& seen_left, const cv::Mat& seen_right,
                                               const Rectification& rect,
                                               const StereoOptions& options) {
  const int levels = options.pyramid_levels;
  std::vector<cv::Mat> pyramid[2], seen[2];
  pyramid[0].push_back(left);
  pyramid[1].push_back(right);
  seen[0].push_back(seen_left);
  seen[1].push_back(seen_right);
  for (int level = 1; level <= levels; ++level) {
    for (int view = 0; view < 2; ++view) {
      cv::Mat down, seen_down;
      cv::pyrDown(pyramid[view].back(), down);
      // A coarse pixel was seen when every finer pixel it averages was.
      cv::resize(seen[view].back(), seen_down, down.size(), 0, 0, cv::INTER_AREA);
      pyramid[view].push_back(down);
      seen[view].push_back(seen_down == 255);
    }
  }
  const double scale = std::ldexp(1.0, levels);
  const int min_disparity = static_cast<int>(std::floor(rect.min_disparity / scale)) - 1;
  const int max_disparity =
      static_cast<int>(std::ceil((rect.min_disparity + rect.disparity_count) / scale)) + 1;
  const int disparity_count = (max_disparity - min_disparity + 15) / 16 * 16;
  const int block = options.coarse_block_size;
  const int area = block * block;
  const cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      min_disparity, disparity_count, block,
      static_cast<int>(std::lround(options.penalty_small * area)),
      static_cast<int>(std::lround(options.coarse_penalty_large * area)), -1,
      options.prefilter_cap, options.uniqueness_ratio,
      static_cast<int>(std::lround(options.speckle_window_px / (scale * scale))),
      options.speckle_range_px, SgbmModeToCv(options.mode));
  const cv::Mat& coarse_left = pyramid[0].back();
  const cv::Mat& coarse_right = pyramid[1].back();
  cv::Mat fixed_left, fixed_right;
  MatchBothWays(*sgbm, coarse_left, coarse_right, &fixed_left, &fixed_right);
  int count = 0;
  std::array<cv::Mat, 2> disparity;
  disparity[0] = DisparityToFloat(
      fixed_left, min_disparity,
      UsableBlocks(coarse_left, seen[0].back(), block, options.coarse_min_texture_grey), &count);
  disparity[1] = DisparityToFloat(
      fixed_right, min_disparity,
      UsableBlocks(coarse_right, seen[1].back(), block, options.coarse_min_texture_grey), &count);
  disparity = CheckBothViews(disparity, 1.0);
  for (int level = levels - 1; level >= 0; --level) {
    cv::Mat grey[2];
    for (int view = 0; view < 2; ++view) {
      disparity[view] = UpsampleDisparity(disparity[view], pyramid[view][level].size());
      disparity[view].setTo(kNaNf, seen[view][level] == 0);
      pyramid[view][level].convertTo(grey[view], CV_32F);
    }
    // A doubled disparity is off by up to a pixel plus the coarse error.
    RefineSubpixel(grey[0], grey[1], -1, options.coarse_refine_radius_px, disparity[0], 2.0,
                   options.coarse_max_sigma_px);
    RefineSubpixel(grey[1], grey[0], +1, options.coarse_refine_radius_px, disparity[1], 2.0,
                   options.coarse_max_sigma_px);
    disparity = CheckBothViews(disparity, 1.0);
  }
  return disparity;
}

// The depth map of view `view` of the rectified pair in `camera`'s undistorted grid.
DepthImage DisparityToCameraDepth(const Camera& camera, const cv::Mat& disparity,
                                  const Rectification& rect, int view,
                                  const StereoOptions& options) {
  DepthImage depth = DepthImage::Constant(camera.height, camera.width, kNaNf);
  const Eigen::Matrix3d K_inv = camera.K.inverse();
  const Eigen::Matrix3d rect_from_pixel = rect.K(view) * rect.rect_from_cam[view] * K_inv;
  const double offset = rect.DisparityOffset();
  const double fb = rect.focal * rect.baseline;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      // Only rays the real camera saw: the distorted pixel of the ray lies inside its image.
      const Eigen::Vector2d normalized((u - camera.K(0, 2)) / camera.K(0, 0),
                                       (v - camera.K(1, 2)) / camera.K(1, 1));
      const Eigen::Vector2d seen = camera.NormalizedToPixel(normalized);
      if (!(seen.x() >= -0.5 && seen.y() >= -0.5 && seen.x() <= camera.width - 0.5 &&
            seen.y() <= camera.height - 0.5)) {
        continue;
      }
      const Eigen::Vector3d q = rect_from_pixel * Eigen::Vector3d(u, v, 1.0);
      if (q.z() <= 0.0) continue;
      const double xr = q.x() / q.z(), yr = q.y() / q.z();
      const int x0 = static_cast<int>(std::floor(xr)), y0 = static_cast<int>(std::floor(yr));
      const double a = xr - x0, b = yr - y0;
      double sum = 0.0, weight = 0.0;
      float lo = std::numeric_limits<float>::infinity(), hi = -lo;
      for (int k = 0; k < 4; ++k) {
        const int x = x0 + (k & 1), y = y0 + (k >> 1);
        if (x < 0 || y < 0 || x >= disparity.cols || y >= disparity.rows) continue;
        const float d = disparity.at<float>(y, x);
        if (!std::isfinite(d)) continue;
        const double w = ((k & 1) ? a : 1.0 - a) * ((k >> 1) ? b : 1.0 - b);
        sum += w * d;
        weight += w;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      // At least half the interpolation weight on matched pixels, and no depth edge inside.
      if (weight < 0.5 || hi - lo > kMaxInterpolationSpreadPx) continue;
      const double d = sum / weight - offset;
      if (d <= 0.0) continue;
      const double z_rect = fb / d;
      const Eigen::Vector3d p_rect(z_rect * (xr - rect.cx[view]) / rect.focal,
                                   z_rect * (yr - rect.cy) / rect.focal, z_rect);
      // Camera z of the point: the rectified point rotated back into the camera frame.
      const double z = rect.rect_from_cam[view].col(2).dot(p_rect);
      if (z < options.min_depth_mm || z > options.max_depth_mm) continue;
      depth(v, u) = static_cast<float>(z);
    }
  }
  return depth;
}

struct PairMaps {
  std::array<DepthImage, 2> depth;  // in the order the cameras were given
  StereoPairReport report;
};

PairMaps MatchPairDepth(const Camera& first, const Camera& second, const Image& image_first,
                        const Image& image_second, const StereoOptions& options, int first_index,
                        int second_index) {
  options.Check();
  first.Check();
  second.Check();
  CheckImage(first, image_first);
  CheckImage(second, image_second);
  const Stopwatch total;
  // The left view is the one that has the other camera towards its image's +x.
  const Eigen::Vector3d second_in_first = first.PointInCamera(second.Center());
  const bool swap = second_in_first.x() < 0.0;
  const Camera& left = swap ? second : first;
  const Camera& right = swap ? first : second;
  const Image& image_left = swap ? image_second : image_first;
  const Image& image_right = swap ? image_first : image_second;

  PairMaps result;
  StereoPairReport& report = result.report;
  report.left = swap ? second_index : first_index;
  report.right = swap ? first_index : second_index;

  Stopwatch watch;
  const Rectification rect = Rectify(left, right, options);
  const RectifiedView view_left = RectifyImage(left, Grey(image_left), rect, 0, options);
  const RectifiedView view_right = RectifyImage(right, Grey(image_right), rect, 1, options);
  const cv::Mat& rect_left = view_left.grey;
  const cv::Mat& rect_right = view_right.grey;
  report.rectify_seconds = watch.Seconds();
  report.baseline_mm = rect.baseline;
  report.rectified_focal_px = rect.focal;
  report.rectified_width = rect.width;
  report.rectified_height = rect.height;
  report.min_disparity = rect.min_disparity;
  report.disparity_count = rect.disparity_count;

  watch = Stopwatch();
  const int area = options.block_size * options.block_size;
  // disp12MaxDiff = -1: OpenCV's internal approximation of the check is off, the explicit
  // left-right check below replaces it.
  const cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      rect.min_disparity, rect.disparity_count, options.block_size,
      static_cast<int>(std::lround(options.penalty_small * area)),
      static_cast<int>(std::lround(options.penalty_large * area)), -1, options.prefilter_cap,
      options.uniqueness_ratio, options.speckle_window_px, options.speckle_range_px,
      SgbmModeToCv(options.mode));
  cv::Mat fixed_left, fixed_right;
  MatchBothWays(*sgbm, rect_left, rect_right, &fixed_left, &fixed_right);
  report.match_seconds = watch.Seconds();

  watch = Stopwatch();
  cv::Mat raw_left =
      DisparityToFloat(fixed_left, rect.min_disparity, view_left.usable, &report.matched_left);
  cv::Mat raw_right =
      DisparityToFloat(fixed_right, rect.min_disparity, view_right.usable, &report.matched_right);
  report.convert_seconds = watch.Seconds();
  // Refined before the left-right check, so that the check also rejects refinements that went
  // astray in one of the views.
  watch = Stopwatch();
  if (options.subpixel_radius_px > 0) {
    cv::Mat grey_left, grey_right;
    rect_left.convertTo(grey_left, CV_32F);
    rect_right.convertTo(grey_right, CV_32F);
    RefineSubpixel(grey_left, grey_right, -1, options.subpixel_radius_px, raw_left);
    RefineSubpixel(grey_right, grey_left, +1, options.subpixel_radius_px, raw_right);
  }
  report.refine_seconds = watch.Seconds();
  watch = Stopwatch();
  cv::Mat disparity_left = LeftRightCheck(raw_left, raw_right, -1, options.left_right_tolerance_px,
                                          &report.consistent_left);
  cv::Mat disparity_right = LeftRightCheck(raw_right, raw_left, +1, options.left_right_tolerance_px,
                                           &report.consistent_right);
  report.convert_seconds += watch.Seconds();
  // Where the full-resolution matching had too little texture for its block, the coarse-to-fine
  // one (checked between the views on its own) may give a pixel a disparity.
  if (options.pyramid_levels > 0) {
    watch = Stopwatch();
    std::array<cv::Mat, 2> coarse = CoarseToFineDisparities(rect_left, rect_right, view_left.seen,
                                                            view_right.seen, rect, options);
    for (int view = 0; view < 2; ++view) {
      cv::Mat& disparity = view == 0 ? disparity_left : disparity_right;
      // The coarse matching's block spreads the face onto the backdrop by up to a coarse block
      // radius at the silhouette: erode its map by that much, in level-0 pixels.
      int kept = 0;
      ErodeDisparity(coarse[view],
                     (options.coarse_block_size / 2) << std::max(0, options.pyramid_levels - 1), &kept);
      // Only where the full-resolution matching had too little texture to try: where it had
      // texture and still found no consistent match, the view is occluded or the surface
      // breaks, and the coarser matching would not do better.
      cv::Mat untextured;
      cv::bitwise_not((view == 0 ? view_left : view_right).usable, untextured);
      coarse[view].copyTo(disparity, untextured);
    }
    report.refine_seconds += watch.Seconds();
  }
  watch = Stopwatch();
  ErodeDisparity(disparity_left, options.edge_erosion_px, &report.consistent_left);
  ErodeDisparity(disparity_right, options.edge_erosion_px, &report.consistent_right);
  DepthImage depth_left = DisparityToCameraDepth(left, disparity_left, rect, 0, options);
  DepthImage depth_right = DisparityToCameraDepth(right, disparity_right, rect, 1, options);
  report.convert_seconds += watch.Seconds();
  result.depth[0] = std::move(swap ? depth_right : depth_left);
  result.depth[1] = std::move(swap ? depth_left : depth_right);
  report.total_seconds = total.Seconds();
  return result;
}

CameraDepth MakeCameraDepth(const Camera& camera, DepthImage depth, int pair_count,
                            const StereoOptions& options) {
  CameraDepth out;
  out.camera = UndistortedCamera(camera);
  out.depth_mm = std::move(depth);
  out.normals = EstimateDepthNormals(out.camera, out.depth_mm, options.normal_radius_px,
                                     options.normal_depth_gap_mm);
  out.pair_count = pair_count;
  return out;
}

}  // namespace

const OptionTable<StereoOptions>& StereoOptions::Describe() {
  using O = StereoOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Add("min_depth_mm", &O::min_depth_mm, Above(0, 1e6),
               "nearest depth of the face, mm (without the rig check)")
          .Add("max_depth_mm", &O::max_depth_mm, Above(0, 1e6),
               "farthest depth of the face, mm (without the rig check)")
          .Add("rectified_scale", &O::rectified_scale, Between(0.25, 4),
               "size of the rectified images relative to the cameras'")
          .Choice("mode", &O::mode,
                  {{"three_way", SgbmMode::kThreeWay},
                   {"hh", SgbmMode::kHH},
                   {"five_path", SgbmMode::kFivePath}},
                  "semi-global matching mode (cv::StereoSGBM)")
          .Add("block_size", &O::block_size, Between(1, 11), "matching block side, odd, px")
          .Add("penalty_small", &O::penalty_small, Above(0, 1e4),
               "SGBM P1 per unit of block area (disparity change of one pixel)")
          .Add("penalty_large", &O::penalty_large, Above(0, 1e4),
               "SGBM P2 per unit of block area (larger jumps), > penalty_small")
          .Add("prefilter_cap", &O::prefilter_cap, Between(1, 63), "clip of the prefiltered image")
          .Add("uniqueness_ratio", &O::uniqueness_ratio, Between(0, 100),
               "the best match must beat the second best by this percentage (0 = off)")
          .Add("speckle_window_px", &O::speckle_window_px, Between(0, 1e6),
               "speckle filter region size, px (0 = off)")
          .Add("speckle_range_px", &O::speckle_range_px, Between(0, 1000),
               "speckle filter disparity variation, px")
          .Add("min_texture_grey", &O::min_texture_grey, Between(0, 255),
               "no depth where the block's grey level deviation is below this (0 = off)")
          .Add("subpixel_radius_px", &O::subpixel_radius_px, Between(0, 7),
               "sub-pixel refinement window radius, px (0 = SGBM's estimate)")
          .Add("left_right_tolerance_px", &O::left_right_tolerance_px, Between(0, 100),
               "left-right check tolerance, px")
          .Add("edge_erosion_px", &O::edge_erosion_px, Between(0, 10),
               "disparities this close to a pixel without one are removed (0 = off)")
          .Add("pyramid_levels", &O::pyramid_levels, Between(0, 4),
               "coarse-to-fine matching where the full-resolution one finds no texture: pyramid "
               "levels (0 = off)")
          .Add("coarse_block_size", &O::coarse_block_size, Between(3, 11),
               "matching block side at the coarsest level, odd, px")
          .Add("coarse_penalty_large", &O::coarse_penalty_large, Above(0, 1e4),
               "smoothness penalty P2 per block area at the coarsest level")
          .Add("coarse_min_texture_grey", &O::coarse_min_texture_grey, Between(0, 255),
               "least grey-level std of a coarse block")
          .Add("coarse_refine_radius_px", &O::coarse_refine_radius_px, Between(1, 7),
               "window radius of the refinement at each finer level, px")
          .Add("coarse_max_sigma_px", &O::coarse_max_sigma_px, Above(0, 100),
               "largest standard error of a refined disparity, px")
          .Add("agreement_mm", &O::agreement_mm, Above(0, 1e4),
               "depths of a camera's two pairs agreeing within this are averaged, mm")
          .Add("keep_single_pair", &O::keep_single_pair, "keep depths that only one pair gives")
          .Add("normal_radius_px", &O::normal_radius_px, Between(1, 10),
               "normals: plane-fit window radius, px")
          .Add("normal_depth_gap_mm", &O::normal_depth_gap_mm, Above(0, 1e4),
               "normals: leave out points whose depth differs by more than this, mm");
  return table;
}

void StereoOptions::Check() const {
  Describe().CheckRanges(*this, "StereoOptions");
  if (!(max_depth_mm > min_depth_mm)) {
    throw InvalidInput(Field("min_depth_mm") + " and max_depth_mm must satisfy 0 < min < max " +
                       "(got " + FormatNumber(min_depth_mm) + " and " + FormatNumber(max_depth_mm) +
                       ")");
  }
  for (const auto& pair : pairs) {
    if (pair[0] == pair[1]) {
      throw InvalidInput(Field("pairs") + " pairs camera " + std::to_string(pair[0]) +
                         " with itself: give two different cameras");
    }
  }
  if (block_size % 2 == 0) {
    throw InvalidInput(Field("block_size") + " must be odd (got " + std::to_string(block_size) +
                       ")");
  }
  if (!(penalty_large > penalty_small)) {
    throw InvalidInput(Field("penalty_small") + " and penalty_large must satisfy 0 < small < " +
                       "large (got " + FormatNumber(penalty_small) + " and " +
                       FormatNumber(penalty_large) + ")");
  }
  if (speckle_window_px > 0 && speckle_range_px < 1) {
    throw InvalidInput(Field("speckle_range_px") + " must be >= 1 when the speckle filter is on " +
                       "(got " + std::to_string(speckle_range_px) + ")");
  }
  if (coarse_block_size % 2 == 0) {
    throw InvalidInput(Field("coarse_block_size") + " must be odd (got " +
                       std::to_string(coarse_block_size) + ")");
  }
  if (!(coarse_penalty_large > penalty_small)) {
    throw InvalidInput(Field("coarse_penalty_large") + " must exceed penalty_small (got " +
                       FormatNumber(coarse_penalty_large) + " and " +
                       FormatNumber(penalty_small) + ")");
  }
}

int CameraDepth::ValidCount() const {
  int count = 0;
  for (Eigen::Index i = 0; i < depth_mm.size(); ++i) count += std::isfinite(depth_mm.data()[i]);
  return count;
}

Camera UndistortedCamera(const Camera& camera) {
  Camera out = camera;
  out.distortion.setZero();
  return out;
}

NormalImage EstimateDepthNormals(const Camera& pinhole, const DepthImage& depth_mm, int radius_px,
                                 double depth_gap_mm) {
  if (depth_mm.rows() != pinhole.height || depth_mm.cols() != pinhole.width) {
    throw InvalidInput("the depth map is " + std::to_string(depth_mm.cols()) + "x" +
                       std::to_string(depth_mm.rows()) + " pixels, camera " + pinhole.name +
                       "'s grid is " + std::to_string(pinhole.width) + "x" +
                       std::to_string(pinhole.height));
  }
  if (radius_px < 1 || radius_px > 10) {
    throw InvalidInput("the normal window radius must be 1 to 10 pixels (got " +
                       std::to_string(radius_px) + ")");
  }
  const int W = pinhole.width, H = pinhole.height;
  NormalImage normals = NormalImage::Constant(static_cast<Eigen::Index>(W) * H, 3, kNaNf);
  const double fx = pinhole.K(0, 0), fy = pinhole.K(1, 1), cx = pinhole.K(0, 2),
               cy = pinhole.K(1, 2);
  auto point = [&](int x, int y, double z) {
    return Eigen::Vector3d(z * (x - cx) / fx, z * (y - cy) / fy, z);
  };
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const double zc = depth_mm(y, x);
      if (!std::isfinite(zc)) continue;
      const Eigen::Vector3d center = point(x, y, zc);
      // Moments relative to the centre point (well conditioned at any distance).
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
      int count = 0;
      for (int yy = std::max(0, y - radius_px); yy <= std::min(H - 1, y + radius_px); ++yy) {
        for (int xx = std::max(0, x - radius_px); xx <= std::min(W - 1, x + radius_px); ++xx) {
          const double z = depth_mm(yy, xx);
          if (!(std::abs(z - zc) <= depth_gap_mm)) continue;  // NaN fails too
          const Eigen::Vector3d q = point(xx, yy, z) - center;
          sum += q;
          outer.noalias() += q * q.transpose();
          ++count;
        }
      }
      // At least half of the window's pixels inside the image.
      const int inside = (std::min(H - 1, y + radius_px) - std::max(0, y - radius_px) + 1) *
                         (std::min(W - 1, x + radius_px) - std::max(0, x - radius_px) + 1);
      if (2 * count < inside) continue;
      const Eigen::Vector3d mean = sum / count;
      const Eigen::Matrix3d covariance = outer / count - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
      solver.computeDirect(covariance);
      Eigen::Vector3d n = solver.eigenvectors().col(0);  // the smallest eigenvalue's
      if (n.dot(center) > 0.0) n = -n;
      normals.row(static_cast<Eigen::Index>(y) * W + x) = n.cast<float>().transpose();
    }
  }
  return normals;
}

StereoPairDepth MatchStereoPair(const Camera& first, const Camera& second, const Image& image_first,
                                const Image& image_second, const StereoOptions& options) {
  PairMaps maps = MatchPairDepth(first, second, image_first, image_second, options, 0, 1);
  StereoPairDepth out;
  out.views[0] = MakeCameraDepth(first, std::move(maps.depth[0]), 1, options);
  out.views[1] = MakeCameraDepth(second, std::move(maps.depth[1]), 1, options);
  out.report = maps.report;
  return out;
}

std::vector<std::array<int, 2>> SideBySidePairs(const CameraRig& rig) {
  const int n = static_cast<int>(rig.cameras.size());
  std::set<std::pair<int, int>> chosen;
  for (int i = 0; i < n; ++i) {
    const Camera& camera = rig.cameras[i];
    // The nearest camera on either side whose baseline runs along this camera's rows.
    int best[2] = {-1, -1};
    double best_distance[2] = {0.0, 0.0};
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const Camera& other = rig.cameras[j];
      const Eigen::Vector3d b = camera.R * (other.Center() - camera.Center());
      if (std::abs(b.x()) <= 2.0 * std::abs(b.y())) continue;  // above or below, or diagonal
      if (camera.ViewDirection().dot(other.ViewDirection()) < 0.5 /* cos 60 degrees */) {
        continue;  // looking too differently to match
      }
      const int side = b.x() > 0 ? 1 : 0;
      const double distance = b.norm();
      if (best[side] < 0 || distance < best_distance[side]) {
        best[side] = j;
        best_distance[side] = distance;
      }
    }
    for (int j : best) {
      if (j >= 0) chosen.insert({std::min(i, j), std::max(i, j)});
    }
  }
  std::vector<std::array<int, 2>> pairs;
  for (const auto& [a, b] : chosen) pairs.push_back({a, b});
  return pairs;
}

StereoDepth ComputeStereoDepth(const CameraRig& rig, const std::vector<Image>& images,
                               const StereoOptions& options) {
  options.Check();
  rig.Check();
  const int n = static_cast<int>(rig.cameras.size());
  if (static_cast<int>(images.size()) != n) {
    throw InvalidInput("stereo got " + std::to_string(images.size()) + " images for a rig of " +
                       std::to_string(n) + " cameras: give one image per camera, in rig order");
  }
  for (int c = 0; c < n; ++c) CheckImage(rig.cameras[c], images[c]);
  std::vector<std::array<int, 2>> pairs = options.pairs;
  if (pairs.empty()) pairs = SideBySidePairs(rig);
  std::set<std::pair<int, int>> seen;
  for (const auto& pair : pairs) {
    for (int c : pair) {
      if (c < 0 || c >= n) {
        throw InvalidInput(Field("pairs") + " names camera " + std::to_string(c) +
                           ", the rig has cameras 0 to " + std::to_string(n - 1));
      }
    }
    if (!seen.insert({std::min(pair[0], pair[1]), std::max(pair[0], pair[1])}).second) {
      throw InvalidInput(Field("pairs") + " lists cameras " + std::to_string(pair[0]) + " and " +
                         std::to_string(pair[1]) + " twice: list each pair once");
    }
  }

  // Each camera's depth maps, one per pair it is in.
  std::vector<std::vector<DepthImage>> per_camera(n);
  StereoDepth result;
  for (const auto& pair : pairs) {
    const Camera& a = rig.cameras[pair[0]];
    const Camera& b = rig.cameras[pair[1]];
    PairMaps maps =
        MatchPairDepth(a, b, images[pair[0]], images[pair[1]], options, pair[0], pair[1]);
    per_camera[pair[0]].push_back(std::move(maps.depth[0]));
    per_camera[pair[1]].push_back(std::move(maps.depth[1]));
    result.pairs.push_back(maps.report);
    LogVerbose("stereo " + a.name + "-" + b.name + ": " +
               std::to_string(maps.report.consistent_left) + " consistent pixels, " +
               FormatNumber(maps.report.total_seconds) + " s");
  }

  for (int c = 0; c < n; ++c) {
    const Camera& camera = rig.cameras[c];
    const std::vector<DepthImage>& maps = per_camera[c];
    DepthImage combined = DepthImage::Constant(camera.height, camera.width, kNaNf);
    for (Eigen::Index i = 0; i < combined.size(); ++i) {
      // Agreeing depths are averaged; any disagreement rejects the pixel (one of the pairs
      // matched wrongly, and which one cannot be told here).
      double sum = 0.0;
      float lo = std::numeric_limits<float>::infinity(), hi = -lo;
      int count = 0;
      for (const DepthImage& map : maps) {
        const float d = map.data()[i];
        if (!std::isfinite(d)) continue;
        sum += d;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
        ++count;
      }
      if (count == 0 || hi - lo > options.agreement_mm) continue;
      if (count == 1 && maps.size() > 1 && !options.keep_single_pair) continue;
      combined.data()[i] = static_cast<float>(sum / count);
    }
    result.cameras.push_back(
        MakeCameraDepth(camera, std::move(combined), static_cast<int>(maps.size()), options));
  }
  return result;
}

}  // namespace facecap
