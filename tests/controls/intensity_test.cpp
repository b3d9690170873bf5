#include "exclone/controls/intensity.h"

#include "exclone/core/errors.h"

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::controls {
namespace {

struct Fixture {
  Vertices neutral;
  Animation anim;
};

Fixture MakeFixture() {
  Fixture x;
  x.neutral.resize(4, 3);
  x.neutral << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  x.anim.Resize(3, 4);
  for (int f = 0; f < 3; ++f) {
    Vertices p = x.neutral;
    for (int v = 0; v < 4; ++v)
      p.row(v) += Vec3(0.1 * f, -0.2 * v, 0.05 * f * v);
    x.anim.SetFrame(f, p);
  }
  return x;
}

TEST(Intensity, ZeroGivesTheNeutralAndTwoDoublesTheMotion) {
  const Fixture x = MakeFixture();
  IntensityOptions zero;
  zero.global = 0;
  const Animation n = ScaleMotion(x.anim, x.neutral, VertexGains(4, {}, zero));
  IntensityOptions two;
  two.global = 2;
  const Animation d = ScaleMotion(x.anim, x.neutral, VertexGains(4, {}, two));
  for (int f = 0; f < 3; ++f) {
    EXPECT_TRUE(test::MatrixNear(n.Frame(f), x.neutral, 1e-7));
    const Vertices motion = x.anim.Frame(f) - x.neutral;
    EXPECT_TRUE(test::MatrixNear(d.Frame(f) - x.neutral, 2.0 * motion, 1e-6));
  }
}

TEST(Intensity, RegionGainAppliesOnlyInsideTheRegionAndBlendsOverlaps) {
  const std::vector<Region> regions = {
      RegionFromVertexGroup("mouth", 4, {0, 1}),
      RegionFromVertexGroup("jaw", 4, {1, 2})};
  IntensityOptions o;
  o.global = 1.5;
  o.region_gains = {{"mouth", 0.0}, {"jaw", 3.0}};
  const Eigen::VectorXd g = VertexGains(4, regions, o);
  EXPECT_DOUBLE_EQ(g[0], 0.0);                         // mouth only
  EXPECT_DOUBLE_EQ(g[1], 1.5 * (1 + (-1 + 2) / 2.0));  // both, averaged
  EXPECT_DOUBLE_EQ(g[2], 1.5 * 3.0);                   // jaw only
  EXPECT_DOUBLE_EQ(g[3], 1.5);                         // neither
}

TEST(Intensity, UnknownRegionIsAnError) {
  IntensityOptions o;
  o.region_gains = {{"ears", 2.0}};
  EXPECT_THROW(VertexGains(4, {}, o), InvalidInputError);
  EXPECT_THROW(RegionFromVertexGroup("x", 4, {4}), InvalidInputError);
}

TEST(DefaultRegions, EachRegionIsOneAtItsLandmarksAndZeroFarAway) {
  LandmarkMap lm = {{"eye_socket_left", {3, 3, 0}},
                    {"eye_socket_right", {-3, 3, 0}},
                    {"nose_top", {0, 3, 1}},
                    {"nose_tip", {0, 0, 3}},
                    {"nose_bottom", {0, -1, 2}},
                    {"lip_top", {0, -2.5, 1.5}},
                    {"lip_bottom", {0, -3.5, 1.5}},
                    {"mouth_corner_left", {2, -3, 1}},
                    {"mouth_corner_right", {-2, -3, 1}},
                    {"chin", {0, -6, 1}}};
  Vertices p(6, 3);
  p << 3, 3, 0,      // left eye socket
      3, 5.7, 0,     // 0.45·d above it: brow
      0, 0, 3,       // nose tip
      0, -2.5, 1.5,  // upper lip
      0, -6, 1,      // chin
      0, 30, 0;      // far away
  const auto regions = DefaultFaceRegions(p, lm);
  ASSERT_EQ(regions.size(), 5u);
  const char* names[] = {"brows", "eyes", "nose", "mouth", "jaw"};
  const int at[] = {1, 0, 2, 3, 4};
  for (int r = 0; r < 5; ++r) {
    EXPECT_EQ(regions[r].name, names[r]);
    EXPECT_DOUBLE_EQ(regions[r].weights[at[r]], 1.0) << names[r];
    EXPECT_DOUBLE_EQ(regions[r].weights[5], 0.0) << names[r];
    EXPECT_GE(regions[r].weights.minCoeff(), 0.0);
    EXPECT_LE(regions[r].weights.maxCoeff(), 1.0);
  }
  EXPECT_DOUBLE_EQ(regions[4].weights[0], 0.0);  // jaw stays below the mouth
  lm.erase("chin");
  EXPECT_THROW(DefaultFaceRegions(p, lm), InvalidInputError);
}

}  // namespace
}  // namespace exclone::controls
