// How much each part of the face moves over a sequence, after removing rigid head motion: the
// weights of the motion quotas (beyond the paper, which sizes quotas by area alone).
#pragma once

#include <vector>

#include "core/rigid.h"
#include "core/sequence.h"
#include "select/segmentation.h"

namespace facecap {

// Each frame's rigid transform onto frame 0: weighted Kabsch, twice — first with the vertex
// areas, then with areas down-weighted where the first fit left large residuals
// (w = area / (1 + (r / median r)^2)), so that the deforming mouth and brows do not drag the
// head pose. Index f maps frame f onto frame 0.
std::vector<RigidTransform> AlignFramesToFirst(const MeshSequence& sequence,
                                               const Eigen::VectorXd& vertex_areas);

// Per-vertex RMS over frames of the distance from its frame-0 position after rigid alignment,
// mesh units (#V).
std::vector<double> VertexMotionRms(const MeshSequence& sequence,
                                    const Eigen::VectorXd& vertex_areas);

// Per segment: sum over its vertices of area x RMS motion (area times mean motion).
std::vector<double> SegmentMotionWeights(const Segmentation& segments,
                                         const Eigen::VectorXd& vertex_areas,
                                         const std::vector<double>& motion_rms);

}  // namespace facecap
