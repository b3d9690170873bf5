#include "exclone/solve/surface_distance.h"

#include <cmath>

#include <gtest/gtest.h>

#include "shapes.h"
#include "synthetic_face.h"

namespace exclone::solve {
namespace {

TEST(SurfaceDistance, PlaneGridIsCloseToEuclidean) {
  const Mesh grid = test::MakeGrid(20, 20);  // [0,1]², quads
  SurfacePoint centre;
  centre.triangle = TriangleId(0);
  centre.barycentric = Vec3(1, 0, 0);
  const Vec3 p = Evaluate(grid.topology, grid.positions, centre);
  const Eigen::MatrixXd d =
      SurfaceDistancesToVertices(grid.topology, grid.positions, {centre});
  for (int v = 0; v < grid.num_vertices(); ++v) {
    const double e = (grid.positions.row(v).transpose() - p).norm();
    EXPECT_GE(d(v, 0), e - 1e-12);
    // 8-neighbour graph metric: at most 1/cos(22.5°) ≈ 8.3 % longer.
    EXPECT_LE(d(v, 0), 1.0824 * e + 1e-12);
  }
}

TEST(SurfaceDistance, ClosedMouthSlitSeparatesTheLips) {
  const test::SyntheticFace face = test::MakeSyntheticFace(0.5);
  // Two vertices at the same position on either side of the slit midline.
  int up = -1, lo = -1;
  for (int v = 0; v < face.mesh.num_vertices(); ++v) {
    if (std::abs(face.mesh.positions(v, 0)) < 1e-9 &&
        std::abs(face.mesh.positions(v, 1)) < 1e-9) {
      (face.side[v] > 0 ? up : lo) = v;
    }
  }
  ASSERT_GE(up, 0);
  ASSERT_GE(lo, 0);
  SurfacePoint at_lo = {};
  for (int t = 0; t < face.mesh.topology.num_triangles(); ++t) {
    for (int c = 0; c < 3; ++c) {
      if (face.mesh.topology.triangles()(t, c) == lo) {
        at_lo.triangle = TriangleId(t);
        at_lo.barycentric = Vec3::Zero();
        at_lo.barycentric[c] = 1;
      }
    }
  }
  const Eigen::MatrixXd d = SurfaceDistancesToVertices(
      face.mesh.topology, face.mesh.positions, {at_lo});
  EXPECT_EQ(d(lo, 0), 0.0);
  // Around a corner at x = ±2.5: at least 2 × 2.5 cm.
  EXPECT_GT(d(up, 0), 5.0);
  // Cut-off: nothing beyond max_distance.
  const Eigen::MatrixXd c = SurfaceDistancesToVertices(
      face.mesh.topology, face.mesh.positions, {at_lo}, 1.0);
  EXPECT_TRUE(std::isinf(c(up, 0)));
}

}  // namespace
}  // namespace exclone::solve
