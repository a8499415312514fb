#include "select/motion.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace facecap {

std::vector<RigidTransform> AlignFramesToFirst(const MeshSequence& sequence,
                                               const Eigen::VectorXd& vertex_areas) {
  const PositionsD frame0 = sequence.Frame(0).cast<double>();
  std::vector<RigidTransform> transforms(sequence.num_frames());
  for (int f = 1; f < sequence.num_frames(); ++f) {
    const PositionsD frame = sequence.Frame(f).cast<double>();
    RigidTransform t = FitRigid(frame, frame0, vertex_areas);
    std::vector<double> residual(frame.rows());
    for (Eigen::Index v = 0; v < frame.rows(); ++v) {
      residual[v] = (t.Apply(frame.row(v).transpose()) - frame0.row(v).transpose()).norm();
    }
    std::vector<double> sorted = residual;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    if (median > 0) {
      Eigen::VectorXd weights(frame.rows());
      for (Eigen::Index v = 0; v < frame.rows(); ++v) {
        const double r = residual[v] / median;
        weights[v] = vertex_areas[v] / (1.0 + r * r);
      }
      t = FitRigid(frame, frame0, weights);
    }
    transforms[f] = t;
  }
  return transforms;
}

std::vector<double> VertexMotionRms(const MeshSequence& sequence,
                                    const Eigen::VectorXd& vertex_areas) {
  const int n = sequence.num_vertices();
  const std::vector<RigidTransform> transforms = AlignFramesToFirst(sequence, vertex_areas);
  const PositionsD frame0 = sequence.Frame(0).cast<double>();
  std::vector<double> sum(n, 0.0);
  for (int f = 1; f < sequence.num_frames(); ++f) {
    const auto frame = sequence.Frame(f);
    for (int v = 0; v < n; ++v) {
      const Eigen::Vector3d p = transforms[f].Apply(frame.row(v).transpose().cast<double>());
      sum[v] += (p - frame0.row(v).transpose()).squaredNorm();
    }
  }
  std::vector<double> rms(n, 0.0);
  for (int v = 0; v < n; ++v) rms[v] = std::sqrt(sum[v] / sequence.num_frames());
  return rms;
}

std::vector<double> SegmentMotionWeights(const Segmentation& segments,
                                         const Eigen::VectorXd& vertex_areas,
                                         const std::vector<double>& motion_rms) {
  if (motion_rms.size() != segments.segment_of.size()) {
    throw InvalidInput("motion weights: one RMS motion per vertex is needed");
  }
  std::vector<double> weights(segments.num_segments(), 0.0);
  for (size_t v = 0; v < motion_rms.size(); ++v) {
    weights[segments.segment_of[v]] += vertex_areas[v] * motion_rms[v];
  }
  return weights;
}

}  // namespace facecap
