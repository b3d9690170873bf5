// Gap filling: analytic trajectories with known answers.
#include "exclone/capture/gap_filling.h"

#include "exclone/core/errors.h"

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::capture {
namespace {

// p(t) = a + b t + c t² per axis, t = frame index.
Vec3 Quadratic(int f) {
  const double t = f;
  return Vec3(1 + 2 * t + 0.5 * t * t, -3 + 0.25 * t - 0.125 * t * t,
              100 - t + 0.01 * t * t);
}

MarkerSequence QuadraticSequence(int frames) {
  MarkerSequence s;
  s.labels = {"q", "r"};
  s.frame_rate = 100;
  s.Allocate(frames);
  for (int f = 0; f < frames; ++f) {
    s.SetPosition(f, MarkerId(0), Quadratic(f));
    s.SetPosition(f, MarkerId(1), Vec3(f, 2 * f, 3 * f));
    s.residuals(f, 0) = s.residuals(f, 1) = 0.5f;
  }
  return s;
}

TEST(GapFilling, ReproducesQuadraticMotionExactly) {
  MarkerSequence s = QuadraticSequence(40);
  for (int f = 10; f < 16; ++f) s.SetInvalid(f, MarkerId(0));  // 6 frames
  GapFillOptions options;
  options.max_gap_frames = 6;
  const GapFillSummary summary = FillGaps(options, &s);
  ASSERT_EQ(summary.filled.size(), 1u);
  EXPECT_EQ(summary.filled[0].first_frame, 10);
  EXPECT_EQ(summary.filled[0].length, 6);
  EXPECT_EQ(summary.samples_filled, 6);
  EXPECT_TRUE(summary.left.empty());
  for (int f = 10; f < 16; ++f) {
    ASSERT_TRUE(s.IsValid(f, MarkerId(0)));
    EXPECT_TRUE(
        test::MatrixNear(s.Position(f, MarkerId(0)), Quadratic(f), 1e-9))
        << f;
    EXPECT_EQ(s.residuals(f, 0), 0.0f);  // interpolated
  }
  EXPECT_TRUE(s.Check());
}

TEST(GapFilling, LinearMotionWithOneSidedNeighbours) {
  MarkerSequence s = QuadraticSequence(8);
  // Marker r is linear; leave only frames 0 and 7 around a 6-frame gap.
  for (int f = 1; f < 7; ++f) s.SetInvalid(f, MarkerId(1));
  FillGaps({}, &s);
  for (int f = 1; f < 7; ++f)
    EXPECT_TRUE(test::MatrixNear(s.Position(f, MarkerId(1)),
                                 Vec3(f, 2 * f, 3 * f), 1e-9))
        << f;
}

TEST(GapFilling, LeavesLongAndEdgeGapsInvalid) {
  MarkerSequence s = QuadraticSequence(50);
  for (int f = 0; f < 3; ++f) s.SetInvalid(f, MarkerId(0));    // leading
  for (int f = 10; f < 30; ++f) s.SetInvalid(f, MarkerId(0));  // 20 frames
  for (int f = 47; f < 50; ++f) s.SetInvalid(f, MarkerId(0));  // trailing
  for (int f = 35; f < 37; ++f) s.SetInvalid(f, MarkerId(1));  // short
  const GapFillSummary summary = FillGaps({}, &s);             // max 10
  EXPECT_EQ(summary.filled.size(), 1u);
  EXPECT_EQ(summary.left.size(), 3u);
  EXPECT_EQ(summary.samples_left, 26);
  EXPECT_EQ(summary.samples_filled, 2);
  EXPECT_EQ(s.ValidCount(MarkerId(0)), 50 - 26);
  EXPECT_EQ(s.ValidCount(MarkerId(1)), 50);
  EXPECT_EQ(summary.BriefReport(),
            "filled 1 gaps (2 samples), left 3 gaps (26 samples)");
  const std::vector<Gap> gaps = FindGaps(s, MarkerId(0));
  ASSERT_EQ(gaps.size(), 3u);
  EXPECT_EQ(gaps[1].first_frame, 10);
  EXPECT_EQ(gaps[1].length, 20);
}

TEST(GapFilling, RejectsBadOptions) {
  MarkerSequence s = QuadraticSequence(5);
  GapFillOptions options;
  options.max_gap_frames = -1;
  EXPECT_FALSE(options.Check());
  EXPECT_THROW(FillGaps(options, &s), InvalidInputError);
  EXPECT_THROW(FindGaps(s, MarkerId(7)), InvalidInputError);
}

}  // namespace
}  // namespace exclone::capture
