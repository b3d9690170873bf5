// Data term of the per-frame marker fit (marker_fit.h):
//
//   r_j(u_j) = √w_j · (u_j − δ_j)  ∈ R³ (mm)
//
// u_j: fitted displacement of marker site j (mm, head frame), the parameter
// block; δ_j: the measured displacement this frame; w_j ≥ 0 the marker's
// weight. The robust loss ρ(‖r_j‖²) (Huber/Cauchy, scale in mm) is attached
// to the residual block, not applied here. The Jacobian is constant:
//
//   ∂r_j/∂u_j = √w_j · I₃.
//
// A marker missing in the frame drops out: `visible` is false, r = 0 and
// ∂r/∂u = 0, so the block is inert and the Problem built once per actor can
// be reused for every frame. δ_j and the flag are read through pointers the
// solver updates per frame.
#pragma once

#include <cmath>

#include <ceres/sized_cost_function.h>

namespace exclone::solve {

class MarkerDataCost : public ceres::SizedCostFunction<3, 3> {
 public:
  /// \param target points at δ_j (3 doubles, mm), owned by the caller.
  /// \param visible points at the frame's visibility flag of marker j.
  MarkerDataCost(const double* target, const bool* visible, double weight)
      : target_(target), visible_(visible), sqrt_weight_(std::sqrt(weight)) {}

  static ceres::CostFunction* Create(const double* target, const bool* visible,
                                     double weight) {
    return new MarkerDataCost(target, visible, weight);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* u = parameters[0];
    const double k = *visible_ ? sqrt_weight_ : 0.0;
    for (int c = 0; c < 3; ++c) {
      residuals[c] = *visible_ ? k * (u[c] - target_[c]) : 0.0;
    }
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      double* J = jacobians[0];  // 3×3 row-major
      for (int i = 0; i < 9; ++i) J[i] = 0.0;
      J[0] = J[4] = J[8] = k;
    }
    return true;
  }

 private:
  const double* target_;
  const bool* visible_;
  double sqrt_weight_;
};

}  // namespace exclone::solve
