// The `facecap landmarks` stage, both ways in:
//
// Session (`facecap landmarks SESSION`): reads
//   SESSION/session.yaml                 the cameras and their face videos (capture/session.h)
//   SESSION/capture/rig.yaml             the calibrated rig, millimetres (capture/camera_rig.h)
//   SESSION/capture/sync.json            video frame of synchronized frame t in camera c:
//                                        t + zero_frame(c) (capture/sync.h)
//   SESSION/reconstruct/sequence.ply     the tracked mesh (one topology, mm, world frame of the
//   SESSION/reconstruct/sequence.pc2     rig); sequence frame i = synchronized frame
//   SESSION/reconstruct/reconstruct.json first_frame + i ("first_frame", 0 when absent)
// detects the 68 points in every camera on `frames` frames spread over the sequence (the face
// whose box holds the projection of the tracked mesh's centre), triangulates, snaps and fuses
// them (multiview_landmarks.h), and writes SESSION/landmarks/ as a whole (a temporary folder
// renamed when complete):
//   landmarks.json   endocanthion, exocanthion, pronasale, cheilion, labiale superius /
//                    inferius, palpebrale superius / inferius (kNamed68Points; vertex of the
//                    tracked mesh, its frame-0 position, mm) and mm_per_unit 1 (the rig is in
//                    millimetres); a landmark whose frames disagree is left out with a warning
//   landmarks.png    the detections drawn on the image of the camera that saw the face best
//   report.json      per landmark: frames used / rejected, spread, views, residual; the measured
//                    intercanthal width; the faces found per camera; the distance of the
//                    mesh-only corners (mesh_landmarks.h, frame 0) from these, a cross-check
// The rig is calibrated in millimetres (rig.yaml accepts no other unit), so the scale is
// measured: the intercanthal width is reported in mm and compared with the anthropometric range.
//
// Measured on synthetic sessions with the true rig, sync and mesh sequence standing in for
// capture and reconstruct (so this stage alone): the default session (configs/synth/default.yaml:
// 4 cameras at 640x480, 50 k vertices, the range of motion; 6 frames, 11 s) endocanthion error
// left / right 0.75 / 0.95 mm (surface point; 0.58 / 0.97 mm with 12 frames), intercanthal width
// 37.33 mm against the true 37.32 mm; exocanthion 2.4 / 1.0, pronasale 3.3, cheilion 0.4 / 2.1
// mm (the lips and lids, added later, on the test session: labiale 1.8 / 2.7 mm, palpebrale
// 0.9-2.1 mm; on the default session both labiale are left out, their frames disagreeing by more
// than 1.5 mm as the lips move); the same with MJPG video and seed 7: 0.32 / 0.17 mm (width 37.68
// mm, true 37.30 mm). The test session (3 cameras, 20 k vertices, 6 frames of a jaw drop;
// tests/landmarks/landmarks_stage_test.cc) 0.48 / 0.78 mm, width 38.5 mm against 37.3. In the
// default session both corners come out 0.5-0.9 mm too high (+y): where dlib's model puts the
// corner against MediaPipe's vertex, a bias that more frames do not remove. It is larger on the
// HD session (configs/synth/hd.yaml: 8 cameras at 1280x1024 in two rows, 200 k vertices; 6
// frames, 75 s): 1.24 / 1.38 mm, +1.1 / +1.2 mm in y, above the goal of 1.0 mm (with
// --max-residual-px 6: 1.24 / 1.25 mm); the mesh-only corners there: 0.54 / 0.93 mm. On real
// reconstructions (facecap capture + reconstruct, true rig given) see docs/landmarks.md: dlib's
// inner corners sit 1.5-4.5 px above the true ones in every view, a bias no view selection
// removes.
//
// Mesh (`facecap landmarks --mesh M.ply --out L.json`): mesh_landmarks.h on one mesh; the scale
// is 1 with --units mm (the width then measured and checked), else mm_per_unit from the width and
// the population's mean of configs/anthropometry.yaml.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/option_table.h"
#include "landmarks/face_detector.h"
#include "landmarks/mesh_landmarks.h"
#include "landmarks/multiview_landmarks.h"

namespace facecap {

// The stage's options, all with defaults (a session config's `landmarks:` section, when `facecap
// run` sets them per session, maps onto these fields by name).
struct LandmarksStageOptions {
  // The 2D detector: dlib's model file (default: Debian's), upsample 0, min_score 0
  // (face_detector.h).
  FaceDetectorOptions detector;
  // Triangulation, snapping and fusion over the frames: views above 3 px dropped, 5 mm from the
  // mesh at most, 1.5 mm from the frames' median, biased views (3 px) left out
  // (multiview_landmarks.h).
  MultiViewLandmarkOptions multiview;
  // Sequence frames used: this many, spread evenly over the sequence (first and last included;
  // all of them when the sequence is shorter).
  int frames = 6;
  // configs/anthropometry.yaml; empty = FindConfigFile("anthropometry.yaml").
  std::string anthropometry_path;
  // The population whose intercanthal width is compared with the measured one; empty = the
  // table's default (international).
  std::string population;
  // Cross-check the corners with the mesh-only method on frame 0 (0.6 s per 20 k vertices).
  bool mesh_only_check = true;
  // A warning when the cross-check's corners lie farther than this from the image-based ones, mm.
  double mesh_only_warning_mm = 3.0;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<LandmarksStageOptions>& Describe();
};

struct LandmarksStageResult {
  std::string session;
  std::string out_dir;  // SESSION/landmarks
  std::vector<LandmarkEstimate> landmarks;
  std::vector<std::string> warnings;  // views without a face, landmarks that failed
  double intercanthal_mm = 0;         // measured, between the surface points
  // Cross-check: the mesh-only corners (mesh_landmarks.h) on frame 0, and their distances from
  // the image-based ones, mm (negative when the mesh-only path failed; the reason in warnings).
  double mesh_only_left_mm = -1, mesh_only_right_mm = -1;
  std::string population;
  double population_mean_mm = 0, population_sd_mm = 0;
  int frames = 0;                     // sequence frames tried
  std::vector<int> faces_per_camera;  // frames in which each camera's face was found
  std::vector<std::string> camera_names;
  std::string picture_camera;
  double seconds = 0;

  std::string ToText() const;
};

// Runs the session stage described above. Throws IoError (a missing input: naming the file and
// the stage that writes it), InvalidInput (inconsistent inputs; no face found in enough views:
// naming the cameras and frames), as the readers do.
LandmarksStageResult RunLandmarksStage(const std::string& session,
                                       const LandmarksStageOptions& options = {});

struct MeshLandmarksJob {
  std::string mesh_path;  // PLY or OBJ
  std::string out_path;   // landmarks.json
  // The unit of the mesh in mm when known (--units mm gives 1); unset = derive from the width.
  std::optional<double> mm_per_unit;
  std::string anthropometry_path;  // empty = FindConfigFile("anthropometry.yaml")
  std::string population;          // empty = the table's default
  MeshLandmarkOptions options;
};

struct MeshLandmarksSummary {
  MeshLandmarks found;
  std::string population;
  double population_mean_mm = 0;
  std::string ToText() const;
};

// Runs the mesh-only path; writes out_path atomically. Throws as FindMeshLandmarks, IoError.
MeshLandmarksSummary RunMeshLandmarksJob(const MeshLandmarksJob& job);

}  // namespace facecap
