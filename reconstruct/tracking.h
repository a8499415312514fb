// Tracking a reference mesh through synchronized, calibrated multi-camera footage into one
// topology (anchor-frame performance capture in the manner of Beeler et al. 2011, "High-quality
// passive facial performance capture using anchor frames", Section 4).
//
// Per frame t (1, 2, ...):
//   1. visibility of every vertex in every camera: its normal faces the camera and no surface of
//      the mesh's z-buffer is nearer at its pixel;
//   2. sequential flow: dense optical flow (OpenCV's DIS, on grey images) from frame t-1 to t moves
//      each visible vertex's projection; triangulating the moved projections over the cameras and
//      solving the regularised least squares below gives a prediction of the mesh at t;
//   3. anchor flow: DIS from frame 0 directly to frame t, initialised with the flow the prediction
//      implies (DIS tries it as a candidate at every pyramid level, so large motion since frame 0
//      does not defeat it), moves each vertex's frame-0 projection;
//   4. each observation blends the two: where they agree within `anchor_agreement_px` the pixel
//      is (1 - anchor_weight) * sequential + anchor_weight * anchor; else the sequential one alone.
//      Why both: the sequential flow spans one frame of motion and barely any change of
//      appearance, so it is precise, but its errors add up from frame to frame (drift); the
//      anchor flow has no memory, so its error does not grow, but it spans everything since
//      frame 0 (wrinkles, shading of rotated skin, large motion) and fails more often. The blend
//      is a fixed-gain filter: a drift e carried into frame t shrinks to (1 - anchor_weight) * e,
//      so drift stays bounded, while the agreement test keeps failures of the anchor out.
//      Where they disagree, the anchor alone is used when its pixel matches the vertex's frame-0
//      patch clearly better than the sequential pixel does (reanchor_margin): a vertex the
//      sequential flow has lost comes back once its skin looks like frame 0 again. On the
//      default session the lips' rim, dragged up to 14 mm by the shout (0.75 mm RMS over the
//      face), came back within 20 frames (0.30 mm RMS at the last frame); without it, it never
//      did (0.74 mm at the last frame).
//      Every flow vector must also pass a patch test (texture in every direction; the patch,
//      warped by the flow, correlates with the other image);
//   5. triangulation of every vertex seen by >= min_views cameras: linear (DLT, on undistorted
//      normalised coordinates), then Gauss-Newton on the distorted pixel residuals; the view with
//      the largest residual is dropped while it exceeds max_residual_px;
//   6. positions by regularised least squares (one sparse system, three right-hand sides):
//        sum_v a_v w_v |x_v - y_v|^2                         data: triangulated targets y_v
//      + smoothing_length_mm^4 sum_{v interior} a_v |(L (x - x_s))_v|^2   smoothness
//      + temporal_weight sum_v a_v |x_v - x_{t-1,v}|^2        keeps unseen regions in place
//      solved robustly: targets far from the solution are down-weighted and the system solved
//      again (robust_scale_mm, robust_iterations),
//      with a_v the vertex areas of the reference, w_v the confidence of the target (views used,
//      residual), L the cotangent (or uniform) Laplacian of the reference (area-normalised, each
//      triangle's part scaled down where the triangle stretches like a membrane) and x_s the
//      previous frame's positions (smooth motion; or the reference's: smooth displacement). The
//      sparsity pattern never changes, so the sparse Cholesky factorisation (Eigen's
//      SimplicialLDLT) analyses it once (fill-reducing ordering, elimination tree); the numeric
//      factorisation is repeated for the first solve of each pass (the data weights on the
//      diagonal and the membrane weights change). The robust re-solves change only the diagonal,
//      so they run conjugate gradients preconditioned by that factorisation, started from the
//      last solution, to a relative residual of 1e-10 (a factorisation afresh if 20 iterations
//      do not reach it). On the default session: 4.5 iterations per re-solve over the first 10
//      frames, 6.9 over all 60 (2.1 factorisations per frame instead of six), 1.71 CPU-s per
//      frame against 1.93; the tracked positions within 0.012 mm of the direct solves' over the
//      first 10 frames and the drift through performance frame 39 unchanged (0.277-0.397 mm).
// Vertices without a data term are moved by the smoothness only; the per-frame quality says how
// many.
//
// A depth data term (per-frame depth maps per camera) plugs in at step 6: it contributes further
// targets y_v with weights to the same data term (the point of the depth map along the vertex's
// ray), so neither the system nor its factorisation changes shape.
//
// Frames are tracked in order from frame 0 (the sequential flow needs the mesh of frame t-1);
// splitting a take into chunks anchored to the reference frame is not implemented yet.
//
// Frames and units: world frame of the rig (capture/camera_rig.h), millimetres; pixels are
// OpenCV's (Camera::Project, distorted).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <utility>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/triangulation.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/option_table.h"
#include "core/sequence.h"

namespace facecap {

// Synchronized frames of every camera, fetched one at a time so that they can be decoded from
// video as tracking goes: the tracker asks for frame 0 of each camera once, then frames 1, 2, ...
// in increasing order (each once per camera), and keeps only frame 0 and the previous frame.
class TrackingFrameSource {
 public:
  virtual ~TrackingFrameSource() = default;
  virtual int NumCameras() const = 0;
  // The number of frames of camera `camera`; every camera must have the same count.
  virtual int NumFrames(int camera) const = 0;
  // The 8-bit RGB image of `camera` at `frame`; may throw IoError (a frame missing from a video).
  virtual Image Frame(int camera, int frame) = 0;
};

// Frames held in memory: frames[camera][frame].
class InMemoryFrameSource : public TrackingFrameSource {
 public:
  explicit InMemoryFrameSource(std::vector<std::vector<Image>> frames)
      : frames_(std::move(frames)) {}
  int NumCameras() const override { return static_cast<int>(frames_.size()); }
  int NumFrames(int camera) const override { return static_cast<int>(frames_[camera].size()); }
  Image Frame(int camera, int frame) override { return frames_[camera][frame]; }

 private:
  std::vector<std::vector<Image>> frames_;
};

// Frames from a callback (a video decoder, a renderer): frame_counts[camera] frames per camera.
class CallbackFrameSource : public TrackingFrameSource {
 public:
  using Callback = std::function<Image(int camera, int frame)>;
  CallbackFrameSource(std::vector<int> frame_counts, Callback callback)
      : frame_counts_(std::move(frame_counts)), callback_(std::move(callback)) {}
  int NumCameras() const override { return static_cast<int>(frame_counts_.size()); }
  int NumFrames(int camera) const override { return frame_counts_[camera]; }
  Image Frame(int camera, int frame) override { return callback_(camera, frame); }

 private:
  std::vector<int> frame_counts_;
  Callback callback_;
};

enum class FlowPreset {
  kMedium,  // DIS PRESET_MEDIUM: flow at half resolution, upsampled
  kFine,    // PRESET_MEDIUM's settings at full resolution (finest scale 0): slower, sharper
};

enum class LaplacianWeights { kCotangent, kUniform };

enum class SmoothnessReference {
  kPreviousFrame,   // smooth motion since the previous frame
  kReferenceFrame,  // smooth displacement from the reference mesh
};

// The defaults are what tests/reconstruct/tracking_test.cc measured best on the synthetic rig
// (21.6 k vertices, 4 cameras at 640x480, 500 mm); tracking_slow_test prints the alternatives.
struct TrackingOptions {
  // Optical flow (OpenCV DIS on grey images). At 1 px = 0.6 mm, kFine's full-resolution flow
  // gave a peak RMS error of 0.19 mm against kMedium's 0.46 mm, for about twice the flow time.
  FlowPreset flow_preset = FlowPreset::kFine;
  // Flow is computed in the bounding box of the face's projection grown by this many pixels.
  int flow_margin_px = 48;

  // Visibility: the vertex's normal must face the camera with at least this cosine (0.3: up to
  // 72.5 degrees from the line of sight; flow on more oblique skin is unreliable).
  double min_facing_cosine = 0.3;
  // The vertex is visible when no surface is nearer than its depth minus this (mm) at its pixel.
  double depth_tolerance_mm = 1.0;
  // Projections closer than this to the image border (pixels) are not used.
  double image_margin_px = 8.0;
  // A flow vector is used only where the image patch of (2 r + 1)^2 pixels around the vertex
  // (r = patch_radius_px; 0 = no test) has texture in every direction (the smaller eigenvalue of
  // its structure tensor, as an RMS gradient, >= min_gradient grey levels per pixel: in uniform or
  // streaked regions flow is mere interpolation, the aperture problem) and, warped by the flow,
  // correlates with the other image (zero-mean normalised cross-correlation >= min_correlation).
  int patch_radius_px = 3;
  double min_gradient = 2.0;
  double min_correlation = 0.9;
  // Where that patch has too little texture (smooth skin without make-up at the cameras'
  // resolution), the vertex's flow comes from pyramidal Lucas-Kanade over a window of
  // (2 large_patch_radius_px + 1)^2 pixels started where the dense flow points (the anchor
  // flow's: started at the sequential observation), checked on that window with the gradient
  // threshold scaled down by the windows' side ratio and the same correlation threshold. 0 = off.
  // Opt-in: on a natural-skin take at 640x480 (30 frames) it gave data for 95 % of the vertices
  // instead of 15 % (tracked RMS 0.96 -> 0.70 mm). Last-frame drift with the velocity seed on
  // (benchmarks/degradation.sh sessions): natural 0.326 -> 0.364 mm, combined 0.680 -> 0.655,
  // combined at twice the pace 4.29 -> 2.78, for 1.5-2.5x the tracking time; not a clear gain,
  // so off. (The crash it once showed at 1280x1024 was OpenCV's DIS reusing a stale initial
  // flow: see tracking.cc's ComputeFlow.) 12 is the radius measured.
  int large_patch_radius_px = 0;
  // The sequential flow (t-1 -> t) is given, as DIS's initial candidate, the flow the mesh's
  // last motion (t-2 -> t-1) implies if it went on; DIS keeps it only where it matches better
  // than its own coarse-to-fine estimate, so a motion that stops or turns costs nothing.
  // Last-frame drift without -> with it (benchmarks/degradation.sh sessions, 640x480): speckle
  // 0.225 -> 0.225 mm, natural 0.426 -> 0.326, combined 0.746 -> 0.680, combined at twice the
  // pace (80 frames, 622 mm/s) 4.48 -> 4.29.
  bool velocity_seed = true;

  // Anchor term (see the header comment): the weight of the anchor flow in the blend, in [0, 1]
  // (0 = sequential flow only: drift accumulates; 1 = anchor only), and the largest disagreement
  // (pixels) between the two at which the anchor is used.
  double anchor_weight = 0.5;
  double anchor_agreement_px = 1.5;
  // Re-anchoring: where the two disagree by more, the anchor alone is used when it matches the
  // vertex's frame-0 patch clearly better than the sequential pixel does (zero-mean normalised
  // cross-correlation of the (2 r + 1)^2 patches, translation only, higher by at least this
  // margin; the anchor has passed the patch test too). Without it a vertex the sequential flow
  // has lost (the lips' rim after a shout) can never come back: the agreement test keeps out
  // the very anchor observations that would correct it. Negative = off.
  double reanchor_margin = 0.1;

  TriangulationOptions triangulation;
  // Confidence weight of a target: views_used / min_views * s^2 / (s^2 + rms^2), with s this
  // residual scale (pixels) and rms the triangulation's RMS residual.
  double residual_scale_px = 0.5;

  // Smoothness: the length over which the displacement field is smoothed (mm); the weight is its
  // fourth power, which makes the balance with the data term independent of mesh resolution.
  // Shorter lets regions with little data (the chin's underside) wander; longer rounds off the
  // motion at the lips.
  double smoothing_length_mm = 1.5;
  LaplacianWeights laplacian = LaplacianWeights::kCotangent;
  // Smoothing each frame's motion rather than the whole displacement from the reference keeps
  // the smoothness from pulling harder the further the expression goes (peak RMS 0.19 against
  // 0.23 mm).
  SmoothnessReference smoothness_reference = SmoothnessReference::kPreviousFrame;
  // Triangles stretched beyond this (their largest principal stretch against the reference) are
  // taken for membranes, like the sheets that span the mouth and the eyes: their smoothness
  // weight falls as (membrane_stretch / stretch)^2 (to at least 0.05), so that the displacement
  // may kink where a stretching sheet meets the lips instead of dragging them along. Skin
  // stretches less than this in expressions. 0 = off.
  double membrane_stretch = 1.3;
  // Weight of the boundary vertices' smoothness rows relative to the interior's, in [0, 1]: at a
  // boundary the operator is one-sided, so it resists rigid and affine motion a little (0 leaves
  // it out, as the tracking of the true synthetic mesh was first measured); but without it the
  // rim of a hole (the reconstructed mesh opens at the mouth) is held by its own targets alone,
  // and one wrong target there sent a vertex 20 mm away.
  double boundary_smoothness = 1.0;
  // Weight of the pull towards the previous frame's positions, relative to a data term of weight
  // 1: tiny, it only fixes what neither data nor smoothness determine (regions no camera sees).
  double temporal_weight = 1e-3;
  // Robust solve: after each solve, every target's weight is multiplied by
  // s^2 / (s^2 + r^2), r its distance (mm) from the solved position and s = robust_scale_mm, and
  // the system solved again, robust_iterations times (iteratively reweighted least squares with
  // Cauchy's loss). A target that disagrees with what its neighbours' targets and the smoothness
  // say (a flow vector that latched onto the wrong texture) then loses its pull, instead of
  // dragging its vertex away, stretching its triangles and (through membrane_stretch) loosening
  // their smoothness further. On a reconstructed (not the true) reference mesh, without this a
  // handful of vertices near the mouth ran off by up to 20 mm within 20 frames.
  // 0 iterations = plain least squares.
  double robust_scale_mm = 0.3;
  int robust_iterations = 2;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<TrackingOptions>& Describe();
};

// Quality of one tracked frame.
struct TrackingFrameQuality {
  int frame = 0;
  // Fraction of all vertices with a data term (a triangulated target).
  double coverage = 0.0;
  // Mean over the vertices with a data term of their triangulation's RMS residual (pixels).
  double mean_residual_px = 0.0;
  // Fraction of all vertices that >= min_views cameras see (the visibility test, at t-1 and in
  // the prediction of t).
  double visible_fraction = 0.0;
  // Of those, the fraction without a data term (their flow failed the patch tests, or their
  // triangulation the residual test): seen, but moved by the smoothness only, like the vertices
  // no camera sees.
  double smoothness_only_fraction = 0.0;
  // Of the observations (vertex, camera) used, the fraction where the anchor flow agreed with the
  // sequential flow and was blended in.
  double anchored_fraction = 0.0;
  // Of the observations used, the fraction re-anchored: the anchor alone, against a sequential
  // flow it disagreed with (reanchor_margin).
  double reanchored_fraction = 0.0;
  // Views dropped by the residual test, over all vertices.
  int rejected_views = 0;
  // Fraction of the targets farther than robust_scale_mm from the final solution (down-weighted
  // by the robust solve).
  double outlier_fraction = 0.0;
};

// The work of one tracked frame's sparse solves; it depends on the input only.
struct TrackingWork {
  int factorisations = 0;    // numeric sparse Cholesky factorisations
  int iterative_solves = 0;  // solves by preconditioned conjugate gradients
  int iterations = 0;        // their iterations (per solve, the most of the three coordinates)
};

// Where one tracked frame's time went (wall seconds, for benchmarks: nothing else in the result
// depends on them).
struct TrackingFrameTiming {
  int frame = 0;
  double flow_seconds = 0.0;  // both flows per camera, their patch tests, the predicted flow
  double triangulation_seconds = 0.0;
  double smoothness_seconds = 0.0;  // membrane weights and the smoothness operator, both passes
  double solve_seconds = 0.0;       // the sparse solves of both passes
  double views_seconds = 0.0;       // visibility of the solved frame, gradients of its images
  TrackingWork work;
};

struct TrackingResult {
  // The reference's topology; frame 0 is the reference, frame t the tracked mesh at frame t.
  MeshSequence sequence;
  // One entry per tracked frame (1 .. frames - 1), in order.
  std::vector<TrackingFrameQuality> quality;
  // Likewise.
  std::vector<TrackingFrameTiming> timing;
};

// Tracks `reference_mm` (the mesh at frame 0, world frame, mm) through every frame of `frames`.
// Throws InvalidInput for invalid options, a rig with fewer than 2 cameras or that fails
// CameraRig::Check, a frame source whose camera count differs from the rig's or whose cameras
// have different frame counts (or none), a frame whose size is not its camera's, and a reference
// mesh that is empty, has no triangles or has a non-finite coordinate. Errors of the frame source
// (IoError) pass through.
TrackingResult TrackMesh(const CameraRig& rig, TrackingFrameSource& frames,
                         const Mesh& reference_mm, const TrackingOptions& options = {});

}  // namespace facecap
