// Rigid alignment (weighted Kabsch): the rotation and translation that best map one point set
// onto another in the least-squares sense. Used to remove rigid head motion before measuring
// how a face deforms.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/mesh.h"

namespace facecap {

struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  RigidTransform Inverse() const;
};

// Minimises sum_i w_i |R from_i + t - to_i|^2 over rotations R (det +1) and translations t.
// `weights` may be empty (uniform). Throws InvalidInput on size mismatch or zero total weight.
RigidTransform FitRigid(const PositionsD& from, const PositionsD& to,
                        const Eigen::VectorXd& weights = Eigen::VectorXd());

// A rigid fit that down-weights what deforms: the uniform fit, then `passes` refits with
// w_i = 1 / (1 + (r_i / median r)^2), r_i the residuals of the previous fit (a median of 0 keeps
// the previous fit). Throws as FitRigid.
RigidTransform FitRigidRobust(const PositionsD& from, const PositionsD& to, int passes = 1);

}  // namespace facecap
