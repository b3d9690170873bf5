// Data term of the per-frame blendshape fit (blendshape_fit.h):
//
//   r_j(w) = √c_j · (B_j w − t_j)  ∈ R³ (mm)
//
// w: the K weights of the observed shapes (one parameter block); B_j (3×K,
// row-major) the shapes' displacements at marker site j in head-frame mm;
// t_j the marker's measured displacement this frame minus the contribution
// of the shapes held fixed (unobserved ones); c_j ≥ 0 the marker's weight.
// The robust loss ρ(‖r_j‖²) is attached to the residual block. The Jacobian
// is constant:
//
//   ∂r_j/∂w = √c_j · B_j.
//
// A marker missing in the frame drops out: `visible` is false, r = 0 and
// ∂r/∂w = 0, so the Problem built once per actor serves every frame. t_j and
// the flag are read through pointers the solver updates per frame.
#pragma once

#include <cmath>

#include <ceres/cost_function.h>

namespace exclone::solve {

class BlendshapeDataCost : public ceres::CostFunction {
 public:
  /// \param basis points at B_j (3×K row-major), owned by the caller.
  /// \param target points at t_j (3 doubles, mm), owned by the caller.
  /// \param visible points at the frame's visibility flag of marker j.
  BlendshapeDataCost(int num_shapes,
                     const double* basis,
                     const double* target,
                     const bool* visible,
                     double weight)
      : k_(num_shapes),
        basis_(basis),
        target_(target),
        visible_(visible),
        sqrt_weight_(std::sqrt(weight)) {
    set_num_residuals(3);
    mutable_parameter_block_sizes()->push_back(num_shapes);
  }

  static ceres::CostFunction* Create(int num_shapes,
                                     const double* basis,
                                     const double* target,
                                     const bool* visible,
                                     double weight) {
    return new BlendshapeDataCost(num_shapes, basis, target, visible, weight);
  }

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* w = parameters[0];
    const double s = *visible_ ? sqrt_weight_ : 0.0;
    for (int c = 0; c < 3; ++c) {
      double bw = 0;
      for (int k = 0; k < k_; ++k) bw += basis_[c * k_ + k] * w[k];
      residuals[c] = s * (bw - target_[c]);
    }
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (int i = 0; i < 3 * k_; ++i) jacobians[0][i] = s * basis_[i];
    }
    return true;
  }

 private:
  int k_;
  const double* basis_;
  const double* target_;
  const bool* visible_;
  double sqrt_weight_;
};

// Prior and temporal terms of the blendshape fit:
//
//   r(w) = [ √α · w ;  √μ · h · (w − w⁽ᶠ⁻¹⁾) ]   (K or 2K residuals, mm)
//
// h ∈ {0, 1}: whether a previous frame exists (read through a pointer).
// Jacobian: [√α I ; √μ h I].
class BlendshapePriorCost : public ceres::CostFunction {
 public:
  BlendshapePriorCost(int num_shapes,
                      double alpha,
                      double mu,
                      const double* previous,
                      const bool* has_previous)
      : k_(num_shapes),
        sqrt_alpha_(std::sqrt(alpha)),
        sqrt_mu_(std::sqrt(mu)),
        previous_(previous),
        has_previous_(has_previous) {
    set_num_residuals(mu > 0 ? 2 * num_shapes : num_shapes);
    mutable_parameter_block_sizes()->push_back(num_shapes);
  }

  static ceres::CostFunction* Create(int num_shapes,
                                     double alpha,
                                     double mu,
                                     const double* previous,
                                     const bool* has_previous) {
    return new BlendshapePriorCost(num_shapes, alpha, mu, previous,
                                   has_previous);
  }

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* w = parameters[0];
    const bool temporal = num_residuals() > k_;
    const double h = temporal && *has_previous_ ? sqrt_mu_ : 0.0;
    for (int k = 0; k < k_; ++k) {
      residuals[k] = sqrt_alpha_ * w[k];
      if (temporal) residuals[k_ + k] = h * (w[k] - previous_[k]);
    }
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      double* J = jacobians[0];  // num_residuals × K, row-major
      for (int i = 0; i < num_residuals() * k_; ++i) J[i] = 0.0;
      for (int k = 0; k < k_; ++k) {
        J[k * k_ + k] = sqrt_alpha_;
        if (temporal) J[(k_ + k) * k_ + k] = h;
      }
    }
    return true;
  }

 private:
  int k_;
  double sqrt_alpha_;
  double sqrt_mu_;
  const double* previous_;
  const bool* has_previous_;
};

}  // namespace exclone::solve
