#include "exclone/controls/mixing.h"

#include "exclone/core/errors.h"

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::controls {
namespace {

TEST(Mixing, WeightedSumOfMotionVectorsWithTimeVaryingWeights) {
  Vertices neutral(2, 3);
  neutral << 0, 0, 0, 1, 1, 1;
  Animation a, b;
  a.Resize(4, 2);
  b.Resize(4, 2);
  for (int f = 0; f < 4; ++f) {
    a.SetFrame(f, neutral + Vertices::Constant(2, 3, 1.0 * f));
    b.SetFrame(f, neutral + Vertices::Constant(2, 3, -2.0));
  }
  std::vector<double> wa = {0, 0.5, 1, 2};
  const Animation m = MixAnimations(neutral, {{&a, wa}, {&b, {0.25}}}, 4, 30);
  for (int f = 0; f < 4; ++f) {
    const double expected_motion = wa[f] * f + 0.25 * -2.0;
    EXPECT_TRUE(test::MatrixNear(
        m.Frame(f), neutral + Vertices::Constant(2, 3, expected_motion), 1e-6));
  }
}

TEST(Mixing, SourcesAtAnotherFrameRateAreInterpolatedAndHeld) {
  Vertices neutral = Vertices::Zero(1, 3);
  Animation a;
  a.frame_rate = 15;  // half the output rate
  a.Resize(3, 1);
  for (int f = 0; f < 3; ++f) a.SetFrame(f, Vertices::Constant(1, 3, f));
  const Animation m = MixAnimations(neutral, {{&a, {1.0}}}, 7, 30);
  const double expected[] = {0, 0.5, 1, 1.5, 2, 2, 2};
  for (int k = 0; k < 7; ++k) EXPECT_NEAR(m.frames(k, 0), expected[k], 1e-6);
}

TEST(Mixing, BlendshapeTracks) {
  Vertices neutral = Vertices::Zero(2, 3);
  BlendshapeSet s;
  s.names = {"jawOpen", "smile"};
  s.deltas = {Vertices::Constant(2, 3, 1.0), Vertices::Constant(2, 3, 10.0)};
  Eigen::MatrixXd w(2, 2);
  w << 0.5, 0, 1, 0.1;
  const Animation m = AnimateBlendshapes(neutral, s, w, 30);
  EXPECT_NEAR(m.frames(0, 0), 0.5, 1e-6);
  EXPECT_NEAR(m.frames(1, 5), 2.0, 1e-6);
  EXPECT_THROW(AnimateBlendshapes(neutral, s, Eigen::MatrixXd(2, 3), 30),
               InvalidInputError);
}

TEST(Mixing, RejectsMismatchedSources) {
  Vertices neutral = Vertices::Zero(2, 3);
  Animation a;
  a.Resize(3, 3);
  EXPECT_THROW(MixAnimations(neutral, {{&a, {1.0}}}, 3, 30), InvalidInputError);
  Animation b;
  b.Resize(3, 2);
  EXPECT_THROW(MixAnimations(neutral, {{&b, {1.0, 2.0}}}, 3, 30),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::controls
