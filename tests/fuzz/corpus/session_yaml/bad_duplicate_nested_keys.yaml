# a session with a calibrated rig
session: {name: synth, length_unit: mm}
cameras:
  - {name: cam00, video: /abs/cam00.avi}
  - {name: cam01, video: videos/cam01.avi}
  - {name: cam02, video: videos/cam02.avi}
calibration:
  rig: ground_truth/rig.yaml
sync: {method: none}
frames: {first: 0, first: 1}
ground_truth: ground_truth
export:
  formats: c3d,pc2
