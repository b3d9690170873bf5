#include "exclone/capture_video/triangulation.h"

#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "test_support.h"

namespace exclone {
namespace {

// Three cameras 1 m from a face-sized volume at the origin, looking at it
// from −30°, 0° and +30° (camera_from_world; the camera's +Z toward the
// origin).
CameraRig MakeRig() {
  CameraRig rig;
  for (double yaw : {-30.0, 0.0, 30.0}) {
    Camera c;
    c.image_width = 1280;
    c.image_height = 720;
    c.camera_matrix << 1400, 0, 640, 0, 1400, 360, 0, 0, 1;
    c.distortion.resize(5);
    c.distortion << -0.12, 0.05, 0.0005, -0.0003, 0.0;
    c.rotation = Eigen::AngleAxisd(yaw * M_PI / 180, Vec3::UnitY())
                     .toRotationMatrix();
    c.translation = Vec3(0, 0, 1000);
    rig.cameras.push_back(c);
  }
  return rig;
}

std::vector<Vec3> RandomPoints(int n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-80, 80);
  std::vector<Vec3> points;
  for (int i = 0; i < n; ++i) points.emplace_back(u(*rng), u(*rng), u(*rng));
  return points;
}

TEST(Triangulation, NoiseFreeViewsGiveTheExactPoint) {
  const CameraRig rig = MakeRig();
  std::mt19937 rng(1);
  for (const Vec3& x : RandomPoints(30, &rng)) {
    std::vector<Observation> obs;
    for (int c = 0; c < 3; ++c) obs.push_back({c, ProjectPoint(rig.cameras[c], x)});
    const TriangulatedPoint t = TriangulatePoint(rig, obs);
    ASSERT_TRUE(t.valid);
    EXPECT_TRUE(test::MatrixNear(t.point_in_world, x, 1e-6));
    EXPECT_LT(t.rms_error_px, 1e-6);
  }
}

TEST(Triangulation, NoisyViewsAndOutliersAreHandled) {
  const CameraRig rig = MakeRig();
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.5);  // px
  double sum_sq = 0;
  int n = 0, outliers_caught = 0;
  const std::vector<Vec3> points = RandomPoints(200, &rng);
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::vector<Observation> obs;
    for (int c = 0; c < 3; ++c) {
      obs.push_back({c, ProjectPoint(rig.cameras[c], points[i]) +
                            Vec2(noise(rng), noise(rng))});
    }
    const bool corrupt = i % 4 == 0;  // one view 25 px off
    if (corrupt) obs[i % 3].pixel += Vec2(25, -10);
    const TriangulatedPoint t = TriangulatePoint(rig, obs);
    ASSERT_TRUE(t.valid) << i;
    if (corrupt) {
      EXPECT_EQ(t.inliers.size(), 2u) << i;
      outliers_caught += t.inliers.size() == 2;
    }
    sum_sq += (t.point_in_world - points[i]).squaredNorm();
    ++n;
  }
  // 0.5 px at f = 1400 px and 1 m is 0.36 mm per axis on the image plane;
  // depth from ±30° baselines is ~2× worse: expect ~0.5 mm RMS, allow 1 mm.
  EXPECT_LT(std::sqrt(sum_sq / n), 1.0);
  EXPECT_EQ(outliers_caught, 50);
}

TEST(Triangulation, TwoInconsistentViewsAreRejected) {
  const CameraRig rig = MakeRig();
  const Vec3 x(10, 20, 30);
  std::vector<Observation> obs = {
      {0, ProjectPoint(rig.cameras[0], x)},
      {2, ProjectPoint(rig.cameras[2], x) + Vec2(0, 15)}};  // vertical error
  EXPECT_FALSE(TriangulatePoint(rig, obs).valid);
  obs.pop_back();
  EXPECT_FALSE(TriangulatePoint(rig, obs).valid);  // one view
  obs.push_back({7, Vec2(1, 1)});
  EXPECT_THROW(TriangulatePoint(rig, obs), InvalidInputError);
}

TEST(Triangulation, TracksAreMatchedByLabelAcrossCameras) {
  const CameraRig rig = MakeRig();
  const std::vector<Vec3> truth = {{0, 0, 0}, {40, -20, 10}, {-30, 25, -15}};
  std::vector<MarkerSequence> tracks(3);
  // Camera 1 lists the labels in another order and misses "c" in frame 1.
  const std::vector<std::vector<int>> order = {{0, 1, 2}, {2, 0, 1}, {1, 2, 0}};
  const std::vector<std::string> names = {"a", "b", "c"};
  for (int c = 0; c < 3; ++c) {
    for (int k : order[c]) tracks[c].labels.push_back(names[k]);
    tracks[c].descriptions.assign(3, "");
    tracks[c].frame_rate = 30;
    tracks[c].Allocate(2);
    for (int f = 0; f < 2; ++f) {
      for (int m = 0; m < 3; ++m) {
        const int k = order[c][m];
        if (c == 1 && f == 1 && k == 2) continue;
        const Vec2 p = ProjectPoint(rig.cameras[c], truth[k] + Vec3(f, 0, 0));
        tracks[c].SetPosition(f, MarkerId(m), Vec3(p.x(), p.y(), 0));
      }
    }
  }
  TriangulationSummary s;
  const MarkerSequence out = TriangulateTracks(rig, tracks, {}, &s);
  ASSERT_EQ(out.labels, names);
  ASSERT_EQ(out.num_frames(), 2);
  std::string why;
  EXPECT_TRUE(out.Check(&why)) << why;
  for (int f = 0; f < 2; ++f) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(out.IsValid(f, MarkerId(k)));
      EXPECT_TRUE(test::MatrixNear(out.Position(f, MarkerId(k)),
                                   truth[k] + Vec3(f, 0, 0), 1e-6));
    }
  }
  EXPECT_EQ(out.camera_masks(1, 2), 0b101);  // cameras 0 and 2 only
  EXPECT_EQ(out.camera_masks(0, 2), 0b111);
  EXPECT_EQ(s.triangulated, 6);
  tracks.pop_back();
  EXPECT_THROW(TriangulateTracks(rig, tracks), InvalidInputError);
}

}  // namespace
}  // namespace exclone
