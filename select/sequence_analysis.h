// Curvature, HK classes and segments on every frame of a sequence (the paper's section
// "Significance of range of motion"): neighbourhoods from the first frame, reused on every frame;
// per vertex the class it has most often (a robust class over the range of motion) and the share
// of frames in which it lies on a segment edge.
#pragma once

#include <cstdint>
#include <vector>

#include "core/curvature.h"
#include "core/option_table.h"
#include "core/sequence.h"
#include "select/hk_classification.h"
#include "select/segmentation.h"

namespace facecap {

struct SequenceAnalysisOptions {
  CurvatureOptions curvature;
  HkOptions hk;
  SegmentationOptions segmentation;
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SequenceAnalysisOptions>& Describe();
};

struct SequenceAnalysis {
  VertexCurvatures frame0;               // curvature of the first frame
  std::vector<uint8_t> frame0_class;     // #V HkClass of the first frame
  std::vector<uint8_t> modal_class;      // #V most frequent HkClass over the frames
  std::vector<float> edge_frequency;     // #V share of frames with the vertex on a segment edge
  std::vector<int> frame_segments;       // segments found in each frame (after merging)
  Segmentation base;                     // segments of the modal classes (merged)
  CurvatureNeighbourhoods neighbourhoods;
  Eigen::VectorXd vertex_areas;          // frame 0, squared mesh units
  int num_frames = 0;
};

// Analyses every frame; mm_per_unit converts the mm options. Throws InvalidInput.
SequenceAnalysis AnalyzeSequence(const MeshSequence& sequence, const VertexAdjacency& adjacency,
                                 double mm_per_unit, const SequenceAnalysisOptions& options);

}  // namespace facecap
