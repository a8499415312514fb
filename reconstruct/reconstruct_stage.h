// The reconstruction stage (`facecap reconstruct SESSION`): from a captured session (synchronized,
// calibrated: SESSION/capture/ from capture/capture_stage.h) to one tracked mesh sequence.
//
//   1. the reference frame (the session's first frame unless given) of every camera, decoded
//      from the videos through the synchronization;
//   2. optionally, the rig checked against that footage with COLMAP (SIFT, triangulation with the
//      rig's poses, bundle adjustment with the intrinsics fixed: reconstruct/rig_check.h); a rig
//      that does not fit is an error naming the camera; the sparse points also give the depth
//      range of the dense matching;
//   3. dense stereo of neighbouring pairs (reconstruct/stereo.h), the depth and normal maps
//      written as COLMAP's dense workspace, `colmap stereo_fusion`, `colmap poisson_mesher`;
//   4. the Poisson mesh trimmed to the fused points, cleaned to one manifold component and
//      decimated to a target vertex count (reconstruct/mesh_cleanup.h): the reference mesh;
//   5. the reference mesh tracked through every frame of the range (reconstruct/tracking.h),
//      frames streamed from the videos.
//
// Output, SESSION/reconstruct/ (written under a temporary name, renamed when complete):
//   reference.ply        the reference mesh (before tracking); vertex property `measured`: 1
//                        where stereo points support the vertex, 0 where the surface is
//                        Poisson's filling of a gap (MeshCleanupOptions::fill_distance_mm)
//   sequence.ply         the tracked sequence's topology (frame 0's positions)
//   sequence.pc2         every frame's positions; PC2 start frame = first_frame, rate = fps
//   reconstruct.json     the figures of every step: range, rig check, stereo, fusion, cleanup,
//                        per-frame tracking quality, timings
//   overlay.png          the mesh shaded over one camera's image, at the reference frame and at
//                        the last frame, beside the plain image
//   colmap/              COLMAP's workspace (sparse check with its logs, dense workspace with
//                        fused.ply and the Poisson mesh), kept for inspection
// Frame i of the sequence is synchronized frame first_frame + i (capture/sync.h); units are
// millimetres; the world frame is capture/rig.yaml's (camera 0's after a calibration).
#pragma once

#include <string>
#include <vector>

#include "core/option_table.h"
#include "reconstruct/colmap_dense.h"
#include "reconstruct/mesh_cleanup.h"
#include "reconstruct/rig_check.h"
#include "reconstruct/stereo.h"
#include "reconstruct/tracking.h"

namespace facecap {

struct ReconstructOptions {
  // Synchronized frames to reconstruct: from first_frame (-1 = session.yaml's frames.first),
  // frame_count frames (-1 = session.yaml's frames.count, else to the last common frame). The
  // first frame is the reference.
  int first_frame = -1;
  int frame_count = -1;

  // Check the rig against the reference frame's footage with COLMAP before anything else.
  bool check_rig = true;
  RigCheckOptions rig_check;
  // With the check: the dense matching's depth range comes from the sparse points (their 2nd
  // and 98th percentile depth in any camera, widened by depth_margin_mm on both sides) instead
  // of stereo.min_depth_mm / max_depth_mm.
  bool depth_range_from_sparse = true;
  double depth_margin_mm = 60.0;

  StereoOptions stereo;
  DenseWorkspaceOptions dense;
  // Fusion keeps points that two consistent pixels support (COLMAP's default is 5, the fusion
  // defaults' 3): on the default synthetic session, 3 dropped about a third of the face (the
  // side seen mainly by one pair: 22.7 k points against 46.4 k), and the stereo's left-right
  // check already vouches for a pair's two pixels.
  FusionOptions fusion = DefaultFusion();
  PoissonOptions poisson;
  // Cleanup of the Poisson mesh; target_vertices is the reference mesh's vertex count.
  MeshCleanupOptions cleanup = DefaultCleanup();
  TrackingOptions tracking;

  // The camera whose image overlay.png shows (-1 = the middle one).
  int overlay_camera = -1;

  static FusionOptions DefaultFusion() {
    FusionOptions o;
    o.min_num_pixels = 2;
    return o;
  }
  // Cleanup keeps faces within 1 mm of the fused points (the cleanup default is 2): beyond the
  // points Poisson's surface bends away, and on the default synthetic session (mesh decimated to
  // 20 k vertices) 2 mm left the reference at 0.30 mm RMS from the true surface (median 0.049,
  // max 2.9 mm, all at the outline), 1 mm at 0.16 mm (median 0.046, max 1.9); 0.7 mm perforates
  // the face.
  static MeshCleanupOptions DefaultCleanup() {
    MeshCleanupOptions o;
    o.max_distance_mm = 1.0;
    o.fill_distance_mm = 6.0;
    o.target_vertices = 20000;
    return o;
  }
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<ReconstructOptions>& Describe();
};

struct ReconstructResult {
  std::string session_folder;
  std::string output_folder;  // SESSION/reconstruct
  int first_frame = 0;
  int frame_count = 0;
  int cameras = 0;
  // The rig check (when run).
  bool rig_checked = false;
  RigCheckReport rig_check;
  double min_depth_mm = 0.0, max_depth_mm = 0.0;
  // Dense geometry of the reference frame.
  std::vector<int> stereo_valid_pixels;  // per camera
  int fused_points = 0;
  int poisson_vertices = 0;
  MeshCleanupReport cleanup;
  int vertices = 0;
  int faces = 0;
  // Reference vertices no fused point lies within cleanup.max_distance_mm of (the filling's:
  // reference.ply and sequence.ply carry a uchar vertex property `measured`, 0 for them), and
  // their share of the mesh's area.
  int filled_vertices = 0;
  double filled_area_fraction = 0.0;
  // Tracking.
  std::vector<TrackingFrameQuality> quality;
  // Wall seconds.
  double decode_seconds = 0.0, rig_check_seconds = 0.0, stereo_seconds = 0.0,
         fusion_seconds = 0.0, poisson_seconds = 0.0, cleanup_seconds = 0.0,
         tracking_seconds = 0.0, total_seconds = 0.0;
  double cpu_seconds = 0.0;

  // Reference frame seconds (everything before tracking) and tracking seconds per frame.
  double ReferenceSeconds() const;
  double SecondsPerTrackedFrame() const;
  // A few lines for the terminal.
  std::string ToText() const;
};

// Runs the stage on SESSION (a folder or its session.yaml). Throws InvalidInput / IoError /
// ExternalToolError with one line (no capture/ output: run `facecap capture` first; a rig or
// sync.json that does not match session.yaml; a frame range outside what every camera recorded;
// a video that ends early; COLMAP missing or failing; a rig that does not fit the footage; no
// depth from stereo; a Poisson mesh that the points do not support); SESSION/reconstruct is then
// left as it was.
ReconstructResult RunReconstructStage(const std::string& session_or_yaml,
                                      const ReconstructOptions& options = {});

}  // namespace facecap
