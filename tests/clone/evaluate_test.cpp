#include "exclone/clone/evaluate.h"

#include <gtest/gtest.h>

#include "exclone/core/errors.h"

namespace exclone::clone {
namespace {

TEST(Evaluate, Eq20And21OnAKnownError) {
  // Four vertices in a box of size (2, 4, 8); motions along x of 1, 2, 0.005,
  // 0 (the last two below 1 % of the largest: not counted).
  Vertices neutral(4, 3);
  neutral << 0, 0, 0, 2, 0, 0, 0, 4, 0, 0, 0, 8;
  Vertices reference = neutral;
  reference(0, 0) += 1;
  reference(1, 0) += 2;
  reference(2, 0) += 0.005;
  Vertices result = reference;
  result(0, 1) += 0.1;   // 10 % of a motion of 1
  result(1, 2) += 0.1;   // 5 % of a motion of 2
  result(2, 0) += 1.0;   // ignored: that vertex does not move enough
  const ExpressionError e = EvaluateExpression(neutral, reference, result, {}, "x");
  EXPECT_EQ(e.num_moving, 2);
  EXPECT_NEAR(e.percent_of_motion, (10.0 + 5.0) / 2, 1e-12);
  EXPECT_NEAR(e.percent_of_face.x(), 0.0, 1e-12);
  EXPECT_NEAR(e.percent_of_face.y(), 100.0 * 0.1 / 4 / 2, 1e-12);
  EXPECT_NEAR(e.percent_of_face.z(), 100.0 * 0.1 / 8 / 2, 1e-12);
  EXPECT_NEAR(e.max_reference_motion, 2.0, 1e-15);
  EXPECT_NEAR(e.max_position_error, 1.0, 1e-15);
  const EvaluationReport r = Summarise({e, EvaluateExpression(neutral, reference, reference)});
  EXPECT_NEAR(r.mean_percent_of_motion, 7.5 / 2, 1e-12);
  EXPECT_THROW(EvaluateExpression(neutral, reference, Vertices::Zero(3, 3)),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::clone
