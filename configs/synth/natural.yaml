# facecap synth: natural skin, the condition most footage is filmed in: no make-up
# speckle; pores at their real scale, mottled pigment, light stubble, a subsurface-like softening;
# one key light with cast shadows and a specular sheen; cameras whose exposure and white balance
# differ, lossy (MJPEG) video, motion blur of half a frame. Everything else as default.yaml.
#   facecap synth --out SESSION --config configs/synth/natural.yaml
# Keys as in configs/synth/default.yaml; omitted keys keep their defaults.

seed: 1

appearance:
  texture_size: 4096          # ~19 texels per mm: pores of 0.05-0.2 mm need the resolution
  noise_sigma: 2.0            # grey levels
  exposure_stops: 0.35
  white_balance_stops: 0.15   # red and blue gains differ by up to 0.15 stops between cameras
  speckle_coverage: 0         # no make-up
  pore_diameter_mm: 0.12      # 0.07-0.17 mm
  pores_per_mm2: 0.8
  pore_darkness: 0.25
  mottle: 0.06                # +-6 % pigment variation at 0.7-5 mm
  freckles_per_cm2: 0         # none; a few per cm^2 for a freckled face
  stubble_per_mm2: 0.3        # a day's beard below the nose and along the jaw (0 = shaven)
  subsurface_mm: 0.25         # light leaves the skin ~0.25 mm from where it entered
  subsurface_mix: 0.5

render:
  lighting: key               # studio (three soft lights) | key (one key light, weak fill)
  shadows: true               # the nose's and the brows' shadows
  specular: 0.05              # sheen: a normalised Blinn-Phong lobe, 5 % of the key light
  specular_exponent: 30
  shutter: 0.5                # motion blur: the shutter open half a frame interval
  shutter_samples: 4

video:
  codec: mjpg                 # lossy, FFmpeg's default quality
