// The synthetic capture session (`facecap synth`): the canonical face (synth/canonical_face.h)
// performing a timeline of FACS-like expressions (synth/expressions.h), skin with make-up
// speckle (synth/appearance.h), filmed by an arc of calibrated cameras (capture/camera_rig.h,
// capture/rig_renderer.h) into ordinary video files, plus a calibration take of a ChArUco board
// (capture/charuco_board.h), exactly as a capture session delivers them, with the ground truth
// written beside them.
//
// Timing of a take (the face take and the calibration take alike). A global clock ticks once per
// frame. Global frames [0, lead_in) show the rest face (or the board at its first pose); global
// frame flash_frame is a flash (the studio lights fire: the exposure of every camera is
// multiplied by flash_gain); from global frame lead_in on, the performance (or the board's
// trajectory) plays, and its last frame is held to the end. Camera c starts recording at global
// frame s_c, a whole number in [0, max_offset_frames] (the smallest is 0), deterministic in the
// seed and different per take, and records lead_in + frames video frames: video frame k of camera
// c shows global frame s_c + k. So the flash is frame flash_frame - s_c of camera c's video and
// the performance starts at frame lead_in - s_c. Without a flash every s_c is 0.
//
// The session folder (docs/formats.md, "The session folder"):
//   session.yaml                     what the later stages read: cameras and their videos, the
//                                    calibration board, the synchronization method, the frames
//   videos/camNN.avi                 the face take, one per camera
//   videos/calibration/camNN.avi     the calibration take
//   ground_truth/rig.yaml            the true cameras (capture/camera_rig.h format)
//   ground_truth/sync.json           per camera and take: start offset s_c, flash and
//                                    performance-start frame in its video
//   ground_truth/sequence.ply        topology + frame 0 of the performance (mm, world frame)
//   ground_truth/sequence.pc2        every performance frame, same vertex order
//   ground_truth/landmarks.json      anthropometric landmarks as vertex ids and frame-0 positions
//   ground_truth/expressions.json    the weight of every field in every frame; the performance
//   ground_truth/heldout/            a second, speech-like performance of the same face
//                                    (sequence.pc2 + expressions.json), geometry only, for
//                                    held-out evaluation; absent when heldout_frames = 0
//   ground_truth/texture.png         the albedo texture
//   ground_truth/cameras.png         one frame of every camera side by side
//   targets/face.ply, landmarks.json another face to retarget the performance onto (`facecap
//                                    retarget`, the run's retarget stage): SessionTargetFace-
//                                    Options() of synth/target_face.h (other proportions,
//                                    ~20 k vertices, face frame), its landmarks with vertices
//   synth.json                       the options used and the time each part took
// The folder is written under a temporary name beside it and renamed when complete, so an
// interrupted or failed run leaves nothing at the output path.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/charuco_board.h"
#include "capture/video.h"
#include "synth/appearance.h"

namespace facecap {

struct SynthOptions {
  // Seed of every random choice (the rig's variation, relief, speckle, noise, offsets, the
  // speech-like performance): the same options give identical files.
  uint32_t seed = 1;

  // Face: vertex count of the refined canonical face (468 to 5 000 000; the result is within
  // about 15 %, see RefineFace) and the range of the skin relief's peak amplitude, mm.
  int vertices = 50000;
  double relief_mm_min = 0.05;
  double relief_mm_max = 0.2;

  // Performance: a timeline in the YAML format of synth/expressions.h (ParseTimeline); empty =
  // the built-in range of motion over `frames` frames. A range of motion without `poses` is the
  // compact one (CompactRangeOfMotionPoses: 16 poses, so 10 frames each by default, the pace of
  // a real face; `poses: all` needs 580 frames for that pace).
  std::string timeline_yaml;
  int frames = 160;
  // Frames of the held-out speech-like performance (geometry only); 0 = none.
  int heldout_frames = 90;

  // Cameras: the arc rig (camera_count 1 to 16, width x height 64x48 to 4096x4096, distance ...).
  ArcRigOptions rig;
  // Antialiasing of the renderer (1 to 4 samples per pixel and axis).
  int supersample = 2;

  // Appearance: texture size (256 to 8192 texels), sensor noise (grey levels) and the spread
  // of the cameras' exposures (stops, each camera 2^e with |e| <= exposure_stops).
  int texture_size = 2048;
  double noise_sigma = 1.0;
  double exposure_stops = 0.25;
  // The skin (synth/appearance.h; its size and seed are texture_size and seed above): the
  // default is make-up speckle; configs/synth/natural.yaml turns it off and paints natural skin
  // (pores at their real scale, mottling, optional freckles and stubble, subsurface softening).
  FaceTextureOptions skin;
  // The spread of the cameras' white balance (red and blue gains, stops; 0 = all neutral).
  double white_balance_stops = 0.0;
  // Lighting: "studio" (three soft lights, the default: Lighting's) or "key" (one strong key
  // light from the face's upper right, a weak fill and little ambient, for hard shading and,
  // with shadows, the nose's shadow on the cheek).
  std::string lighting = "studio";
  // Specular sheen and cast shadows (RigRenderOptions).
  double specular = 0.0;
  double specular_exponent = 30.0;
  bool shadows = false;
  // Motion blur: the shutter is open for this fraction of a frame interval (0 = an instant),
  // centred on the frame's time; the image averages shutter_samples renders of the face
  // interpolated linearly between its frames. The ground truth stays the frame's own pose.
  double shutter = 0.0;
  int shutter_samples = 4;

  // Calibration take: the board and the number of trajectory frames (0 = no calibration take).
  CharucoBoardOptions board;
  int calibration_frames = 50;

  // Synchronization (see the timing above).
  bool flash = true;
  int lead_in_frames = 8;
  int flash_frame = 4;
  int max_offset_frames = 3;
  double flash_gain = 3.0;

  // Video files.
  VideoCodec codec = VideoCodec::kFfv1;
  double frames_per_second = 30.0;

  // Throws InvalidInput naming the field and the bad value (including an invalid timeline).
  void Check() const;
};

// Reads a synth config (configs/synth/*.yaml) on top of `defaults`. Every key maps onto a field
// of SynthOptions (the file documents them); an unknown key, a wrong type or an out-of-range value
// throws InvalidInput naming the file, the key and its line. Throws IoError when the file cannot
// be read.
SynthOptions LoadSynthConfig(const std::string& path, const SynthOptions& defaults = {});

// The ground-truth landmarks (ground_truth/landmarks.json): anthropometric name and canonical
// vertex id (MediaPipe's numbering; "left" is the face's own left, at +x): endocanthion,
// exocanthion, pronasale, subnasale, sellion, cheilion, labiale superius / inferius, gnathion,
// palpebrale superius / inferius (the middle of the upper / lower lid margin; 386 / 374 on the
// left, 159 / 145 on the right).
const std::vector<std::pair<std::string, int>>& SynthCanonicalLandmarks();

// Where each take's camera starts recording (s_c above) for a seed; all 0 without a flash.
std::vector<int> SynthStartOffsets(const SynthOptions& options, int take);

struct SynthSummary {
  std::string out_dir;
  int cameras = 0;
  int width = 0;
  int height = 0;
  int vertices = 0;
  int frames = 0;              // performance frames
  int video_frames = 0;        // frames per face video (lead-in + performance)
  int calibration_frames = 0;  // frames per calibration video
  std::string performance;
  // The largest frame-to-frame displacement of any vertex in the performance, times the frame
  // rate (mm/s), and the performance frame it ends at. Above kPlausibleSpeedMmPerS, about the
  // theoretical unloaded maximum velocity of jaw opening (457 +- 183 mm/s, J Oral Rehabil
  // 1991;18:169), the take is faster than a face and synth warns.
  double peak_speed_mm_per_s = 0.0;
  int peak_speed_frame = 0;
  static constexpr double kPlausibleSpeedMmPerS = 450.0;
  std::vector<int> face_offsets;         // s_c of the face take
  std::vector<int> calibration_offsets;  // s_c of the calibration take
  // Wall seconds of each part and in total; CPU seconds of the process over the run.
  double seconds_face = 0, seconds_texture = 0, seconds_perform = 0, seconds_face_video = 0,
         seconds_calibration_video = 0, seconds_ground_truth = 0, seconds_total = 0,
         cpu_seconds = 0;

  std::string ToText() const;
};

// Writes the session folder described above at `out_dir`. An existing out_dir is refused
// (InvalidInput) unless `overwrite`, in which case it is replaced only once the new session is
// complete. Throws InvalidInput for invalid options, IoError when the folder cannot be written or
// the face package is missing (naming scripts/setup.sh).
SynthSummary RunSynthSession(const SynthOptions& options, const std::string& out_dir,
                             bool overwrite = false);

}  // namespace facecap
