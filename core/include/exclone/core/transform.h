// Rigid and similarity transforms and their closed-form fit (Umeyama 1991).
// Named by what they map: `target_from_source.Apply(p_in_source)` gives the
// point in the target frame (COLMAP's convention).
//
// Rigid3 keeps [qw qx qy qz tx ty tz] contiguous so it can be a Ceres
// parameter block directly.
#pragma once

#include <Eigen/Geometry>

#include "exclone/core/types.h"

namespace exclone {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Vec3 translation = Vec3::Zero();

  Vec3 Apply(const Vec3& p) const { return rotation * p + translation; }
  /// Applies to every row of a #N×3 matrix.
  Vertices Apply(const Vertices& points) const;
  Rigid3 Inverse() const;
  Eigen::Matrix4d Matrix() const;
  /// (a * b).Apply(p) == a.Apply(b.Apply(p))
  friend Rigid3 operator*(const Rigid3& a, const Rigid3& b);
};

/// x ↦ scale·R·x + t.
struct Sim3 {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Vec3 translation = Vec3::Zero();

  Vec3 Apply(const Vec3& p) const {
    return scale * (rotation * p) + translation;
  }
  Vertices Apply(const Vertices& points) const;
  Sim3 Inverse() const;
  Eigen::Matrix4d Matrix() const;
  friend Sim3 operator*(const Sim3& a, const Sim3& b);
};

/// Least-squares similarity (or rigid, with estimate_scale = false) that maps
/// `source` onto `target`: argmin Σ w_i ‖s·R·src_i + t − tgt_i‖².
/// Closed form (Umeyama 1991), proper rotations only (det R = +1).
/// \param source, target #N×3 corresponding points, N ≥ 3 not collinear.
/// \param weights empty (all 1) or N non-negative weights.
/// \throws InvalidInputError on mismatched sizes, fewer than 3 points with
///         positive weight, non-finite input or collinear points.
Sim3 FitSimilarity(const Vertices& source, const Vertices& target,
                   const Eigen::VectorXd& weights = Eigen::VectorXd(),
                   bool estimate_scale = true);

/// FitSimilarity with estimate_scale = false.
Rigid3 FitRigid(const Vertices& source, const Vertices& target,
                const Eigen::VectorXd& weights = Eigen::VectorXd());

}  // namespace exclone
