// Temporal term of the per-frame marker fit (marker_fit.h): pulls each site
// value towards its value in the previous frame,
//
//   r_j(u_j) = √μ · (u_j − u_j^(f−1))  ∈ R³ (mm),   ∂r_j/∂u_j = √μ · I₃.
//
// u^(f−1) and the "have a previous frame" flag are read through pointers
// (updated by the solver after each frame); without a previous frame the
// residual and Jacobian are zero.
#pragma once

#include <cmath>

#include <ceres/sized_cost_function.h>

namespace exclone::solve {

class TemporalCost : public ceres::SizedCostFunction<3, 3> {
 public:
  TemporalCost(const double* previous, const bool* has_previous, double weight)
      : previous_(previous),
        has_previous_(has_previous),
        sqrt_weight_(std::sqrt(weight)) {}

  static ceres::CostFunction* Create(const double* previous,
                                     const bool* has_previous, double weight) {
    return new TemporalCost(previous, has_previous, weight);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double k = *has_previous_ ? sqrt_weight_ : 0.0;
    for (int c = 0; c < 3; ++c) {
      residuals[c] = *has_previous_ ? k * (parameters[0][c] - previous_[c]) : 0.0;
    }
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (int i = 0; i < 9; ++i) jacobians[0][i] = 0.0;
      jacobians[0][0] = jacobians[0][4] = jacobians[0][8] = k;
    }
    return true;
  }

 private:
  const double* previous_;
  const bool* has_previous_;
  double sqrt_weight_;
};

}  // namespace exclone::solve
