#include "exclone/solve/stabilisation.h"

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "synthetic_face.h"

namespace exclone::solve {
namespace {

std::vector<MarkerId> RigidIds(const test::SyntheticTake& take) {
  std::vector<MarkerId> ids;
  for (const std::string& l : take.rigid_labels) {
    ids.push_back(*take.sequence.FindMarker(l));
  }
  return ids;
}

TEST(Stabilisation, RecoversTheKnownHeadMotion) {
  const test::SyntheticFace face = test::MakeSyntheticFace(1.0);
  const test::SyntheticTake take = test::MakeSyntheticTake(face);
  const PoseTrack track = EstimateHeadPoses(take.sequence, RigidIds(take), 0);
  ASSERT_EQ(track.poses.size(), take.head_motion.size());
  for (std::size_t f = 0; f < track.poses.size(); ++f) {
    ASSERT_TRUE(track.poses[f].valid);
    const Rigid3& got = track.poses[f].capture_from_head;
    const Rigid3& want = take.head_motion[f];
    EXPECT_LT(got.rotation.angularDistance(want.rotation), 1e-9) << f;
    EXPECT_LT((got.translation - want.translation).norm(), 1e-6) << f;
  }
  EXPECT_LT(track.rms_residual_mm, 1e-6);
}

TEST(Stabilisation, HuberRefinementResistsASlippedMarker) {
  const test::SyntheticFace face = test::MakeSyntheticFace(1.0);
  test::SyntheticTakeOptions o;
  o.num_frames = 10;
  const test::SyntheticTake take = test::MakeSyntheticTake(face, o);
  const auto ids = RigidIds(take);
  // Frame 5: one head marker slipped 8 mm. Add a fifth rigid marker so the
  // other four outvote it.
  Vertices in_head(5, 3), in_capture(5, 3);
  const Rigid3& pose = take.head_motion[5];
  for (int i = 0; i < 4; ++i) {
    in_head.row(i) = take.sequence.Position(0, ids[i]).transpose();
    in_capture.row(i) = take.sequence.Position(5, ids[i]).transpose();
  }
  in_head.row(4) = (in_head.row(0) + in_head.row(2)) / 2 + Eigen::RowVector3d(0, 30, 0);
  in_capture.row(4) = pose.Apply(Vec3(in_head.row(4).transpose())).transpose();
  in_capture(1, 0) += 8.0;
  const std::vector<bool> all(5, true);
  StabilisationOptions plain;
  plain.refine = false;
  const HeadPose closed = FitHeadPose(in_head, in_capture, all, plain);
  const HeadPose robust = FitHeadPose(in_head, in_capture, all);
  auto error = [&](const HeadPose& p) {
    return (p.capture_from_head.translation - pose.translation).norm() +
           100 * p.capture_from_head.rotation.angularDistance(pose.rotation);
  };
  EXPECT_LT(error(robust), error(closed));
  EXPECT_GT(robust.max_residual_mm, 6.0);  // the slipped marker stands out
}

TEST(Stabilisation, TooFewRigidMarkers) {
  const test::SyntheticFace face = test::MakeSyntheticFace(1.0);
  test::SyntheticTakeOptions o;
  o.num_frames = 5;
  test::SyntheticTake take = test::MakeSyntheticTake(face, o);
  const auto ids = RigidIds(take);
  take.sequence.SetInvalid(2, ids[0]);
  take.sequence.SetInvalid(2, ids[1]);
  const PoseTrack track = EstimateHeadPoses(take.sequence, ids, 0);
  EXPECT_FALSE(track.poses[2].valid);
  EXPECT_EQ(track.num_invalid_frames, 1);
  EXPECT_TRUE(track.poses[2].capture_from_head.translation.allFinite());
  take.sequence.SetInvalid(0, ids[0]);
  take.sequence.SetInvalid(0, ids[1]);
  EXPECT_THROW(EstimateHeadPoses(take.sequence, ids, 0), InvalidInputError);
}

}  // namespace
}  // namespace exclone::solve
