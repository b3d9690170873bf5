// Reprojection residual of the monocular solve (monocular_fit.h):
//
//   x = n + u                         marker in the head frame (mm)
//   X = q · x + t                     in the camera (q, t: camera_from_head)
//   r = √w · (π(K, dist, X) − p)  ∈ R² (pixels)
//
// π is OpenCV's distorted pinhole projection (PinholeCamera), n the
// neutral marker position, p the observed pixel. Parameter blocks: q (4,
// Eigen's x y z w order, on ceres::EigenQuaternionManifold), t (3, mm) and
// u (3, mm; a constant zero block for rigid markers). Automatic
// differentiation: π's rational distortion makes a hand Jacobian long and
// error-prone for little gain at ~40 markers per frame.
//
// A point behind the camera (Z ≤ 0) has no projection; the residual is
// then large and smooth (Z clamped to a small positive depth) instead of
// failing, so a bad starting pose can still recover.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>

namespace exclone::solve {

struct PinholeIntrinsics {
  double fx = 1, fy = 1, cx = 0, cy = 0;
  std::array<double, 8> distortion{};  ///< k1 k2 p1 p2 k3 k4 k5 k6
};

template <typename T>
Eigen::Matrix<T, 2, 1> ProjectPinhole(const PinholeIntrinsics& k,
                                      const Eigen::Matrix<T, 3, 1>& p) {
  using std::max;
  const T z = p.z() > T(1e-6) ? p.z() : T(1e-6);
  const T x = p.x() / z, y = p.y() / z;
  const double* d = k.distortion.data();
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2, r6 = r4 * r2;
  const T radial = (T(1) + d[0] * r2 + d[1] * r4 + d[4] * r6) /
                   (T(1) + d[5] * r2 + d[6] * r4 + d[7] * r6);
  const T xd = x * radial + T(2 * d[2]) * x * y + d[3] * (r2 + T(2) * x * x);
  const T yd = y * radial + d[2] * (r2 + T(2) * y * y) + T(2 * d[3]) * x * y;
  return {k.fx * xd + k.cx, k.fy * yd + k.cy};
}

class ReprojectionCost {
 public:
  ReprojectionCost(const PinholeIntrinsics& intrinsics,
                   const Eigen::Vector3d& neutral,
                   const Eigen::Vector2d& observed,
                   double weight)
      : k_(intrinsics),
        neutral_(neutral),
        observed_(observed),
        sqrt_weight_(std::sqrt(weight)) {}

  static ceres::CostFunction* Create(const PinholeIntrinsics& intrinsics,
                                     const Eigen::Vector3d& neutral,
                                     const Eigen::Vector2d& observed,
                                     double weight) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 4, 3, 3>(
        new ReprojectionCost(intrinsics, neutral, observed, weight));
  }

  template <typename T>
  bool operator()(const T* q, const T* t, const T* u, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(t);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> displacement(u);
    const Eigen::Matrix<T, 3, 1> x = neutral_.cast<T>() + displacement;
    const Eigen::Matrix<T, 3, 1> in_camera = rotation * x + translation;
    const Eigen::Matrix<T, 2, 1> px = ProjectPinhole(k_, in_camera);
    r[0] = T(sqrt_weight_) * (px.x() - observed_.x());
    r[1] = T(sqrt_weight_) * (px.y() - observed_.y());
    return true;
  }

 private:
  PinholeIntrinsics k_;
  Eigen::Vector3d neutral_;
  Eigen::Vector2d observed_;
  double sqrt_weight_;
};

/// Prior on a site displacement u (mm):
///   [α·(rᵀ(u − c)); β·(u − c); γ·(u − u_prev)] ∈ R⁷
/// with r the unit viewing ray (head frame) and c the centre the priors pull
/// toward (0: the source's neutral; the per-actor neutral offset u0 in the
/// second pass of the monocular solve), in px-equivalents.
class SitePriorCost {
 public:
  SitePriorCost(const Eigen::Vector3d& ray,
                double depth_weight,
                double displacement_weight,
                const Eigen::Vector3d& previous,
                double temporal_weight,
                const Eigen::Vector3d& centre = Eigen::Vector3d::Zero())
      : ray_(ray),
        alpha_(depth_weight),
        beta_(displacement_weight),
        previous_(previous),
        gamma_(temporal_weight),
        centre_(centre) {}

  static ceres::CostFunction* Create(
      const Eigen::Vector3d& ray,
      double depth_weight,
      double displacement_weight,
      const Eigen::Vector3d& previous,
      double temporal_weight,
      const Eigen::Vector3d& centre = Eigen::Vector3d::Zero()) {
    return new ceres::AutoDiffCostFunction<SitePriorCost, 7, 3>(
        new SitePriorCost(ray, depth_weight, displacement_weight, previous,
                          temporal_weight, centre));
  }

  template <typename T>
  bool operator()(const T* u, T* r) const {
    T d[3];
    for (int c = 0; c < 3; ++c) d[c] = u[c] - T(centre_[c]);
    r[0] = T(alpha_) *
           (T(ray_.x()) * d[0] + T(ray_.y()) * d[1] + T(ray_.z()) * d[2]);
    for (int c = 0; c < 3; ++c) {
      r[1 + c] = T(beta_) * d[c];
      r[4 + c] = T(gamma_) * (u[c] - T(previous_[c]));
    }
    return true;
  }

 private:
  Eigen::Vector3d ray_;
  double alpha_, beta_;
  Eigen::Vector3d previous_;
  double gamma_;
  Eigen::Vector3d centre_;
};

}  // namespace exclone::solve
