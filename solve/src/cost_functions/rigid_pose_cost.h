// Head-pose term of the stabilisation (stabilisation.h): a rigid marker's
// position in the head frame p_h (its neutral position) mapped by the pose
// capture_from_head = (q, t) should land on its measured position p_c:
//
//   r(q, t) = R(q) p_h + t − p_c  ∈ R³ (mm),
//
// with q a unit quaternion in Eigen's storage order [x, y, z, w] (kept on
// the sphere by ceres::EigenQuaternionManifold) and t ∈ R³. The robust loss
// (Huber, scale in mm) is attached to the residual block. Automatic
// differentiation gives ∂r/∂q and ∂r/∂t = I₃.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>

namespace exclone::solve {

class RigidPoseCost {
 public:
  RigidPoseCost(const Eigen::Vector3d& in_head, const Eigen::Vector3d& in_capture)
      : in_head_(in_head), in_capture_(in_capture) {}

  static ceres::CostFunction* Create(const Eigen::Vector3d& in_head,
                                     const Eigen::Vector3d& in_capture) {
    return new ceres::AutoDiffCostFunction<RigidPoseCost, 3, 4, 3>(
        new RigidPoseCost(in_head, in_capture));
  }

  template <typename T>
  bool operator()(const T* q_xyzw, const T* t, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(q_xyzw);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(t);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residuals);
    r = q * in_head_.cast<T>() + translation - in_capture_.cast<T>();
    return true;
  }

 private:
  Eigen::Vector3d in_head_;
  Eigen::Vector3d in_capture_;
};

}  // namespace exclone::solve
