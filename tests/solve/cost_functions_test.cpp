// Every cost functor's Jacobian against numeric differentiation
// (ceres::GradientChecker), after COLMAP's reprojection_error_test.cc.
#include <random>
#include <vector>

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include "cost_functions/blendshape_data_cost.h"
#include "cost_functions/marker_data_cost.h"
#include "cost_functions/rigid_pose_cost.h"
#include "cost_functions/smoothness_cost.h"
#include "cost_functions/temporal_cost.h"
#include "test_support.h"

namespace exclone::solve {
namespace {

// Central differences on O(1) values reach ~1e-9 relative; the analytic
// Jacobians are exact, so this only absorbs the numeric side.
constexpr double kJacobianTolerance = 1e-7;

// GradientChecker's own verdict is relative per entry, which fails on
// structurally zero entries (1e-15 vs 2e-15); compare the analytic and the
// numeric Jacobians (in the manifold's tangent space) entry by entry with an
// absolute tolerance scaled by the Jacobian's largest entry instead.
::testing::AssertionResult CheckGradient(
    const ceres::CostFunction* cost, const std::vector<const double*>& params,
    const std::vector<const ceres::Manifold*>* manifolds = nullptr) {
  ceres::NumericDiffOptions numeric;
  ceres::GradientChecker checker(cost, manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params.data(), kJacobianTolerance, &results);
  if (!results.return_value) {
    return ::testing::AssertionFailure() << "cost function failed to evaluate";
  }
  for (std::size_t b = 0; b < results.local_jacobians.size(); ++b) {
    const Eigen::MatrixXd& J = results.local_jacobians[b];
    const Eigen::MatrixXd& N = results.local_numeric_jacobians[b];
    const double scale = std::max(1.0, J.cwiseAbs().maxCoeff());
    auto r = test::MatrixNear(J, N, kJacobianTolerance * scale);
    if (!r) return r << " (parameter block " << b << ")";
  }
  return ::testing::AssertionSuccess();
}

TEST(CostFunctions, MarkerDataJacobianAndResidual) {
  const double target[3] = {1.5, -2.0, 0.25};
  bool visible = true;
  std::unique_ptr<ceres::CostFunction> cost(
      MarkerDataCost::Create(target, &visible, 4.0));
  const double u[3] = {0.5, 1.0, -1.0};
  const double* params[1] = {u};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  // √4 · (u − δ)
  EXPECT_DOUBLE_EQ(r[0], 2 * (0.5 - 1.5));
  EXPECT_DOUBLE_EQ(r[1], 2 * (1.0 + 2.0));
  EXPECT_DOUBLE_EQ(r[2], 2 * (-1.0 - 0.25));
  EXPECT_TRUE(CheckGradient(cost.get(), {u}));
}

TEST(CostFunctions, MarkerDataInvisibleIsInert) {
  const double target[3] = {1, 2, 3};
  bool visible = false;
  std::unique_ptr<ceres::CostFunction> cost(
      MarkerDataCost::Create(target, &visible, 1.0));
  const double u[3] = {5, 6, 7};
  const double* params[1] = {u};
  double r[3], J[9];
  double* jac[1] = {J};
  ASSERT_TRUE(cost->Evaluate(params, r, jac));
  for (double x : r) EXPECT_EQ(x, 0.0);
  for (double x : J) EXPECT_EQ(x, 0.0);
}

TEST(CostFunctions, SmoothnessJacobianAndEnergy) {
  // Random SPD K = B Bᵀ + I; residual norm² must equal λ Σ_c u_cᵀ K⁻¹ u_c.
  std::mt19937 rng(42);
  std::normal_distribution<double> n01;
  const int m = 5;
  Eigen::MatrixXd B(m, m);
  for (int i = 0; i < m * m; ++i) B.data()[i] = n01(rng);
  const Eigen::MatrixXd K = B * B.transpose() + Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd L = K.llt().matrixL();
  const Eigen::MatrixXd Linv = L.triangularView<Eigen::Lower>().solve(
      Eigen::MatrixXd::Identity(m, m));
  const double sqrt_lambda = std::sqrt(0.3);
  std::unique_ptr<ceres::CostFunction> cost(
      SmoothnessCost::Create(Linv, &sqrt_lambda));
  std::vector<std::vector<double>> u(m, std::vector<double>(3));
  Eigen::MatrixXd U(m, 3);
  for (int j = 0; j < m; ++j) {
    for (int c = 0; c < 3; ++c) U(j, c) = u[j][c] = n01(rng);
  }
  std::vector<const double*> params;
  for (auto& b : u) params.push_back(b.data());
  std::vector<double> r(3 * m);
  ASSERT_TRUE(cost->Evaluate(params.data(), r.data(), nullptr));
  double norm2 = 0;
  for (double x : r) norm2 += x * x;
  const double energy = 0.3 * (U.transpose() * K.inverse() * U).trace();
  EXPECT_NEAR(norm2, energy, 1e-10 * energy);
  EXPECT_TRUE(CheckGradient(cost.get(), params));
}

TEST(CostFunctions, TemporalJacobian) {
  const double prev[3] = {0.1, 0.2, 0.3};
  bool has = true;
  std::unique_ptr<ceres::CostFunction> cost(TemporalCost::Create(prev, &has, 2.0));
  const double u[3] = {1, -1, 2};
  EXPECT_TRUE(CheckGradient(cost.get(), {u}));
  const double* params[1] = {u};
  double r[3];
  cost->Evaluate(params, r, nullptr);
  EXPECT_NEAR(r[0], std::sqrt(2.0) * 0.9, 1e-15);
}

TEST(CostFunctions, RigidPoseJacobianOnManifold) {
  std::unique_ptr<ceres::CostFunction> cost(RigidPoseCost::Create(
      Eigen::Vector3d(10, -20, 30), Eigen::Vector3d(5, 5, 5)));
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const double qx[4] = {q.x(), q.y(), q.z(), q.w()};
  const double t[3] = {1, 2, 3};
  ceres::EigenQuaternionManifold quaternion;
  std::vector<const ceres::Manifold*> manifolds = {&quaternion, nullptr};
  EXPECT_TRUE(CheckGradient(cost.get(), {qx, t}, &manifolds));
  // Residual = R p + t − p_c.
  const double* params[2] = {qx, t};
  double r[3];
  cost->Evaluate(params, r, nullptr);
  const Eigen::Vector3d expect =
      q * Eigen::Vector3d(10, -20, 30) + Eigen::Vector3d(1, 2, 3) -
      Eigen::Vector3d(5, 5, 5);
  EXPECT_NEAR((Eigen::Vector3d(r[0], r[1], r[2]) - expect).norm(), 0, 1e-12);
}

TEST(CostFunctions, BlendshapeDataJacobianAndResidual) {
  // r = √c (B w − t) for a random 3×K B.
  std::mt19937 rng(42);
  std::normal_distribution<double> n01;
  constexpr int kShapes = 5;
  Eigen::Matrix<double, 3, kShapes, Eigen::RowMajor> B;
  for (int i = 0; i < 3 * kShapes; ++i) B.data()[i] = n01(rng);
  const double target[3] = {0.5, -1.0, 2.0};
  bool visible = true;
  std::unique_ptr<ceres::CostFunction> cost(
      BlendshapeDataCost::Create(kShapes, B.data(), target, &visible, 2.25));
  Eigen::Matrix<double, kShapes, 1> w;
  for (int k = 0; k < kShapes; ++k) w[k] = n01(rng);
  const double* params[1] = {w.data()};
  double r[3];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  const Eigen::Vector3d expect =
      1.5 * (B * w - Eigen::Map<const Eigen::Vector3d>(target));
  EXPECT_NEAR((Eigen::Vector3d(r[0], r[1], r[2]) - expect).norm(), 0, 1e-13);
  EXPECT_TRUE(CheckGradient(cost.get(), {w.data()}));
  visible = false;
  double J[3 * kShapes];
  double* jac[1] = {J};
  ASSERT_TRUE(cost->Evaluate(params, r, jac));
  for (double x : r) EXPECT_EQ(x, 0.0);
  for (double x : J) EXPECT_EQ(x, 0.0);
}

TEST(CostFunctions, BlendshapePriorJacobianAndResidual) {
  constexpr int kShapes = 4;
  const double w[kShapes] = {0.2, -0.5, 1.0, 0.0};
  const double previous[kShapes] = {0.1, 0.1, 0.1, 0.1};
  bool has_previous = true;
  std::unique_ptr<ceres::CostFunction> cost(BlendshapePriorCost::Create(
      kShapes, /*alpha=*/0.25, /*mu=*/4.0, previous, &has_previous));
  ASSERT_EQ(cost->num_residuals(), 2 * kShapes);
  const double* params[1] = {w};
  double r[2 * kShapes];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (int k = 0; k < kShapes; ++k) {
    EXPECT_NEAR(r[k], 0.5 * w[k], 1e-15);                  // √α w
    EXPECT_NEAR(r[kShapes + k], 2.0 * (w[k] - 0.1), 1e-15);  // √μ (w − w⁻)
  }
  EXPECT_TRUE(CheckGradient(cost.get(), {w}));
  has_previous = false;  // first frame: the temporal rows are inert
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  for (int k = 0; k < kShapes; ++k) EXPECT_EQ(r[kShapes + k], 0.0);
  std::unique_ptr<ceres::CostFunction> prior_only(
      BlendshapePriorCost::Create(kShapes, 0.25, 0.0, previous, &has_previous));
  EXPECT_EQ(prior_only->num_residuals(), kShapes);
  EXPECT_TRUE(CheckGradient(prior_only.get(), {w}));
}

}  // namespace
}  // namespace exclone::solve
