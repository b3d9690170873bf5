#include "exclone/clone/target_parts.h"

#include <algorithm>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "exclone/core/errors.h"

namespace exclone::clone {

const char* PartMotionName(PartMotion motion) {
  switch (motion) {
    case PartMotion::kFollow:
      return "follow";
    case PartMotion::kStill:
      return "still";
    case PartMotion::kRigid:
      return "rigid";
  }
  return "?";
}

std::optional<PartMotion> ParsePartMotion(std::string_view name) {
  for (PartMotion m : {PartMotion::kFollow, PartMotion::kStill, PartMotion::kRigid}) {
    if (name == PartMotionName(m)) return m;
  }
  return std::nullopt;
}

PartMotionRules::PartMotionRules(std::vector<Part> parts, const Vertices& target_neutral)
    : parts_(std::move(parts)) {
  const int n = static_cast<int>(target_neutral.rows());
  std::vector<char> used(n, 0);
  for (std::size_t k = 0; k < parts_.size(); ++k) {
    const Part& p = parts_[k];
    if (p.vertices.empty()) {
      throw InvalidInputError("target parts: part " + std::to_string(k + 1) + " is empty");
    }
    Eigen::Matrix3Xd rest(3, p.vertices.size());
    for (std::size_t i = 0; i < p.vertices.size(); ++i) {
      const int v = p.vertices[i];
      if (v < 0 || v >= n) {
        throw InvalidInputError("target parts: vertex " + std::to_string(v) +
                                " of part " + std::to_string(k + 1) +
                                " is outside the target (" + std::to_string(n) +
                                " vertices)");
      }
      if (used[v]) {
        throw InvalidInputError("target parts: vertex " + std::to_string(v) +
                                " is in two parts");
      }
      used[v] = 1;
      rest.col(i) = target_neutral.row(v).transpose();
    }
    const Vec3 c = rest.rowwise().mean();
    rest.colwise() -= c;
    // Rank of the spread: a line or a point has no defined rotation.
    const Eigen::JacobiSVD<Mat3> svd(rest * rest.transpose());
    const Vec3 s = svd.singularValues();
    degenerate_.push_back(!(s(1) > 1e-12 * std::max(s(0), 1e-300)));
    rest_.push_back(std::move(rest));
  }
}

void PartMotionRules::SetMotion(int k, PartMotion motion) {
  if (k < 1 || k > static_cast<int>(parts_.size())) {
    throw InvalidInputError("target parts: no part " + std::to_string(k) + " (the target has " +
                            std::to_string(parts_.size()) +
                            " secondary part(s) besides the skin)");
  }
  parts_[k - 1].motion = motion;
}

void PartMotionRules::Apply(float* target_motion) const {
  for (std::size_t k = 0; k < parts_.size(); ++k) {
    const Part& p = parts_[k];
    if (p.motion == PartMotion::kFollow) continue;
    if (p.motion == PartMotion::kStill) {
      for (int v : p.vertices) std::fill_n(target_motion + 3 * std::size_t(v), 3, 0.0f);
      continue;
    }
    // Kabsch: neutral a_i = x_i − c (rest_), moved q_i = x_i + m_i.
    const Eigen::Matrix3Xd& a = rest_[k];
    const std::size_t m = p.vertices.size();
    Vec3 mean_motion = Vec3::Zero();
    for (int v : p.vertices) {
      const float* mv = target_motion + 3 * std::size_t(v);
      mean_motion += Vec3(mv[0], mv[1], mv[2]);
    }
    mean_motion /= static_cast<double>(m);
    // Moved positions relative to their centroid: a_i + m_i − mean_motion.
    Mat3 h = Mat3::Zero();
    for (std::size_t i = 0; i < m; ++i) {
      const float* mv = target_motion + 3 * std::size_t(p.vertices[i]);
      const Vec3 b = a.col(i) + Vec3(mv[0], mv[1], mv[2]) - mean_motion;
      h.noalias() += b * a.col(i).transpose();
    }
    Mat3 r = Mat3::Identity();
    if (!degenerate_[k] && h.allFinite()) {
      const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Mat3 d = Mat3::Identity();
      d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
      r = svd.matrixU() * d * svd.matrixV().transpose();
    }
    // Moved x_i = R a_i + c + mean_motion, so m_i = R a_i − a_i + mean_motion.
    for (std::size_t i = 0; i < m; ++i) {
      const Vec3 mi = r * a.col(i) - a.col(i) + mean_motion;
      float* mv = target_motion + 3 * std::size_t(p.vertices[i]);
      mv[0] = static_cast<float>(mi.x());
      mv[1] = static_cast<float>(mi.y());
      mv[2] = static_cast<float>(mi.z());
    }
  }
}

}  // namespace exclone::clone
