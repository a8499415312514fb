#include "select/selection_picture.h"

#include <algorithm>
#include <cmath>

#include "core/render.h"

namespace facecap {
namespace {

Rgb RoleColour(PointRole role) {
  switch (role) {
    case PointRole::kLandmark: return {220, 20, 20};
    case PointRole::kDeepest: return {20, 40, 200};
    case PointRole::kEdge: return {255, 150, 0};
    case PointRole::kFarthest: return {255, 255, 255};
    case PointRole::kSample: return {255, 255, 255};
    case PointRole::kGreedy: return {20, 170, 60};
  }
  return {255, 255, 255};
}

}  // namespace

std::vector<std::array<uint8_t, 3>> SegmentColours(const Segmentation& segments) {
  std::vector<std::array<uint8_t, 3>> colours(segments.segment_of.size());
  for (size_t v = 0; v < colours.size(); ++v) colours[v] = CategoricalColour(segments.segment_of[v]);
  return colours;
}

void WriteSelectionPicture(const std::string& path, const Mesh& mesh,
                           const Segmentation& segments, const Selection& selection,
                           const RangeOfMotionResult* range_of_motion) {
  std::vector<Rgb> colours = SegmentColours(segments);
  // Segment edges a little darker, range-of-motion paths dark.
  for (size_t v = 0; v < colours.size(); ++v) {
    double factor = segments.is_edge[v] ? 0.8 : 1.0;
    if (range_of_motion != nullptr && !range_of_motion->on_path.empty() &&
        range_of_motion->on_path[v]) {
      factor = 0.15;
    }
    for (auto& c : colours[v]) c = static_cast<uint8_t>(std::lround(c * factor));
  }
  RenderOptions options;
  options.width = 900;
  options.height = 1000;
  const PositionsD positions = MeshPositions(mesh);
  // Markers sized to the picture, not to the mesh.
  const double radius = selection.points.size() > 400 ? 2.5 : selection.points.size() > 100 ? 3.5 : 5.0;
  for (const auto& p : selection.points) {
    Marker m;
    m.position = positions.row(p.vertex).transpose();
    m.colour = RoleColour(p.role);
    m.radius_px = p.role == PointRole::kLandmark ? radius + 2.5 : radius;
    options.markers.push_back(m);
  }
  Image image = RenderMesh(mesh, colours, options);
  const std::string title = std::to_string(selection.points.size()) + " feature points, " +
                            std::to_string(segments.num_segments()) + " segments";
  DrawText(image, 12, 12, title, {0, 0, 0}, 2);
  int y = 40;
  for (const auto& [label, role] :
       {std::pair<const char*, PointRole>("landmark", PointRole::kLandmark),
        {"deepest", PointRole::kDeepest},
        {"edge", PointRole::kEdge},
        {"farthest / sampled", PointRole::kFarthest},
        {"rom-greedy round", PointRole::kGreedy}}) {
    FillDisc(image, 20, y + 6, 6, RoleColour(role));
    DrawText(image, 32, y, label, {0, 0, 0}, 2);
    y += 22;
  }
  WritePng(path, image);
}

}  // namespace facecap
