#include "exclone/clone/rbf_morph.h"

#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

Vertices RandomPoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-5, 5);
  Vertices p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) = Eigen::RowVector3d(u(rng), u(rng), u(rng));
  return p;
}

Vertices SmoothWarp(const Vertices& p) {
  Vertices q(p.rows(), 3);
  for (int i = 0; i < p.rows(); ++i) {
    const double x = p(i, 0), y = p(i, 1), z = p(i, 2);
    q.row(i) = Eigen::RowVector3d(1.1 * x + 0.3 * std::sin(0.4 * y),
                                  0.9 * y + 0.2 * std::cos(0.3 * z),
                                  z + 0.1 * x * y / 5);
  }
  return q;
}

// SmoothWarp(src) plus noise: coordinate c of every point gets
// sigma[c]·N(0, 1), for the columns sigma lists, drawn point by point.
Vertices NoisyWarp(const Vertices& src, unsigned seed, const std::vector<double>& sigma) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  Vertices dst = SmoothWarp(src);
  for (int i = 0; i < dst.rows(); ++i) {
    for (std::size_t c = 0; c < sigma.size(); ++c) dst(i, c) += sigma[c] * noise(rng);
  }
  return dst;
}

TEST(RbfMorph, InterpolatesLandmarksExactlyAtZeroLambda) {
  const Vertices src = RandomPoints(25, 1);
  const Vertices dst = SmoothWarp(src);
  for (bool affine : {false, true}) {
    RbfMorphOptions o;
    o.estimate_lambda = false;
    o.lambda = 0.0;
    o.affine = affine;
    RbfMorphSummary s;
    const RbfMorph m = RbfMorph::Fit(src, dst, o, &s);
    // Interpolation: only rounding error is left (coordinates ~5 units).
    EXPECT_LT(s.max_landmark_residual, 1e-8) << "affine " << affine;
    EXPECT_TRUE(test::MatrixNear(m.Apply(src), dst, 1e-8));
  }
}

TEST(RbfMorph, HardyShapesAreNearestCentreDistances) {
  Vertices c(4, 3);
  c << 0, 0, 0, 1, 0, 0, 0, 3, 0, 0, 0, 7;
  const RbfMorph m = RbfMorph::Fit(c, c, RbfMorphOptions{});
  EXPECT_NEAR(m.shapes()[0], 1.0, 1e-15);
  EXPECT_NEAR(m.shapes()[1], 1.0, 1e-15);
  EXPECT_NEAR(m.shapes()[2], 3.0, 1e-15);
  EXPECT_NEAR(m.shapes()[3], 7.0, 1e-15);  // (0,0,7) is nearest to (0,0,0)
}

TEST(RbfMorph, AffineTermReproducesAnAffineMapExactly) {
  const Vertices src = RandomPoints(20, 2);
  Eigen::Matrix3d A;
  A << 1.2, 0.1, 0, -0.2, 0.9, 0.3, 0.05, 0, 1.1;
  const Eigen::RowVector3d t(3, -2, 1);
  const Vertices dst = (src * A.transpose()).rowwise() + t;
  RbfMorphOptions o;
  o.affine = true;  // λ by GCV: the affine part is exact whatever λ is
  const RbfMorph m = RbfMorph::Fit(src, dst, o);
  const Vertices probe = RandomPoints(50, 3);
  const Vertices expected = (probe * A.transpose()).rowwise() + t;
  EXPECT_TRUE(test::MatrixNear(m.Apply(probe), expected, 1e-9));
}

// The GCV iteration (eqs 5–9, eigen-decomposition) must end at the minimum
// of GCV as computed directly from its definition (eq. 4, matrix inverses)
// over a fine grid of λ.
TEST(RbfMorph, GcvIterationFindsTheBruteForceMinimum) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.5);
  const int n = 40;
  const Vertices x = RandomPoints(n, 4);
  Eigen::MatrixXd H(n, n);
  Eigen::VectorXd s(n);
  for (int j = 0; j < n; ++j) {
    double best = 1e300;
    for (int i = 0; i < n; ++i) {
      if (i != j) best = std::min(best, (x.row(i) - x.row(j)).norm());
    }
    s[j] = best;
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      H(i, j) = std::sqrt((x.row(i) - x.row(j)).squaredNorm() + s[j] * s[j]);
    }
  }
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) y[i] = 0.2 * x(i, 0) + noise(rng);

  RbfMorphOptions o;
  o.lambda = 1.0;
  const GcvRegression r = RidgeGcv(H, y, o);
  // The eigen formulas agree with the direct definition at the result.
  EXPECT_NEAR(r.gcv, GcvDirect(H, y, r.lambda), 1e-9 * r.gcv);
  double best_gcv = 1e300, best_lambda = 0;
  for (double e = -8; e <= 6; e += 0.01) {
    const double g = GcvDirect(H, y, std::pow(10.0, e));
    if (g < best_gcv) {
      best_gcv = g;
      best_lambda = std::pow(10.0, e);
    }
  }
  ASSERT_GT(best_lambda, 1e-7) << "the test problem needs an interior minimum";
  ASSERT_LT(best_lambda, 1e5);
  // Not worse than the grid minimum (beyond the convergence tolerance) and
  // at the same λ to within the grid resolution (a factor 10^0.01) plus the
  // flatness of GCV near its minimum.
  EXPECT_LE(r.gcv, best_gcv + 1e-6);
  EXPECT_NEAR(std::log10(r.lambda), std::log10(best_lambda), 0.1);
  // The weights are the ridge solution at that λ.
  const Eigen::VectorXd w =
      (H.transpose() * H + r.lambda * Eigen::MatrixXd::Identity(n, n))
          .ldlt()
          .solve(H.transpose() * y);
  EXPECT_TRUE(test::MatrixNear(r.weights, w, 1e-8 * w.norm()));
}

// RbfMorph::Fit with λ by GCV runs the bidiagonal solver (Givens on
// [B; √λI], singular values from the Golub–Kahan matrix); RidgeGcv runs the
// SVD of the same design. Without the affine term the morph's design is H
// itself, so the two must find the same λ, GCV and weights, and the morph
// evaluated at the centres must equal H·w.
TEST(RbfMorph, BidiagonalGcvAgreesWithTheSvdRoute) {
  const int n = 60;
  const Vertices src = RandomPoints(n, 5);
  const Vertices dst = NoisyWarp(src, 11, {0.3, 0.3, 0.3});
  RbfMorphOptions o;
  o.lambda = 1.0;
  RbfMorphSummary summary;
  const RbfMorph morph = RbfMorph::Fit(src, dst, o, &summary);
  const Eigen::VectorXd s = morph.shapes();
  Eigen::MatrixXd H(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      H(i, j) = std::sqrt((src.row(i) - src.row(j)).squaredNorm() + s[j] * s[j]);
    }
  }
  const Vertices fitted = morph.Apply(src);
  for (int c = 0; c < 3; ++c) {
    const GcvRegression r = RidgeGcv(H, dst.col(c), o);
    ASSERT_GT(summary.iterations[c], 1) << "GCV must iterate for the test";
    EXPECT_NEAR(summary.lambda[c], r.lambda, 1e-8 * r.lambda) << "coordinate " << c;
    EXPECT_NEAR(summary.gcv[c], r.gcv, 1e-8 * r.gcv) << "coordinate " << c;
    const Eigen::VectorXd Hw = H * r.weights;
    EXPECT_TRUE(test::MatrixNear(Eigen::VectorXd(fitted.col(c)), Hw,
                                 1e-8 * Hw.norm()))
        << "coordinate " << c;
  }
}

// A system built once fits several target sets exactly as a fresh fit does
// (the ICP refits at fixed centres), with and without the affine term.
TEST(RbfMorph, SystemRefitsEqualFreshFits) {
  const Vertices src = RandomPoints(50, 6);
  const Vertices probe = RandomPoints(20, 8);
  for (const bool affine : {false, true}) {
    RbfMorphOptions o;
    o.affine = affine;
    const RbfMorphSystem system(src, o);
    for (unsigned seed : {21u, 22u}) {
      const Vertices dst = NoisyWarp(src, seed, {0.2, 0.2, 0.2});
      RbfMorphSummary a, b;
      const Vertices from_system = system.Fit(dst, &a).Apply(probe);
      const Vertices fresh = RbfMorph::Fit(src, dst, o, &b).Apply(probe);
      EXPECT_EQ(from_system, fresh) << "affine " << affine << " seed " << seed;
      EXPECT_EQ(a.lambda, b.lambda);
      EXPECT_EQ(a.gcv, b.gcv);
    }
  }
}

// The ICP's stiffness annealing: lambda_scale multiplies the GCV λ. Scale 1
// is the plain fit; a huge scale leaves only the affine term, i.e. the
// least-squares affine map of the landmarks (computed here independently);
// the landmark residual grows with the stiffness. The values at the centres
// returned by Fit equal Apply(centres).
TEST(RbfMorph, LambdaScaleStiffensTowardsTheAffineFit) {
  const Vertices src = RandomPoints(60, 11);
  const Vertices probe = RandomPoints(25, 12);
  const Vertices dst = NoisyWarp(src, 13, {0.05, 0.05, 0.05});
  RbfMorphOptions o;
  o.affine = true;
  const RbfMorphSystem system(src, o);
  RbfMorphSummary plain, one;
  Vertices at_centres;
  EXPECT_EQ(system.Fit(dst, &one, 1.0, &at_centres).Apply(probe),
            system.Fit(dst, &plain).Apply(probe));
  EXPECT_TRUE(test::MatrixNear(at_centres, system.Fit(dst).Apply(src),
                               1e-9 * dst.norm()));

  Eigen::MatrixXd P(src.rows(), 4);
  P.col(0).setOnes();
  P.rightCols(3) = src;
  const Eigen::MatrixXd X = P.colPivHouseholderQr().solve(Eigen::MatrixXd(dst));
  Eigen::MatrixXd Q(probe.rows(), 4);
  Q.col(0).setOnes();
  Q.rightCols(3) = probe;
  const Vertices affine = Q * X;
  RbfMorphSummary stiff;
  const Vertices very_stiff = system.Fit(dst, &stiff, 1e12).Apply(probe);
  EXPECT_TRUE(test::MatrixNear(very_stiff, affine, 1e-6 * affine.norm()));
  EXPECT_NEAR(stiff.lambda[0], 1e12 * plain.lambda[0], 1e-6 * stiff.lambda[0]);

  double previous = -1;
  for (double scale : {1.0, 1e2, 1e4, 1e6}) {
    RbfMorphSummary s;
    system.Fit(dst, &s, scale);
    EXPECT_GT(s.max_landmark_residual, previous) << "scale " << scale;
    previous = s.max_landmark_residual;
  }
  EXPECT_THROW(system.Fit(dst, nullptr, 0.0), InvalidInputError);
  EXPECT_THROW(system.Fit(dst, nullptr, std::nan("")), InvalidInputError);
}

// lambda_frame: the λ per coordinate along the columns of a rotation. A
// target turned by Q, fitted along the turned frame Q·F, gives the same λ
// per column and the turned morph; along the fixed axes (the paper) the λ
// change with the turn and the morph of the turned target is not the
// turned morph. A frame that is not orthonormal is refused.
TEST(RbfMorph, LambdaFrameTurnsWithTheTarget) {
  const int n = 40;
  const Vertices src = RandomPoints(n, 9);
  // Anisotropic noise: the per-coordinate λ then differ clearly.
  const Vertices dst = NoisyWarp(src, 5, {0.2, 0.04});
  for (const bool affine : {false, true}) {
    RbfMorphOptions o;
    o.lambda = 1.0;
    o.affine = affine;
    RbfMorphSummary s;
    const RbfMorph m = RbfMorph::Fit(src, dst, o, &s);
    ASSERT_GT(s.lambda.maxCoeff(), 2 * s.lambda.minCoeff()) << "affine " << affine;

    const Mat3 q = (Eigen::AngleAxisd(0.52, Vec3(0.2, 1, 0.1).normalized()) *
                    Eigen::AngleAxisd(-0.3, Vec3::UnitX()))
                       .toRotationMatrix();
    const Vertices turned = dst * q.transpose();
    const Vertices probe = RandomPoints(30, 21);
    RbfMorphOptions ot = o;
    ot.lambda_frame = q;
    RbfMorphSummary st;
    const RbfMorph mt = RbfMorph::Fit(src, turned, ot, &st);
    EXPECT_TRUE(test::MatrixNear(st.lambda, s.lambda, 1e-6 * s.lambda.maxCoeff()))
        << st.lambda.transpose() << " vs " << s.lambda.transpose();
    EXPECT_TRUE(test::MatrixNear(mt.Apply(probe), m.Apply(probe) * q.transpose(), 1e-7))
        << "affine " << affine;

    RbfMorphSummary sf;
    const RbfMorph mf = RbfMorph::Fit(src, turned, o, &sf);
    EXPECT_GT((sf.lambda - s.lambda).cwiseAbs().maxCoeff(), 0.1 * s.lambda.maxCoeff());
    EXPECT_GT((mf.Apply(probe) - m.Apply(probe) * q.transpose()).cwiseAbs().maxCoeff(), 1e-4);
  }
  RbfMorphOptions bad;
  bad.lambda_frame = 1.1 * Mat3::Identity();
  std::string why;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("orthonormal"), std::string::npos) << why;
}

// Fit's fixed_lambda (the ICP refits): the morph equals a fresh fit with
// that λ given as the options' fixed λ (the ridge solution at λ, no GCV),
// times lambda_scale; being one λ for the three coordinates, it does not
// depend on the λ frame, so a turned target gets the turned morph whatever
// the frame. A system without a ridge (λ = 0, no GCV) refuses it.
TEST(RbfMorph, FixedLambdaIsOneRidgeForEveryCoordinate) {
  const Vertices src = RandomPoints(45, 31);
  const Vertices probe = RandomPoints(20, 32);
  const Vertices dst = NoisyWarp(src, 33, {0.1});
  for (const bool affine : {false, true}) {
    RbfMorphOptions gcv;
    gcv.affine = affine;
    RbfMorphOptions fixed = gcv;
    fixed.estimate_lambda = false;
    fixed.lambda = 0.7 * 4.0;
    RbfMorphSummary s, f;
    const RbfMorphSystem system(src, gcv);
    const Vertices got = system.Fit(dst, &s, 4.0, nullptr, 0.7).Apply(probe);
    const Vertices want = RbfMorph::Fit(src, dst, fixed, &f).Apply(probe);
    EXPECT_TRUE(test::MatrixNear(got, want, 1e-9 * want.norm())) << "affine " << affine;
    EXPECT_TRUE(test::MatrixNear(s.lambda, Eigen::Vector3d::Constant(2.8), 1e-12));

    const Mat3 q = Eigen::AngleAxisd(0.8, Vec3(0.3, 1, -0.2).normalized()).toRotationMatrix();
    RbfMorphOptions framed = gcv;
    framed.lambda_frame = Eigen::AngleAxisd(-0.4, Vec3::UnitZ()).toRotationMatrix();
    const RbfMorphSystem framed_system(src, framed);
    const Vertices turned =
        framed_system.Fit(dst * q.transpose(), nullptr, 4.0, nullptr, 0.7).Apply(probe);
    EXPECT_TRUE(test::MatrixNear(turned, want * q.transpose(), 1e-8 * want.norm()))
        << "affine " << affine;
  }
  RbfMorphOptions exact;
  exact.estimate_lambda = false;
  exact.lambda = 0;
  const RbfMorphSystem interpolating(src, exact);
  EXPECT_THROW(interpolating.Fit(dst, nullptr, 1.0, nullptr, 0.5), InvalidInputError);
  EXPECT_THROW(RbfMorphSystem(src).Fit(dst, nullptr, 1.0, nullptr, std::nan("")),
               InvalidInputError);
}

TEST(RbfMorph, BadLandmarksGiveClearErrors) {
  Vertices three = RandomPoints(3, 5);
  EXPECT_THROW(RbfMorph::Fit(three, three), InvalidInputError);
  Vertices dup = RandomPoints(6, 6);
  dup.row(4) = dup.row(1);
  try {
    RbfMorph::Fit(dup, dup, {}, nullptr, {"a", "b", "c", "d", "e", "f"});
    FAIL() << "no error for duplicated landmarks";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"b\" and \"e\""), std::string::npos)
        << e.what();
  }
  Vertices flat = RandomPoints(10, 8);
  flat.col(2).setConstant(1.5);
  try {
    RbfMorph::Fit(flat, flat);
    FAIL() << "no error for coplanar landmarks";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("one plane"), std::string::npos);
  }
  Vertices nan = RandomPoints(6, 9);
  nan(2, 1) = std::nan("");
  EXPECT_THROW(RbfMorph::Fit(nan, RandomPoints(6, 9)), InvalidInputError);
  EXPECT_THROW(RbfMorph::Fit(RandomPoints(6, 9), RandomPoints(7, 9)),
               InvalidInputError);
  RbfMorphOptions bad;
  bad.lambda = -1;
  EXPECT_THROW(RbfMorph::Fit(RandomPoints(6, 1), RandomPoints(6, 2), bad),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::clone
