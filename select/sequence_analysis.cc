#include "select/sequence_analysis.h"

#include <tbb/parallel_for.h>

#include <array>

#include "core/error.h"
#include "core/log.h"

namespace facecap {

const OptionTable<SequenceAnalysisOptions>& SequenceAnalysisOptions::Describe() {
  using O = SequenceAnalysisOptions;
  static const OptionTable<O> table =
      OptionTable<O>()
          .Nest("curvature", &O::curvature, CurvatureOptions::Describe())
          .Nest("hk", &O::hk, HkOptions::Describe())
          .Nest("segmentation", &O::segmentation, SegmentationOptions::Describe());
  return table;
}

void SequenceAnalysisOptions::Check() const {
  curvature.Check();
  hk.Check();
  segmentation.Check();
}

SequenceAnalysis AnalyzeSequence(const MeshSequence& sequence, const VertexAdjacency& adjacency,
                                 double mm_per_unit, const SequenceAnalysisOptions& options) {
  options.Check();
  if (sequence.num_frames() == 0) throw InvalidInput("the sequence has no frames");
  const int n = sequence.num_vertices();
  const Triangles triangles = MeshTriangles(sequence.topology());
  SequenceAnalysis a;
  a.num_frames = sequence.num_frames();
  const PositionsD frame0 = sequence.Frame(0).cast<double>();
  a.neighbourhoods = BuildCurvatureNeighbourhoods(sequence.topology(), adjacency, frame0,
                                                  mm_per_unit, options.curvature);
  a.vertex_areas = VertexAreas(triangles, frame0);
  const double min_area = options.segmentation.min_area_mm2 / (mm_per_unit * mm_per_unit);

  // Frames are independent: analyse them in parallel (each frame's curvature is parallel over
  // vertices too; TBB balances the nesting). Per frame, only classes and edge flags are kept.
  std::vector<std::vector<uint8_t>> classes(a.num_frames), edges(a.num_frames);
  a.frame_segments.assign(a.num_frames, 0);
  Progress progress("curvature and segments per frame", a.num_frames);
  tbb::parallel_for(0, a.num_frames, [&](int f) {
    const PositionsD positions = f == 0 ? frame0 : PositionsD(sequence.Frame(f).cast<double>());
    VertexCurvatures c =
        EstimateCurvature(triangles, a.neighbourhoods, positions, options.curvature);
    classes[f] = ClassifyHk(c, mm_per_unit, options.hk);
    const Eigen::VectorXd areas = f == 0 ? a.vertex_areas : VertexAreas(triangles, positions);
    Segmentation s = SegmentByLabels(adjacency, positions, classes[f], areas, min_area);
    a.frame_segments[f] = s.num_segments();
    edges[f] = std::move(s.is_edge);
    if (f == 0) a.frame0 = std::move(c);
    progress.Advance();
  });
  progress.Finish();
  a.frame0_class = classes[0];
  a.modal_class.resize(n);
  a.edge_frequency.resize(n);
  tbb::parallel_for(0, n, [&](int v) {
    std::array<int, kNumHkClasses + 1> votes{};
    int edge_count = 0;
    for (int f = 0; f < a.num_frames; ++f) {
      ++votes[classes[f][v]];
      edge_count += edges[f][v];
    }
    int best = a.frame0_class[v];  // ties keep the first frame's class
    for (int c = 1; c <= kNumHkClasses; ++c) {
      if (votes[c] > votes[best]) best = c;
    }
    a.modal_class[v] = static_cast<uint8_t>(best);
    a.edge_frequency[v] = static_cast<float>(edge_count) / a.num_frames;
  });
  a.base = SegmentByLabels(adjacency, frame0, a.modal_class, a.vertex_areas, min_area);
  return a;
}

}  // namespace facecap
