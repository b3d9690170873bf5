// Temporal smoothing of marker trajectories (head frame) before the
// per-frame fit: a Whittaker smoother (penalised least squares on second
// differences, the discrete smoothing spline) whose λ is chosen per
// trajectory by generalised cross-validation, made robust to tracking
// errors (swaps, ghosts) by trimming samples far from the fit.
//
// Why: the per-frame fit cannot tell measurement noise from motion (its
// GCV picks λ ≈ 0 on a single frame), while in time the noise is white and
// the face's motion is smooth. Head-pose noise (rotation error of a few
// close rigid markers) moves every head-frame trajectory of a frame
// coherently; it is white in time too, so the same smoothing removes it.
#pragma once

#include <string>

#include <Eigen/Core>

namespace exclone::solve {

struct TrajectorySmoothingOptions {
  /// λ of Σ‖z_t − y_t‖² + λ Σ‖z_{t+1} − 2z_t + z_{t−1}‖² (frames⁻⁴ units,
  /// dimensionless for unit frame spacing). < 0: by GCV per trajectory over
  /// [min_lambda, max_lambda]; 0: no smoothing.
  double lambda = -1.0;
  double min_lambda = 1e-3;
  double max_lambda = 1e6;
  /// Robust passes (0: plain least squares): samples farther than
  /// max(robust_c × the residuals' robust σ, min_robust_cutoff) from the
  /// fit get no weight in the next pass (tracking errors).
  int robust_iterations = 2;
  double robust_c = 4.685;
  /// The cutoff is at least this (samples' units; the take uses
  /// mm): on clean data σ ≈ 0 and every fast sample would be cut.
  double min_robust_cutoff = 10.0;
  /// Gaps of at most this many missing frames between valid samples are
  /// filled from the smooth fit (0: missing rows stay missing).
  int max_gap_fill = 0;
  bool Check(std::string* why = nullptr) const;
};

struct SmoothedTrajectory {
  /// n×3 smoothed positions; rows missing in the input stay NaN unless
  /// filled (max_gap_fill).
  Eigen::MatrixXd values;
  double lambda = 0;  ///< the λ used (last pass)
  int num_downweighted = 0;  ///< samples given zero robust weight
  int num_filled = 0;        ///< missing rows filled in (max_gap_fill)
};

/// Smooths one trajectory.
/// \param samples n×3, one row per frame (any unit); a row with a
///        non-finite entry is missing (no data term; not filled in).
/// \throws InvalidInputError on bad options.
/// Fewer than 5 valid samples: returned unchanged.
SmoothedTrajectory SmoothTrajectory(const Eigen::MatrixXd& samples,
                                    const TrajectorySmoothingOptions& options = {});

}  // namespace exclone::solve
