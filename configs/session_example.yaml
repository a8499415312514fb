# A capture session of your own footage, for `facecap run`. Copy it into the session folder as
# session.yaml, put the videos beside it, and run `facecap run SESSION`. Paths are relative to
# this file's folder. `facecap config --check SESSION/session.yaml` checks it without running.
#
# The session blocks (capture/session.h) describe the footage; the stage sections below them
# (capture:, reconstruct:, landmarks:, select:, evaluate:) hold each stage's options, one key per
# field of its Options struct. Every stage key is optional: `facecap config --print-defaults`
# lists them all with their defaults, and `facecap run` writes them all back here, resolved.

session:
  name: take_1                # default: the folder's name
  length_unit: mm             # the only accepted value (the board's squares are in mm)
  frames_per_second: 30       # default: the videos' rate

cameras:                      # in rig order (at least two); neighbours are matched in stereo
  - name: cam00
    video: videos/cam00.avi                    # the face take
    calibration_video: videos/calibration/cam00.avi   # the ChArUco take (with calibration.board)
  - name: cam01
    video: videos/cam01.avi
    calibration_video: videos/calibration/cam01.avi
  - name: cam02
    video: videos/cam02.avi
    calibration_video: videos/calibration/cam02.avi

calibration:                  # either a board filmed in the calibration take ...
  board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 30, marker_mm: 22,
          dictionary: DICT_5X5_100}
  # rig: rig.yaml             # ... or a calibrated rig (capture/camera_rig.h format), used as is

sync:
  method: flash               # flash (a frame the studio lights flash) | brightness | none

frames:                       # on the synchronized timeline (the flash is frame 0)
  first: 4                    # the first performance frame: the reference of the reconstruction
  count: 60                   # default: to the end of the common range

# ground_truth: ground_truth  # synthetic sessions only: enables the evaluate stage

capture:
  calibration:
    max_rms_px: 1.0           # refuse a calibration above this reprojection RMS, px

reconstruct:
  stereo:
    min_depth_mm: 350         # the face's depth range, used without the COLMAP rig check
    max_depth_mm: 650
  cleanup:
    target_vertices: 20000    # vertex count of the tracked mesh
  tracking:
    flow_preset: fine         # fine | medium (about twice as fast)

landmarks:
  frames: 6                   # frames used for the 2D landmarks, spread over the take
  population: ""              # configs/anthropometry.yaml population for the scale check

select:
  selection:
    num_points: 500           # feature points, including the landmarks
    strategy: paper           # paper | fps | random | rom-greedy
    quota: area               # area (the paper) | motion
