#include "exclone/core/transform.h"

#include <random>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "test_support.h"

namespace exclone {
namespace {

Vertices RandomPoints(int n, std::mt19937& rng) {
  std::normal_distribution<double> g(0, 5);
  Vertices p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << g(rng), g(rng), g(rng);
  return p;
}

TEST(Transform, FitSimilarityRecoversAKnownTransform) {
  std::mt19937 rng(42);
  Sim3 truth;
  truth.scale = 2.5;
  truth.rotation = Eigen::Quaterniond(
      Eigen::AngleAxisd(1.1, Vec3(1, 2, 3).normalized()));
  truth.translation = Vec3(3, -4, 5);
  const Vertices src = RandomPoints(20, rng);
  const Vertices dst = truth.Apply(src);
  const Sim3 fit = FitSimilarity(src, dst);
  EXPECT_NEAR(fit.scale, truth.scale, 1e-12);
  EXPECT_NEAR(fit.rotation.angularDistance(truth.rotation), 0.0, 1e-12);
  EXPECT_TRUE(fit.translation.isApprox(truth.translation, 1e-12));
  EXPECT_TRUE(test::MatrixNear(fit.Apply(src), dst, 1e-10));
}

TEST(Transform, FitRigidIgnoresScaleAndGivesAProperRotation) {
  std::mt19937 rng(7);
  const Vertices src = RandomPoints(10, rng);
  // A mirror image: the best proper rotation, never a reflection.
  Vertices dst = src;
  dst.col(0) *= -1;
  const Rigid3 fit = FitRigid(src, dst);
  EXPECT_NEAR(fit.rotation.toRotationMatrix().determinant(), 1.0, 1e-12);
}

TEST(Transform, WeightsSelectPoints) {
  std::mt19937 rng(3);
  const Vertices src = RandomPoints(8, rng);
  Rigid3 truth;
  truth.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vec3::UnitY()));
  truth.translation = Vec3(1, 2, 3);
  Vertices dst = truth.Apply(src);
  dst.row(7) += Eigen::RowVector3d(100, 0, 0);  // an outlier, weighted out
  Eigen::VectorXd w = Eigen::VectorXd::Ones(8);
  w[7] = 0;
  const Rigid3 fit = FitRigid(src, dst, w);
  EXPECT_NEAR(fit.rotation.angularDistance(truth.rotation), 0.0, 1e-12);
}

TEST(Transform, InverseAndComposition) {
  Sim3 a;
  a.scale = 2;
  a.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vec3::UnitZ()));
  a.translation = Vec3(1, 0, 0);
  Sim3 b;
  b.scale = 0.5;
  b.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-1.0, Vec3::UnitX()));
  b.translation = Vec3(0, 2, 0);
  const Vec3 p(0.3, -0.7, 1.9);
  EXPECT_TRUE((a * b).Apply(p).isApprox(a.Apply(b.Apply(p))));
  EXPECT_TRUE(a.Inverse().Apply(a.Apply(p)).isApprox(p));
  EXPECT_TRUE((a.Matrix() * b.Matrix()).isApprox((a * b).Matrix()));
}

TEST(Transform, RejectsDegenerateInput) {
  Vertices line(4, 3);
  line << 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0;
  EXPECT_THROW(FitSimilarity(line, line), InvalidInputError);
  Vertices two(2, 3);
  two << 0, 0, 0, 1, 1, 1;
  EXPECT_THROW(FitSimilarity(two, two), InvalidInputError);
  Vertices three(3, 3);
  three << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  EXPECT_THROW(FitSimilarity(three, two), InvalidInputError);
  three(0, 0) = std::nan("");
  EXPECT_THROW(FitSimilarity(three, three), InvalidInputError);
}

}  // namespace
}  // namespace exclone
