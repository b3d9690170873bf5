// §2.1.1 RBF volume morph, eqs 1–9 (Noh & Neumann 2001; Orr 1996 for the
// ridge regression and its GCV re-estimation). See
// ../shared/paper/EQUATIONS.md for the equations written out.
//
// f(x) = Σ_j w_j h_j(x) (1) with Hardy multiquadrics h_j(x) =
// sqrt(‖x − x_j‖² + s_j²) (2), s_j = min_{i≠j} ‖x_i − x_j‖ (3). One ridge
// regression per output coordinate: w = (HᵀH + λI)⁻¹Hᵀy, λ re-estimated by
// eq. 5 from the eigen-decomposition of HHᵀ (eqs 6–9) until GCV (eq. 4)
// changes by less than 1e-6.
#include "exclone/clone/rbf_morph.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "exclone/core/errors.h"

namespace exclone::clone {
namespace {

std::string LandmarkName(const std::vector<std::string>& names, int i) {
  if (i < static_cast<int>(names.size())) return "\"" + names[i] + "\"";
  return "#" + std::to_string(i);
}

Eigen::VectorXd HardyShapes(const Vertices& c) {
  const int n = static_cast<int>(c.rows());
  Eigen::VectorXd s(n);
  for (int j = 0; j < n; ++j) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (i != j) best = std::min(best, (c.row(i) - c.row(j)).squaredNorm());
    }
    s[j] = std::sqrt(best);
  }
  return s;
}

// The GCV quantities of eqs 6–9 at λ from the spectrum u of HHᵀ and the
// projections z of the targets on its eigenvectors.
struct GcvTerms {
  double eta = 0, ete = 0, wAw = 0, n_minus_gamma = 0, gcv = 0;
};
GcvTerms EvaluateGcv(const Eigen::VectorXd& u, const Eigen::VectorXd& z,
                     double lambda) {
  GcvTerms t;
  for (Eigen::Index i = 0; i < u.size(); ++i) {
    const double d = u[i] + lambda;
    const double z2 = z[i] * z[i];
    t.eta += u[i] / (d * d);                       // (6)
    t.ete += lambda * lambda * z2 / (d * d);       // (7)
    t.wAw += u[i] * z2 / (d * d * d);              // (8)
    t.n_minus_gamma += lambda / d;                 // (9)
  }
  const double n = static_cast<double>(u.size());
  t.gcv = n * t.ete / (t.n_minus_gamma * t.n_minus_gamma);  // (4)
  return t;
}

// Eqs 6–9 need the spectrum of HHᵀ and the projections of y on its
// eigenvectors. They come from the thin SVD H = U Σ Vᵀ (u_i = σ_i²,
// z = Uᵀy) rather than from an eigen-decomposition of HHᵀ: forming HHᵀ
// squares the condition number, and multiquadric systems are badly
// conditioned (≈1e8 for 70 face landmarks), so that route lost the
// interpolation (λ = 0) to truncated eigenvalues. One decomposition serves
// the three coordinates.
Eigen::BDCSVD<Eigen::MatrixXd> DecomposeDesign(const Eigen::MatrixXd& H) {
  Eigen::BDCSVD<Eigen::MatrixXd> svd(H, Eigen::ComputeThinU | Eigen::ComputeThinV);
  if (svd.info() != Eigen::Success) {
    throw SolverError("RBF morph: singular value decomposition failed");
  }
  return svd;
}

// The GCV re-estimation of λ (eq. 5) until GCV (eq. 4) changes by less
// than the tolerance, from terms(λ) → GcvTerms; λ kept within 1e∓14 of the
// largest eigenvalue u_max of HHᵀ. Fills lambda, gcv and iterations.
template <typename Terms>
GcvRegression IterateGcv(const Terms& terms, double u_max,
                         const RbfMorphOptions& options) {
  GcvRegression r;
  const double lambda_min = 1e-14 * u_max, lambda_max = 1e14 * u_max;
  double lambda = options.lambda;
  int it = 0;
  if (options.estimate_lambda) {
    lambda = std::clamp(lambda, lambda_min, lambda_max);
    double gcv = terms(lambda).gcv;
    for (it = 1; it <= options.gcv_max_iterations; ++it) {
      const GcvTerms t = terms(lambda);
      if (!(t.wAw > 0) || !(t.n_minus_gamma > 0)) break;  // y ⟂ range(H)
      // (5): λ = η eᵀe / ((n − γ) wᵀA⁻¹w)
      const double next = std::clamp(
          t.eta * t.ete / (t.n_minus_gamma * t.wAw), lambda_min, lambda_max);
      const double next_gcv = terms(next).gcv;
      lambda = next;
      const bool converged = std::abs(next_gcv - gcv) < options.gcv_tolerance;
      gcv = next_gcv;
      if (converged) break;
    }
    r.gcv = gcv;
  } else {
    r.gcv = lambda > 0 ? terms(lambda).gcv
                       : std::numeric_limits<double>::quiet_NaN();
  }
  r.lambda = lambda;
  r.iterations = std::min(it, options.gcv_max_iterations);
  return r;
}

}  // namespace

bool RbfMorphOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(lambda >= 0) || !std::isfinite(lambda)) {
    return fail("lambda must be finite and >= 0");
  }
  if (estimate_lambda && !(lambda > 0)) {
    return fail("the GCV iteration needs a starting lambda > 0");
  }
  if (!(gcv_tolerance > 0)) return fail("gcv_tolerance must be > 0");
  if (!lambda_frame.allFinite() ||
      !(lambda_frame.transpose() * lambda_frame).isIdentity(1e-9)) {
    return fail("lambda_frame must be orthonormal");
  }
  if (!std::isfinite(shape)) return fail("shape must be finite");
  if (gcv_max_iterations < 1) return fail("gcv_max_iterations must be >= 1");
  return true;
}

// Eqs 4–9 for one target column, from the decomposition of its design.
static GcvRegression RidgeGcvFromSvd(const Eigen::BDCSVD<Eigen::MatrixXd>& svd,
                                     Eigen::Index n, const Eigen::VectorXd& y,
                                     const RbfMorphOptions& options);

GcvRegression RidgeGcv(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                       const RbfMorphOptions& options) {
  const Eigen::BDCSVD<Eigen::MatrixXd> svd = DecomposeDesign(H);
  return RidgeGcvFromSvd(svd, H.rows(), y, options);
}

static GcvRegression RidgeGcvFromSvd(const Eigen::BDCSVD<Eigen::MatrixXd>& svd,
                                     Eigen::Index n, const Eigen::VectorXd& y,
                                     const RbfMorphOptions& options) {
  // The n − r directions outside range(H) have u = 0: they add their part
  // of y to eᵀe and 1 each to n − γ.
  const Eigen::VectorXd sigma = svd.singularValues();
  const double sigma_max = sigma.size() ? std::max(sigma[0], 1e-300) : 1e-300;
  // Singular values below this are numerically zero (treated as u = 0).
  const double sigma_floor = 1e-13 * sigma_max;
  const Eigen::VectorXd z = svd.matrixU().transpose() * y;
  const double y_outside =
      std::max(0.0, y.squaredNorm() - z.squaredNorm());  // ‖y‖² off range(U)
  Eigen::VectorXd u(sigma.size());
  for (Eigen::Index i = 0; i < sigma.size(); ++i) {
    u[i] = sigma[i] > sigma_floor ? sigma[i] * sigma[i] : 0.0;
  }
  const double extra_dof = static_cast<double>(n - sigma.size());
  auto terms = [&](double lambda) {
    GcvTerms t = EvaluateGcv(u, z, lambda);
    t.ete += y_outside;
    t.n_minus_gamma += extra_dof;
    t.gcv = static_cast<double>(n) * t.ete / (t.n_minus_gamma * t.n_minus_gamma);
    return t;
  };
  GcvRegression r = IterateGcv(terms, sigma_max * sigma_max, options);
  const double lambda = r.lambda;
  // w = (HᵀH + λI)⁻¹Hᵀy = V diag(σ/(σ² + λ)) Uᵀy; at λ = 0 the
  // pseudo-inverse.
  Eigen::VectorXd coef(sigma.size());
  for (Eigen::Index i = 0; i < sigma.size(); ++i) {
    coef[i] = sigma[i] > sigma_floor ? sigma[i] * z[i] / (u[i] + lambda) : 0.0;
  }
  r.weights = svd.matrixV() * coef;
  return r;
}

double GcvDirect(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                 double lambda) {
  const Eigen::Index n = H.rows(), m = H.cols();
  const Eigen::MatrixXd A =
      H.transpose() * H + lambda * Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd A_inv = A.inverse();
  const Eigen::VectorXd w = A_inv * H.transpose() * y;
  const Eigen::VectorXd e = y - H * w;
  const double gamma = static_cast<double>(m) - lambda * A_inv.trace();
  const double dof = static_cast<double>(n) - gamma;
  return static_cast<double>(n) * e.squaredNorm() / (dof * dof);
}

void CheckLandmarkGeometry(const Vertices& points,
                           const std::vector<std::string>& names,
                           const std::string& what,
                           bool check_coincident) {
  const int n = static_cast<int>(points.rows());
  if (n < 4) {
    throw InvalidInputError("RBF morph: " + std::to_string(n) + " " + what +
                            " landmarks; at least 4 are needed");
  }
  for (int i = 0; i < n; ++i) {
    if (!points.row(i).allFinite()) {
      throw InvalidInputError("RBF morph: " + what + " landmark " +
                              LandmarkName(names, i) + " is not finite");
    }
  }
  const Eigen::RowVector3d mean = points.colwise().mean();
  const Eigen::MatrixXd centred = points.rowwise() - mean;
  const double spread = std::sqrt(centred.rowwise().squaredNorm().maxCoeff());
  if (!(spread > 0)) {
    throw InvalidInputError("RBF morph: all " + what +
                            " landmarks are at one point");
  }
  for (int i = 0; check_coincident && i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if ((points.row(i) - points.row(j)).norm() <= 1e-9 * spread) {
        throw InvalidInputError("RBF morph: " + what + " landmarks " +
                                LandmarkName(names, i) + " and " +
                                LandmarkName(names, j) +
                                " are at the same place (singular system)");
      }
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(centred);
  const Eigen::VectorXd sv = svd.singularValues();
  if (sv[2] <= 1e-6 * sv[0]) {
    throw InvalidInputError(
        "RBF morph: the " + what +
        " landmarks lie in one plane (or on one line): a volume morph needs "
        "landmarks spread in 3D (singular system)");
  }
}

namespace {

// The ridge regression of one target column on a square design H_fit,
// from its bidiagonalisation H_fit = U B Vᵀ (Householder, 8/3 m³ flops,
// about a third of the SVD with vectors, and done once per centre set).
// Per λ the GCV terms of eqs 6–9 then cost O(m): the spectrum terms η and
// n − γ from the singular values of B; eᵀe = ‖c − Bx‖² and
// wᵀA⁻¹w = ‖R⁻ᵀx‖² from x = (BᵀB + λI)⁻¹Bᵀc, c = Uᵀy, solved by Givens
// rotations of [B; √λ I] into the upper bidiagonal R (RᵀR = BᵀB + λI;
// Eldén 1977), so nothing squares the condition number of H. Needs λ > 0.
// sqrt(a² + b²) without std::hypot's overflow guards (a third of the GCV
// iteration's time): the entries here are singular values and √λ, far
// from the double range's ends (λ is clamped to 1e±14 of σ_max²).
inline double Norm2(double a, double b) { return std::sqrt(a * a + b * b); }

class BidiagonalRidge {
 public:
  explicit BidiagonalRidge(const Eigen::MatrixXd& H)
      : bd_(H), vt_(bd_.householder().transpose()) {
    const Eigen::Index m = H.rows();
    auto band = bd_.bidiagonal();  // a copy: diagonal<1>() is not const
    d_ = band.diagonal();
    e_ = m > 1 ? Eigen::VectorXd(band.diagonal<1>()) : Eigen::VectorXd();
    // The singular values of B are the nonnegative eigenvalues of the
    // Golub–Kahan matrix (zero diagonal, off-diagonal d0 e0 d1 e1 … d_m−1),
    // found to an absolute eps·σ_max as by the SVD (BᵀB would lose the small
    // ones to eps·σ_max²).
    Eigen::VectorXd diag = Eigen::VectorXd::Zero(2 * m);
    Eigen::VectorXd sub(2 * m - 1);
    for (Eigen::Index i = 0; i < m; ++i) {
      sub[2 * i] = d_[i];
      if (i + 1 < m) sub[2 * i + 1] = e_[i];
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> tgk;
    tgk.computeFromTridiagonal(diag, sub, Eigen::EigenvaluesOnly);
    if (tgk.info() != Eigen::Success) {
      throw SolverError("RBF morph: singular values of the design failed");
    }
    const Eigen::VectorXd ev = tgk.eigenvalues();  // ascending
    const double sigma_max = std::max(ev[2 * m - 1], 1e-300);
    // As in RidgeGcvFromSvd: below 1e-13 σ_max a singular value is zero.
    const double sigma_floor = 1e-13 * sigma_max;
    u_.resize(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double sigma = std::abs(ev[2 * m - 1 - i]);
      u_[i] = sigma > sigma_floor ? sigma * sigma : 0.0;
    }
    u_max_ = sigma_max * sigma_max;
  }

  // Uᵀ Y and V X for the three coordinates together, one reflection at a
  // time (each reflector read once for all columns). Eigen's own
  // application either takes one column at a time (reading the n × n
  // reflectors three times) or, for several columns, its blocked form,
  // whose triangular factors cost O(n² · 48): both several times this.
  // Storage (Eigen's UpperBidiagonalization): U's reflector k is
  // [1; h(k+1:n, k)] with τ = h(k, k), on rows k…n−1; V's is
  // [1; h(k, k+2:n)ᵀ] with τ = h(k, k+1), on rows k+1…n−1.
  Eigen::MatrixXd ApplyUt(const Eigen::MatrixXd& Y) const {
    const Eigen::MatrixXd& h = bd_.householder();
    const Eigen::Index n = h.rows();
    Eigen::MatrixXd C = Y;
    for (Eigen::Index k = 0; k < n; ++k) {
      const double tau = h(k, k);
      if (tau == 0) continue;
      const Eigen::Index len = n - k - 1;
      Eigen::RowVectorXd w = C.row(k);
      if (len > 0) w.noalias() += h.col(k).tail(len).transpose() * C.bottomRows(len);
      w *= tau;
      C.row(k) -= w;
      if (len > 0) C.bottomRows(len).noalias() -= h.col(k).tail(len) * w;
    }
    return C;
  }
  Eigen::MatrixXd ApplyV(const Eigen::MatrixXd& X) const {
    const Eigen::Index n = vt_.rows();
    Eigen::MatrixXd W = X;
    for (Eigen::Index k = n - 2; k >= 0; --k) {
      const double tau = vt_(k + 1, k);
      if (tau == 0) continue;
      const Eigen::Index len = n - k - 2;
      Eigen::RowVectorXd w = W.row(k + 1);
      if (len > 0) w.noalias() += vt_.col(k).tail(len).transpose() * W.bottomRows(len);
      w *= tau;
      W.row(k + 1) -= w;
      if (len > 0) W.bottomRows(len).noalias() -= vt_.col(k).tail(len) * w;
    }
    return W;
  }

  /// The regression from c = Uᵀy; `weights` holds x (w = V x).
  GcvRegression SolveProjected(const Eigen::VectorXd& c,
                               const RbfMorphOptions& options,
                               double lambda_scale) const {
    const Eigen::Index m = d_.size();
    Eigen::VectorXd x(m), rd(m), re(std::max<Eigen::Index>(m - 1, 0)), rc(m);
    // x(λ) and R(λ) into x, rd, re.
    auto solve = [&](double lambda) {
      const double mu = std::sqrt(lambda);
      double t = mu, g = 0;  // the λ-row's entry at column i and its rhs
      for (Eigen::Index i = 0; i < m; ++i) {
        const double r = Norm2(d_[i], t);
        const double cs = d_[i] / r, sn = t / r;
        rd[i] = r;
        rc[i] = cs * c[i] + sn * g;
        g = cs * g - sn * c[i];
        if (i + 1 < m) {
          re[i] = cs * e_[i];
          const double f = -sn * e_[i];  // fill of the λ-row at column i+1
          const double t2 = Norm2(f, mu);
          g *= f / t2;  // merged with the next λ-row (rhs 0)
          t = t2;
        }
      }
      x[m - 1] = rc[m - 1] / rd[m - 1];
      for (Eigen::Index i = m - 2; i >= 0; --i) {
        x[i] = (rc[i] - re[i] * x[i + 1]) / rd[i];
      }
    };
    auto terms = [&](double lambda) {
      GcvTerms t;
      for (Eigen::Index i = 0; i < m; ++i) {
        const double dd = u_[i] + lambda;
        t.eta += u_[i] / (dd * dd);     // (6)
        t.n_minus_gamma += lambda / dd;  // (9)
      }
      solve(lambda);
      double v = 0;
      for (Eigen::Index i = 0; i < m; ++i) {
        const double bx = d_[i] * x[i] + (i + 1 < m ? e_[i] * x[i + 1] : 0.0);
        const double res = c[i] - bx;
        t.ete += res * res;  // (7): ‖y − Hw‖²
        v = (x[i] - (i > 0 ? re[i - 1] * v : 0.0)) / rd[i];
        t.wAw += v * v;  // (8): ‖R⁻ᵀx‖²
      }
      t.gcv = static_cast<double>(m) * t.ete /
              (t.n_minus_gamma * t.n_minus_gamma);  // (4)
      return t;
    };
    GcvRegression r = IterateGcv(terms, u_max_, options);
    if (lambda_scale != 1.0) {
      r.lambda *= lambda_scale;
      r.gcv = terms(r.lambda).gcv;
    }
    solve(r.lambda);
    r.weights = x;
    return r;
  }

 private:
  // householderV() is not const in Eigen 3.4.
  mutable Eigen::internal::UpperBidiagonalization<Eigen::MatrixXd> bd_;
  // hᵀ: V's reflectors (rows of h) as contiguous columns.
  Eigen::MatrixXd vt_;
  Eigen::VectorXd d_, e_, u_;
  double u_max_ = 0;
};

}  // namespace

struct RbfMorphSystem::Impl {
  RbfMorphOptions options;
  std::vector<std::string> names;
  Vertices centres;
  Eigen::VectorXd shapes;
  Eigen::MatrixXd H;
  Eigen::HouseholderQR<Eigen::MatrixXd> p_qr;  // of P = [1 x y z] (affine)
  std::optional<BidiagonalRidge> ridge;               // λ > 0
  std::optional<Eigen::BDCSVD<Eigen::MatrixXd>> svd;  // λ = 0
};

RbfMorphSystem::RbfMorphSystem(const Vertices& source_points,
                               const RbfMorphOptions& options,
                               const std::vector<std::string>& names)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("RBF morph options: " + why);
  }
  CheckLandmarkGeometry(source_points, names, "source");
  Impl& s = *impl_;
  s.options = options;
  s.names = names;
  const int n = static_cast<int>(source_points.rows());
  s.centres = source_points;
  s.shapes = options.shape > 0
                 ? Eigen::VectorXd(Eigen::VectorXd::Constant(n, options.shape))
                 : HardyShapes(source_points);
  s.H.resize(n, n);
  for (int j = 0; j < n; ++j) {
    const double s2 = s.shapes[j] * s.shapes[j];
    for (int i = 0; i < n; ++i) {
      const double r2 =
          (source_points.row(i) - source_points.row(j)).squaredNorm();
      s.H(i, j) = std::sqrt(r2 + s2);
    }
  }

  // The affine term: y = Hw + Pa with the side conditions Pᵀw = 0 (the
  // standard multiquadric-plus-linear interpolant; without them the
  // multiquadrics grow like |x| away from the landmarks and the morph
  // swings by centimetres behind the head and under the chin). w = Qc with
  // Q an orthonormal basis of null(Pᵀ) meets the conditions; Qᵀ removes a,
  // leaving the ridge regression of Qᵀy on QᵀHQ (the same eqs 4–9 with
  // n − 4 samples and parameters); a is then the least-squares fit of the
  // residual y − Hw (exact when λ = 0). Q is the last n − 4 columns of
  // P's Householder Q: applied as 4 reflections (O(n²)), never formed.
  Eigen::MatrixXd H_fit;
  if (options.affine) {
    if (n < 5) {
      throw InvalidInputError(
          "RBF morph: the affine term needs at least 5 landmarks");
    }
    Eigen::MatrixXd P(n, 4);
    P.col(0).setOnes();
    P.rightCols(3) = source_points;
    s.p_qr.compute(P);
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> rank_check(P);
    if (rank_check.rank() < 4) {
      throw SolverError(
          "RBF morph: the source landmarks are coplanar: the affine term is "
          "singular");
    }
    Eigen::MatrixXd QtHQ = s.H;
    QtHQ.applyOnTheLeft(s.p_qr.householderQ().adjoint());
    QtHQ.applyOnTheRight(s.p_qr.householderQ());
    H_fit = QtHQ.bottomRightCorner(n - 4, n - 4);
  } else {
    H_fit = s.H;
  }
  if (options.estimate_lambda || options.lambda > 0) {
    s.ridge.emplace(H_fit);
  } else {
    s.svd.emplace(DecomposeDesign(H_fit));
  }
}

RbfMorphSystem::~RbfMorphSystem() = default;
RbfMorphSystem::RbfMorphSystem(RbfMorphSystem&&) noexcept = default;
RbfMorphSystem& RbfMorphSystem::operator=(RbfMorphSystem&&) noexcept = default;

const Vertices& RbfMorphSystem::centres() const { return impl_->centres; }

RbfMorph RbfMorphSystem::Fit(const Vertices& target_points,
                             RbfMorphSummary* summary,
                             double lambda_scale,
                             Vertices* fitted_centres,
                             double fixed_lambda) const {
  const Impl& s = *impl_;
  if (!(lambda_scale > 0) || !std::isfinite(lambda_scale)) {
    throw InvalidInputError("RBF morph: lambda_scale must be finite and > 0");
  }
  if (!std::isfinite(fixed_lambda)) {
    throw InvalidInputError("RBF morph: fixed_lambda must be finite");
  }
  if (fixed_lambda > 0 && !s.ridge) {
    throw InvalidInputError(
        "RBF morph: a fixed lambda needs a system built for a ridge "
        "(estimate_lambda or lambda > 0)");
  }
  RbfMorphOptions column_options = s.options;
  if (fixed_lambda > 0) {
    column_options.estimate_lambda = false;
    column_options.lambda = fixed_lambda;
  }
  const Eigen::Index n = s.centres.rows();
  if (target_points.rows() != n) {
    throw InvalidInputError("RBF morph: " + std::to_string(n) +
                            " source landmarks vs " +
                            std::to_string(target_points.rows()) + " target");
  }
  // Coincident targets are fine (see RbfMorph::Fit); only the centres matter.
  CheckLandmarkGeometry(target_points, s.names, "target",
                        /*check_coincident=*/false);
  const bool affine = s.options.affine;
  const Eigen::Index m = affine ? n - 4 : n;

  RbfMorph morph;
  morph.centres_ = s.centres;
  morph.shapes_ = s.shapes;
  RbfMorphSummary sum;
  // The three coordinates go through each orthogonal factor together (one
  // blocked Householder application instead of three).
  Eigen::MatrixXd Y_fit = target_points;
  if (affine) {
    Y_fit.applyOnTheLeft(s.p_qr.householderQ().adjoint());  // 4 reflections
    Y_fit = Eigen::MatrixXd(Y_fit.bottomRows(m));
  }
  Eigen::MatrixXd W_fit(m, 3);
  // The components along the λ frame's axes (Y·F), each with its own λ;
  // the weights go back to the target frame at the end (W = W'·Fᵀ). One
  // fixed λ for all three needs no frame.
  const Mat3& frame = s.options.lambda_frame;
  const bool framed = !(fixed_lambda > 0) && !frame.isIdentity(0.0);
  if (framed) Y_fit = Y_fit * frame;
  const Eigen::MatrixXd C = s.ridge ? s.ridge->ApplyUt(Y_fit) : Eigen::MatrixXd();
  for (int c = 0; c < 3; ++c) {
    // λ = 0 (the SVD path) is exact interpolation: no scale applies.
    const GcvRegression r =
        s.ridge ? s.ridge->SolveProjected(C.col(c), column_options, lambda_scale)
                : RidgeGcvFromSvd(*s.svd, m, Y_fit.col(c), s.options);
    if (!r.weights.allFinite()) {
      throw SolverError("RBF morph: the regression for coordinate " +
                        std::to_string(c) + " is singular");
    }
    W_fit.col(c) = r.weights;
    sum.lambda[c] = r.lambda;
    sum.gcv[c] = r.gcv;
    sum.iterations[c] = r.iterations;
  }
  if (s.ridge) {
    W_fit = s.ridge->ApplyV(W_fit);
  }
  if (framed) W_fit = W_fit * frame.transpose();
  if (affine) {
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, 3);
    W.bottomRows(m) = W_fit;
    W.applyOnTheLeft(s.p_qr.householderQ());
    morph.weights_ = W;
  } else {
    morph.weights_ = W_fit;
  }
  // f at the centres from H (a product, not n² square roots again).
  Vertices fitted = s.H * morph.weights_;
  if (affine) morph.affine_ = s.p_qr.solve(Eigen::MatrixXd(target_points - fitted));
  fitted.rowwise() += morph.affine_.row(0);
  fitted += s.centres * morph.affine_.bottomRows(3);
  sum.max_landmark_residual =
      (fitted - target_points).rowwise().norm().maxCoeff();
  if (summary) *summary = sum;
  if (fitted_centres) *fitted_centres = std::move(fitted);
  return morph;
}

RbfMorph RbfMorph::Fit(const Vertices& source_points,
                       const Vertices& target_points,
                       const RbfMorphOptions& options,
                       RbfMorphSummary* summary,
                       const std::vector<std::string>& names) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("RBF morph options: " + why);
  }
  if (source_points.rows() != target_points.rows()) {
    throw InvalidInputError("RBF morph: " +
                            std::to_string(source_points.rows()) +
                            " source landmarks vs " +
                            std::to_string(target_points.rows()) + " target");
  }
  // Both sides checked before the system's own errors (affine term).
  CheckLandmarkGeometry(source_points, names, "source");
  // Only coincident *source* points make H singular (it is built on the
  // source centres). Two source points may well map to one target point:
  // an open lip slit (ICT) onto a closed mouth whose two lips are
  // duplicated vertices at one place.
  CheckLandmarkGeometry(target_points, names, "target",
                        /*check_coincident=*/false);
  return RbfMorphSystem(source_points, options, names).Fit(target_points, summary);
}

Vec3 RbfMorph::Apply(const Vec3& p) const {
  Vec3 out = affine_.row(0).transpose() + affine_.bottomRows(3).transpose() * p;
  for (Eigen::Index j = 0; j < centres_.rows(); ++j) {
    const double r2 = (p - centres_.row(j).transpose()).squaredNorm();
    out += std::sqrt(r2 + shapes_[j] * shapes_[j]) * weights_.row(j).transpose();
  }
  return out;
}

Mat3 RbfMorph::Jacobian(const Vec3& p) const {
  // ∂/∂x sqrt(‖x − x_j‖² + s_j²) = (x − x_j)ᵀ / h_j(x).
  Mat3 J = affine_.bottomRows(3).transpose();
  for (Eigen::Index j = 0; j < centres_.rows(); ++j) {
    const Vec3 d = p - centres_.row(j).transpose();
    const double h = std::sqrt(d.squaredNorm() + shapes_[j] * shapes_[j]);
    if (h > 0) J += weights_.row(j).transpose() * (d / h).transpose();
  }
  return J;
}

Vertices RbfMorph::Apply(const Vertices& points) const {
  Vertices out(points.rows(), 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    out.row(i) = Apply(Vec3(points.row(i).transpose())).transpose();
  }
  return out;
}

}  // namespace exclone::clone
