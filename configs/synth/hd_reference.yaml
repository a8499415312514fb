# facecap synth: configs/synth/hd.yaml's rig, face and calibration take with a 2-frame neutral
# performance, for measuring the reference frame (dense stereo, fusion, meshing) at high
# definition without rendering and tracking the 60-frame take:
#   facecap synth --out SESSION --config configs/synth/hd_reference.yaml
#   facecap capture SESSION && facecap reconstruct SESSION && facecap evaluate reconstruct SESSION
# Keys as in configs/synth/default.yaml; omitted keys keep their defaults.

seed: 1

face:
  vertices: 200000

performance:
  frames: 2
  builtin: none
  heldout_frames: 0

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
