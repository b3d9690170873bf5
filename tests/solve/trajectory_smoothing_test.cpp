#include "exclone/solve/trajectory_smoothing.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"

namespace exclone::solve {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Second differences vanish on a straight line: any λ reproduces it (up to
// the factorisation's round-off).
TEST(SmoothTrajectory, ReproducesAStraightLineForAnyLambda) {
  const int n = 200;
  Eigen::MatrixXd y(n, 3);
  for (int t = 0; t < n; ++t) y.row(t) << 1 + 0.5 * t, -2 + 0.1 * t, 3.0;
  for (double lambda : {-1.0, 1.0, 1e4}) {
    TrajectorySmoothingOptions o;
    o.lambda = lambda;
    const SmoothedTrajectory s = SmoothTrajectory(y, o);
    EXPECT_LT((s.values - y).cwiseAbs().maxCoeff(), 1e-6) << lambda;
  }
}

// White noise on a smooth signal: GCV's λ removes most of it (the RMS
// error to the truth falls well below σ), on the signal a smoothing
// spline can follow (period 100 frames).
TEST(SmoothTrajectory, GcvRemovesWhiteNoise) {
  const int n = 600;
  const double sigma = 0.5;
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, sigma);
  Eigen::MatrixXd truth(n, 3), y(n, 3);
  for (int t = 0; t < n; ++t) {
    truth.row(t) << 5 * std::sin(2 * M_PI * t / 100.0),
        3 * std::cos(2 * M_PI * t / 150.0), 0.01 * t;
    for (int c = 0; c < 3; ++c) y(t, c) = truth(t, c) + noise(rng);
  }
  const SmoothedTrajectory s = SmoothTrajectory(y);
  const double rms_in = std::sqrt((y - truth).squaredNorm() / (3 * n));
  const double rms_out = std::sqrt((s.values - truth).squaredNorm() / (3 * n));
  EXPECT_NEAR(rms_in, sigma, 0.05);
  EXPECT_LT(rms_out, 0.35 * sigma);
  EXPECT_GT(s.lambda, 1.0);  // not the interpolating end of the range
}

// Noise-free data: GCV keeps the samples (λ at the bottom of the range),
// so clean takes are not blurred.
TEST(SmoothTrajectory, CleanDataIsKept) {
  const int n = 300;
  Eigen::MatrixXd y(n, 3);
  for (int t = 0; t < n; ++t) {
    const double s = std::tanh((t - 150) / 4.0);  // a fast step, 8 frames
    y.row(t) << 10 * s, 2 * s * s, std::sin(t / 7.0);
  }
  const SmoothedTrajectory s = SmoothTrajectory(y);
  EXPECT_LT((s.values - y).cwiseAbs().maxCoeff(), 0.05);
}

// A tracking error (one sample 50 units off) is trimmed: the smoothed value
// there stays near the truth instead of being pulled halfway.
TEST(SmoothTrajectory, TrimsASpike) {
  const int n = 300;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3);
  Eigen::MatrixXd truth(n, 3), y(n, 3);
  for (int t = 0; t < n; ++t) {
    truth.row(t) << std::sin(t / 20.0) * 8, 0, 0;
    for (int c = 0; c < 3; ++c) y(t, c) = truth(t, c) + noise(rng);
  }
  y(120, 1) += 50.0;
  const SmoothedTrajectory s = SmoothTrajectory(y);
  EXPECT_LT((s.values.row(120) - truth.row(120)).norm(), 1.0);
  EXPECT_GE(s.num_downweighted, 1);
  TrajectorySmoothingOptions plain;
  plain.robust_iterations = 0;
  const SmoothedTrajectory p = SmoothTrajectory(y, plain);
  EXPECT_GT((p.values.row(120) - truth.row(120)).norm(), 1.0);
}

// Missing rows get no data term and are not filled in; their neighbours
// are smoothed across the gap.
TEST(SmoothTrajectory, MissingRowsStayMissing) {
  const int n = 100;
  Eigen::MatrixXd y(n, 3);
  for (int t = 0; t < n; ++t) y.row(t) << t, 2.0 * t, -t;
  for (int t = 40; t < 45; ++t) y.row(t).setConstant(kNaN);
  y(10, 2) = kNaN;
  const SmoothedTrajectory s = SmoothTrajectory(y);
  for (int t = 0; t < n; ++t) {
    const bool missing = (t >= 40 && t < 45) || t == 10;
    EXPECT_EQ(s.values.row(t).allFinite(), !missing) << t;
    if (!missing) {
      EXPECT_LT((s.values.row(t) - y.row(t)).norm(), 1e-6) << t;
    }
  }
}

// With max_gap_fill, short gaps between valid samples are filled from the
// fit (on a line: the line), longer gaps and the ends stay missing.
TEST(SmoothTrajectory, FillsShortGapsOnly) {
  const int n = 100;
  Eigen::MatrixXd y(n, 3);
  for (int t = 0; t < n; ++t) y.row(t) << t, 2.0 * t, -t;
  for (int t = 20; t < 24; ++t) y.row(t).setConstant(kNaN);  // 4 frames
  for (int t = 50; t < 60; ++t) y.row(t).setConstant(kNaN);  // 10 frames
  y.row(0).setConstant(kNaN);                                // an end
  TrajectorySmoothingOptions o;
  o.max_gap_fill = 5;
  const SmoothedTrajectory s = SmoothTrajectory(y, o);
  EXPECT_EQ(s.num_filled, 4);
  for (int t = 20; t < 24; ++t) {
    ASSERT_TRUE(s.values.row(t).allFinite()) << t;
    EXPECT_LT((s.values.row(t) - Eigen::RowVector3d(t, 2.0 * t, -t)).norm(), 1e-6);
  }
  EXPECT_FALSE(s.values.row(55).allFinite());
  EXPECT_FALSE(s.values.row(0).allFinite());
}

TEST(SmoothTrajectory, BadOptionsThrowAndTinyInputPassesThrough) {
  TrajectorySmoothingOptions o;
  o.min_lambda = 0;
  EXPECT_THROW(SmoothTrajectory(Eigen::MatrixXd::Zero(10, 3), o), InvalidInputError);
  o = {};
  o.robust_iterations = -1;
  EXPECT_THROW(SmoothTrajectory(Eigen::MatrixXd::Zero(10, 3), o), InvalidInputError);
  const Eigen::MatrixXd few = Eigen::MatrixXd::Random(4, 3);
  EXPECT_EQ(SmoothTrajectory(few).values, few);
}

}  // namespace
}  // namespace exclone::solve
