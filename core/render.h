// A small CPU renderer for pictures people look at (selection.png, report figures): a shaded,
// orthographic view of a triangle mesh with per-vertex colours, and markers (feature points)
// drawn on top where the surface does not hide them. No GPU, no display.
//
// Frames: positions are in mesh units in the world frame. The camera frame has x to the image's
// right, y to the image's top and z along the view direction (into the picture). Image
// coordinates are pixels, x right, y down, the centre of pixel (i, j) at (i + 0.5, j + 0.5).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/image.h"
#include "core/mesh.h"

namespace facecap {

// A point drawn as a disc on top of the rendered surface.
struct Marker {
  // Position in the world frame, mesh units.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Rgb colour = {255, 0, 0};
  // Radius of the disc in output pixels.
  double radius_px = 5.0;
};

struct RenderOptions {
  // Size of the output image in pixels.
  int width = 1024;
  int height = 1024;
  // The camera looks along this direction (world frame); the default looks from +z towards the
  // origin, i.e. at a face that faces +z.
  Eigen::Vector3d view_direction = Eigen::Vector3d(0, 0, -1);
  // World direction that points to the top of the image (made orthogonal to view_direction).
  Eigen::Vector3d up = Eigen::Vector3d(0, 1, 0);
  // Empty border on each side, as a fraction of the image size; the mesh's extent seen by the
  // camera is fitted into the rest, keeping its aspect ratio.
  double margin = 0.05;
  // Direction the light travels, in the camera frame (x right, y up, z into the picture).
  // The default light comes from above-left of the viewer; (0, 0, 1) is a frontal light.
  Eigen::Vector3d light_direction = Eigen::Vector3d(0.35, -0.45, 1.0);
  // Fraction of the surface colour that an unlit surface keeps (0 = black where unlit).
  double ambient = 0.25;
  // Antialiasing: render at supersample x the size in each direction, then average each
  // supersample x supersample block (1 = none).
  int supersample = 2;
  Rgb background = {255, 255, 255};
  // Drawn on top where visible, nearer markers over farther ones.
  std::vector<Marker> markers;
  Rgb marker_outline = {0, 0, 0};
  double marker_outline_px = 1.5;
  // A marker is visible when its depth is at most the surface's depth at its pixel plus this
  // tolerance, as a fraction of the mesh's bounding-box diagonal (markers on the surface sit
  // at the surface's depth up to discretisation).
  double marker_depth_tolerance = 0.01;

  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
};

// The orthographic projection of a render: camera axes and the fit of the mesh into the image.
struct RenderView {
  int width = 0;
  int height = 0;
  // Camera axes as unit vectors in the world frame.
  Eigen::Vector3d right, up, forward;
  // Camera-plane coordinates (along right, up) that land on the centre of the image.
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double pixels_per_unit = 1.0;
  // Diagonal of the mesh's bounding box in the camera frame, mesh units.
  double diagonal = 0.0;

  // Distance of a world point along the view direction (larger = farther from the camera).
  double Depth(const Eigen::Vector3d& point_in_world) const { return forward.dot(point_in_world); }
};

// The view RenderMesh uses for these positions (#V by 3): fitted to the extent of all vertices as
// seen along options.view_direction. Throws InvalidInput for invalid options, no vertices or
// non-finite positions.
RenderView FitView(const PositionsD& positions, const RenderOptions& options);
// Image coordinates (pixels, x right, y down) of a world point, for annotating a render.
Eigen::Vector2d ProjectToImage(const RenderView& view, const Eigen::Vector3d& point_in_world);

// Renders triangles (#F by 3 vertex indices) over positions (#V by 3, world frame) with one colour
// per vertex (#V; empty = grey), Lambert shading with area-weighted vertex normals and two-sided
// lighting (a triangle seen from its back is lit as if its normal faced the camera), z-buffered
// and supersampled; then draws options.markers. `view`, when given, receives the projection.
// Throws InvalidInput for invalid options, a colour count other than 0 or #V, a triangle index
// outside the positions, no vertices or non-finite positions.
Image RenderMesh(const Triangles& triangles, const PositionsD& positions,
                 const std::vector<Rgb>& vertex_colours, const RenderOptions& options,
                 RenderView* view = nullptr);
Image RenderMesh(const Mesh& mesh, const std::vector<Rgb>& vertex_colours,
                 const RenderOptions& options, RenderView* view = nullptr);

// A deterministic palette for groups (segments, regions): golden-angle steps of hue with
// alternating saturation and value, so that consecutive indices are far apart. A negative index
// (no group) gives grey.
Rgb CategoricalColour(int index);
// Blue (value <= -limit) through white (0) to red (value >= limit), for signed quantities such as
// mean curvature (red = convex in facecap's sign convention). Values beyond +-limit saturate;
// NaN gives grey. Throws InvalidInput unless limit is positive and finite.
Rgb DivergingColour(double value, double limit);

}  // namespace facecap
