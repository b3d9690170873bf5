#include "exclone/core/transform.h"

#include <Eigen/SVD>

#include "exclone/core/errors.h"

namespace exclone {

Vertices Rigid3::Apply(const Vertices& points) const {
  const Mat3 r = rotation.toRotationMatrix();
  Vertices out = points * r.transpose();
  out.rowwise() += translation.transpose();
  return out;
}

Rigid3 Rigid3::Inverse() const {
  Rigid3 inv;
  inv.rotation = rotation.conjugate();
  inv.translation = -(inv.rotation * translation);
  return inv;
}

Eigen::Matrix4d Rigid3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Rigid3 operator*(const Rigid3& a, const Rigid3& b) {
  Rigid3 c;
  c.rotation = (a.rotation * b.rotation).normalized();
  c.translation = a.rotation * b.translation + a.translation;
  return c;
}

Vertices Sim3::Apply(const Vertices& points) const {
  const Mat3 sr = scale * rotation.toRotationMatrix();
  Vertices out = points * sr.transpose();
  out.rowwise() += translation.transpose();
  return out;
}

Sim3 Sim3::Inverse() const {
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.conjugate();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

Eigen::Matrix4d Sim3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Sim3 operator*(const Sim3& a, const Sim3& b) {
  Sim3 c;
  c.scale = a.scale * b.scale;
  c.rotation = (a.rotation * b.rotation).normalized();
  c.translation = a.scale * (a.rotation * b.translation) + a.translation;
  return c;
}

Sim3 FitSimilarity(const Vertices& source, const Vertices& target,
                   const Eigen::VectorXd& weights, bool estimate_scale) {
  const Eigen::Index n = source.rows();
  if (target.rows() != n) {
    throw InvalidInputError("FitSimilarity: " + std::to_string(n) +
                            " source points but " +
                            std::to_string(target.rows()) + " target points");
  }
  if (weights.size() != 0 && weights.size() != n) {
    throw InvalidInputError("FitSimilarity: weight count differs from points");
  }
  if (!source.allFinite() || !target.allFinite() ||
      (weights.size() && !weights.allFinite())) {
    throw InvalidInputError("FitSimilarity: non-finite input");
  }
  Eigen::VectorXd w = weights.size() ? weights : Eigen::VectorXd::Ones(n);
  if ((w.array() < 0).any()) {
    throw InvalidInputError("FitSimilarity: negative weight");
  }
  if ((w.array() > 0).count() < 3) {
    throw InvalidInputError("FitSimilarity: fewer than 3 weighted points");
  }
  const double wsum = w.sum();
  const Vec3 mu_s = (source.transpose() * w) / wsum;
  const Vec3 mu_t = (target.transpose() * w) / wsum;
  const Eigen::MatrixXd s_c = source.rowwise() - mu_s.transpose();
  const Eigen::MatrixXd t_c = target.rowwise() - mu_t.transpose();
  const Mat3 cov = (t_c.transpose() * w.asDiagonal() * s_c) / wsum;
  const double var_s = (s_c.array().square().rowwise().sum() * w.array()).sum() /
                       wsum;
  Eigen::JacobiSVD<Mat3> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  // Collinear points leave two singular values ~0: the rotation about the
  // line is undetermined.
  if (!(var_s > 0) || sv[1] <= 1e-12 * std::max(sv[0], 1e-300)) {
    throw InvalidInputError(
        "FitSimilarity: the points are collinear or coincident");
  }
  Mat3 d = Mat3::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) {
    d(2, 2) = -1;
  }
  const Mat3 r = svd.matrixU() * d * svd.matrixV().transpose();
  Sim3 out;
  out.scale = estimate_scale ? (sv.asDiagonal() * d).trace() / var_s : 1.0;
  out.rotation = Eigen::Quaterniond(r).normalized();
  out.translation = mu_t - out.scale * (r * mu_s);
  return out;
}

Rigid3 FitRigid(const Vertices& source, const Vertices& target,
                const Eigen::VectorXd& weights) {
  const Sim3 s = FitSimilarity(source, target, weights, false);
  Rigid3 r;
  r.rotation = s.rotation;
  r.translation = s.translation;
  return r;
}

}  // namespace exclone
