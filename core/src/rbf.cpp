// RBF interpolation and the paper's GCV ridge regression (Noh & Neumann
// 2001 §2.1.1, eqs 4–9, after Orr 1996).
#include "exclone/core/rbf.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include "exclone/core/errors.h"

namespace exclone {
namespace {

constexpr int kAffineTerms = 4;

Eigen::MatrixXd PolynomialMatrix(const Vertices& x) {
  Eigen::MatrixXd p(x.rows(), kAffineTerms);
  p.col(0).setOnes();
  p.rightCols<3>() = x;
  return p;
}

}  // namespace

bool RbfOptions::Check(std::string* why) const {
  std::string msg;
  if (lambda < 0 || !std::isfinite(lambda)) msg = "lambda must be >= 0";
  else if (gcv && fit != RbfFit::kRidgeRegression)
    msg = "gcv needs fit = kRidgeRegression";
  else if (gcv_tolerance <= 0) msg = "gcv_tolerance must be > 0";
  else if (gcv_max_iterations < 1) msg = "gcv_max_iterations must be >= 1";
  else if (!affine && (kernel == RbfKernel::kLinear ||
                       kernel == RbfKernel::kCubic ||
                       kernel == RbfKernel::kThinPlate))
    msg = "polyharmonic kernels need the affine term";
  if (msg.empty()) return true;
  if (why) *why = msg;
  return false;
}

double RbfKernelValue(RbfKernel kernel, double r, double s) {
  switch (kernel) {
    case RbfKernel::kMultiquadric:
      return std::sqrt(r * r + s * s);
    case RbfKernel::kInverseMultiquadric:
      return 1.0 / std::sqrt(r * r + s * s);
    case RbfKernel::kGaussian:
      return std::exp(-r * r / (2.0 * s * s));
    case RbfKernel::kThinPlate:
      return r > 0 ? r * r * std::log(r) : 0.0;
    case RbfKernel::kLinear:
      return r;
    case RbfKernel::kCubic:
      return r * r * r;
  }
  return 0.0;
}

Eigen::VectorXd NearestNeighbourDistances(const Vertices& centres) {
  const Eigen::Index n = centres.rows();
  Eigen::VectorXd s = Eigen::VectorXd::Constant(
      n, std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double d = (centres.row(i) - centres.row(j)).norm();
      s[i] = std::min(s[i], d);
      s[j] = std::min(s[j], d);
    }
  if (n == 1) s[0] = 1.0;
  return s;
}

GcvResult RidgeRegressionGcv(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                             double initial_lambda, double tolerance,
                             int max_iterations, bool estimate_lambda) {
  const Eigen::Index p = H.rows();
  if (y.size() != p) throw InvalidInputError("RidgeRegressionGcv: size mismatch");
  if (p == 0) throw InvalidInputError("RidgeRegressionGcv: no data");
  // Eigen-decomposition of HHᵀ (p×p): eigenvalues u_i, eigenvectors U.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H * H.transpose());
  if (eig.info() != Eigen::Success)
    throw SolverError("RidgeRegressionGcv: eigen-decomposition failed");
  const Eigen::VectorXd u = eig.eigenvalues().cwiseMax(0.0);
  const Eigen::VectorXd z = eig.eigenvectors().transpose() * y;  // z_i = yᵀu_i
  const double u_mean = std::max(u.mean(), 1e-300);
  double lambda = initial_lambda > 0 ? initial_lambda : 1e-4 * u_mean;
  const double lambda_floor = 1e-14 * u.maxCoeff() + 1e-300;

  auto evaluate = [&](double lam, double* eta, double* ete, double* wAw,
                      double* n_minus_gamma) {
    *eta = *ete = *wAw = *n_minus_gamma = 0;
    for (Eigen::Index i = 0; i < p; ++i) {
      const double d = u[i] + lam;
      *eta += u[i] / (d * d);                             // (6)
      *ete += lam * lam * z[i] * z[i] / (d * d);          // (7)
      *wAw += u[i] * z[i] * z[i] / (d * d * d);           // (8)
      *n_minus_gamma += lam / d;                          // (9)
    }
    return *n_minus_gamma > 0
               ? double(p) * (*ete) / (*n_minus_gamma * *n_minus_gamma)  // (4)
               : std::numeric_limits<double>::infinity();
  };

  GcvResult r;
  double eta, ete, wAw, nmg;
  double gcv = evaluate(lambda, &eta, &ete, &wAw, &nmg);
  if (estimate_lambda) {
    for (int it = 0; it < max_iterations; ++it) {
      if (!(wAw > 0) || !(nmg > 0)) break;
      double next = eta * ete / (nmg * wAw);                // (5)
      if (!std::isfinite(next)) break;
      next = std::max(next, lambda_floor);
      double eta2, ete2, wAw2, nmg2;
      const double gcv2 = evaluate(next, &eta2, &ete2, &wAw2, &nmg2);
      r.iterations = it + 1;
      const double change = std::abs(gcv2 - gcv);
      lambda = next;
      eta = eta2, ete = ete2, wAw = wAw2, nmg = nmg2;
      gcv = gcv2;
      if (change < tolerance || change <= 1e-12 * std::abs(gcv)) break;
    }
  }
  r.lambda = lambda;
  r.gcv = gcv;
  // w = Hᵀ (HHᵀ + λI)⁻¹ y = (HᵀH + λI)⁻¹ Hᵀ y.
  const Eigen::VectorXd c =
      eig.eigenvectors() * (z.array() / (u.array() + lambda)).matrix();
  r.weights = H.transpose() * c;
  return r;
}

RbfInterpolant RbfInterpolant::Fit(const Vertices& centres,
                                   const Eigen::MatrixXd& values,
                                   const RbfOptions& options,
                                   RbfFitSummary* summary) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("RBF options: " + why);
  const Eigen::Index n = centres.rows();
  if (values.rows() != n) {
    std::ostringstream os;
    os << "RBF fit: " << n << " centres but " << values.rows() << " values";
    throw InvalidInputError(os.str());
  }
  if (!centres.allFinite() || !values.allFinite())
    throw InvalidInputError("RBF fit: non-finite centres or values");
  const int k = options.affine ? kAffineTerms : 0;
  if (n < std::max(1, k)) {
    std::ostringstream os;
    os << "RBF fit: " << n << " centres, at least " << std::max(1, k)
       << " needed";
    throw InvalidInputError(os.str());
  }
  const Eigen::VectorXd nn = NearestNeighbourDistances(centres);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(nn[i] > 0)) {
      std::ostringstream os;
      os << "RBF fit: centre " << i << " is duplicated (two centres at ("
         << centres.row(i) << "))";
      throw InvalidInputError(os.str());
    }
  }

  RbfInterpolant rbf;
  rbf.options_ = options;
  rbf.centres_ = centres;
  rbf.shapes_ = options.shape > 0 ? Eigen::VectorXd::Constant(n, options.shape)
                                  : nn;
  Eigen::MatrixXd phi(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      phi(i, j) = RbfKernelValue(options.kernel,
                                 (centres.row(i) - centres.row(j)).norm(),
                                 rbf.shapes_[j]);

  Eigen::MatrixXd P;
  if (k) {
    P = PolynomialMatrix(centres);
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(P);
    qr.setThreshold(1e-10);
    if (qr.rank() < k) {
      throw SolverError(
          "RBF fit: the centres are coplanar, so the affine term is "
          "undetermined (add a landmark off the plane or disable the affine "
          "term)");
    }
  }

  RbfFitSummary sum;
  const Eigen::Index d = values.cols();
  if (options.fit == RbfFit::kInterpolate) {
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + k, n + k);
    m.topLeftCorner(n, n) = phi;
    m.topLeftCorner(n, n).diagonal().array() += options.lambda;
    if (k) {
      m.topRightCorner(n, k) = P;
      m.bottomLeftCorner(k, n) = P.transpose();
    }
    Eigen::FullPivLU<Eigen::MatrixXd> lu(m);
    lu.setThreshold(1e-12);
    if (!lu.isInvertible()) {
      throw SolverError(
          "RBF fit: singular system (nearly duplicated centres?)");
    }
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + k, n);
    rhs.topRows(n).setIdentity();
    rbf.values_to_weights_ = lu.solve(rhs);
    rbf.weights_ = rbf.values_to_weights_ * values;
    sum.lambda.assign(d, options.lambda);
  } else {
    rbf.weights_.setZero(n + k, d);
    Eigen::MatrixXd H = phi, Q2;
    if (k) {
      // Project out the affine part: minimise ‖Q2ᵀ(y − Φw)‖² + λ‖w‖².
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(P);
      const Eigen::MatrixXd q = qr.householderQ() *
                                Eigen::MatrixXd::Identity(n, n);
      Q2 = q.rightCols(n - k);
      H = Q2.transpose() * phi;
    }
    for (Eigen::Index c = 0; c < d; ++c) {
      const Eigen::VectorXd y =
          k ? Eigen::VectorXd(Q2.transpose() * values.col(c))
            : Eigen::VectorXd(values.col(c));
      GcvResult g;
      if (H.rows() == 0) {
        g.weights = Eigen::VectorXd::Zero(n);
        g.lambda = options.lambda;
      } else {
        g = RidgeRegressionGcv(H, y, options.lambda, options.gcv_tolerance,
                               options.gcv_max_iterations, options.gcv);
      }
      rbf.weights_.col(c).head(n) = g.weights;
      if (k) {
        const Eigen::VectorXd rest = values.col(c) - phi * g.weights;
        rbf.weights_.col(c).tail(k) = P.colPivHouseholderQr().solve(rest);
      }
      sum.lambda.push_back(g.lambda);
      sum.gcv.push_back(g.gcv);
      sum.iterations.push_back(g.iterations);
    }
  }
  const Eigen::MatrixXd fitted = rbf.Evaluate(centres);
  sum.max_training_residual =
      n ? (fitted - values).cwiseAbs().maxCoeff() : 0.0;
  if (!rbf.weights_.allFinite())
    throw SolverError("RBF fit: non-finite weights (ill-conditioned system)");
  if (summary) *summary = std::move(sum);
  return rbf;
}

Eigen::RowVectorXd RbfInterpolant::Basis(const Vec3& x) const {
  const Eigen::Index n = centres_.rows();
  const int k = options_.affine ? kAffineTerms : 0;
  Eigen::RowVectorXd b(n + k);
  for (Eigen::Index j = 0; j < n; ++j)
    b[j] = RbfKernelValue(options_.kernel,
                          (x - centres_.row(j).transpose()).norm(), shapes_[j]);
  if (k) b.tail<4>() << 1.0, x.x(), x.y(), x.z();
  return b;
}

Eigen::MatrixXd RbfInterpolant::Evaluate(const Vertices& points) const {
  Eigen::MatrixXd out(points.rows(), weights_.cols());
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    out.row(i) = Basis(points.row(i).transpose()) * weights_;
  return out;
}

Eigen::MatrixXd RbfInterpolant::OperatorAt(const Vertices& points) const {
  if (options_.fit != RbfFit::kInterpolate) {
    throw InvalidInputError(
        "RbfInterpolant::OperatorAt needs fit = kInterpolate (GCV ridge fits "
        "are not one linear map for all outputs)");
  }
  Eigen::MatrixXd basis(points.rows(), values_to_weights_.rows());
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    basis.row(i) = Basis(points.row(i).transpose());
  return basis * values_to_weights_;
}

}  // namespace exclone
