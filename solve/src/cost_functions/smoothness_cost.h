// Smoothness (regulariser) term of the per-frame marker fit (marker_fit.h).
//
// The fitted field is d = A u with u the M site values; its smoothness
// energy per coordinate c is u_cᵀ S u_c with S symmetric positive
// semidefinite (S = K⁻¹ for an RBF, Aᵀ L M⁻¹ L A for the thin shell).
// With any factor S = Fᵀ F (F is M×M),
//
//   λ u_cᵀ S u_c = ‖√λ · F u_c‖²,
//
// and the residual vector (3M, ordered site-major, coordinate-minor) is
//
//   r[3i + c] = √λ Σ_j F_ij u_j[c].
//
// The parameters are the M site blocks u_j ∈ R³; the Jacobian block of u_j
// is the 3M×3 matrix with entries ∂r[3i + c]/∂u_j[c'] = √λ F_ij δ_cc'.
// √λ is read through a pointer so the solver can change λ without
// rebuilding the Problem.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>

namespace exclone::solve {

class SmoothnessCost : public ceres::CostFunction {
 public:
  /// \param factor F with S = FᵀF (M×M), copied.
  /// \param sqrt_lambda points at √λ, owned by the caller.
  SmoothnessCost(const Eigen::MatrixXd& factor,
                 const double* sqrt_lambda)
      : factor_(factor), sqrt_lambda_(sqrt_lambda) {
    const int m = static_cast<int>(factor_.rows());
    set_num_residuals(3 * m);
    for (int j = 0; j < m; ++j) mutable_parameter_block_sizes()->push_back(3);
  }

  static ceres::CostFunction* Create(const Eigen::MatrixXd& factor,
                                     const double* sqrt_lambda) {
    return new SmoothnessCost(factor, sqrt_lambda);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int m = static_cast<int>(factor_.rows());
    const double s = *sqrt_lambda_;
    for (int i = 0; i < 3 * m; ++i) residuals[i] = 0.0;
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) {
        const double a = s * factor_(i, j);
        for (int c = 0; c < 3; ++c) residuals[3 * i + c] += a * parameters[j][c];
      }
    }
    if (jacobians == nullptr) return true;
    for (int j = 0; j < m; ++j) {
      double* J = jacobians[j];  // 3M×3 row-major
      if (J == nullptr) continue;
      for (int k = 0; k < 9 * m; ++k) J[k] = 0.0;
      for (int i = 0; i < m; ++i) {
        const double a = s * factor_(i, j);
        for (int c = 0; c < 3; ++c) J[(3 * i + c) * 3 + c] = a;
      }
    }
    return true;
  }

 private:
  Eigen::MatrixXd factor_;
  const double* sqrt_lambda_;
};

}  // namespace exclone::solve
