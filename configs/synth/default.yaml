# facecap synth: the default synthetic capture session, the built-in demo (small and quick).
#   facecap synth --out SESSION --config configs/synth/default.yaml
# Every key is optional; an omitted key keeps its default (the values below). Command-line
# options (--cameras, --size, --frames, --vertices, --seed) override this file.

seed: 1                       # every random choice: rig variation, relief, speckle, noise, offsets

face:
  vertices: 50000             # refined canonical face (468 .. 5 000 000; within ~15 %)
  relief_mm_min: 0.05         # skin relief: its peak amplitude varies over the face in this range
  relief_mm_max: 0.2

performance:
  frames: 160                 # frames of the performance (30 per second)
  builtin: range_of_motion    # range_of_motion | speech | none
  poses: compact              # range of motion: compact (16 poses) | all (58) | [pose, ...];
                              # 10 frames a pose is a real face's pace (docs/expressions.md)
  # keyframes:                # optional {frame, field, weight}; see docs/expressions.md
  #   - {frame: 0, field: jaw_drop, weight: 0}
  #   - {frame: 30, field: jaw_drop, weight: 1}
  heldout_frames: 90          # a speech-like performance, geometry only, for evaluation; 0 = none

rig:
  cameras: 4                  # 1 .. 16, on an arc in front of the face (two rows above 4)
  width: 640                  # pixels (even)
  height: 480
  distance_mm: 500            # camera centre to the middle of the face
  arc_degrees: 70             # the cameras' azimuths spread over this arc
  elevation_degrees: 8        # rows above and below the horizontal (more than 4 cameras)
  face_fill: 0.7              # fraction of the image height a 200 mm face spans
  k1_max: 0.05                # radial lens distortion, each camera |k1| <= k1_max
  k2_max: 0.01

render:
  supersample: 2              # antialiasing, samples per pixel and axis (1 .. 4)
  lighting: studio            # studio (three soft lights) | key (one key light, weak fill)
  shadows: false              # cast shadows of the lights
  specular: 0                 # specular sheen (normalised Blinn-Phong), fraction of the light
  specular_exponent: 30       # its sharpness
  shutter: 0                  # motion blur: fraction of a frame the shutter is open (0 = none)
  shutter_samples: 4          # renders averaged per frame when shutter > 0 (2 .. 32)

appearance:
  texture_size: 2048          # albedo texture, texels per side
  noise_sigma: 1.0            # sensor noise, grey levels
  exposure_stops: 0.25        # cameras' exposures differ by up to this many stops
  white_balance_stops: 0      # cameras' red and blue gains differ by up to this many stops
  speckle_coverage: 0.35      # make-up speckle: fraction of the skin its dots cover (0 = none)
  speckle_diameter_min_mm: 0.5
  speckle_diameter_max_mm: 1.5
  pore_diameter_mm: 0.25      # pores: diameters 0.6 .. 1.4 x this
  pores_per_mm2: 1.5
  pore_darkness: 0.12
  mottle: 0                   # natural skin (configs/synth/natural.yaml): pigment variation
  freckles_per_cm2: 0         #   freckles of 1-3 mm
  freckle_darkness: 0.3
  stubble_per_mm2: 0          #   beard stubble below the nose and along the jaw
  subsurface_mm: 0            #   subsurface-like softening of the painted detail (blur, mm)
  subsurface_mix: 0.5

calibration:
  frames: 50                  # ChArUco board poses in the calibration take (0 = no take)
  squares_x: 7
  squares_y: 5
  square_mm: 30
  marker_mm: 22
  dictionary: DICT_5X5_100

sync:
  flash: true                 # a bright frame at a known time; cameras start at offsets
  lead_in_frames: 8           # rest face before the performance starts
  flash_frame: 4              # global frame of the flash (> max_offset_frames, < lead_in_frames)
  max_offset_frames: 3        # each camera starts 0 .. max_offset_frames frames late
  flash_gain: 3.0             # exposure multiplier of the flash frame

video:
  codec: ffv1                 # ffv1 (lossless) | mjpg (lossy, FFmpeg's default quality) | h264 (libx264, rate factor 23)
  fps: 30
