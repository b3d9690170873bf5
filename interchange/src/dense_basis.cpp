// Greedy principal motion basis with a measured error bound (dense_basis.h).
// The directions are the leading left singular vectors of D: for short
// takes the eigenvectors of the #frames×#frames Gram matrix D·Dᵀ; for long
// ones (3,000 frames of a real take: the Gram matrix and its
// eigendecomposition took ~1 min) a randomised range finder. Each one is
// re-orthogonalised
// and the weights are projections of the current residual, so the residual
// and hence the reported error are exact whatever the Gram matrix's
// rounding.
#include "exclone/interchange/dense_basis.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace exclone::interchange {
namespace {

using RowMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Max and RMS per-vertex Euclidean norm of the rows of r (#F×3V).
void VertexErrors(const RowMatrix& r, double* max_error, double* rms) {
  double worst = 0, sum = 0;
  const Eigen::Index nv = r.cols() / 3;
  for (Eigen::Index f = 0; f < r.rows(); ++f) {
    for (Eigen::Index v = 0; v < nv; ++v) {
      const double e2 = r.row(f).segment<3>(3 * v).squaredNorm();
      worst = std::max(worst, e2);
      sum += e2;
    }
  }
  *max_error = std::sqrt(worst);
  *rms = std::sqrt(sum / std::max<double>(1, double(r.rows()) * nv));
}

// Orthonormal basis (#rows×#cols) of the columns of y.
Eigen::MatrixXd Orthonormalise(const Eigen::MatrixXd& y) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(y);
  return qr.householderQ() * Eigen::MatrixXd::Identity(y.rows(), y.cols());
}

// #F×L: left singular directions of d (#F×3V), largest singular value first,
// at least `wanted` of them (fewer only if d has fewer rows or columns).
Eigen::MatrixXd LeftDirections(const RowMatrix& d, int wanted) {
  const Eigen::Index nf = d.rows();
  const Eigen::Index l = std::min<Eigen::Index>(
      {static_cast<Eigen::Index>(wanted) + 10, nf, d.cols()});
  if (nf <= 2 * l) {
    const Eigen::MatrixXd gram = d * d.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
    return eig.eigenvectors().rowwise().reverse();  // eigenvalues ascend
  }
  // Halko, Martinsson & Tropp 2011 (algorithm 4.4): the range of D·Ω for a
  // Gaussian Ω with 10 extra columns and two power iterations, then the
  // exact SVD of the small projection QᵀD. Seeded: the same take gives the
  // same file. A direction it gets slightly wrong only costs one more
  // component: the greedy loop measures the true residual.
  std::mt19937 rng(20011);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd omega(d.cols(), l);
  for (Eigen::Index j = 0; j < l; ++j) {
    for (Eigen::Index i = 0; i < d.cols(); ++i) omega(i, j) = normal(rng);
  }
  Eigen::MatrixXd q = Orthonormalise(d * omega);
  for (int it = 0; it < 2; ++it) {
    const Eigen::MatrixXd z = Orthonormalise(d.transpose() * q);
    q = Orthonormalise(d * z);
  }
  const Eigen::MatrixXd b = q.transpose() * d;  // L×3V
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(b * b.transpose());
  return q * eig.eigenvectors().rowwise().reverse();
}

}  // namespace

MorphBasis CompressMotion(const Animation& animation,
                          const Vertices& neutral,
                          double max_error,
                          int max_components) {
  const int nv = animation.num_vertices();
  const int nf = animation.num_frames();
  if (neutral.rows() != nv || nf < 1) {
    std::ostringstream os;
    os << "dense animation: " << nf << " frames of " << nv
       << " vertices for a neutral of " << neutral.rows() << " vertices";
    throw InvalidInputError(os.str());
  }
  if (!(max_error > 0) || max_components < 1) {
    throw InvalidInputError(
        "dense animation: the error tolerance and component cap must be "
        "positive");
  }
  // The displacements D, which become the residual R = D − Σ w_j b_j: one
  // #F×3V matrix, not two (a 300-frame take on a 100k-vertex target is
  // 750 MB of doubles each).
  RowMatrix residual = animation.frames.cast<double>();
  for (int v = 0; v < nv; ++v) {
    for (int c = 0; c < 3; ++c) residual.col(3 * v + c).array() -= neutral(v, c);
  }
  const int cap = std::min({max_components, nf, 3 * nv});
  const Eigen::MatrixXd directions = LeftDirections(residual, cap);

  MorphBasis out;
  std::vector<Eigen::RowVectorXd> basis;
  std::vector<Eigen::VectorXd> weights;
  double err = 0, rms = 0;
  VertexErrors(residual, &err, &rms);
  for (int k = 0; k < cap && k < directions.cols() && err > max_error; ++k) {
    const Eigen::VectorXd u = directions.col(k);
    // uᵀ D = uᵀ R + Σ_j (u·w_j) b_j.
    Eigen::RowVectorXd b = u.transpose() * residual;
    for (std::size_t j = 0; j < basis.size(); ++j) b += u.dot(weights[j]) * basis[j];
    for (const auto& prev : basis) b -= b.dot(prev) * prev;
    const double norm = b.norm();
    if (!(norm > 1e-12)) break;  // the motion has no further directions
    b /= norm;
    // Store b as float and project onto the stored value so the measured
    // residual is the one a glTF reader reproduces.
    b = b.cast<float>().cast<double>();
    const Eigen::VectorXd w = (residual * b.transpose() / b.squaredNorm())
                                  .cast<float>()
                                  .cast<double>();
    residual.noalias() -= w * b;
    basis.push_back(b);
    weights.push_back(w);
    VertexErrors(residual, &err, &rms);
  }
  const int K = static_cast<int>(basis.size());
  out.basis.resize(K, 3 * nv);
  out.weights.resize(nf, K);
  for (int k = 0; k < K; ++k) {
    out.basis.row(k) = basis[k].cast<float>();
    out.weights.col(k) = weights[k].cast<float>();
  }
  out.max_error = err;
  out.rms_error = rms;
  out.met_tolerance = err <= max_error;
  return out;
}

}  // namespace exclone::interchange
