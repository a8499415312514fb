// The synthetic capture rig's renderer: a deterministic perspective CPU rasteriser that renders a
// textured triangle mesh (the posed face, a calibration board) as a Camera of capture/camera_rig.h
// records it: z-buffered, perspective-correct UVs with trilinear (mipmapped) texture sampling,
// Lambert shading with interpolated vertex normals under fixed lights (optionally a specular
// lobe and cast shadows), supersampled antialiasing, lens distortion, exposure, white balance and
// sensor noise, and a dark, faintly textured backdrop.
//
// How: each frame is rasterised at `supersample` x the resolution with the pinhole K (no
// distortion) onto a canvas large enough to hold every output pixel's undistorted position; each
// output pixel then takes `supersample`^2 samples at its subpixel positions, each mapped through
// the inverse lens distortion (Camera::PixelToNormalized, tabulated per camera once) and read
// bilinearly from the canvas. Pixel coordinates are OpenCV's (centre of pixel (i, j) at (i, j)),
// as in capture/camera_rig.h, so Camera::Project of a point lands where the renderer draws it.
//
// The result depends only on the inputs: the same mesh, texture, camera and options give the
// identical image on any number of threads (TBB parallelises over rows).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/shading.h"
#include "core/image.h"
#include "core/mesh.h"

namespace facecap {

// #V by 2 texture coordinates in [0, 1]: u to the texture's right, v down (image convention).
using TextureCoordinates = Eigen::Matrix<float, Eigen::Dynamic, 2>;

// An 8-bit sRGB texture with its mipmap pyramid (box-filtered in linear light), sampled
// trilinearly in linear light with clamp-to-edge addressing.
class Texture {
 public:
  Texture() = default;
  // Throws InvalidInput for an empty image or one whose pixel buffer does not match its size.
  explicit Texture(const Image& srgb);

  int width() const { return levels_.empty() ? 0 : levels_[0].width; }
  int height() const { return levels_.empty() ? 0 : levels_[0].height; }
  int level_count() const { return static_cast<int>(levels_.size()); }
  const Image& level(int i) const { return levels_[i]; }

  // Linear RGB at (u, v) (texel (i, j) covers [i, i + 1] / width x [j, j + 1] / height) at mip
  // level `lod` (0 = full resolution; fractional levels blend the two nearest, clamped to the
  // pyramid).
  Eigen::Vector3f Sample(float u, float v, float lod) const;

 private:
  void SampleLevel(int level, float u, float v, float* rgb) const;
  std::vector<Image> levels_;
};

// A textured triangle mesh in the world frame.
struct TexturedMesh {
  // #V by 3 vertex positions, world frame, millimetres.
  PositionsD positions_mm;
  // #F by 3 vertex indices.
  Triangles triangles;
  // #V by 2 texture coordinates.
  TextureCoordinates uv;
  // #V by 3 unit vertex normals in the world frame, pointing to the side the texture is meant
  // to be seen from; empty = area-weighted normals of the triangles (core/geometry.h), computed
  // on every render (set them once per frame when several cameras render the same pose).
  PositionsD normals;
  // With RigRenderOptions::shadows: per light of the renderer's lighting, #V visibilities in
  // [0, 1] (RigRenderer::LightVisibility); empty = computed on every render (set them once per
  // frame when several cameras render the same pose).
  std::vector<std::vector<float>> light_visibility;

  // Throws InvalidInput for mismatched sizes, an index out of range, non-finite positions or UVs.
  void Check() const;
};

struct RigRenderOptions {
  // Antialiasing: supersample x supersample samples per output pixel (1 to 4).
  int supersample = 2;
  // The studio lights (world frame).
  Lighting lighting;
  // Specular reflection (0 = off: Lambert only): per light a normalised Blinn-Phong lobe,
  // specular * (m + 8) / (8 pi) * (n . h)^m * (n . l) * irradiance with m = specular_exponent,
  // added to the diffuse light and not tinted by the albedo (skin reflects about 3-6 % at its
  // surface, as a sheen). It depends on the viewpoint: each camera sees the highlights elsewhere.
  // Evaluated per vertex (Gouraud), on front faces only.
  double specular = 0.0;
  double specular_exponent = 30.0;
  // Cast shadows: each light's visibility per vertex from a shadow map of the mesh along the
  // light (orthographic, square cells of shadow_cell_mm, a vertex lit where its depth is within
  // shadow_bias_mm of the nearest surface, the fraction of its 3 x 3 cells that are lit, so
  // shadow edges are about a cell soft). The ambient light is not shadowed.
  bool shadows = false;
  double shadow_cell_mm = 0.5;
  double shadow_bias_mm = 1.0;
  // Triangles seen from behind are lit as if their normal faced the camera (open meshes show
  // their inside at grazing views); false = they are not drawn (back-face culling).
  bool two_sided = true;
  // Triangles with a vertex nearer than this to the camera's centre plane (z in the camera frame,
  // mm) are not drawn (no near-plane clipping).
  double near_mm = 20.0;
  // The backdrop: an infinitely distant, dark grey surround with a faint smooth texture (a
  // function of the viewing direction only, so that every camera sees the same backdrop), sRGB,
  // with variation of +-backdrop_variation grey levels over about 1 to 6 degrees.
  Rgb backdrop = {30, 32, 36};
  double backdrop_variation = 5.0;
  uint32_t backdrop_seed = 1;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// One rendered image with its depth.
struct RenderedFrame {
  // width x height, 8-bit sRGB.
  Image image;
  // width * height row-major: the camera-frame z (mm) of the surface seen at the centre of each
  // output pixel (through the lens distortion), NaN where the backdrop is seen. Interpolated
  // bilinearly from the supersampled depth where the four nearest samples lie on one surface
  // (within 5 mm of each other), else the nearest sample.
  std::vector<float> depth_mm;

  float Depth(int x, int y) const { return depth_mm[static_cast<size_t>(y) * image.width + x]; }
};

// Renders textured meshes as the cameras of a rig see them. Construction tabulates, per camera,
// the inverse lens distortion and the backdrop (about 40 ms per camera at 640x480, 0.2 s at
// 1280x1024); Render is const and thread-safe (renders of several cameras may run concurrently).
class RigRenderer {
 public:
  // Throws InvalidInput for an invalid rig or options, or a camera whose lens distortion cannot
  // be inverted over its image (the distortion polynomial folds inside the image).
  explicit RigRenderer(CameraRig rig, const RigRenderOptions& options = {});
  ~RigRenderer();
  RigRenderer(RigRenderer&&) noexcept;
  RigRenderer& operator=(RigRenderer&&) noexcept;

  const CameraRig& rig() const { return rig_; }
  const RigRenderOptions& options() const { return options_; }

  // Renders `mesh` textured with `texture` as camera `camera` (an index into the rig) records it,
  // with the sensor's exposure and noise. Throws InvalidInput for a camera index out of range, an
  // invalid mesh (TexturedMesh::Check), an empty texture or invalid sensor options.
  // Measured on the 2-core machine, the 48 601-vertex face at 640x480: 0.08 CPU-seconds per image
  // (0.04 s wall on 2 threads); at 1280x1024 0.3 CPU-seconds.
  // Per light of the options' lighting, the visibility of each vertex of `mesh` (the shadow
  // map of RigRenderOptions::shadows); empty when shadows are off. Depends on the mesh only, not
  // the camera: compute it once per pose into TexturedMesh::light_visibility.
  std::vector<std::vector<float>> LightVisibility(const TexturedMesh& mesh) const;

  RenderedFrame Render(int camera, const TexturedMesh& mesh, const Texture& texture,
                       const SensorOptions& sensor = {}) const;

 private:
  struct CameraTables;
  struct CanvasPool;  // canvases reused between renders (one per concurrent render)
  CameraRig rig_;
  RigRenderOptions options_;
  std::vector<CameraTables> tables_;
  std::unique_ptr<CanvasPool> pool_;
};

}  // namespace facecap
