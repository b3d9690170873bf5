#include "exclone/core/aabb_tree.h"

#include <random>

#include <gtest/gtest.h>

#include "shapes.h"

namespace exclone {
namespace {

Vec3 Corner(const Mesh& m, int t, int k) {
  return m.positions.row(m.topology.triangles()(t, k)).transpose();
}

// Brute-force closest distance over all triangles (sampled exactly with
// the same ground truth as the tree would need: project and clamp).
double BruteForceDistance(const Mesh& m, const Vec3& p) {
  double best = 1e300;
  for (int t = 0; t < m.topology.num_triangles(); ++t) {
    // Dense barycentric sampling is too slow; instead use the tree on a
    // one-triangle mesh, which is tested analytically below.
    const Triangles one = m.topology.triangles().row(t);
    const MeshTopology tt = MeshTopology::FromTriangles(m.num_vertices(), one);
    const AabbTree single(tt, m.positions);
    best = std::min(best, std::sqrt(single.ClosestPoint(p)->squared_distance));
  }
  return best;
}

TEST(AabbTree, ClosestPointOnOneTriangleIsAnalytic) {
  Mesh m;
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 2, 0, 0, 0, 2, 0;
  m.topology = MeshTopology::FromPolygons(3, {{0, 1, 2}});
  const AabbTree tree(m.topology, m.positions);
  // Above the interior: straight down.
  auto hit = tree.ClosestPoint(Vec3(0.5, 0.5, 3));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->squared_distance, 9.0, 1e-12);
  EXPECT_TRUE(hit->barycentric.isApprox(Vec3(0.5, 0.25, 0.25)));
  // Beyond corner 1: the corner itself.
  hit = tree.ClosestPoint(Vec3(5, -1, 0));
  EXPECT_TRUE(hit->point.isApprox(Vec3(2, 0, 0)));
  EXPECT_TRUE(hit->barycentric.isApprox(Vec3(0, 1, 0)));
  // Beyond the hypotenuse: its projection.
  hit = tree.ClosestPoint(Vec3(2, 2, 0));
  EXPECT_TRUE(hit->point.isApprox(Vec3(1, 1, 0)));
  EXPECT_NEAR(hit->squared_distance, 2.0, 1e-12);
}

TEST(AabbTree, ClosestPointAgreesWithBruteForceOnASphere) {
  const Mesh s = test::MakeIcosphere(2);
  const AabbTree tree(s.topology, s.positions);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int i = 0; i < 40; ++i) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const auto hit = tree.ClosestPoint(p);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(std::sqrt(hit->squared_distance), BruteForceDistance(s, p),
                1e-12);
    // The returned barycentric coordinates reproduce the point.
    const int t = hit->triangle.value();
    const Vec3 q = hit->barycentric[0] * Corner(s, t, 0) +
                   hit->barycentric[1] * Corner(s, t, 1) +
                   hit->barycentric[2] * Corner(s, t, 2);
    EXPECT_TRUE(q.isApprox(hit->point, 1e-12));
    EXPECT_NEAR(hit->barycentric.sum(), 1.0, 1e-12);
  }
}

TEST(AabbTree, ClosestPointRespectsMaxDistance) {
  const Mesh s = test::MakeIcosphere(1);
  const AabbTree tree(s.topology, s.positions);
  EXPECT_FALSE(tree.ClosestPoint(Vec3(0, 0, 5), 1.0));
  EXPECT_TRUE(tree.ClosestPoint(Vec3(0, 0, 5), 4.5));
}

TEST(AabbTree, RaysHitTheSphereWhereTheyShould) {
  const Mesh s = test::MakeIcosphere(3);
  const AabbTree tree(s.topology, s.positions);
  // From the centre outward along +X: one hit near x = 1.
  auto hit = tree.Raycast(Vec3::Zero(), Vec3(1, 0, 0));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->point.x(), 1.0, 0.01);
  EXPECT_GT(hit->t, 0);
  // From outside, pointing away: no hit unless both directions are allowed.
  EXPECT_FALSE(tree.Raycast(Vec3(3, 0, 0), Vec3(1, 0, 0)));
  RayOptions both;
  both.both_directions = true;
  hit = tree.Raycast(Vec3(3, 0, 0), Vec3(1, 0, 0), both);
  ASSERT_TRUE(hit);
  EXPECT_LT(hit->t, 0);
  EXPECT_NEAR(hit->point.x(), 1.0, 0.01);  // the nearer side, not x = −1
  // Missing the sphere entirely.
  EXPECT_FALSE(tree.Raycast(Vec3(0, 2, 0), Vec3(1, 0, 0), both));
  // A hit is on the triangle it names.
  const int t = hit->triangle.value();
  const Vec3 q = hit->barycentric[0] * Corner(s, t, 0) +
                 hit->barycentric[1] * Corner(s, t, 1) +
                 hit->barycentric[2] * Corner(s, t, 2);
  EXPECT_TRUE(q.isApprox(hit->point, 1e-9));
}

TEST(AabbTree, BarycentricToleranceWidensTriangles) {
  Mesh m;
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.topology = MeshTopology::FromPolygons(3, {{0, 1, 2}});
  const AabbTree tree(m.topology, m.positions);
  // Just outside the edge x = 0 (barycentric of vertex 1 = −0.003).
  const Vec3 o(-0.003, 0.3, 1), d(0, 0, -1);
  EXPECT_FALSE(tree.Raycast(o, d));
  RayOptions tol;
  tol.barycentric_tolerance = 0.005;
  const auto hit = tree.Raycast(o, d, tol);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->barycentric[1], -0.003, 1e-12);
  RayOptions tight;
  tight.barycentric_tolerance = 0.002;
  EXPECT_FALSE(tree.Raycast(o, d, tight));
}

TEST(AabbTree, RefitFollowsNewPositions) {
  const Mesh s = test::MakeIcosphere(2);
  AabbTree tree(s.topology, s.positions);
  tree.Refit(2.0 * s.positions);
  const auto hit = tree.Raycast(Vec3::Zero(), Vec3(0, 0, 1));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->point.z(), 2.0, 0.02);
  EXPECT_NEAR(std::sqrt(tree.ClosestPoint(Vec3(0, 0, 3))->squared_distance),
              1.0, 0.02);
}

}  // namespace
}  // namespace exclone
