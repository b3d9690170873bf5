// Per-frame sparse-to-dense marker fit (see marker_fit.h for the model).
#include "exclone/solve/marker_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "cost_functions/marker_data_cost.h"
#include "cost_functions/smoothness_cost.h"
#include "cost_functions/temporal_cost.h"
#include "exclone/core/errors.h"
#include "exclone/solve/surface_distance.h"

namespace exclone::solve {

bool MarkerFitOptions::Check(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!std::isfinite(kernel_radius)) return fail("kernel_radius must be finite");
  if (!(kernel_radius_factor > 0)) return fail("kernel_radius_factor must be > 0");
  if (!(kernel_cutoff > 0)) return fail("kernel_cutoff must be > 0");
  if (!(loss_scale_mm > 0) || !std::isfinite(loss_scale_mm)) {
    return fail("loss_scale_mm must be finite and > 0");
  }
  if (!(rejection_threshold_mm > 0)) return fail("rejection_threshold_mm must be > 0");
  if (!(regularization >= 0) || !std::isfinite(regularization)) {
    return fail("regularization must be finite and >= 0");
  }
  if (!(temporal_weight >= 0) || !std::isfinite(temporal_weight)) {
    return fail("temporal_weight must be finite and >= 0");
  }
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (min_markers < 1) return fail("min_markers must be >= 1");
  return true;
}

struct MarkerFitSolver::Impl {
  MarkerFitOptions options;
  int m = 0;
  int nv = 0;
  double radius = 0;
  Eigen::VectorXd weights;
  Mat3 source_from_head;
  Eigen::MatrixXd K;        // M×M kernel between sites
  Eigen::MatrixXd K_inv;    // M×M
  Eigen::MatrixXd A;        // #V×M dense operator G K⁻¹

  // Ceres state, updated per frame through pointers held by the functors.
  std::vector<double> u;         // 3M
  std::vector<double> targets;   // 3M
  std::vector<double> previous;  // 3M
  std::unique_ptr<bool[]> visible;
  bool has_previous = false;
  double sqrt_lambda = 0;
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Options solver_options;

  double Phi(double r) const {
    if (!std::isfinite(r)) return 0.0;
    return RbfKernelValue(options.kernel, r, radius);
  }
  void BuildKernels(const Mesh& source, const std::vector<SurfacePoint>& sites);
  void BuildProblem();
};

void MarkerFitSolver::Impl::BuildKernels(const Mesh& source,
                                         const std::vector<SurfacePoint>& sites) {
  const MeshTopology& topo = source.topology;
  const Vertices& P = source.positions;
  Vertices site_pos(m, 3);
  for (int j = 0; j < m; ++j) {
    site_pos.row(j) = Evaluate(topo, P, sites[j]).transpose();
  }
  // Site-to-site distances first (unbounded), they fix the kernel radius.
  Eigen::MatrixXd D_sites;
  Eigen::MatrixXd D_vertices;
  if (options.distance == KernelDistance::kSurface) {
    D_vertices = SurfaceDistancesToVertices(topo, P, sites);
    D_sites = SurfaceDistancesBetween(topo, P, sites, D_vertices);
  } else {
    D_sites.resize(m, m);
    D_vertices.resize(nv, m);
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < m; ++i) {
        D_sites(i, j) = (site_pos.row(i) - site_pos.row(j)).norm();
      }
      for (int v = 0; v < nv; ++v) {
        D_vertices(v, j) = (P.row(v) - site_pos.row(j)).norm();
      }
    }
  }
  radius = options.kernel_radius;
  if (radius <= 0) {
    std::vector<double> nearest;
    for (int j = 0; j < m; ++j) {
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < m; ++i) {
        if (i != j && D_sites(i, j) > 1e-12) best = std::min(best, D_sites(i, j));
      }
      if (std::isfinite(best)) nearest.push_back(best);
    }
    if (nearest.empty()) {
      // A single site (or all coincident): one tenth of the mesh's extent.
      radius = 0.1 * (P.colwise().maxCoeff() - P.colwise().minCoeff()).norm();
    } else {
      std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2,
                       nearest.end());
      radius = options.kernel_radius_factor * nearest[nearest.size() / 2];
    }
  }
  if (!(radius > 0) || !std::isfinite(radius)) {
    throw InvalidInputError("marker fit: cannot choose a kernel radius (sites "
                            "coincide?)");
  }
  const bool compact = options.kernel == RbfKernel::kGaussian;
  const double cutoff = options.kernel_cutoff * radius;
  K.resize(m, m);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) K(i, j) = Phi(D_sites(i, j));
  }
  // A tiny ridge keeps the factorisation defined when two sites nearly
  // coincide; it is far below any λ GCV picks.
  const double jitter = 1e-10 * std::max(1.0, K.diagonal().cwiseAbs().mean());
  Eigen::LLT<Eigen::MatrixXd> llt;
  double ridge = jitter;
  for (int attempt = 0; attempt < 8; ++attempt) {
    llt.compute(K + ridge * Eigen::MatrixXd::Identity(m, m));
    if (llt.info() == Eigen::Success) break;
    ridge *= 100;
  }
  if (llt.info() != Eigen::Success) {
    throw SolverError(
        "marker fit: the kernel matrix is not positive definite (choose "
        "a Gaussian or inverse multiquadric kernel)");
  }
  K += ridge * Eigen::MatrixXd::Identity(m, m);
  K_inv = llt.solve(Eigen::MatrixXd::Identity(m, m));
  Eigen::MatrixXd G(nv, m);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < m; ++j) {
      const double d = D_vertices(v, j);
      G(v, j) = (compact && !(d <= cutoff)) ? 0.0 : Phi(d);
    }
  }
  A = G * K_inv;
  // Ceres smoothness functor needs L⁻¹.
  const Eigen::MatrixXd L = llt.matrixL();
  Eigen::MatrixXd L_inv =
      L.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(m, m));
  sqrt_lambda = std::sqrt(options.regularization);
  u.assign(3 * m, 0.0);
  targets.assign(3 * m, 0.0);
  previous.assign(3 * m, 0.0);
  visible.reset(new bool[m]);
  for (int j = 0; j < m; ++j) visible[j] = false;

  problem = std::make_unique<ceres::Problem>();
  std::vector<double*> blocks;
  for (int j = 0; j < m; ++j) {
    blocks.push_back(&u[3 * j]);
    problem->AddParameterBlock(&u[3 * j], 3);
  }
  for (int j = 0; j < m; ++j) {
    ceres::LossFunction* loss = nullptr;
    const double a = options.loss_scale_mm;
    if (options.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(a);
    if (options.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(a);
    problem->AddResidualBlock(
        MarkerDataCost::Create(&targets[3 * j], &visible[j], weights[j]), loss,
        &u[3 * j]);
  }
  problem->AddResidualBlock(SmoothnessCost::Create(L_inv, &sqrt_lambda),
                            nullptr, blocks);
  if (options.temporal_weight > 0) {
    for (int j = 0; j < m; ++j) {
      problem->AddResidualBlock(
          TemporalCost::Create(&previous[3 * j], &has_previous,
                               options.temporal_weight),
          nullptr, &u[3 * j]);
    }
  }
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  solver_options.num_threads = 1;
  solver_options.function_tolerance = 1e-8;
  solver_options.gradient_tolerance = 1e-10;
  solver_options.parameter_tolerance = 1e-8;
}

MarkerFitSolver::MarkerFitSolver(const Mesh& source,
                                 const std::vector<SurfacePoint>& sites,
                                 const Eigen::VectorXd& weights,
                                 const Mat3& source_from_head,
                                 const MarkerFitOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("marker fit options: " + why);
  }
  if (sites.empty()) throw InvalidInputError("marker fit: no marker sites");
  if (source.positions.rows() != source.topology.num_vertices() ||
      source.topology.num_triangles() == 0) {
    throw InvalidInputError(
        "marker fit: the source mesh needs triangles and one position per "
        "vertex");
  }
  if (!source.positions.allFinite() || !source_from_head.allFinite()) {
    throw InvalidInputError("marker fit: non-finite source positions or "
                            "source_from_head");
  }
  Impl& s = *impl_;
  s.options = options;
  s.m = static_cast<int>(sites.size());
  s.nv = static_cast<int>(source.positions.rows());
  s.source_from_head = source_from_head;
  s.weights = weights.size() == 0 ? Eigen::VectorXd::Ones(s.m) : weights;
  if (s.weights.size() != s.m || !s.weights.allFinite() ||
      s.weights.minCoeff() < 0) {
    throw InvalidInputError("marker fit: need one finite weight >= 0 per site");
  }
  for (int j = 0; j < s.m; ++j) {
    const SurfacePoint& p = sites[j];
    if (!p.triangle.is_valid() ||
        p.triangle.value() >= source.topology.num_triangles() ||
        !p.barycentric.allFinite()) {
      throw InvalidInputError("marker fit: site " + std::to_string(j) +
                              " is not on the source mesh (triangle " +
                              std::to_string(p.triangle.value()) + ")");
    }
  }
  s.BuildKernels(source, sites);
}

MarkerFitSolver::~MarkerFitSolver() = default;

FrameFit MarkerFitSolver::SolveFrame(const Vertices& displacements_in_head,
                                     const std::vector<bool>& visible) {
  Impl& s = *impl_;
  const int m = s.m;
  if (displacements_in_head.rows() != m ||
      static_cast<int>(visible.size()) != m) {
    throw InvalidInputError(
        "marker fit: SolveFrame needs " + std::to_string(m) +
        " displacements and flags, got " +
        std::to_string(displacements_in_head.rows()) + " and " +
        std::to_string(visible.size()));
  }
  FrameFit fit;
  Eigen::VectorXd d(m);  // data weights a_j w_j
  for (int j = 0; j < m; ++j) {
    const bool ok = visible[j] && displacements_in_head.row(j).allFinite() &&
                    s.weights[j] > 0;
    s.visible[j] = ok;
    d[j] = ok ? s.weights[j] : 0.0;
    for (int c = 0; c < 3; ++c) {
      s.targets[3 * j + c] = ok ? displacements_in_head(j, c) : 0.0;
    }
    if (ok) ++fit.num_markers;
  }
  fit.site_values = Vertices::Zero(m, 3);
  if (fit.num_markers < s.options.min_markers) {
    fit.displacements = Vertices::Zero(s.nv, 3);
    return fit;  // not solved; the temporal state is kept
  }
  // Closed form of the quadratic problem, per coordinate:
  //   (D + λK⁻¹ + μI) u_c = D δ_c + μ u_c^(f−1).
  const double lambda = s.sqrt_lambda * s.sqrt_lambda;
  const double mu = s.has_previous ? s.options.temporal_weight : 0.0;
  Eigen::MatrixXd H = lambda * s.K_inv;
  H.diagonal() += d + Eigen::VectorXd::Constant(m, mu);
  Eigen::MatrixXd rhs(m, 3);
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 3; ++c) {
      rhs(j, c) = d[j] * s.targets[3 * j + c] + mu * s.previous[3 * j + c];
    }
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  Eigen::MatrixXd U = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !U.allFinite()) {
    // λ = 0 with a missing marker leaves its site free: fall back to a
    // minimal ridge so the site follows the field.
    H.diagonal().array() += 1e-9 * std::max(1.0, s.K_inv.diagonal().mean());
    U = Eigen::LDLT<Eigen::MatrixXd>(H).solve(rhs);
  }
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 3; ++c) s.u[3 * j + c] = U(j, c);
  }
  // Huber is the identity below its scale: if every residual is inside, the
  // quadratic minimiser is also the minimiser of the (convex) robust
  // problem and Ceres has nothing to improve.
  bool refine = s.options.loss == RobustLoss::kCauchy;
  if (s.options.loss == RobustLoss::kHuber) {
    const double a2 = s.options.loss_scale_mm * s.options.loss_scale_mm;
    for (int j = 0; j < m && !refine; ++j) {
      if (!s.visible[j]) continue;
      double r2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double e = U(j, c) - s.targets[3 * j + c];
        r2 += s.weights[j] * e * e;
      }
      if (r2 > a2) refine = true;
    }
  }
  if (refine) {
    ceres::Solver::Summary summary;
    ceres::Solve(s.solver_options, s.problem.get(), &summary);
    fit.iterations = static_cast<int>(summary.iterations.size());
    bool finite = true;
    for (double x : s.u) finite = finite && std::isfinite(x);
    if (!finite) {
      for (int j = 0; j < m; ++j) {
        for (int c = 0; c < 3; ++c) s.u[3 * j + c] = U(j, c);
      }
    }
  }
  double sum2 = 0;
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 3; ++c) fit.site_values(j, c) = s.u[3 * j + c];
    if (!s.visible[j]) continue;
    double r2 = 0;
    for (int c = 0; c < 3; ++c) {
      const double e = s.u[3 * j + c] - s.targets[3 * j + c];
      r2 += e * e;
    }
    sum2 += r2;
    fit.max_residual_mm = std::max(fit.max_residual_mm, std::sqrt(r2));
    if (std::sqrt(r2) > s.options.rejection_threshold_mm) {
      fit.rejected.push_back(j);
    }
  }
  fit.rms_residual_mm = std::sqrt(sum2 / fit.num_markers);
  // Dense product: (#V×M)(M×3) in head mm, then into mesh units.
  fit.displacements = (s.A * fit.site_values) * s.source_from_head.transpose();
  fit.solved = true;
  std::copy(s.u.begin(), s.u.end(), s.previous.begin());
  s.has_previous = true;
  return fit;
}

void MarkerFitSolver::ResetTemporal() { impl_->has_previous = false; }

double MarkerFitSolver::EstimateRegularizationGcv(
    const std::vector<Vertices>& frames) const {
  const Impl& s = *impl_;
  const int m = s.m;
  // K = Q Λ Qᵀ: the hat matrix S(λ) = K(K + λI)⁻¹ has eigenvalues
  // Λ_k/(Λ_k + λ), so for ỹ = Qᵀy
  //   GCV(λ) = M ‖(I − S)y‖² / tr(I − S)²
  //          = M Σ_k (λ/(Λ_k+λ))² ỹ_k² / (Σ_k λ/(Λ_k+λ))².
  // Summed over coordinates and frames (one λ for the whole take).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(s.K);
  const Eigen::VectorXd ev = eig.eigenvalues().cwiseMax(0.0);
  std::vector<Eigen::VectorXd> projected;
  for (const Vertices& f : frames) {
    if (f.rows() != m || !f.allFinite()) continue;
    for (int c = 0; c < 3; ++c) {
      projected.push_back(eig.eigenvectors().transpose() * f.col(c));
    }
  }
  if (projected.empty()) return s.options.regularization;
  auto gcv = [&](double log_lambda) {
    const double lambda = std::exp(log_lambda);
    const Eigen::ArrayXd shrink = lambda / (ev.array() + lambda);
    const double trace = shrink.sum();
    double total = 0;
    for (const Eigen::VectorXd& y : projected) {
      total += m * (shrink * y.array()).square().sum() / (trace * trace);
    }
    return total;
  };
  const double scale = std::max(s.K.trace() / m, 1e-300);
  double lo = std::log(1e-8 * scale), hi = std::log(1e2 * scale);
  const int kGrid = 61;
  double best = lo, best_value = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kGrid; ++i) {
    const double x = lo + (hi - lo) * i / (kGrid - 1);
    const double g = gcv(x);
    if (g < best_value) {
      best_value = g;
      best = x;
    }
  }
  // Golden-section refinement in the bracket around the best grid point.
  const double step = (hi - lo) / (kGrid - 1);
  double a = best - step, b = best + step;
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - phi * (b - a), x2 = a + phi * (b - a);
  double g1 = gcv(x1), g2 = gcv(x2);
  for (int it = 0; it < 40; ++it) {
    if (g1 < g2) {
      b = x2; x2 = x1; g2 = g1; x1 = b - phi * (b - a); g1 = gcv(x1);
    } else {
      a = x1; x1 = x2; g1 = g2; x2 = a + phi * (b - a); g2 = gcv(x2);
    }
  }
  const double result = std::exp(0.5 * (a + b));
  return std::isfinite(result) ? result : s.options.regularization;
}

void MarkerFitSolver::SetRegularization(double lambda) {
  if (!(lambda >= 0) || !std::isfinite(lambda)) {
    throw InvalidInputError("marker fit: regularization must be finite and >= 0");
  }
  impl_->options.regularization = lambda;
  impl_->sqrt_lambda = std::sqrt(lambda);
}

int MarkerFitSolver::num_sites() const { return impl_->m; }
int MarkerFitSolver::num_vertices() const { return impl_->nv; }
double MarkerFitSolver::kernel_radius() const { return impl_->radius; }
double MarkerFitSolver::regularization() const {
  return impl_->options.regularization;
}
const Eigen::MatrixXd& MarkerFitSolver::dense_operator() const {
  return impl_->A;
}

}  // namespace exclone::solve
