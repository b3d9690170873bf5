#include "exclone/core/rbf.h"

#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "test_support.h"

namespace exclone {
namespace {

Vertices RandomPoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10, 10);
  Vertices p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  return p;
}

Eigen::MatrixXd SmoothField(const Vertices& x) {
  Eigen::MatrixXd y(x.rows(), 3);
  for (int i = 0; i < x.rows(); ++i) {
    y(i, 0) = std::sin(0.2 * x(i, 0)) + 0.1 * x(i, 1);
    y(i, 1) = std::cos(0.15 * x(i, 2)) * x(i, 0) * 0.05;
    y(i, 2) = 0.01 * x(i, 0) * x(i, 1);
  }
  return y;
}

TEST(Rbf, KernelValuesAtZeroAndOne) {
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kMultiquadric, 0, 2), 2.0);
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kMultiquadric, 3, 4), 5.0);
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kInverseMultiquadric, 3, 4), 0.2);
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kGaussian, 0, 1), 1.0);
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kThinPlate, 0, 1), 0.0);
  EXPECT_DOUBLE_EQ(RbfKernelValue(RbfKernel::kCubic, 2, 1), 8.0);
}

TEST(Rbf, InterpolatesTheCentresExactly) {
  const Vertices c = RandomPoints(30, 1);
  const Eigen::MatrixXd y = SmoothField(c);
  for (RbfKernel k : {RbfKernel::kMultiquadric, RbfKernel::kGaussian,
                      RbfKernel::kThinPlate, RbfKernel::kCubic}) {
    RbfOptions opt;
    opt.kernel = k;
    RbfFitSummary sum;
    const RbfInterpolant rbf = RbfInterpolant::Fit(c, y, opt, &sum);
    EXPECT_TRUE(test::MatrixNear(rbf.Evaluate(c), y, 1e-8));
    EXPECT_LT(sum.max_training_residual, 1e-8);
  }
}

TEST(Rbf, AffineTermReproducesAffineMapsEverywhere) {
  const Vertices c = RandomPoints(12, 2);
  Eigen::Matrix3d a;
  a << 1.2, 0.1, -0.3, 0.0, 0.8, 0.2, 0.4, -0.1, 1.5;
  const Eigen::RowVector3d t(1, -2, 3);
  auto affine = [&](const Vertices& x) {
    Eigen::MatrixXd y = x * a.transpose();
    y.rowwise() += t;
    return y;
  };
  const RbfInterpolant rbf = RbfInterpolant::Fit(c, affine(c));
  const Vertices q = RandomPoints(50, 3);
  EXPECT_TRUE(test::MatrixNear(rbf.Evaluate(q), affine(q), 1e-8));
  // The RBF part carries nothing.
  EXPECT_LT(rbf.weights().topRows(12).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Rbf, OperatorAtIsTheLinearMapOfTheValues) {
  const Vertices c = RandomPoints(15, 4);
  const Eigen::MatrixXd y = SmoothField(c);
  RbfOptions opt;
  opt.lambda = 0.1;
  const RbfInterpolant rbf = RbfInterpolant::Fit(c, y, opt);
  const Vertices q = RandomPoints(20, 5);
  EXPECT_TRUE(test::MatrixNear(rbf.OperatorAt(q) * y, rbf.Evaluate(q), 1e-9));
}

TEST(Rbf, RidgeRegressionMatchesTheNormalEquations) {
  const Vertices c = RandomPoints(10, 6);
  RbfOptions opt;
  opt.fit = RbfFit::kRidgeRegression;
  opt.affine = false;
  opt.lambda = 0.5;
  const Eigen::MatrixXd y = SmoothField(c);
  const RbfInterpolant rbf = RbfInterpolant::Fit(c, y, opt);
  Eigen::MatrixXd H(10, 10);
  for (int i = 0; i < 10; ++i) H.row(i) = rbf.Basis(c.row(i).transpose());
  const Eigen::MatrixXd A =
      H.transpose() * H + 0.5 * Eigen::MatrixXd::Identity(10, 10);
  const Eigen::MatrixXd w = A.ldlt().solve(H.transpose() * y);
  EXPECT_TRUE(test::MatrixNear(rbf.weights(), w, 1e-8));
}

// GCV(λ) = n eᵀe / (n − γ)², computed directly from its definition (4).
double DirectGcv(const Eigen::MatrixXd& H, const Eigen::VectorXd& y,
                 double lambda) {
  const int n = static_cast<int>(H.rows()), m = static_cast<int>(H.cols());
  const Eigen::MatrixXd A =
      H.transpose() * H + lambda * Eigen::MatrixXd::Identity(m, m);
  const Eigen::MatrixXd Ainv = A.inverse();
  const Eigen::VectorXd w = Ainv * H.transpose() * y;
  const Eigen::VectorXd e = y - H * w;
  const double gamma = m - lambda * Ainv.trace();
  return n * e.squaredNorm() / ((n - gamma) * (n - gamma));
}

TEST(Rbf, GcvFindsTheMinimumOfTheGcvCurve) {
  // Noisy samples of a smooth field: GCV should pick a λ near the minimum of
  // the directly computed GCV curve.
  const Vertices c = RandomPoints(40, 8);
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0, 0.05);
  Eigen::VectorXd y = SmoothField(c).col(0);
  for (int i = 0; i < y.size(); ++i) y[i] += noise(rng);
  Eigen::MatrixXd H(40, 40);
  const Eigen::VectorXd s = NearestNeighbourDistances(c);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j)
      H(i, j) = RbfKernelValue(RbfKernel::kMultiquadric,
                               (c.row(i) - c.row(j)).norm(), s[j]);
  const GcvResult g = RidgeRegressionGcv(H, y, 1.0, 1e-10, 500, true);
  EXPECT_NEAR(g.gcv, DirectGcv(H, y, g.lambda), 1e-9 * g.gcv);
  double best = 1e300;
  for (double e = -8; e <= 4; e += 0.05)
    best = std::min(best, DirectGcv(H, y, std::pow(10.0, e)));
  EXPECT_LE(g.gcv, best * (1 + 1e-3));
  EXPECT_GT(g.iterations, 0);
}

TEST(Rbf, RejectsBadCentres) {
  Vertices dup = RandomPoints(6, 10);
  dup.row(5) = dup.row(2);
  EXPECT_THROW(RbfInterpolant::Fit(dup, SmoothField(dup)), InvalidInputError);
  Vertices plane = RandomPoints(8, 11);
  plane.col(2).setZero();
  EXPECT_THROW(RbfInterpolant::Fit(plane, SmoothField(plane)), SolverError);
  RbfOptions no_affine;
  no_affine.affine = false;
  EXPECT_NO_THROW(RbfInterpolant::Fit(plane, SmoothField(plane), no_affine));
  const Vertices three = RandomPoints(3, 12);
  EXPECT_THROW(RbfInterpolant::Fit(three, SmoothField(three)),
               InvalidInputError);
  Eigen::MatrixXd bad = SmoothField(plane);
  bad(0, 0) = std::nan("");
  EXPECT_THROW(RbfInterpolant::Fit(plane, bad, no_affine), InvalidInputError);
}

}  // namespace
}  // namespace exclone
