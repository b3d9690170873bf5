// RBF volume morph of the source face onto the target (Noh & Neumann 2001,
// §2.1.1, eqs 1–9): Hardy multiquadrics centred on the source landmarks,
// h_j(x) = sqrt(‖x − x_j‖² + s_j²), s_j = distance from x_j to the nearest
// other centre, trained once per output coordinate by ridge regression with
// λ re-estimated by generalised cross-validation (Orr 1996).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/types.h"

namespace exclone::clone {

struct RbfMorphOptions {
  /// Re-estimate λ per coordinate (see lambda_frame) by GCV (eq. 5) until
  /// GCV changes by less than gcv_tolerance (the paper: 1e-6). false: use
  /// `lambda` as given.
  bool estimate_lambda = true;
  /// Fixed λ (estimate_lambda = false) or the start of the GCV iteration.
  /// Units: those of HᵀH (source mesh units²). 0 with estimate_lambda =
  /// false is exact interpolation. CloneOperator::Build reads this and
  /// gcv_tolerance as given for faces in cm and rescales both by the units
  /// it detects (DetectFaceUnit).
  double lambda = 1e-2;
  /// Absolute, in the units of GCV (target mesh units²).
  double gcv_tolerance = 1e-6;
  int gcv_max_iterations = 500;
  /// Add an affine term a0 + A·x fitted by least squares alongside the
  /// multiquadrics (not in the paper; makes the morph reproduce any affine
  /// map of the landmarks exactly). The GCV then acts on the part of the
  /// targets orthogonal to the affine functions.
  bool affine = false;
  /// Hardy shape s_j: ≤ 0 → the distance to the nearest other centre (the
  /// paper's eq. 3); > 0 → this constant for every centre (mesh units).
  double shape = -1.0;
  /// The directions along which the three λ are estimated (the paper:
  /// the target frame's x, y, z, i.e. the identity): column c is the unit
  /// direction, in the target frame, of "coordinate" c; the targets'
  /// components along the columns are regressed with a λ each, and the
  /// morph is put back into the target frame. Orthonormal (checked). A
  /// frame that turns with the target (CloneOptions::
  /// lambda_along_source_axes) makes the morph the same whatever way the
  /// target is turned, which per-axis λ along fixed axes is not: a target
  /// turned by 30° about +Y got a clone 8 % of its largest motion off the
  /// turned clone. The summary's λ and GCV are per column of this frame.
  Mat3 lambda_frame = Mat3::Identity();

  bool Check(std::string* why = nullptr) const;
};

struct RbfMorphSummary {
  /// Final λ per x, y, z (per column of RbfMorphOptions::lambda_frame).
  Eigen::Vector3d lambda = Eigen::Vector3d::Zero();
  Eigen::Vector3d gcv = Eigen::Vector3d::Zero();  ///< final GCV, as lambda
  Eigen::Vector3i iterations = Eigen::Vector3i::Zero();
  /// max over landmarks of ‖f(x_i) − y_i‖ (mesh units): 0 for interpolation.
  double max_landmark_residual = 0;
};

/// GCV ridge regression of one target column (eqs 4–9). H is n×m, y n.
/// `projector` (n×k, orthonormal columns, may be empty) restricts the
/// regression to the subspace it spans (used for the affine term).
struct GcvRegression {
  double lambda = 0;
  double gcv = 0;
  int iterations = 0;
  Eigen::VectorXd weights;  ///< m
};
GcvRegression RidgeGcv(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                       const RbfMorphOptions& options);
/// The GCV value (eq. 4) of ridge regression of y on H at a given λ, by the
/// direct matrix formulas (no eigen-decomposition): for tests and checks.
double GcvDirect(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                 double lambda);

/// Checks that landmark points can train a morph: at least 4, finite, no two
/// closer than 1e-9 of their spread (with check_coincident), not all
/// (nearly) in one plane.
/// \param what "source" or "target", for the message.
/// \param check_coincident false for target points: only coincident source
///        centres make the system singular; two source points may map to
///        one target point (an open lip slit onto a closed mouth).
/// \throws InvalidInputError naming the offending landmarks.
void CheckLandmarkGeometry(const Vertices& points,
                           const std::vector<std::string>& names,
                           const std::string& what,
                           bool check_coincident = true);

/// The trained morph x ↦ f(x) (source frame → target frame).
class RbfMorph {
 public:
  /// Trains on landmark pairs (#n×3 each).
  /// \throws InvalidInputError for fewer than 4 pairs, non-finite values,
  ///         mismatched sizes, invalid options or duplicated centres
  ///         (s_j = 0); SolverError when the system is singular (e.g.
  ///         coplanar centres with the affine term).
  /// \param names optional landmark names for error messages (empty or n).
  static RbfMorph Fit(const Vertices& source_points,
                      const Vertices& target_points,
                      const RbfMorphOptions& options = {},
                      RbfMorphSummary* summary = nullptr,
                      const std::vector<std::string>& names = {});

  /// Morphed positions (#p×3) of source-frame points (#p×3).
  Vertices Apply(const Vertices& points) const;
  Vec3 Apply(const Vec3& p) const;
  /// The Jacobian ∂f/∂x at p (3×3; row = output coordinate).
  Mat3 Jacobian(const Vec3& p) const;

  const Vertices& centres() const { return centres_; }
  const Eigen::VectorXd& shapes() const { return shapes_; }

 private:
  friend class RbfMorphSystem;
  Vertices centres_;
  Eigen::VectorXd shapes_;
  Eigen::MatrixXd weights_;  ///< n×3
  Eigen::Matrix<double, 4, 3> affine_ = Eigen::Matrix<double, 4, 3>::Zero();
};

/// The centre-only part of a morph fit: the design matrix H of the source
/// points, the affine projector and the decomposition of the regression
/// system (with λ > 0: a bidiagonalisation H = U B Vᵀ and the singular
/// values of B; λ = 0: the SVD). Built once, it fits any targets at the same
/// centres in O(n²) each: the non-rigid ICP refits its samples' targets
/// several times at fixed centres. RbfMorph::Fit(S, D) equals
/// RbfMorphSystem(S).Fit(D).
class RbfMorphSystem {
 public:
  /// \throws InvalidInputError for invalid options or bad source points
  ///         (CheckLandmarkGeometry; the affine term needs ≥ 5); SolverError
  ///         for coplanar centres with the affine term or a failed
  ///         decomposition.
  /// \param names optional landmark names for error messages (empty or n).
  explicit RbfMorphSystem(const Vertices& source_points,
                          const RbfMorphOptions& options = {},
                          const std::vector<std::string>& names = {});
  ~RbfMorphSystem();
  RbfMorphSystem(RbfMorphSystem&&) noexcept;
  RbfMorphSystem& operator=(RbfMorphSystem&&) noexcept;

  /// Trains the morph onto target points (#n×3, one per centre, same order).
  /// \throws InvalidInputError for a size mismatch or bad target points;
  ///         SolverError when a regression is singular.
  /// \param lambda_scale multiplies the λ used for the weights (the GCV
  ///        estimate, or the fixed λ): > 1 a stiffer, smoother morph (the
  ///        ICP's early iterations), 1 the options' λ. Must be > 0.
  /// \param fitted_centres if not null: the morph at the centres (#n×3,
  ///        = Apply(centres()) up to rounding), from H·W.
  /// \param fixed_lambda > 0: every coordinate's λ (before lambda_scale),
  ///        instead of the options' rule (GCV or options.lambda); as it is
  ///        the same for all three, the fit does not depend on
  ///        options.lambda_frame. Needs a system built for a ridge
  ///        (estimate_lambda or lambda > 0), else InvalidInputError.
  ///        ≤ 0: the options' rule.
  RbfMorph Fit(const Vertices& target_points,
               RbfMorphSummary* summary = nullptr,
               double lambda_scale = 1.0,
               Vertices* fitted_centres = nullptr,
               double fixed_lambda = 0.0) const;

  const Vertices& centres() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace exclone::clone
