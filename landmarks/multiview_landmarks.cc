#include "landmarks/multiview_landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "core/error.h"
#include "core/log.h"
#include "core/stats.h"
#include "core/surface_locator.h"

namespace facecap {

const OptionTable<MultiViewLandmarkOptions>& MultiViewLandmarkOptions::Describe() {
  using O = MultiViewLandmarkOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Nest("triangulation", &O::triangulation, TriangulationOptions::Describe())
          .Add("max_surface_distance_mm", &O::max_surface_distance_mm, Above(0, 1e4),
               "a triangulated point this far from the mesh is not snapped onto it, mm")
          .Add("max_rig_distance_mm", &O::max_rig_distance_mm, Between(0, 1e4),
               "where every frame's point lies off the mesh: from the views and rig alone within "
               "this distance, mm (0 = off)")
          .Add("fit_on_surface", &O::fit_on_surface,
               "after snapping, fit the surface point to the detections")
          .Add("max_frame_deviation_mm", &O::max_frame_deviation_mm, Above(0, 1e4),
               "reject a frame's estimate this far from the median over the frames, mm")
          .Add("max_view_bias_px", &O::max_view_bias_px, Between(0, 1e4),
               "leave out a landmark's most biased camera beyond this, px (0 = off)");
  return table;
}

void MultiViewLandmarkOptions::Check() const {
  Describe().CheckRanges(*this, "multiview");
  triangulation.Check();
  if (!(view_bias_ratio >= 1) || !std::isfinite(view_bias_ratio)) {
    throw InvalidInput("multi-view landmarks: view_bias_ratio must be at least 1, got " +
                       FormatNumber(view_bias_ratio));
  }
}

namespace {

struct FrameEstimate {
  Eigen::Vector3d point_in_frame0;
  int views = 0;
  double residual_px = 0;
};

struct SurfaceFit {
  bool valid = false;
  SurfaceLocator::Hit hit;
  int views = 0;
  double rms_px = 0;
};

// The surface point whose projections best match the observations (least squares over the
// pixels): Gauss-Newton in the tangent plane, each step re-snapped onto the surface. While the
// largest residual exceeds max_residual_px (and more than min_views remain), the view whose
// removal leaves the smallest largest residual is dropped (leave-one-out: with 3 views and one
// 25 px outlier, least squares spreads the error so that the worst residual can be a good view's).
SurfaceFit FitOnSurface(const CameraRig& rig, const std::vector<PointObservation>& observations,
                        const SurfaceLocator& locator, const Eigen::Vector3d& start,
                        double max_residual_px, int min_views) {
  auto residual = [&](size_t i, const Eigen::Vector3d& x) {
    return Eigen::Vector2d(rig.cameras[observations[i].camera].Project(x) - observations[i].pixel);
  };
  // Gauss-Newton from `hit` with the views in `used`; false when a projection is undefined.
  auto solve = [&](const std::vector<bool>& used, SurfaceLocator::Hit* hit) {
    for (int iteration = 0; iteration < 30; ++iteration) {
      const Eigen::Vector3d x = hit->point;
      const Eigen::Vector3d t1 = hit->normal.unitOrthogonal();
      const Eigen::Vector3d t2 = hit->normal.cross(t1);
      Eigen::Matrix2d normal_matrix = Eigen::Matrix2d::Zero();
      Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
      const double h = 0.01;  // mm
      for (size_t i = 0; i < observations.size(); ++i) {
        if (!used[i]) continue;
        const Eigen::Vector2d r = residual(i, x);
        Eigen::Matrix2d J;
        J.col(0) = (residual(i, x + h * t1) - r) / h;
        J.col(1) = (residual(i, x + h * t2) - r) / h;
        if (!r.allFinite() || !J.allFinite()) return false;
        normal_matrix += J.transpose() * J;
        gradient += J.transpose() * r;
      }
      Eigen::Vector2d step = -normal_matrix.ldlt().solve(gradient);
      if (!step.allFinite()) return false;
      if (step.norm() > 2.0) step *= 2.0 / step.norm();  // mm: stay on the local surface
      *hit = locator.Closest(x + step.x() * t1 + step.y() * t2);
      if (step.norm() < 1e-4) break;
    }
    return true;
  };
  // Largest residual of the used views (and its index), RMS in *rms.
  auto evaluate = [&](const std::vector<bool>& used, const Eigen::Vector3d& x, size_t* worst_index,
                      double* rms) {
    double worst = -1, sum = 0;
    int count = 0;
    for (size_t i = 0; i < observations.size(); ++i) {
      if (!used[i]) continue;
      const double e = residual(i, x).norm();
      sum += e * e;
      ++count;
      if (e > worst) {
        worst = e;
        if (worst_index) *worst_index = i;
      }
    }
    if (rms) *rms = std::sqrt(sum / std::max(1, count));
    return worst;
  };
  std::vector<bool> used(observations.size(), true);
  int count = static_cast<int>(observations.size());
  SurfaceFit fit;
  fit.hit = locator.Closest(start);
  if (!solve(used, &fit.hit)) return {};
  for (;;) {
    const double worst = evaluate(used, fit.hit.point, nullptr, &fit.rms_px);
    fit.views = count;
    if (worst <= max_residual_px) {
      fit.valid = true;
      return fit;
    }
    if (count <= min_views) return fit;  // invalid
    double best = std::numeric_limits<double>::infinity();
    size_t drop = 0;
    SurfaceLocator::Hit best_hit = fit.hit;
    for (size_t i = 0; i < observations.size(); ++i) {
      if (!used[i]) continue;
      std::vector<bool> without = used;
      without[i] = false;
      SurfaceLocator::Hit hit = fit.hit;
      if (!solve(without, &hit)) continue;
      const double w = evaluate(without, hit.point, nullptr, nullptr);
      if (w < best) {
        best = w;
        drop = i;
        best_hit = hit;
      }
    }
    if (!std::isfinite(best)) return fit;  // invalid
    used[drop] = false;
    --count;
    fit.hit = best_hit;
  }
}

}  // namespace

std::vector<LandmarkEstimate> TriangulateLandmarks(const CameraRig& rig,
                                                   const MeshSequence& sequence,
                                                   const std::vector<FrameDetections>& detections,
                                                   const std::vector<std::string>& names,
                                                   const MultiViewLandmarkOptions& options,
                                                   std::vector<std::string>* failures) {
  options.Check();
  std::vector<Named68Point> named;
  for (const std::string& name : names) {
    const Named68Point* p = FindNamed68Point(name);
    if (!p) throw InvalidInput("multi-view landmarks: unknown landmark '" + name + "'");
    named.push_back(*p);
  }
  for (const FrameDetections& f : detections) {
    if (f.views.size() != rig.cameras.size()) {
      throw InvalidInput("multi-view landmarks: frame " + std::to_string(f.sequence_frame) +
                         " has detections for " + std::to_string(f.views.size()) +
                         " views, the rig has " + std::to_string(rig.cameras.size()) + " cameras");
    }
    if (f.sequence_frame < 0 || f.sequence_frame >= sequence.num_frames()) {
      throw InvalidInput("multi-view landmarks: frame " + std::to_string(f.sequence_frame) +
                         " is outside the sequence (" + std::to_string(sequence.num_frames()) +
                         " frames)");
    }
  }
  const Triangles triangles = MeshTriangles(sequence.topology());
  const PositionsD frame0 = sequence.Frame(0).cast<double>();
  std::vector<PositionsD> positions;
  std::vector<std::unique_ptr<SurfaceLocator>> locators;
  for (const FrameDetections& f : detections) {
    positions.push_back(sequence.Frame(f.sequence_frame).cast<double>());
    locators.push_back(std::make_unique<SurfaceLocator>(triangles, positions.back()));
  }
  const SurfaceLocator locator0(triangles, frame0);
  const int cameras = static_cast<int>(rig.cameras.size());

  // Why the frames of the last estimate_frames call failed, for the error message: too few
  // views with a detection, no triangulation within the residual, a triangulation off the
  // tracked mesh (the nearest and farthest such distance), no surface point fitting the views.
  struct Failures {
    int few_views = 0, no_triangulation = 0, off_mesh = 0, no_surface_fit = 0;
    double off_min_mm = 0.0, off_max_mm = 0.0;
  } failures_of_last;
  // Landmark l's estimate of every frame (carried to frame 0), from the views not excluded.
  // Frames whose triangulation lies off the mesh (within max_rig_distance_mm) give a point from
  // the views alone, carried to frame 0 by the motion of its nearest surface point: `off_mesh`.
  auto estimate_frames = [&](size_t l, const std::vector<bool>& excluded, int* failed,
                             std::vector<FrameEstimate>* off_mesh) {
    std::vector<FrameEstimate> estimates;
    off_mesh->clear();
    *failed = 0;
    failures_of_last = Failures();
    for (size_t i = 0; i < detections.size(); ++i) {
      const FrameDetections& f = detections[i];
      const SurfaceLocator& locator = *locators[i];
      std::vector<PointObservation> observations;
      for (size_t c = 0; c < f.views.size(); ++c) {
        if (f.views[c] && !excluded[c]) {
          observations.push_back({int(c), NamedPosition(f.views[c]->points, named[l])});
        }
      }
      if (static_cast<int>(observations.size()) < options.triangulation.min_views) {
        ++*failed;
        ++failures_of_last.few_views;
        continue;
      }
      const std::string where =
          "landmarks: frame " + std::to_string(f.sequence_frame) + " " + names[l];
      TriangulatedPoint t = TriangulatePoint(rig, observations, options.triangulation);
      if (!t.valid && options.fit_on_surface) {
        // A start for the surface fit: every view, none dropped.
        TriangulationOptions lenient = options.triangulation;
        lenient.max_residual_px = 1e9;
        t = TriangulatePoint(rig, observations, lenient);
      }
      if (!t.valid) {
        LogVerbose(where + ": no triangulation within " +
                   FormatNumber(options.triangulation.max_residual_px) + " px in " +
                   std::to_string(options.triangulation.min_views) + " of " +
                   std::to_string(observations.size()) + " views");
        ++*failed;
        ++failures_of_last.no_triangulation;
        continue;
      }
      SurfaceLocator::Hit hit = locator.Closest(t.point_in_world);
      if (hit.distance > options.max_surface_distance_mm) {
        LogVerbose(where + ": triangulated " + FormatNumber(hit.distance) + " mm off the mesh");
        ++*failed;
        Failures& w = failures_of_last;
        w.off_min_mm = w.off_mesh == 0 ? hit.distance : std::min(w.off_min_mm, hit.distance);
        w.off_max_mm = std::max(w.off_max_mm, hit.distance);
        ++w.off_mesh;
        if (hit.distance <= options.max_rig_distance_mm) {
          Eigen::Vector3d motion = Eigen::Vector3d::Zero();  // of the nearest surface point
          for (int k = 0; k < 3; ++k) {
            const int v = triangles(hit.triangle, k);
            motion += hit.barycentric[k] * (frame0.row(v) - positions[i].row(v)).transpose();
          }
          off_mesh->push_back({t.point_in_world + motion, t.views_used, t.rms_residual_px});
        }
        continue;
      }
      int views = t.views_used;
      double residual_px = t.rms_residual_px;
      if (options.fit_on_surface) {
        const SurfaceFit fit =
            FitOnSurface(rig, observations, locator, hit.point,
                         options.triangulation.max_residual_px, options.triangulation.min_views);
        if (!fit.valid) {
          LogVerbose(where + ": no surface point within " +
                     FormatNumber(options.triangulation.max_residual_px) + " px in " +
                     std::to_string(options.triangulation.min_views) + " views");
          ++*failed;
          ++failures_of_last.no_surface_fit;
          continue;
        }
        hit = fit.hit;
        views = fit.views;
        residual_px = fit.rms_px;
      }
      Eigen::Vector3d in_frame0 = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) {
        in_frame0 += hit.barycentric[k] * frame0.row(triangles(hit.triangle, k)).transpose();
      }
      estimates.push_back({in_frame0, views, residual_px});
    }
    return estimates;
  };

  // Fuses the frames' estimates (median, rejection, mean, snap); false when none is left.
  // With from_rig, `e` are off-mesh points (see estimate_frames) and the result keeps the fused
  // point instead of snapping it.
  auto fuse = [&](size_t l, const std::vector<FrameEstimate>& e, int failed, bool from_rig,
                  LandmarkEstimate* r, SurfaceLocator::Hit* hit_out,
                  std::vector<std::string>* why) {
    *r = LandmarkEstimate();
    r->name = names[l];
    r->frames_failed = failed;
    if (e.empty()) {
      if (why) {
        // Which stage left it off: the detections (too few views), the triangulation (the views
        // disagree), or the reconstruction (the landmark lies where the tracked mesh does not
        // reach: its stereo found no depth there).
        const Failures& w = failures_of_last;
        std::vector<std::string> parts;
        if (w.off_mesh > 0) {
          parts.push_back(std::to_string(w.off_mesh) + " triangulated " +
                          FormatFixed(w.off_min_mm, 1) +
                          (w.off_max_mm > w.off_min_mm + 0.05
                               ? "-" + FormatFixed(w.off_max_mm, 1)
                               : std::string()) +
                          " mm off the tracked mesh, farther than max_surface_distance_mm " +
                          FormatNumber(options.max_surface_distance_mm) +
                          " (the reconstruction does not reach it: see reconstruct/overlay.png)");
        }
        if (w.few_views > 0) {
          parts.push_back(std::to_string(w.few_views) + " with the face detected in fewer than " +
                          std::to_string(options.triangulation.min_views) + " views");
        }
        if (w.no_triangulation > 0) {
          parts.push_back(std::to_string(w.no_triangulation) +
                          " whose views disagree beyond the residual limit");
        }
        if (w.no_surface_fit > 0) {
          parts.push_back(std::to_string(w.no_surface_fit) + " with no surface point fitting the views");
        }
        std::string text;
        for (size_t i = 0; i < parts.size(); ++i) text += (i ? "; " : "") + parts[i];
        why->push_back(names[l] + ": no frame gave an estimate (of " + std::to_string(failed) +
                       " frames: " + text + ")");
      }
      return false;
    }
    Eigen::Vector3d median;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> values;
      for (const FrameEstimate& x : e) values.push_back(x.point_in_frame0[k]);
      median[k] = Median(values);
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const FrameEstimate& x : e) {
      if ((x.point_in_frame0 - median).norm() > options.max_frame_deviation_mm) {
        ++r->frames_rejected;
        continue;
      }
      sum += x.point_in_frame0;
      r->mean_views += x.views;
      r->mean_residual_px += x.residual_px;
      ++r->frames_used;
    }
    if (r->frames_used == 0) {
      if (why) {
        why->push_back(names[l] + ": the " + std::to_string(e.size()) +
                       " frames' estimates disagree by more than " +
                       FormatNumber(options.max_frame_deviation_mm) + " mm");
      }
      return false;
    }
    const Eigen::Vector3d mean = sum / r->frames_used;
    r->mean_views /= r->frames_used;
    r->mean_residual_px /= r->frames_used;
    double spread = 0;
    for (const FrameEstimate& x : e) {
      if ((x.point_in_frame0 - median).norm() <= options.max_frame_deviation_mm) {
        spread += (x.point_in_frame0 - mean).squaredNorm();
      }
    }
    r->spread_mm = std::sqrt(spread / r->frames_used);
    const SurfaceLocator::Hit hit = locator0.Closest(mean);
    *hit_out = hit;
    if (from_rig) {
      // No vertex is claimed: the mesh does not reach the point.
      r->from_rig = true;
      r->frames_failed -= r->frames_used + r->frames_rejected;
      r->off_mesh_mm = hit.distance;
      r->surface_point = mean;
      r->vertex = -1;
      r->vertex_position = mean;
      return true;
    }
    r->surface_point = hit.point;
    // The nearest vertex of the surface point's triangle is its nearest vertex of the mesh in all
    // but degenerate cases; check the triangle's corners.
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const int v = triangles(hit.triangle, k);
      const double d = (frame0.row(v).transpose() - hit.point).norm();
      if (d < best) {
        best = d;
        r->vertex = v;
      }
    }
    r->vertex_position = frame0.row(r->vertex).transpose();
    return true;
  };

  // Per camera, the median over the frames of |detection - projection of the fused material
  // point in that frame|, pixels (-1 where the camera has no detection of it).
  // (`offset`: the fused point minus its nearest surface point, zero unless it came from the rig.)
  auto view_bias = [&](size_t l, const SurfaceLocator::Hit& hit, const Eigen::Vector3d& offset) {
    std::vector<double> bias(cameras, -1.0);
    for (int c = 0; c < cameras; ++c) {
      std::vector<double> residuals;
      for (size_t i = 0; i < detections.size(); ++i) {
        if (!detections[i].views[c]) continue;
        Eigen::Vector3d x = offset;
        for (int k = 0; k < 3; ++k) {
          x += hit.barycentric[k] * positions[i].row(triangles(hit.triangle, k)).transpose();
        }
        const Eigen::Vector2d px = rig.cameras[c].Project(x);
        if (px.allFinite()) {
          residuals.push_back((px - NamedPosition(detections[i].views[c]->points, named[l])).norm());
        }
      }
      if (!residuals.empty()) bias[c] = Median(residuals);
    }
    return bias;
  };

  std::vector<LandmarkEstimate> out;
  for (size_t l = 0; l < names.size(); ++l) {
    std::vector<bool> excluded(cameras, false);
    int failed = 0;
    LandmarkEstimate r;
    SurfaceLocator::Hit hit;
    std::vector<FrameEstimate> off_mesh;
    const std::vector<FrameEstimate> first = estimate_frames(l, excluded, &failed, &off_mesh);
    // Only where no frame's point lies on the mesh do the views and the rig alone give it.
    const bool from_rig = first.empty() && !off_mesh.empty();
    std::vector<std::string> why;
    const bool found = fuse(l, from_rig ? off_mesh : first, failed, from_rig, &r, &hit, &why);
    if (failures) failures->insert(failures->end(), why.begin(), why.end());
    if (!found) continue;
    const Eigen::Vector3d offset =
        r.from_rig ? Eigen::Vector3d(r.surface_point - hit.point) : Eigen::Vector3d::Zero();
    r.view_bias_px = view_bias(l, hit, offset);
    // A view whose detections stay off the fused point frame after frame is biased (the far
    // eye's inner corner behind the nasal bridge: 4-12 px where the others are within 2-3 px);
    // per frame it is not always the worst view and it pulls the point along the surface.
    // Exclude the most biased view when it exceeds max_view_bias_px and twice the next one, as
    // long as min_views cameras remain, and fuse again.
    if (options.max_view_bias_px > 0) {
      int worst = -1, available = 0;
      for (int c = 0; c < cameras; ++c) {
        if (r.view_bias_px[c] < 0) continue;
        ++available;
        if (worst < 0 || r.view_bias_px[c] > r.view_bias_px[worst]) worst = c;
      }
      std::vector<double> others;
      for (int c = 0; c < cameras; ++c) {
        if (c != worst && r.view_bias_px[c] >= 0) others.push_back(r.view_bias_px[c]);
      }
      const double next = others.empty() ? 0.0 : Median(others);
      if (worst >= 0 && available - 1 >= options.triangulation.min_views &&
          r.view_bias_px[worst] > options.max_view_bias_px &&
          r.view_bias_px[worst] > options.view_bias_ratio * next) {
        excluded[worst] = true;
        LandmarkEstimate again;
        SurfaceLocator::Hit again_hit;
        const std::vector<FrameEstimate> second =
            estimate_frames(l, excluded, &failed, &off_mesh);
        if (fuse(l, from_rig ? off_mesh : second, failed, from_rig, &again, &again_hit,
                 nullptr)) {
          LogVerbose("landmarks: " + names[l] + ": " + rig.cameras[worst].name +
                     "'s detections lie " + FormatFixed(r.view_bias_px[worst], 1) +
                     " px (median) from the fused point, the others' median " +
                     FormatFixed(next, 1) + " px: that view is left out");
          again.view_bias_px = r.view_bias_px;
          r = again;
          r.excluded_cameras.push_back(rig.cameras[worst].name);
        }
      }
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace facecap
