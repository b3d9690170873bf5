// The blendshape layer of the marker solve (blendshape_fit.h): per-frame
// bounded, regularised least squares for the weights (exact active-set
// solve of the quadratic problem on precomputed K×K normal matrices; the
// robust loss by reweighted bounded QPs or by Ceres), then the thin shell
// on the residual.
#include "exclone/solve/blendshape_fit.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "cost_functions/blendshape_data_cost.h"
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

namespace exclone::solve {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

bool BlendshapeFitOptions::Check(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (std::isnan(lower_bound) || std::isnan(upper_bound) ||
      !(lower_bound <= upper_bound) || lower_bound == kInf ||
      upper_bound == -kInf) {
    return fail("blendshape bounds must satisfy lower <= upper (not NaN)");
  }
  if (!(regularization >= 0) || !std::isfinite(regularization)) {
    return fail("blendshape regularization must be finite and >= 0");
  }
  if (!(temporal_weight >= 0) || !std::isfinite(temporal_weight)) {
    return fail("blendshape temporal_weight must be finite and >= 0");
  }
  if (!(loss_scale_mm > 0) || !std::isfinite(loss_scale_mm)) {
    return fail("blendshape loss_scale_mm must be finite and > 0");
  }
  if (max_iterations < 1) return fail("blendshape max_iterations must be >= 1");
  if (!(unobserved_fraction >= 0 && unobserved_fraction < 1)) {
    return fail("blendshape unobserved_fraction must be in [0, 1)");
  }
  if (!(outlier_threshold_mm >= 0) || !std::isfinite(outlier_threshold_mm)) {
    return fail("blendshape outlier_threshold_mm must be finite and >= 0");
  }
  return true;
}

namespace {

// min ½ wᵀHw − gᵀw subject to lo ≤ w ≤ hi, H symmetric positive definite:
// the primal active-set method (Nocedal & Wright §16.5). Each step solves
// the equality problem on the free set; an infeasible step is cut at the
// first bound it crosses (which joins the active set); a feasible one
// releases the bound whose multiplier has the wrong sign, until none has.
// Converges in finitely many steps; `w` is the warm start (clamped), and
// warm-starting from the previous frame usually needs 1–3 steps.
Eigen::VectorXd BoxQp(const Eigen::MatrixXd& H,
                      const Eigen::VectorXd& g,
                      const Eigen::VectorXd& lo,
                      const Eigen::VectorXd& hi,
                      Eigen::VectorXd w) {
  const int k = static_cast<int>(g.size());
  std::vector<int> state(k, 0);  // −1 at lower, +1 at upper, 0 free
  for (int i = 0; i < k; ++i) {
    if (w[i] <= lo[i]) {
      w[i] = lo[i];
      state[i] = -1;
    } else if (w[i] >= hi[i]) {
      w[i] = hi[i];
      state[i] = 1;
    }
  }
  // Multipliers below this are zero: far above the rounding of H w − g
  // (~1e-16 of its terms), and small enough that a weight set by the prior
  // alone (a duplicated shape's split, gradient α·w) is still resolved.
  const double tol =
      1e-13 *
      (g.cwiseAbs().maxCoeff() +
       H.cwiseAbs().maxCoeff() * (1.0 + w.cwiseAbs().maxCoeff()) + 1e-300);
  std::vector<int> free_set;
  for (int iter = 0; iter < 4 * k + 20; ++iter) {
    free_set.clear();
    for (int i = 0; i < k; ++i) {
      if (state[i] == 0) free_set.push_back(i);
    }
    const int nf = static_cast<int>(free_set.size());
    if (nf > 0) {
      Eigen::MatrixXd Hff(nf, nf);
      Eigen::VectorXd rhs(nf);
      for (int a = 0; a < nf; ++a) {
        const int i = free_set[a];
        double r = g[i];
        for (int j = 0; j < k; ++j) {
          if (state[j] != 0) r -= H(i, j) * w[j];
        }
        rhs[a] = r;
        for (int b = 0; b < nf; ++b) Hff(a, b) = H(i, free_set[b]);
      }
      const Eigen::VectorXd x = Eigen::LLT<Eigen::MatrixXd>(Hff).solve(rhs);
      double t = 1.0;
      int block = -1, block_state = 0;
      for (int a = 0; a < nf; ++a) {
        const int i = free_set[a];
        if (x[a] < lo[i]) {
          const double ti = (w[i] - lo[i]) / (w[i] - x[a]);
          if (ti < t) {
            t = ti;
            block = i;
            block_state = -1;
          }
        } else if (x[a] > hi[i]) {
          const double ti = (hi[i] - w[i]) / (x[a] - w[i]);
          if (ti < t) {
            t = ti;
            block = i;
            block_state = 1;
          }
        }
      }
      for (int a = 0; a < nf; ++a) {
        const int i = free_set[a];
        w[i] += t * (x[a] - w[i]);
        w[i] = std::clamp(w[i], lo[i], hi[i]);
      }
      if (block >= 0) {
        w[block] = block_state < 0 ? lo[block] : hi[block];
        state[block] = block_state;
        continue;
      }
    }
    // Feasible minimiser on this active set: check the multipliers. At a
    // lower bound the gradient must be ≥ 0, at an upper bound ≤ 0.
    const Eigen::VectorXd grad = H * w - g;
    int release = -1;
    double worst = tol;
    for (int i = 0; i < k; ++i) {
      if (lo[i] == hi[i]) continue;  // a fixed weight never leaves its bound
      const double v = state[i] < 0 ? -grad[i] : state[i] > 0 ? grad[i] : 0.0;
      if (v > worst) {
        worst = v;
        release = i;
      }
    }
    if (release < 0) break;
    state[release] = 0;
  }
  return w;
}

}  // namespace

struct BlendshapeFitSolver::Impl {
  BlendshapeFitOptions options;
  int m = 0, k = 0, nv = 0;
  std::vector<std::string> names;
  std::vector<std::string> unobserved_names;
  std::vector<std::string> warnings;
  Eigen::VectorXd data_weights;  // c_j
  Eigen::MatrixXd B;             // 3M×K, head mm
  // Observed shapes (the optimisation variables) and the fixed values of
  // the others.
  std::vector<int> observed;
  Eigen::VectorXd fixed;  // K: value of every shape when not observed
  int ko = 0;
  Eigen::MatrixXd Bo;               // 3M×Ko
  std::vector<Eigen::MatrixXd> Nj;  // per site c_j B_jᵀB_j (Ko×Ko)
  Eigen::MatrixXd N_all;            // Σ_j Nj
  Eigen::VectorXd lo, hi;           // Ko
  // Dense basis: per shape the vertices it moves and their deltas.
  std::vector<std::vector<int>> moved;
  std::vector<Vertices> moved_delta;

  // Ceres state (pointers held by the functors).
  std::vector<double> w;         // Ko
  std::vector<double> targets;   // 3M
  std::vector<double> previous;  // Ko
  std::vector<Eigen::Matrix<double, 3, -1, Eigen::RowMajor>> basis_rows;
  std::unique_ptr<bool[]> visible;
  bool has_previous = false;
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Options solver_options;

  std::unique_ptr<ceres::LossFunction> irls_loss;  // ρ for the IRLS weights

  void CheckDegeneracy();
  void BuildProblem();
  int Irls(const std::vector<bool>& ok,
           const Eigen::MatrixXd& H0,
           const Eigen::VectorXd& g0,
           const Eigen::MatrixXd& gj,
           Eigen::Map<Eigen::VectorXd>* w) const;
};

// The robust problem by iteratively reweighted least squares: with
// s_j = c_j‖B_j w − t_j‖², ρ concave in s (Huber, Cauchy) lies below its
// tangent, ρ(s) ≤ ρ(s⁰) + ρ'(s⁰)(s − s⁰), so each step
//   w ← argmin_{lo ≤ w ≤ hi} Σ_j ρ'(s_j⁰) c_j ‖B_j w − t_j‖² + α‖w‖² + μ‖w −
//   w⁻‖²
// (the bounded QP on H = H₀ − Σ_j (1 − ρ'_j) N_j, only markers outside the
// Huber scale change it) does not increase the robust objective: a
// majorise-minimise descent to its minimum (the global one for Huber,
// which is convex), the same one Ceres reaches (tested), several times
// faster since the K×K normal matrices are precomputed.
int BlendshapeFitSolver::Impl::Irls(const std::vector<bool>& ok,
                                    const Eigen::MatrixXd& H0,
                                    const Eigen::VectorXd& g0,
                                    const Eigen::MatrixXd& gj,
                                    Eigen::Map<Eigen::VectorXd>* w) const {
  int it = 0;
  Eigen::VectorXd current = *w;
  for (; it < options.max_iterations; ++it) {
    const Eigen::VectorXd bw = Bo * current;
    Eigen::MatrixXd H = H0;
    Eigen::VectorXd g = g0;
    for (int j = 0; j < m; ++j) {
      if (!ok[j]) continue;
      double r2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double e = bw[3 * j + c] - targets[3 * j + c];
        r2 += e * e;
      }
      double rho[3];
      irls_loss->Evaluate(data_weights[j] * r2, rho);
      const double drop = 1.0 - rho[1];
      if (drop <= 0) continue;
      H -= drop * Nj[j];
      g -= drop * gj.col(j);
    }
    const Eigen::VectorXd next = BoxQp(H, g, lo, hi, current);
    const double step = (next - current).cwiseAbs().maxCoeff();
    current = next;
    if (step < 1e-10 * (1.0 + current.cwiseAbs().maxCoeff())) {
      ++it;
      break;
    }
  }
  if (current.allFinite()) *w = current;
  return it;
}

void BlendshapeFitSolver::Impl::CheckDegeneracy() {
  // Duplicated shapes (parallel at the sites) and a rank-deficient basis.
  Eigen::VectorXd norm(ko);
  for (int a = 0; a < ko; ++a) norm[a] = Bo.col(a).norm();
  int pa = -1, pb = -1;
  double best_cos = 0;
  for (int a = 0; a < ko; ++a) {
    for (int b = a + 1; b < ko; ++b) {
      const double c = std::abs(Bo.col(a).dot(Bo.col(b))) / (norm[a] * norm[b]);
      if (c > best_cos) {
        best_cos = c;
        pa = a;
        pb = b;
      }
      if (c > 1 - 1e-9) {
        warnings.push_back("blendshapes '" + names[observed[a]] + "' and '" +
                           names[observed[b]] +
                           "' move the marker sites alike (parallel): the "
                           "markers cannot tell them apart, the prior "
                           "splits their weight");
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(N_all);
  const double top = std::max(eig.eigenvalues().maxCoeff(), 1e-300);
  const double bottom = eig.eigenvalues().minCoeff();
  if (bottom <= 1e-10 * top) {
    std::ostringstream os;
    os << "the " << ko << " observed blendshapes are linearly dependent at the "
       << m << " marker sites";
    if (pa >= 0) {
      os << " (most alike: '" << names[observed[pa]] << "' and '"
         << names[observed[pb]] << "', |cos| " << best_cos << ")";
    }
    if (options.regularization <= 0) {
      throw InvalidInputError("blendshape fit: " + os.str() +
                              "; set a regularization > 0");
    }
    warnings.push_back(os.str() + "; the prior (regularization " +
                       std::to_string(options.regularization) +
                       ") picks the smallest weights");
  }
}

void BlendshapeFitSolver::Impl::BuildProblem() {
  w.assign(ko, 0.0);
  for (int a = 0; a < ko; ++a) w[a] = std::clamp(0.0, lo[a], hi[a]);
  targets.assign(3 * m, 0.0);
  previous.assign(ko, 0.0);
  visible.reset(new bool[m]);
  basis_rows.resize(m);
  problem = std::make_unique<ceres::Problem>();
  problem->AddParameterBlock(w.data(), ko);
  for (int j = 0; j < m; ++j) {
    visible[j] = false;
    basis_rows[j] = Bo.middleRows(3 * j, 3);
    ceres::LossFunction* loss = nullptr;
    const double a = options.loss_scale_mm;
    if (options.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(a);
    if (options.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(a);
    problem->AddResidualBlock(
        BlendshapeDataCost::Create(ko, basis_rows[j].data(), &targets[3 * j],
                                   &visible[j], data_weights[j]),
        loss, w.data());
  }
  if (options.regularization > 0 || options.temporal_weight > 0) {
    problem->AddResidualBlock(
        BlendshapePriorCost::Create(ko, options.regularization,
                                    options.temporal_weight, previous.data(),
                                    &has_previous),
        nullptr, w.data());
  }
  for (int a = 0; a < ko; ++a) {
    if (std::isfinite(lo[a]))
      problem->SetParameterLowerBound(w.data(), a, lo[a]);
    if (std::isfinite(hi[a]))
      problem->SetParameterUpperBound(w.data(), a, hi[a]);
  }
  const double a = options.loss_scale_mm;
  if (options.loss == RobustLoss::kHuber)
    irls_loss = std::make_unique<ceres::HuberLoss>(a);
  if (options.loss == RobustLoss::kCauchy)
    irls_loss = std::make_unique<ceres::CauchyLoss>(a);
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = 1;
  solver_options.function_tolerance = 1e-10;
  solver_options.gradient_tolerance = 1e-12;
  solver_options.parameter_tolerance = 1e-10;
}

BlendshapeFitSolver::BlendshapeFitSolver(const Mesh& source,
                                         const BlendshapeSet& shapes,
                                         const std::vector<SurfacePoint>& sites,
                                         const Eigen::VectorXd& weights,
                                         const Mat3& source_from_head,
                                         const BlendshapeFitOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("blendshape fit: " + why);
  if (shapes.size() == 0 || shapes.deltas.size() != shapes.names.size()) {
    throw InvalidInputError(
        "blendshape fit: no blendshapes (or names and "
        "deltas of different counts)");
  }
  if (sites.empty()) throw InvalidInputError("blendshape fit: no marker sites");
  if (!source_from_head.allFinite() ||
      std::abs(source_from_head.determinant()) < 1e-300) {
    throw InvalidInputError(
        "blendshape fit: source_from_head is singular or "
        "non-finite");
  }
  Impl& s = *impl_;
  s.options = options;
  s.m = static_cast<int>(sites.size());
  s.k = shapes.size();
  s.nv = source.num_vertices();
  s.names = shapes.names;
  s.data_weights = weights.size() == 0 ? Eigen::VectorXd::Ones(s.m) : weights;
  if (s.data_weights.size() != s.m || !s.data_weights.allFinite() ||
      s.data_weights.minCoeff() < 0) {
    throw InvalidInputError(
        "blendshape fit: need one finite weight >= 0 per site");
  }
  for (int i = 0; i < s.k; ++i) {
    const Vertices& d = shapes.deltas[i];
    if (d.rows() != s.nv || d.cols() != 3) {
      throw InvalidInputError("blendshape fit: shape '" + shapes.names[i] +
                              "' has " + std::to_string(d.rows()) +
                              " vertices, the source mesh " +
                              std::to_string(s.nv));
    }
    if (!d.allFinite()) {
      throw InvalidInputError("blendshape fit: shape '" + shapes.names[i] +
                              "' has non-finite deltas");
    }
  }
  const Triangles& T = source.topology.triangles();
  for (int j = 0; j < s.m; ++j) {
    const SurfacePoint& p = sites[j];
    if (!p.triangle.is_valid() || p.triangle.value() >= T.rows() ||
        !p.barycentric.allFinite()) {
      throw InvalidInputError("blendshape fit: site " + std::to_string(j) +
                              " is not on the source mesh (triangle " +
                              std::to_string(p.triangle.value()) + ")");
    }
  }
  // B_j = head_from_source · Σ_c b_c D_k[tri(c)]  (mesh units → head mm).
  const Mat3 head_from_source = source_from_head.inverse();
  s.B.resize(3 * s.m, s.k);
  for (int i = 0; i < s.k; ++i) {
    for (int j = 0; j < s.m; ++j) {
      Vec3 d = Vec3::Zero();
      for (int c = 0; c < 3; ++c) {
        d += sites[j].barycentric[c] *
             shapes.deltas[i].row(T(sites[j].triangle.value(), c)).transpose();
      }
      s.B.block<3, 1>(3 * j, i) = head_from_source * d;
    }
  }
  // Unobserved shapes: fixed at the feasible value nearest 0.
  const double lo0 = options.lower_bound, hi0 = options.upper_bound;
  s.fixed = Eigen::VectorXd::Constant(s.k, std::clamp(0.0, lo0, hi0));
  const double largest = s.B.cwiseAbs().maxCoeff();
  for (int i = 0; i < s.k; ++i) {
    if (largest > 0 && s.B.col(i).cwiseAbs().maxCoeff() >
                           options.unobserved_fraction * largest) {
      s.observed.push_back(i);
    } else {
      s.unobserved_names.push_back(shapes.names[i]);
    }
  }
  s.ko = static_cast<int>(s.observed.size());
  if (!s.unobserved_names.empty()) {
    std::ostringstream os;
    os << s.unobserved_names.size()
       << " blendshapes move no marker site and keep weight " << s.fixed[0]
       << " (e.g. '" << s.unobserved_names.front() << "')";
    s.warnings.push_back(os.str());
  }
  s.Bo.resize(3 * s.m, s.ko);
  for (int a = 0; a < s.ko; ++a) s.Bo.col(a) = s.B.col(s.observed[a]);
  s.lo = Eigen::VectorXd::Constant(s.ko, lo0);
  s.hi = Eigen::VectorXd::Constant(s.ko, hi0);
  s.N_all = Eigen::MatrixXd::Zero(s.ko, s.ko);
  s.Nj.resize(s.m);
  for (int j = 0; j < s.m; ++j) {
    const auto Bj = s.Bo.middleRows(3 * j, 3);
    s.Nj[j] = s.data_weights[j] * (Bj.transpose() * Bj);
    s.N_all += s.Nj[j];
  }
  if (s.ko > 0) s.CheckDegeneracy();
  // The dense basis keeps only the vertices each shape moves (blendshapes
  // are local: ICT's 55 move 17 % of the 3·11k coordinates on average), so
  // the per-frame Σ w_k D_k reads a fraction of #V×K.
  s.moved.resize(s.k);
  s.moved_delta.resize(s.k);
  for (int i = 0; i < s.k; ++i) {
    const Vertices& d = shapes.deltas[i];
    for (int v = 0; v < s.nv; ++v) {
      if (d.row(v).squaredNorm() > 0) s.moved[i].push_back(v);
    }
    s.moved_delta[i].resize(static_cast<Eigen::Index>(s.moved[i].size()), 3);
    for (std::size_t r = 0; r < s.moved[i].size(); ++r) {
      s.moved_delta[i].row(static_cast<Eigen::Index>(r)) = d.row(s.moved[i][r]);
    }
  }
  if (s.ko > 0) s.BuildProblem();
}

BlendshapeFitSolver::~BlendshapeFitSolver() = default;

BlendshapeFrameFit BlendshapeFitSolver::SolveFrame(
    const Vertices& displacements_in_head, const std::vector<bool>& visible) {
  Impl& s = *impl_;
  const int m = s.m, ko = s.ko;
  if (displacements_in_head.rows() != m || displacements_in_head.cols() != 3 ||
      static_cast<int>(visible.size()) != m) {
    throw InvalidInputError("blendshape fit: SolveFrame needs " +
                            std::to_string(m) +
                            " displacements (#M×3) and flags, got " +
                            std::to_string(displacements_in_head.rows()) +
                            " and " + std::to_string(visible.size()));
  }
  BlendshapeFrameFit fit;
  fit.weights = s.fixed;
  std::vector<bool> ok(m);
  // Targets: δ_j minus the fixed shapes' contribution.
  const Eigen::VectorXd fixed_at_sites = s.B * s.fixed;
  for (int j = 0; j < m; ++j) {
    ok[j] = visible[j] && displacements_in_head.row(j).allFinite() &&
            s.data_weights[j] > 0;
    if (ko > 0) s.visible[j] = ok[j];
    fit.num_markers += ok[j];
  }
  // A marker the basis misses by more than outlier_threshold_mm is a
  // tracking error (swap, ghost): drop the worst and fit again. Huber alone
  // cannot do this: its bounded pull still moves weakly observed weights.
  const int max_drops = s.options.outlier_threshold_mm > 0 ? m / 4 : 0;
  for (int pass = 0;; ++pass) {
    fit.weights = s.fixed;
    fit.num_at_bound = 0;
    if (fit.num_markers > 0 && ko > 0) {
      // Normal equations of the visible markers (all: precomputed; else
      // remove the missing ones or add the visible ones, whichever is less).
      Eigen::MatrixXd H;
      if (fit.num_markers == m) {
        H = s.N_all;
      } else if (2 * fit.num_markers >= m) {
        H = s.N_all;
        for (int j = 0; j < m; ++j) {
          if (!ok[j]) H -= s.Nj[j];
        }
      } else {
        H = Eigen::MatrixXd::Zero(ko, ko);
        for (int j = 0; j < m; ++j) {
          if (ok[j]) H += s.Nj[j];
        }
      }
      Eigen::VectorXd g = Eigen::VectorXd::Zero(ko);
      Eigen::MatrixXd gj = Eigen::MatrixXd::Zero(ko, m);  // c_j B_jᵀ t_j
      for (int j = 0; j < m; ++j) {
        for (int c = 0; c < 3; ++c) {
          const double t =
              ok[j] ? displacements_in_head(j, c) - fixed_at_sites[3 * j + c]
                    : 0.0;
          s.targets[3 * j + c] = t;
        }
        if (ok[j]) {
          gj.col(j).noalias() =
              s.data_weights[j] *
              (s.Bo.middleRows(3 * j, 3).transpose() *
               Eigen::Map<const Eigen::Vector3d>(&s.targets[3 * j]));
          g += gj.col(j);
        }
      }
      const double mu = s.has_previous ? s.options.temporal_weight : 0.0;
      // α = 0 with missing markers may leave shapes free: a minimal ridge.
      const double ridge = s.options.regularization + mu +
                           1e-12 * std::max(1.0, H.diagonal().maxCoeff());
      H.diagonal().array() += ridge;
      Eigen::Map<Eigen::VectorXd> prev(s.previous.data(), ko);
      if (mu > 0) g += mu * prev;
      Eigen::Map<Eigen::VectorXd> wv(s.w.data(), ko);
      const Eigen::VectorXd w_qp = BoxQp(H, g, s.lo, s.hi, wv);
      wv = w_qp;
      // Huber is the identity below its scale: if no residual exceeds it the
      // bounded quadratic minimiser already satisfies the robust problem's
      // KKT conditions (convex), and Ceres has nothing to improve.
      bool refine = s.options.loss == RobustLoss::kCauchy;
      if (s.options.loss == RobustLoss::kHuber) {
        const double a2 = s.options.loss_scale_mm * s.options.loss_scale_mm;
        const Eigen::VectorXd bw = s.Bo * w_qp;
        for (int j = 0; j < m && !refine; ++j) {
          if (!ok[j]) continue;
          double r2 = 0;
          for (int c = 0; c < 3; ++c) {
            const double e = bw[3 * j + c] - s.targets[3 * j + c];
            r2 += e * e;
          }
          if (s.data_weights[j] * r2 > a2) refine = true;
        }
      }
      if (refine && s.options.robust_solver == BlendshapeRobustSolver::kCeres) {
        ceres::Solver::Summary summary;
        ceres::Solve(s.solver_options, s.problem.get(), &summary);
        fit.iterations += static_cast<int>(summary.iterations.size());
        if (!wv.allFinite()) wv = w_qp;
      } else if (refine) {
        fit.iterations += s.Irls(ok, H, g, gj, &wv);
      }
      for (int a = 0; a < ko; ++a) {
        fit.weights[s.observed[a]] = s.w[a];
        fit.num_at_bound += s.w[a] <= s.lo[a] || s.w[a] >= s.hi[a];
      }
      fit.solved = true;
    } else if (fit.num_markers > 0) {
      fit.solved = true;  // nothing observable: the fixed weights
    }
    // Residual δ − B w for the thin shell (NaN rows: not visible).
    const Eigen::VectorXd bw = s.B * fit.weights;
    fit.residual_in_head =
        Vertices::Constant(m, 3, std::numeric_limits<double>::quiet_NaN());
    double sum2 = 0;
    for (int j = 0; j < m; ++j) {
      if (!ok[j]) continue;
      for (int c = 0; c < 3; ++c) {
        fit.residual_in_head(j, c) =
            displacements_in_head(j, c) - bw[3 * j + c];
      }
      sum2 += fit.residual_in_head.row(j).squaredNorm();
    }
    fit.rms_residual_mm =
        fit.num_markers ? std::sqrt(sum2 / fit.num_markers) : 0;
    int worst = -1;
    double worst_norm = s.options.outlier_threshold_mm;
    for (int j = 0; j < m && pass < max_drops && fit.num_markers > 1; ++j) {
      if (!ok[j]) continue;
      const double r = fit.residual_in_head.row(j).norm();
      if (r > worst_norm) {
        worst_norm = r;
        worst = j;
      }
    }
    if (worst < 0) break;
    ok[worst] = false;
    if (ko > 0) s.visible[worst] = false;
    --fit.num_markers;
    fit.outliers.push_back(worst);
  }
  if (fit.solved && ko > 0) {
    Eigen::Map<Eigen::VectorXd>(s.previous.data(), ko) =
        Eigen::Map<const Eigen::VectorXd>(s.w.data(), ko);
    s.has_previous = true;
  }
  return fit;
}

Vertices BlendshapeFitSolver::DenseDisplacements(
    const Eigen::VectorXd& weights) const {
  const Impl& s = *impl_;
  if (weights.size() != s.k || !weights.allFinite()) {
    throw InvalidInputError("blendshape fit: DenseDisplacements needs " +
                            std::to_string(s.k) + " finite weights, got " +
                            std::to_string(weights.size()));
  }
  Vertices out = Vertices::Zero(s.nv, 3);
  for (int i = 0; i < s.k; ++i) {
    const double wi = weights[i];
    if (wi == 0) continue;
    const std::vector<int>& rows = s.moved[i];
    const Vertices& d = s.moved_delta[i];
    for (std::size_t r = 0; r < rows.size(); ++r) {
      out.row(rows[r]) += wi * d.row(static_cast<Eigen::Index>(r));
    }
  }
  return out;
}

void BlendshapeFitSolver::ResetTemporal() { impl_->has_previous = false; }
int BlendshapeFitSolver::num_shapes() const { return impl_->k; }
int BlendshapeFitSolver::num_sites() const { return impl_->m; }
const std::vector<std::string>& BlendshapeFitSolver::shape_names() const {
  return impl_->names;
}
const Eigen::MatrixXd& BlendshapeFitSolver::site_basis() const {
  return impl_->B;
}
const std::vector<std::string>& BlendshapeFitSolver::unobserved_shapes() const {
  return impl_->unobserved_names;
}
const std::vector<std::string>& BlendshapeFitSolver::warnings() const {
  return impl_->warnings;
}

LayeredFrameFit SolveLayeredFrame(BlendshapeFitSolver& blendshapes,
                                  MarkerFitSolver& field,
                                  const Vertices& displacements_in_head,
                                  const std::vector<bool>& visible) {
  if (blendshapes.num_sites() != field.num_sites()) {
    throw InvalidInputError("layered fit: the blendshape solver has " +
                            std::to_string(blendshapes.num_sites()) +
                            " sites, the field " +
                            std::to_string(field.num_sites()));
  }
  LayeredFrameFit out;
  out.blendshapes = blendshapes.SolveFrame(displacements_in_head, visible);
  std::vector<bool> seen(visible.size());
  for (std::size_t j = 0; j < visible.size(); ++j) {
    seen[j] = out.blendshapes.residual_in_head.row(static_cast<Eigen::Index>(j))
                  .allFinite();
  }
  out.field = field.SolveFrame(out.blendshapes.residual_in_head, seen);
  // A frame the field cannot solve (too few markers) keeps the neutral
  // face, as without the layer.
  if (out.field.solved) {
    Vertices dense = blendshapes.DenseDisplacements(out.blendshapes.weights);
    if (dense.rows() != out.field.displacements.rows()) {
      throw InvalidInputError("layered fit: the solvers are on meshes of " +
                              std::to_string(dense.rows()) + " and " +
                              std::to_string(out.field.displacements.rows()) +
                              " vertices");
    }
    out.field.displacements += dense;
  }
  return out;
}

}  // namespace exclone::solve
