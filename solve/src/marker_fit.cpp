// Per-frame sparse-to-dense marker fit (see marker_fit.h for the model).
#include "exclone/solve/marker_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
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
  if (!std::isfinite(pin_distance)) return fail("pin_distance must be finite");
  if (!(pin_distance_factor > 0)) return fail("pin_distance_factor must be > 0");
  if (!(membrane >= 0) || !std::isfinite(membrane)) return fail("membrane must be >= 0");
  if (!(corner_join_fraction >= 0 && corner_join_fraction < 0.5)) {
    return fail("corner_join_fraction must be in [0, 0.5)");
  }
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
  if (!(outlier_threshold_mm >= 0) || !std::isfinite(outlier_threshold_mm)) {
    return fail("outlier_threshold_mm must be finite and >= 0");
  }
  if (min_markers < 1) return fail("min_markers must be >= 1");
  if (rotation_neighbours < 2) return fail("rotation_neighbours must be >= 2");
  return true;
}

namespace {

// Boundary loops of a triangle mesh (edges used by one triangle), as vertex
// cycles; vertices where the boundary is not manifold end a walk.
std::vector<std::vector<int>> BoundaryLoops(const Triangles& T, int nv) {
  std::map<std::pair<int, int>, int> uses;
  for (int t = 0; t < T.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int a = T(t, k), b = T(t, (k + 1) % 3);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::vector<std::vector<int>> next(nv);
  for (const auto& [e, n] : uses) {
    if (n != 1) continue;
    next[e.first].push_back(e.second);
    next[e.second].push_back(e.first);
  }
  std::vector<char> seen(nv, 0);
  std::vector<std::vector<int>> loops;
  for (int v = 0; v < nv; ++v) {
    if (seen[v] || next[v].size() != 2) continue;
    std::vector<int> loop = {v};
    seen[v] = 1;
    int prev = v, cur = next[v][0];
    while (cur != v && !seen[cur] && next[cur].size() == 2) {
      loop.push_back(cur);
      seen[cur] = 1;
      const int n = next[cur][0] == prev ? next[cur][1] : next[cur][0];
      prev = cur;
      cur = n;
    }
    if (cur == v && loop.size() >= 8) loops.push_back(loop);
  }
  return loops;
}

}  // namespace

std::vector<std::pair<int, int>> SlitCornerPairs(const Triangles& T,
                                                 const Vertices& X,
                                                 double fraction) {
  std::vector<std::pair<int, int>> pairs;
  for (const std::vector<int>& loop : BoundaryLoops(T, static_cast<int>(X.rows()))) {
    const int n = static_cast<int>(loop.size());
    // Corners: the two loop vertices farthest apart (mouth corners, canthi).
    int ia = 0, ib = 0;
    double best = -1;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        const double d = (X.row(loop[i]) - X.row(loop[j])).squaredNorm();
        if (d > best) {
          best = d;
          ia = i;
          ib = j;
        }
      }
    }
    // The two sides from corner a to corner b, with arc length from a.
    std::vector<int> side[2];
    for (int i = ia; i != ib; i = (i + 1) % n) side[0].push_back(loop[i]);
    side[0].push_back(loop[ib]);
    for (int i = ia; i != ib; i = (i + n - 1) % n) side[1].push_back(loop[i]);
    side[1].push_back(loop[ib]);
    std::vector<double> arc[2];
    for (int k = 0; k < 2; ++k) {
      arc[k].push_back(0);
      for (std::size_t i = 1; i < side[k].size(); ++i) {
        arc[k].push_back(arc[k].back() +
                         (X.row(side[k][i]) - X.row(side[k][i - 1])).norm());
      }
    }
    const double len0 = arc[0].back(), len1 = arc[1].back();
    // Pair vertices at the same relative arc from either corner, within
    // `fraction` of the side's length, where the sides are close (gap below
    // 2.5× the arc from the corner and 15 % of the corner-to-corner width).
    for (std::size_t i = 1; i + 1 < side[0].size(); ++i) {
      const double t = arc[0][i] / len0;
      const double from_corner = std::min(t, 1 - t);
      if (from_corner > fraction) continue;
      std::size_t best_j = 1;
      double best_dt = 1e300;
      for (std::size_t j = 1; j + 1 < side[1].size(); ++j) {
        const double dt = std::abs(arc[1][j] / len1 - t);
        if (dt < best_dt) {
          best_dt = dt;
          best_j = j;
        }
      }
      const int a = side[0][i], b = side[1][best_j];
      const double gap = (X.row(a) - X.row(b)).norm();
      if (gap < 2.5 * from_corner * len0 && gap < 0.15 * std::sqrt(best)) {
        pairs.emplace_back(a, b);
      }
    }
  }
  return pairs;
}

struct MarkerFitSolver::Impl {
  MarkerFitOptions options;
  int m = 0;
  int nv = 0;
  double radius = 0;
  Eigen::VectorXd weights;
  Mat3 source_from_head;
  Eigen::MatrixXd K;        // M×M kernel between sites (kRbf)
  Eigen::MatrixXd P;        // M×M smoothness matrix S of the header
  Eigen::MatrixXd A;        // #V×M dense operator
  int num_pinned = 0;
  // First-order interpolation (options.first_order): site and vertex
  // positions in the head frame (mm, centred), and per site its
  // neighbourhood (site ids, Kabsch weights).
  Eigen::MatrixXd site_head;    // M×3
  Eigen::MatrixXd vertex_head;  // #V×3
  std::vector<std::vector<std::pair<int, double>>> neighbourhood;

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
  void BuildRbf(const Mesh& source, const Eigen::MatrixXd& D_sites,
                const Eigen::MatrixXd& D_vertices);
  void BuildBiharmonic(const Mesh& source, const std::vector<SurfacePoint>& sites,
                       const Eigen::MatrixXd& D_vertices, double median_nn);
  void BuildProblem();
  void BuildFirstOrder(const Mesh& source, const Vertices& site_pos,
                       const Eigen::MatrixXd& D_sites);
  Vertices FirstOrderField(const Vertices& U) const;
  std::vector<int> LeaveOneOutOutliers() const;
};

// A marker the smooth field of the others cannot come near (a swap, a
// ghost) is dropped before the fit: the robust loss alone cannot do it, as
// the field interpolates any single marker with a small residual. With the
// smoothness uᵀSu over the visible markers (invisible ones eliminated: the
// Schur complement H = S_vv − S_vi S_ii⁻¹ S_iv), the value the others
// predict for marker k is the minimiser over u_k alone, so its
// leave-one-out residual is (H δ)_k / H_kk. The worst marker above the
// threshold goes, and the test repeats.
std::vector<int> MarkerFitSolver::Impl::LeaveOneOutOutliers() const {
  std::vector<int> out;
  std::vector<char> on(m, 0);
  for (int j = 0; j < m; ++j) on[j] = visible[j];
  const double limit = options.outlier_threshold_mm;
  for (;;) {
    std::vector<int> vis, inv;
    for (int j = 0; j < m; ++j) (on[j] ? vis : inv).push_back(j);
    if (static_cast<int>(vis.size()) <= std::max(options.min_markers, 3)) break;
    const int nvis = static_cast<int>(vis.size()), ninv = static_cast<int>(inv.size());
    Eigen::MatrixXd H(nvis, nvis);
    for (int a = 0; a < nvis; ++a) {
      for (int b = 0; b < nvis; ++b) H(a, b) = P(vis[a], vis[b]);
    }
    if (ninv > 0) {
      Eigen::MatrixXd Sii(ninv, ninv), Svi(nvis, ninv);
      for (int a = 0; a < ninv; ++a) {
        for (int b = 0; b < ninv; ++b) Sii(a, b) = P(inv[a], inv[b]);
        Sii(a, a) += 1e-12 * std::max(1.0, P.diagonal().mean());
      }
      for (int a = 0; a < nvis; ++a) {
        for (int b = 0; b < ninv; ++b) Svi(a, b) = P(vis[a], inv[b]);
      }
      H -= Svi * Sii.ldlt().solve(Svi.transpose());
    }
    Eigen::MatrixXd delta(nvis, 3);
    for (int a = 0; a < nvis; ++a) {
      for (int c = 0; c < 3; ++c) delta(a, c) = targets[3 * vis[a] + c];
    }
    const Eigen::MatrixXd r = H * delta;
    int worst = -1;
    double worst_norm = limit;
    for (int a = 0; a < nvis; ++a) {
      if (!(H(a, a) > 0)) continue;
      const double e = r.row(a).norm() / H(a, a);
      if (e > worst_norm) {
        worst_norm = e;
        worst = a;
      }
    }
    if (worst < 0) break;
    on[vis[worst]] = 0;
    out.push_back(vis[worst]);
  }
  return out;
}

void MarkerFitSolver::Impl::BuildKernels(const Mesh& source,
                                         const std::vector<SurfacePoint>& sites) {
  const MeshTopology& topo = source.topology;
  const Vertices& P_mesh = source.positions;
  Vertices site_pos(m, 3);
  for (int j = 0; j < m; ++j) {
    site_pos.row(j) = Evaluate(topo, P_mesh, sites[j]).transpose();
  }
  // Site-to-site distances first (unbounded), they fix the kernel radius.
  Eigen::MatrixXd D_sites;
  Eigen::MatrixXd D_vertices;
  if (options.distance == KernelDistance::kSurface ||
      options.interpolation == Interpolation::kBiharmonic) {
    D_vertices = SurfaceDistancesToVertices(topo, P_mesh, sites);
    D_sites = SurfaceDistancesBetween(topo, P_mesh, sites, D_vertices);
  } else {
    D_sites.resize(m, m);
    D_vertices.resize(nv, m);
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < m; ++i) {
        D_sites(i, j) = (site_pos.row(i) - site_pos.row(j)).norm();
      }
      for (int v = 0; v < nv; ++v) {
        D_vertices(v, j) = (P_mesh.row(v) - site_pos.row(j)).norm();
      }
    }
  }
  // Median distance from each site to its nearest other site: the scale of
  // the marker layout, from which the default radius and pin distance come.
  std::vector<double> nearest;
  for (int j = 0; j < m; ++j) {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) {
      if (i != j && D_sites(i, j) > 1e-12) best = std::min(best, D_sites(i, j));
    }
    if (std::isfinite(best)) nearest.push_back(best);
  }
  double median_nn = 0.1 * (P_mesh.colwise().maxCoeff() - P_mesh.colwise().minCoeff()).norm();
  if (!nearest.empty()) {
    std::nth_element(nearest.begin(), nearest.begin() + nearest.size() / 2,
                     nearest.end());
    median_nn = nearest[nearest.size() / 2];
  }
  if (options.interpolation == Interpolation::kRbf) {
    radius = options.kernel_radius > 0 ? options.kernel_radius
                                       : options.kernel_radius_factor * median_nn;
    BuildRbf(source, D_sites, D_vertices);
  } else {
    BuildBiharmonic(source, sites, D_vertices, median_nn);
  }
  if (options.first_order) BuildFirstOrder(source, site_pos, D_sites);
  // Normalise S to trace M so λ is comparable across meshes, units and
  // interpolations (λ = 1: smoothness and data weigh alike on average).
  P *= m / std::max(P.trace(), 1e-300);
  // S = FᵀF for the smoothness functor, from S's eigen-decomposition
  // (S is only semidefinite for the thin shell without pinned vertices).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P);
  const Eigen::VectorXd mu = eig.eigenvalues().cwiseMax(0.0);
  const Eigen::MatrixXd F = mu.cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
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
  problem->AddResidualBlock(SmoothnessCost::Create(F, &sqrt_lambda),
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

void MarkerFitSolver::Impl::BuildRbf(const Mesh& source,
                                     const Eigen::MatrixXd& D_sites,
                                     const Eigen::MatrixXd& D_vertices) {
  (void)source;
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
  P = llt.solve(Eigen::MatrixXd::Identity(m, m));
  Eigen::MatrixXd G(nv, m);
  for (int v = 0; v < nv; ++v) {
    for (int j = 0; j < m; ++j) {
      const double d = D_vertices(v, j);
      G(v, j) = (compact && !(d <= cutoff)) ? 0.0 : Phi(d);
    }
  }
  A = G * P;
}

// Positions in the head frame (the inverse of source_from_head, centred on
// the sites: only differences x − b_j enter) and each site's neighbourhood:
// itself and its nearest sites by surface distance, Gaussian weights on the
// distance with the farthest neighbour's distance as width.
void MarkerFitSolver::Impl::BuildFirstOrder(const Mesh& source,
                                            const Vertices& site_pos,
                                            const Eigen::MatrixXd& D_sites) {
  const Mat3 head_from_source = source_from_head.inverse();
  const Eigen::RowVector3d centre = site_pos.colwise().mean();
  site_head = (site_pos.rowwise() - centre) * head_from_source.transpose();
  vertex_head =
      (source.positions.rowwise() - centre) * head_from_source.transpose();
  const int k = std::min(options.rotation_neighbours, m - 1);
  neighbourhood.assign(m, {});
  for (int j = 0; j < m; ++j) {
    std::vector<std::pair<double, int>> by_distance;
    for (int i = 0; i < m; ++i) {
      if (i != j && std::isfinite(D_sites(i, j))) {
        by_distance.emplace_back(D_sites(i, j), i);
      }
    }
    std::sort(by_distance.begin(), by_distance.end());
    if (static_cast<int>(by_distance.size()) > k) by_distance.resize(k);
    const double width = by_distance.empty() ? 1.0 : by_distance.back().first;
    neighbourhood[j].emplace_back(j, 1.0);
    for (const auto& [dist, i] : by_distance) {
      const double r = dist / std::max(width, 1e-300);
      neighbourhood[j].emplace_back(i, std::exp(-r * r));
    }
  }
}

// d = Σ_j A_j(x) [u_j + G_j (x − b_j)], G_j = R_j − I, evaluated as one
// dense product A [C | G⁰ | G¹ | G²] (#V×12) with C_j = u_j − G_j b_j and
// Gᵇ_j = column b of G_j, then d_v = (AC)_v + Σ_b x_vb (AGᵇ)_v.
Vertices MarkerFitSolver::Impl::FirstOrderField(const Vertices& U) const {
  Eigen::MatrixXd coeff(m, 12);
  for (int j = 0; j < m; ++j) {
    // Kabsch: the rotation taking the neighbourhood's neutral sites to
    // their displaced positions (weighted, centred).
    Vec3 c0 = Vec3::Zero(), c1 = Vec3::Zero();
    double wsum = 0;
    for (const auto& [i, w] : neighbourhood[j]) {
      c0 += w * site_head.row(i).transpose();
      c1 += w * (site_head.row(i) + U.row(i)).transpose();
      wsum += w;
    }
    c0 /= wsum;
    c1 /= wsum;
    Mat3 cov = Mat3::Zero();
    for (const auto& [i, w] : neighbourhood[j]) {
      cov += w * ((site_head.row(i) + U.row(i)).transpose() - c1) *
             (site_head.row(i).transpose() - c0).transpose();
    }
    Eigen::JacobiSVD<Mat3> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 flip = Mat3::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) {
      flip(2, 2) = -1;
    }
    const Mat3 G = svd.matrixU() * flip * svd.matrixV().transpose() -
                   Mat3::Identity();
    const Vec3 cj = U.row(j).transpose() - G * site_head.row(j).transpose();
    coeff.block<1, 3>(j, 0) = cj.transpose();
    for (int b = 0; b < 3; ++b) coeff.block<1, 3>(j, 3 + 3 * b) = G.col(b).transpose();
  }
  const Eigen::MatrixXd Y = A * coeff;
  Vertices d = Y.leftCols<3>();
  for (int b = 0; b < 3; ++b) {
    d += vertex_head.col(b).asDiagonal() * Y.middleCols<3>(3 + 3 * b);
  }
  return d;
}

// Thin-shell interpolation: minimise dᵀ Q d, Q = L M⁻¹ L, subject (by a
// stiff penalty w) to the site constraints C d = u, with far vertices held
// at zero. The columns of A are the responses to unit site values:
//   (Q_FF + w C_Fᵀ C_F) A_F = w C_Fᵀ,  A_pinned = 0,
// and the smoothness of site values u is uᵀ (A_Fᵀ Q_FF A_F) u.
void MarkerFitSolver::Impl::BuildBiharmonic(
    const Mesh& source, const std::vector<SurfacePoint>& sites,
    const Eigen::MatrixXd& D_vertices, double median_nn) {
  using Sparse = Eigen::SparseMatrix<double>;
  using Triplet = Eigen::Triplet<double>;
  const Triangles& T = source.topology.triangles();
  const Vertices& X = source.positions;
  radius = 0;
  // Cotangent Laplacian (negative semidefinite) and lumped mass.
  std::vector<Triplet> lt;
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(nv);
  for (int t = 0; t < T.rows(); ++t) {
    const int i[3] = {T(t, 0), T(t, 1), T(t, 2)};
    const Vec3 p[3] = {X.row(i[0]).transpose(), X.row(i[1]).transpose(),
                       X.row(i[2]).transpose()};
    const double area2 = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    for (int k = 0; k < 3; ++k) mass[i[k]] += area2 / 6.0;
    for (int k = 0; k < 3; ++k) {
      // The angle at corner k faces the edge (k+1, k+2).
      const Vec3 a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
      const double cot = a.dot(b) / std::max(a.cross(b).norm(), 1e-12);
      const double w = 0.5 * cot;
      const int u = i[(k + 1) % 3], v = i[(k + 2) % 3];
      lt.emplace_back(u, v, w);
      lt.emplace_back(v, u, w);
      lt.emplace_back(u, u, -w);
      lt.emplace_back(v, v, -w);
    }
  }
  if (options.corner_join_fraction > 0) {
    double mean_w = 0;
    int count = 0;
    for (const Triplet& t : lt) {
      if (t.row() != t.col()) {
        mean_w += std::abs(t.value());
        ++count;
      }
    }
    mean_w = count ? mean_w / count : 1.0;
    for (const auto& [a, b] : SlitCornerPairs(T, X, options.corner_join_fraction)) {
      lt.emplace_back(a, b, mean_w);
      lt.emplace_back(b, a, mean_w);
      lt.emplace_back(a, a, -mean_w);
      lt.emplace_back(b, b, -mean_w);
    }
  }
  Sparse L(nv, nv);
  L.setFromTriplets(lt.begin(), lt.end());
  const double mean_mass = std::max(mass.mean(), 1e-300);
  Eigen::VectorXd inv_mass(nv);
  for (int v = 0; v < nv; ++v) {
    inv_mass[v] = 1.0 / std::max(mass[v], 1e-6 * mean_mass);
  }
  Sparse Q = L * inv_mass.asDiagonal() * L;
  if (options.membrane > 0) {
    // Scale −L to Q's diagonal so `membrane` is a relative weight.
    const double q = Q.diagonal().mean(), l = -L.diagonal().mean();
    Q = Q - (options.membrane * q / std::max(l, 1e-300)) * L;
  }
  // Pinned: vertices far from every site, and vertices in no triangle.
  const double pin = options.pin_distance > 0
                         ? options.pin_distance
                         : options.pin_distance_factor * median_nn;
  std::vector<int> free_index(nv, -1);
  int nfree = 0;
  for (int v = 0; v < nv; ++v) {
    const bool used = mass[v] > 0;
    const double d = D_vertices.row(v).minCoeff();
    if (used && d <= pin) free_index[v] = nfree++;
  }
  num_pinned = nv - nfree;
  std::vector<Triplet> qt;
  for (int k = 0; k < Q.outerSize(); ++k) {
    for (Sparse::InnerIterator it(Q, k); it; ++it) {
      const int r = free_index[it.row()], c = free_index[it.col()];
      if (r >= 0 && c >= 0) qt.emplace_back(r, c, it.value());
    }
  }
  Sparse Qff(nfree, nfree);
  Qff.setFromTriplets(qt.begin(), qt.end());
  double diag = 0;
  for (int k = 0; k < nfree; ++k) diag += Qff.coeff(k, k);
  const double w = 1e6 * std::max(diag / std::max(nfree, 1), 1e-300);
  std::vector<Triplet> ct;
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 3; ++c) {
      const int v = T(sites[j].triangle.value(), c);
      if (free_index[v] >= 0 && sites[j].barycentric[c] != 0.0) {
        ct.emplace_back(j, free_index[v], sites[j].barycentric[c]);
      }
    }
  }
  Sparse C(m, nfree);
  C.setFromTriplets(ct.begin(), ct.end());
  const Sparse system = Qff + w * Sparse(C.transpose() * C);
  Eigen::SimplicialLDLT<Sparse> ldlt(system);
  if (ldlt.info() != Eigen::Success) {
    throw SolverError("marker fit: the thin-shell system cannot be factored");
  }
  const Eigen::MatrixXd rhs = w * Eigen::MatrixXd(C.transpose());
  const Eigen::MatrixXd Af = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !Af.allFinite()) {
    throw SolverError("marker fit: the thin-shell solve failed");
  }
  A = Eigen::MatrixXd::Zero(nv, m);
  for (int v = 0; v < nv; ++v) {
    if (free_index[v] >= 0) A.row(v) = Af.row(free_index[v]);
  }
  P = Af.transpose() * (Qff * Af);
  P = 0.5 * (P + P.transpose()).eval();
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
  std::vector<int> outliers;
  if (s.options.outlier_threshold_mm > 0) {
    outliers = s.LeaveOneOutOutliers();
    for (int j : outliers) {
      s.visible[j] = false;
      d[j] = 0.0;
      --fit.num_markers;
    }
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
  Eigen::MatrixXd H = lambda * s.P;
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
    H.diagonal().array() += 1e-9 * std::max(1.0, s.P.diagonal().mean());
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
  fit.outliers = outliers;
  // Dense product: (#V×M)(M×3) in head mm, then into mesh units.
  if (s.options.first_order) {
    fit.displacements =
        s.FirstOrderField(fit.site_values) * s.source_from_head.transpose();
  } else {
    fit.displacements = (s.A * fit.site_values) * s.source_from_head.transpose();
  }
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
  // S = Q diag(μ) Qᵀ: the hat matrix H(λ) = (I + λS)⁻¹ has eigenvalues
  // 1/(1 + λμ_k), so for ỹ = Qᵀy, with r_k = λμ_k/(1 + λμ_k),
  //   GCV(λ) = M ‖(I − H)y‖² / tr(I − H)² = M Σ_k (r_k ỹ_k)² / (Σ_k r_k)².
  // (For an RBF, S = K⁻¹ and this is the usual K(K + λI)⁻¹ form.) Summed
  // over coordinates and frames: one λ for the whole take.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(s.P);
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
    const Eigen::ArrayXd shrink =
        (lambda * ev.array()) / (1.0 + lambda * ev.array());
    const double trace = std::max(shrink.sum(), 1e-300);
    double total = 0;
    for (const Eigen::VectorXd& y : projected) {
      total += m * (shrink * y.array()).square().sum() / (trace * trace);
    }
    return total;
  };
  const double scale = m / std::max(s.P.trace(), 1e-300);
  double lo = std::log(1e-12 * scale), hi = std::log(1e2 * scale);
  const int kGrid = 71;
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
