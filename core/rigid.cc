#include "core/rigid.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.h"

namespace facecap {

RigidTransform RigidTransform::Inverse() const {
  RigidTransform inverse;
  inverse.rotation = rotation.transpose();
  inverse.translation = -(rotation.transpose() * translation);
  return inverse;
}

RigidTransform FitRigid(const PositionsD& from, const PositionsD& to,
                        const Eigen::VectorXd& weights) {
  if (from.rows() != to.rows() || from.rows() == 0 ||
      (weights.size() != 0 && weights.size() != from.rows())) {
    throw InvalidInput("rigid fit: point sets and weights must have the same, non-zero size");
  }
  const Eigen::VectorXd w =
      weights.size() == 0 ? Eigen::VectorXd::Ones(from.rows()) : weights;
  const double total = w.sum();
  if (!(total > 0)) throw InvalidInput("rigid fit: the weights sum to zero");
  const Eigen::RowVector3d from_mean = (w.transpose() * from) / total;
  const Eigen::RowVector3d to_mean = (w.transpose() * to) / total;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < from.rows(); ++i) {
    covariance += w[i] * (from.row(i) - from_mean).transpose() * (to.row(i) - to_mean);
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) correction(2, 2) = -1;
  RigidTransform t;
  t.rotation = svd.matrixV() * correction * svd.matrixU().transpose();
  t.translation = to_mean.transpose() - t.rotation * from_mean.transpose();
  return t;
}

RigidTransform FitRigidRobust(const PositionsD& from, const PositionsD& to, int passes) {
  RigidTransform pose = FitRigid(from, to);
  const Eigen::Index n = from.rows();
  for (int pass = 0; pass < passes; ++pass) {
    std::vector<double> r(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      r[i] = (pose.Apply(from.row(i).transpose()) - to.row(i).transpose()).norm();
    }
    std::vector<double> sorted = r;
    std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
    const double median = sorted[n / 2];
    if (!(median > 0)) break;
    Eigen::VectorXd w(n);
    for (Eigen::Index i = 0; i < n; ++i) w[i] = 1.0 / (1.0 + std::pow(r[i] / median, 2));
    pose = FitRigid(from, to, w);
  }
  return pose;
}

}  // namespace facecap
