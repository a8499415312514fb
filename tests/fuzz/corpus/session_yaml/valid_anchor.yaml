cameras:
  - &c0 {name: a, video: a.avi}
  - {name: b, video: b.avi}
calibration: {rig: rig.yaml}
sync: {method: brightness}
