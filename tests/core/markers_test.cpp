#include "exclone/core/markers.h"

#include <gtest/gtest.h>

namespace exclone {
namespace {

TEST(MarkerSequence, AllocateMakesEverySampleInvalid) {
  MarkerSequence seq;
  seq.labels = {"a", "b"};
  seq.Allocate(3);
  EXPECT_EQ(seq.num_frames(), 3);
  EXPECT_EQ(seq.InvalidSampleCount(), 6);
  EXPECT_TRUE(seq.Check());
  seq.SetPosition(1, MarkerId(1), Vec3(1, 2, 3));
  EXPECT_TRUE(seq.IsValid(1, MarkerId(1)));
  EXPECT_EQ(seq.Position(1, MarkerId(1)), Vec3(1, 2, 3));
  EXPECT_EQ(seq.ValidCount(MarkerId(1)), 1);
  EXPECT_EQ(seq.InvalidSampleCount(), 5);
  EXPECT_EQ(seq.FindMarker("b")->value(), 1);
  EXPECT_FALSE(seq.FindMarker("c").has_value());
}

TEST(MarkerSequence, CheckCatchesValidNaN) {
  MarkerSequence seq;
  seq.labels = {"a"};
  seq.Allocate(2);
  seq.valid(0, 0) = 1;  // valid flag without a position
  std::string why;
  EXPECT_FALSE(seq.Check(&why));
  EXPECT_NE(why.find("valid but not finite"), std::string::npos);
}

}  // namespace
}  // namespace exclone
