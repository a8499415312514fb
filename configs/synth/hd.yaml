# facecap synth: a high-definition session, 8 cameras at 1280x1024 in two rows, a denser face.
#   facecap synth --out SESSION --config configs/synth/hd.yaml
# Keys as in configs/synth/default.yaml; omitted keys keep their defaults.

seed: 1

face:
  vertices: 200000

performance:
  frames: 160
  builtin: range_of_motion
  poses: compact
  heldout_frames: 90

rig:
  cameras: 8
  width: 1280
  height: 1024
  arc_degrees: 80

appearance:
  texture_size: 4096

calibration:
  frames: 60

video:
  codec: ffv1
