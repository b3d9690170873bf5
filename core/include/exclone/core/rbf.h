// Radial basis function interpolation in pure Eigen, shared by solve/ and
// clone/. f(x) = Σ_j w_j φ(‖x − c_j‖, s_j) [+ a0 + A·x], one column of
// weights per output dimension.
//
// Two fitting modes:
//  - kInterpolate: solve (Φ + λI) w + P a = y, Pᵀw = 0 (classic RBF
//    interpolation with optional affine term and ridge λ ≥ 0);
//  - kRidgeRegression: Orr's ridge regression w = (ΦᵀΦ + λI)⁻¹Φᵀy, with λ
//    either given or re-estimated by generalised cross-validation per output
//    column, the paper's eqs 4–9 (Noh & Neumann 2001, §2.1.1). With an
//    affine term the polynomial part is projected out first (P's orthogonal
//    complement), so GCV acts on the non-affine residual.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/types.h"

namespace exclone {

enum class RbfKernel {
  kMultiquadric,         ///< sqrt(r² + s²)  (Hardy; the paper's choice)
  kInverseMultiquadric,  ///< 1 / sqrt(r² + s²)
  kGaussian,             ///< exp(−r² / (2 s²))
  kThinPlate,            ///< r² log r
  kLinear,               ///< r (polyharmonic, needs the affine term)
  kCubic,                ///< r³ (polyharmonic, needs the affine term)
};

enum class RbfFit { kInterpolate, kRidgeRegression };

struct RbfOptions {
  RbfKernel kernel = RbfKernel::kMultiquadric;
  RbfFit fit = RbfFit::kInterpolate;
  /// Shape parameter s (input units). ≤ 0: per-centre s_j = distance from
  /// c_j to the nearest other centre (the paper's eq. 3).
  double shape = -1.0;
  /// Add the affine term a0 + A·x (reproduces any affine map exactly).
  bool affine = true;
  /// Ridge parameter λ ≥ 0 (input units of Φ). With kRidgeRegression and
  /// gcv = true it is the starting value of the GCV iteration.
  double lambda = 0.0;
  /// kRidgeRegression only: re-estimate λ by GCV (eq. 5) until GCV changes
  /// by less than gcv_tolerance (the paper: 1e-6).
  bool gcv = false;
  double gcv_tolerance = 1e-6;
  int gcv_max_iterations = 200;

  bool Check(std::string* why = nullptr) const;
};

/// What a fit did (per output column for GCV).
struct RbfFitSummary {
  std::vector<double> lambda;  ///< final λ per output column
  std::vector<double> gcv;     ///< final GCV value per column (ridge mode)
  std::vector<int> iterations;  ///< GCV iterations per column
  double max_training_residual = 0;  ///< max ‖f(c_i) − y_i‖∞
};

/// The kernel value φ(r, s).
double RbfKernelValue(RbfKernel kernel, double r, double s);

/// The paper's GCV ridge regression for one design matrix H (n×m) and target
/// vector y (n): re-estimates λ with eq. 5 from the eigen-decomposition of
/// HHᵀ (eqs 6–9) until GCV (eq. 4) changes by less than tolerance.
struct GcvResult {
  double lambda = 0;
  double gcv = 0;
  int iterations = 0;
  Eigen::VectorXd weights;  ///< m, (HᵀH + λI)⁻¹Hᵀy
};
GcvResult RidgeRegressionGcv(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                             double initial_lambda = 1e-2,
                             double tolerance = 1e-6, int max_iterations = 200,
                             bool estimate_lambda = true);

class RbfInterpolant {
 public:
  RbfInterpolant() = default;

  /// Fits centres (#n×3, input units) to values (#n×d).
  /// \throws InvalidInputError if sizes differ, values are non-finite, there
  ///         are fewer centres than the affine term needs (4), or options are
  ///         invalid; SolverError if the system is singular (duplicate or
  ///         coplanar centres with the affine term).
  static RbfInterpolant Fit(const Vertices& centres, const Eigen::MatrixXd& values,
                            const RbfOptions& options = {},
                            RbfFitSummary* summary = nullptr);

  /// Values at the points (#p×3 → #p×d).
  Eigen::MatrixXd Evaluate(const Vertices& points) const;

  /// The linear map from the training values to the values at `points`:
  /// Evaluate(points) == OperatorAt(points) · values, #p×n. Lets solve/
  /// precompute a per-frame product (kInterpolate with fixed λ only).
  Eigen::MatrixXd OperatorAt(const Vertices& points) const;

  /// Basis row at x: [φ_1(x) ... φ_n(x) (1 x y z)], length n (+4).
  Eigen::RowVectorXd Basis(const Vec3& x) const;

  int num_centres() const { return static_cast<int>(centres_.rows()); }
  int num_outputs() const { return static_cast<int>(weights_.cols()); }
  const Vertices& centres() const { return centres_; }
  const Eigen::VectorXd& shapes() const { return shapes_; }
  /// (n [+4])×d: RBF weights, then the affine coefficients (1, x, y, z).
  const Eigen::MatrixXd& weights() const { return weights_; }
  const RbfOptions& options() const { return options_; }

 private:
  RbfOptions options_;
  Vertices centres_;
  Eigen::VectorXd shapes_;
  Eigen::MatrixXd weights_;
  /// kInterpolate: (n+k)×n map from values to weights (for OperatorAt).
  Eigen::MatrixXd values_to_weights_;
};

/// Per-centre Hardy shape parameters: s_j = min_{i≠j} ‖c_i − c_j‖.
Eigen::VectorXd NearestNeighbourDistances(const Vertices& centres);

}  // namespace exclone
