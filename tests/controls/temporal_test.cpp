#include "exclone/controls/temporal.h"

#include "exclone/core/errors.h"

#include <cmath>

#include "test_support.h"
#include <Eigen/QR>
#include <gtest/gtest.h>

namespace exclone::controls {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Least-squares amplitude and phase of a sinusoid of known frequency over
// samples [begin, end).
void FitSinusoid(const Eigen::VectorXd& x,
                 double fs,
                 double f,
                 int begin,
                 int end,
                 double* amplitude,
                 double* phase) {
  Eigen::MatrixXd A(end - begin, 2);
  Eigen::VectorXd b(end - begin);
  for (int i = begin; i < end; ++i) {
    A(i - begin, 0) = std::sin(2 * kPi * f * i / fs);
    A(i - begin, 1) = std::cos(2 * kPi * f * i / fs);
    b[i - begin] = x[i];
  }
  const Eigen::Vector2d c = A.colPivHouseholderQr().solve(b);
  *amplitude = c.norm();
  *phase = std::atan2(c[1], c[0]);
}

TEST(LowPass, SinusoidAboveCutoffIsAttenuatedByTheAnalyticGainWithZeroPhase) {
  const double fs = 60.0, fc = 6.0;
  for (int order : {1, 2, 3, 4}) {
    LowPassOptions options;
    options.cutoff_hz = fc;
    options.order = order;
    const auto sections = DesignButterworthLowPass(options, fs);
    for (double f : {3.0, 6.0, 9.0, 15.0}) {
      const int n = 1200;
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; ++i) x[i] = std::sin(2 * kPi * f * i / fs + 0.3);
      const Eigen::VectorXd y = FiltFilt(sections, x, fs, fc);
      double amp = 0, phase = 0;
      // Away from the edges (the start-up transient lives in the padding,
      // but the reflection is not exactly steady state for a sinusoid).
      FitSinusoid(y, fs, f, 200, n - 200, &amp, &phase);
      // |H|² of the digital Butterworth with prewarping, written out here
      // independently of ZeroPhaseGain.
      const double r = std::tan(kPi * f / fs) / std::tan(kPi * fc / fs);
      const double expected = 1.0 / (1.0 + std::pow(r, 2 * order));
      EXPECT_NEAR(amp, expected, 1e-6) << "order " << order << " f " << f;
      EXPECT_NEAR(ZeroPhaseGain(options, fs, f), expected, 1e-12);
      if (expected > 1e-3) {
        EXPECT_NEAR(phase, 0.3, 1e-6) << "order " << order << " f " << f;
      }
    }
  }
}

TEST(LowPass, AttenuatesAtCutoffToHalfAfterTwoPasses) {
  LowPassOptions options;
  options.cutoff_hz = 5.0;
  EXPECT_NEAR(ZeroPhaseGain(options, 30.0, 5.0), 0.5, 1e-12);
}

TEST(LowPass, ConstantPassesExactlyIncludingEdges) {
  Animation a;
  a.frame_rate = 30;
  a.Resize(40, 2);
  a.frames.setConstant(3.25f);
  LowPassOptions options;
  options.cutoff_hz = 4;
  const Animation b = LowPassFilter(a, options);
  EXPECT_TRUE(test::MatrixNear(b.frames, a.frames, 1e-5));
}

TEST(LowPass, LinearRampIsKeptNearTheEdges) {
  // Odd reflection makes a ramp continue as a ramp, so after the transient
  // in the padding the ramp comes out unchanged, edges included.
  const int n = 90;
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x[i] = 0.5 * i - 3.0;
  LowPassOptions options;
  options.cutoff_hz = 3;
  const auto sections = DesignButterworthLowPass(options, 30.0);
  const Eigen::VectorXd y = FiltFilt(sections, x, 30.0, 3.0);
  EXPECT_LT((y - x).cwiseAbs().maxCoeff(), 1e-3 * 0.5 * n);
}

TEST(LowPass, RejectsCutoffAtOrAboveNyquist) {
  LowPassOptions options;
  options.cutoff_hz = 15;
  std::string why;
  EXPECT_FALSE(options.Check(30.0, &why));
  EXPECT_NE(why.find("Nyquist"), std::string::npos);
  EXPECT_THROW(DesignButterworthLowPass(options, 30.0), InvalidInputError);
}

Animation LinearMotion(int frames, int vertices) {
  Animation a;
  a.frame_rate = 24;
  a.Resize(frames, vertices);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < 3 * vertices; ++c)
      a.frames(f, c) = static_cast<float>(0.25 * f * (c + 1) - c);
  return a;
}

TEST(RemapTime, HalfSpeedDoublesTheSpanAndIsExactOnLinearMotion) {
  const Animation a = LinearMotion(31, 3);
  for (auto interp : {Interpolation::kLinear, Interpolation::kCatmullRom}) {
    const Animation b = RemapTime(a, 0.5, interp);
    ASSERT_EQ(b.num_frames(), 2 * 31 - 1);
    EXPECT_EQ(b.frame_rate, a.frame_rate);
    for (int k = 0; k < b.num_frames(); ++k) {
      for (int c = 0; c < 9; ++c) {
        const double expected = 0.25 * (0.5 * k) * (c + 1) - c;
        EXPECT_NEAR(b.frames(k, c), expected, 1e-5) << k << "," << c;
      }
    }
  }
}

TEST(RemapTime, DoubleSpeedKeepsEveryOtherFrame) {
  const Animation a = LinearMotion(11, 2);
  const Animation b = RemapTime(a, 2.0);
  ASSERT_EQ(b.num_frames(), 6);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(b.frames.row(k), a.frames.row(2 * k));
}

TEST(RemapTime, CatmullRomInterpolatesAQuadraticBetterThanLinear) {
  Animation a;
  a.Resize(20, 1);
  for (int f = 0; f < 20; ++f) a.frames.row(f).setConstant(float(f * f));
  const Animation lin = RemapTime(a, 0.5, Interpolation::kLinear);
  const Animation cr = RemapTime(a, 0.5, Interpolation::kCatmullRom);
  // Interior half frames: true value (k/2)², linear is off by 0.25,
  // Catmull-Rom is exact on quadratics in the interior.
  for (int k = 3; k < 35; k += 2) {
    EXPECT_NEAR(lin.frames(k, 0), 0.25 * k * k + 0.25, 1e-3);
    EXPECT_NEAR(cr.frames(k, 0), 0.25 * k * k, 1e-3);
  }
}

TEST(RemapTime, RejectsBadSpeed) {
  const Animation a = LinearMotion(3, 1);
  EXPECT_THROW(RemapTime(a, 0.0), InvalidInputError);
  EXPECT_THROW(RemapTime(a, -1.0), InvalidInputError);
  EXPECT_THROW(RemapTime(a, NAN), InvalidInputError);
}

}  // namespace
}  // namespace exclone::controls
