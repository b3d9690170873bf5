#include "exclone/interchange/dense_basis.h"

#include <random>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::interchange {
namespace {

// Motion of rank 3 (three fixed displacement fields with varying weights).
Animation LowRank(const Vertices& neutral, int frames) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::vector<Vertices> fields(3, Vertices(neutral.rows(), 3));
  for (auto& f : fields)
    for (Eigen::Index i = 0; i < f.size(); ++i) f.data()[i] = g(rng);
  Animation a;
  a.Resize(frames, int(neutral.rows()));
  for (int t = 0; t < frames; ++t) {
    a.SetFrame(t, neutral + std::sin(0.1 * t) * fields[0] +
                      0.5 * std::cos(0.23 * t) * fields[1] +
                      0.01 * t * fields[2]);
  }
  return a;
}

TEST(DenseBasis, LowRankMotionNeedsAtMostItsRankAndMeetsTheBound) {
  Vertices neutral = Vertices::Random(200, 3) * 10;
  const Animation a = LowRank(neutral, 120);
  const MorphBasis b = CompressMotion(a, neutral, 1e-4, 64);
  EXPECT_LE(b.basis.rows(), 4);  // 3 + float rounding of the frames
  EXPECT_TRUE(b.met_tolerance);
  // Independent check of the claimed bound: reconstruct in double.
  double worst = 0;
  for (int t = 0; t < a.num_frames(); ++t) {
    Eigen::RowVectorXd r =
        b.weights.row(t).cast<double>() * b.basis.cast<double>();
    for (int v = 0; v < 200; ++v) {
      const Vec3 p =
          neutral.row(v).transpose() + r.segment<3>(3 * v).transpose();
      worst = std::max(worst, (p - a.Frame(t).row(v).transpose()).norm());
    }
  }
  EXPECT_LE(worst, 1e-4);
  EXPECT_NEAR(worst, b.max_error, 1e-6);
}

TEST(DenseBasis, ReportsWhenTheCapIsTooSmall) {
  Vertices neutral = Vertices::Zero(50, 3);
  const Animation a = LowRank(neutral, 30);
  const MorphBasis b = CompressMotion(a, neutral, 1e-6, 1);
  EXPECT_EQ(b.basis.rows(), 1);
  EXPECT_FALSE(b.met_tolerance);
  EXPECT_GT(b.max_error, 1e-6);
}

// A long take (more frames than twice the cap) takes the randomised range
// finder instead of the #frames² Gram matrix: it must find the same rank-3
// basis and meet the bound, checked by reconstructing in double.
TEST(DenseBasis, LongTakeFindsTheRankThroughTheRandomisedRangeFinder) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-10, 10);
  Vertices neutral(300, 3);
  for (Eigen::Index i = 0; i < neutral.size(); ++i) neutral.data()[i] = u(rng);
  const Animation a = LowRank(neutral, 1500);
  const MorphBasis b = CompressMotion(a, neutral, 1e-4, 16);
  EXPECT_LE(b.basis.rows(), 4);
  EXPECT_TRUE(b.met_tolerance);
  double worst = 0;
  for (int t = 0; t < a.num_frames(); ++t) {
    const Eigen::RowVectorXd r =
        b.weights.row(t).cast<double>() * b.basis.cast<double>();
    for (int v = 0; v < neutral.rows(); ++v) {
      const Vec3 p =
          neutral.row(v).transpose() + r.segment<3>(3 * v).transpose();
      worst = std::max(worst, (p - a.Frame(t).row(v).transpose()).norm());
    }
  }
  EXPECT_LE(worst, 1e-4);
}

}  // namespace
}  // namespace exclone::interchange
