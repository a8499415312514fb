// Appearance of the synthetic capture rig's face: an albedo texture in the face's UV space (skin
// tone, brows, lips, eyes painted on the closed-lid surfaces, and a make-up speckle that stereo
// can match), and the per-camera differences of a real rig (exposure and white-balance gains,
// noise seeds). The lights and the sensor model the renderer applies are capture/shading.h.
//
// Colours: textures are 8-bit sRGB.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/image.h"
#include "synth/canonical_face.h"

namespace facecap {

struct FaceTextureOptions {
  // The texture is size x size texels over UV [0, 1]^2 (about 9 texels per mm on the canonical
  // face at 2048).
  int size = 2048;
  // Base skin tone (sRGB) and the relative amplitude of its smooth variation over the face
  // (blotches, redder cheeks and nose), wavelengths 15 to 60 mm.
  Rgb skin = {222, 170, 138};
  double tone_variation = 0.08;
  // Make-up speckle (Section "Appearance" of issue 4: stereo needs texture to match): random
  // round dots on the skin, diameters uniform in [min, max] mm measured on the surface, each
  // darkening the skin by a factor uniform in [darkness_min, darkness_max], placed with a density
  // such that their areas add up to `speckle_coverage` of the skin (overlaps make the covered
  // fraction somewhat smaller). None on the eyes, half strength on the lips.
  double speckle_diameter_min_mm = 0.5;
  double speckle_diameter_max_mm = 1.5;
  double speckle_coverage = 0.35;
  double speckle_darkness_min = 0.35;
  double speckle_darkness_max = 0.8;
  // Pores: much smaller, fainter dots (seen only by high-resolution cameras), diameters uniform
  // in [0.6, 1.4] x pore_diameter_mm, darkness uniform in [0.5, 1] x pore_darkness.
  double pore_diameter_mm = 0.25;
  double pores_per_mm2 = 1.5;
  double pore_darkness = 0.12;
  // Natural skin (issue 17; all off by default): what a face without make-up shows.
  // Mottling: a multiplicative variation of the albedo at wavelengths of about 0.7 to 5 mm (the
  // uneven pigmentation and small vessels a close-up shows), relative amplitude (0.05 = +-5 %).
  double mottle = 0.0;
  // Freckles: brown dots of 1 to 3 mm (darker in blue than in red), per cm^2 of skin, each
  // darkening the skin by up to freckle_darkness; none on the lips.
  double freckles_per_cm2 = 0.0;
  double freckle_darkness = 0.3;
  // Stubble: the cut ends of beard hairs, dark dots of 0.08 to 0.16 mm, per mm^2 of the beard
  // area (below the nose and along the jaw; none on the lips).
  double stubble_per_mm2 = 0.0;
  // A subsurface-like softening of the painted detail: light entering skin leaves it a fraction
  // of a millimetre away, which blurs pores and pigment. The albedo is mixed with its Gaussian
  // blur of standard deviation subsurface_mm by subsurface_mix (0 = off). Applied to the skin,
  // not to the eyes.
  double subsurface_mm = 0.0;
  double subsurface_mix = 0.5;
  // Seed of every random choice: the same options give the identical texture.
  uint32_t seed = 1;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// Paints the albedo texture of the canonical face in its UV space (MediaPipe's texture layout:
// u grows towards the face's left, v downwards; a frontal photograph of the face, as the viewer
// sees it). Regions come from canonical landmark contours (brows, lip contours, eye lid
// contours), sizes in millimetres from the canonical mesh (the local map from the surface to
// UV): the irises are 11.6 mm across, the pupils 4 mm. Texels outside the face are skin.
// Deterministic. Takes about 0.8 s at 2048 (2 cores). Throws InvalidInput for invalid options or a
// mesh that is not the canonical face (468 vertices with UVs).
Image MakeFaceTexture(const CanonicalFace& face, const FaceTextureOptions& options = {});

// A noise seed for one camera and frame of a session seed, so that frames differ.
uint64_t NoiseSeed(uint32_t session_seed, int camera, int frame);

// Per-camera white-balance gains: each camera's red and blue gains relative to green are 2^e
// with e uniform in [-max_stops, max_stops] (green 1), deterministic in the seed. Throws
// InvalidInput for a negative count or max_stops outside [0, 1].
std::vector<Eigen::Vector3d> MakeWhiteBalanceGains(int camera_count, double max_stops,
                                                   uint32_t seed = 1);

// Per-camera exposure gains, as unequal cameras in a real rig have: 2^e with e uniform in
// [-max_stops, max_stops], deterministic in the seed. Throws InvalidInput for a negative count or
// max_stops outside [0, 3].
std::vector<double> MakeExposureGains(int camera_count, double max_stops = 0.25, uint32_t seed = 1);

}  // namespace facecap
