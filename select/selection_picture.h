// selection.png: a shaded front view of the mesh with segments coloured, range-of-motion paths
// drawn dark and feature points marked by role.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "select/range_of_motion.h"
#include "select/segmentation.h"
#include "select/selection.h"

namespace facecap {

// One colour per vertex from its segment (a deterministic categorical palette).
std::vector<std::array<uint8_t, 3>> SegmentColours(const Segmentation& segments);

// Renders and writes the picture (atomically). `range_of_motion` may be null.
void WriteSelectionPicture(const std::string& path, const Mesh& mesh,
                           const Segmentation& segments, const Selection& selection,
                           const RangeOfMotionResult* range_of_motion);

}  // namespace facecap
