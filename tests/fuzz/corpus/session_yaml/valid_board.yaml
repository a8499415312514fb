session:
  name: take_1
  length_unit: mm
  frames_per_second: 30
cameras:
  - name: cam00
    video: videos/cam00.avi
    calibration_video: videos/calibration/cam00.avi
  - name: cam01
    video: videos/cam01.avi
    calibration_video: videos/calibration/cam01.avi
calibration:
  board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 30, marker_mm: 22,
          dictionary: DICT_5X5_100}
sync:
  method: flash
frames:
  first: 4
  count: 60
capture:
  calibration:
    max_rms_px: 1.0
reconstruct:
  stereo:
    min_depth_mm: 350
    max_depth_mm: 650
  tracking:
    flow_preset: fine
landmarks:
  frames: 6
select:
  selection:
    num_points: 500
    strategy: paper
    quota: area
