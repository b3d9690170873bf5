// Greedy principal motion basis with a measured error bound (dense_basis.h).
// The directions come from the eigenvectors of the #frames×#frames Gram
// matrix D·Dᵀ (cheap: #frames ≪ 3·#V), but each one is re-orthogonalised
// and the weights are projections of the current residual, so the residual
// and hence the reported error are exact whatever the Gram matrix's
// rounding.
#include "exclone/interchange/dense_basis.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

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
  RowMatrix d = animation.frames.cast<double>();
  for (int v = 0; v < nv; ++v) {
    for (int c = 0; c < 3; ++c) d.col(3 * v + c).array() -= neutral(v, c);
  }
  const Eigen::MatrixXd gram = d * d.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(gram);
  const int cap = std::min({max_components, nf, 3 * nv});

  MorphBasis out;
  std::vector<Eigen::RowVectorXd> basis;
  std::vector<Eigen::VectorXd> weights;
  RowMatrix residual = d;
  double err = 0, rms = 0;
  VertexErrors(residual, &err, &rms);
  for (int k = 0; k < cap && err > max_error; ++k) {
    // Eigenvalues ascend: take them from the top.
    const Eigen::VectorXd u = eig.eigenvectors().col(nf - 1 - k);
    Eigen::RowVectorXd b = u.transpose() * d;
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
