// Whittaker smoother with GCV and robust reweighting (see
// trajectory_smoothing.h). Garcia, "Robust smoothing of gridded data in one
// and higher dimensions with missing values", CSDA 2010, does the same with
// a DCT; here the banded system is factored directly, so missing samples
// need no iteration.
#include "exclone/solve/trajectory_smoothing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "exclone/core/errors.h"

namespace exclone::solve {

bool TrajectorySmoothingOptions::Check(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!std::isfinite(lambda)) return fail("lambda must be finite");
  if (!(min_lambda > 0) || !(max_lambda >= min_lambda) || !std::isfinite(max_lambda)) {
    return fail("need 0 < min_lambda <= max_lambda < inf");
  }
  if (robust_iterations < 0) return fail("robust_iterations must be >= 0");
  if (max_gap_fill < 0) return fail("max_gap_fill must be >= 0");
  if (!(robust_c > 0) || !std::isfinite(robust_c)) return fail("robust_c must be > 0");
  if (!(min_robust_cutoff >= 0) || !std::isfinite(min_robust_cutoff)) {
    return fail("min_robust_cutoff must be finite and >= 0");
  }
  return true;
}

namespace {

using Sparse = Eigen::SparseMatrix<double>;

// DᵀD for the second-difference operator D ((n−2)×n).
Sparse SecondDifferenceGram(int n) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i + 2 < n; ++i) {
    const int c[3] = {i, i + 1, i + 2};
    const double w[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) t.emplace_back(c[a], c[b], w[a] * w[b]);
    }
  }
  Sparse g(n, n);
  g.setFromTriplets(t.begin(), t.end());
  return g;
}

struct Fit {
  Eigen::MatrixXd z;
  double gcv = std::numeric_limits<double>::infinity();
};

// One penalised fit for weights w and λ. GCV = n ‖W^½(y − z)‖² / (n − tr H)²
// with tr H from the eigenvalues of DᵀD on n_valid equally spaced samples,
// (2 − 2cos(πk/n))², k = 0..n−1: exact for complete data up to the
// boundary rows, a close approximation with gaps.
Fit Solve(const Sparse& gram, const Eigen::VectorXd& w, const Eigen::MatrixXd& y,
          double lambda, Eigen::SimplicialLDLT<Sparse>* ldlt) {
  Sparse system = lambda * gram;
  for (int i = 0; i < system.rows(); ++i) system.coeffRef(i, i) += w[i];
  ldlt->factorize(system);
  Fit fit;
  if (ldlt->info() != Eigen::Success) return fit;
  fit.z = ldlt->solve(w.asDiagonal() * y);
  double rss = 0, n_eff = 0;
  for (int i = 0; i < y.rows(); ++i) {
    if (w[i] <= 0) continue;
    rss += w[i] * (y.row(i) - fit.z.row(i)).squaredNorm();
    n_eff += 1;
  }
  const int n = static_cast<int>(n_eff);
  double trace = 0;
  for (int k = 0; k < n; ++k) {
    const double mu = 2 - 2 * std::cos(M_PI * k / n);
    trace += 1 / (1 + lambda * mu * mu);
  }
  const double dof = std::max(n - trace, 1e-9);
  fit.gcv = n * rss / (dof * dof);
  return fit;
}

}  // namespace

SmoothedTrajectory SmoothTrajectory(const Eigen::MatrixXd& samples,
                                    const TrajectorySmoothingOptions& options) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("trajectory smoothing options: " + why);
  }
  SmoothedTrajectory out;
  out.values = samples;
  const int n = static_cast<int>(samples.rows());
  Eigen::VectorXd valid = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd y = Eigen::MatrixXd::Zero(n, samples.cols());
  for (int i = 0; i < n; ++i) {
    if (samples.row(i).allFinite()) {
      valid[i] = 1;
      y.row(i) = samples.row(i);
    }
  }
  if (options.lambda == 0 || valid.sum() < 5) return out;
  const Sparse gram = SecondDifferenceGram(n);
  Eigen::SimplicialLDLT<Sparse> ldlt;
  {
    Sparse pattern = gram;
    for (int i = 0; i < n; ++i) pattern.coeffRef(i, i) += 1;
    ldlt.analyzePattern(pattern);
  }
  Eigen::VectorXd w = valid;
  Fit best;
  for (int pass = 0; pass <= options.robust_iterations; ++pass) {
    best = Fit{};
    if (options.lambda > 0) {
      best = Solve(gram, w, y, options.lambda, &ldlt);
      out.lambda = options.lambda;
    } else {
      // Log grid, 4 per decade: GCV is flat enough near its minimum that a
      // finer search changes the fit by far less than the noise.
      const double lo = std::log10(options.min_lambda);
      const double hi = std::log10(options.max_lambda);
      const int steps = std::max(1, static_cast<int>(std::ceil(4 * (hi - lo))));
      for (int s = 0; s <= steps; ++s) {
        const double lambda = std::pow(10.0, lo + (hi - lo) * s / steps);
        Fit f = Solve(gram, w, y, lambda, &ldlt);
        if (f.gcv < best.gcv) {
          best = std::move(f);
          out.lambda = lambda;
        }
      }
    }
    if (!std::isfinite(best.gcv) || best.z.size() == 0) return out;
    if (pass == options.robust_iterations) break;
    // Robust scale of the residual norms. For 3-D Gaussian noise of σ
    // per axis the median norm is 1.54σ.
    std::vector<double> r;
    Eigen::VectorXd norms = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n; ++i) {
      if (valid[i] == 0) continue;
      norms[i] = (y.row(i) - best.z.row(i)).norm();
      r.push_back(norms[i]);
    }
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    const double sigma = r[r.size() / 2] / (samples.cols() == 3 ? 1.54 : 0.6745);
    const double c = std::max(options.robust_c * sigma, options.min_robust_cutoff);
    if (!(c > 0)) break;
    // Hard (trimmed) weights: a sample beyond the cutoff is a tracking error
    // and gets none, the others full weight; stop when nothing changes.
    int cut = 0;
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      if (valid[i] == 0) continue;
      const double wi = norms[i] < c ? 1.0 : 0.0;
      changed = changed || wi != w[i];
      w[i] = wi;
      cut += wi == 0;
    }
    out.num_downweighted = cut;
    if (!changed) break;
  }
  for (int i = 0; i < n; ++i) {
    if (valid[i] != 0 && best.z.row(i).allFinite()) out.values.row(i) = best.z.row(i);
  }
  // Gaps of at most max_gap_fill missing frames between valid samples are
  // filled from the fit (cubic-spline-like across the gap).
  if (options.max_gap_fill > 0) {
    int i = 0;
    while (i < n) {
      if (valid[i] != 0) { ++i; continue; }
      int j = i;
      while (j < n && valid[j] == 0) ++j;
      if (i > 0 && j < n && j - i <= options.max_gap_fill) {
        for (int k = i; k < j; ++k) out.values.row(k) = best.z.row(k);
        out.num_filled += j - i;
      }
      i = j;
    }
  }
  return out;
}

}  // namespace exclone::solve
