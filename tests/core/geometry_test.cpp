#include "exclone/core/geometry.h"

#include <cmath>

#include <random>
#include <map>
#include <algorithm>
#include <gtest/gtest.h>

#include "exclone/core/validation.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone {
namespace {

constexpr double kTol = 1e-12;

TEST(Geometry, CubeAreasNormalsAndVolume) {
  const Mesh cube = test::MakeCube();
  EXPECT_NEAR(SurfaceArea(cube.topology, cube.positions), 6.0, kTol);
  EXPECT_NEAR(SignedVolume(cube.topology, cube.positions), 1.0, kTol);
  const Vertices n = FaceNormals(cube.topology, cube.positions);
  // Each face normal is an axis pointing away from the centre.
  for (int f = 0; f < 6; ++f) {
    Vec3 c = Vec3::Zero();
    for (int v : cube.topology.FaceVertices(FaceId(f)))
      c += cube.positions.row(v).transpose();
    c = c / 4.0 - Vec3(0.5, 0.5, 0.5);
    EXPECT_TRUE(test::MatrixNear(n.row(f), 2.0 * c.transpose(), kTol)) << f;
  }
  // Vertex normals of a cube corner: the normalised diagonal.
  const Vertices vn = VertexNormals(cube.topology, cube.positions);
  EXPECT_TRUE(test::MatrixNear(vn.row(7),
                               Vec3(1, 1, 1).normalized().transpose(), kTol));
  EXPECT_NEAR(OutwardFacingFraction(cube.topology, cube.positions), 1.0, kTol);
}

TEST(Geometry, FlippedCubeHasNegativeVolumeAndFacesInward) {
  const Mesh cube = test::MakeCube();
  std::vector<std::vector<int>> flipped;
  for (int f = 0; f < 6; ++f) {
    const IndexRange p = cube.topology.FaceVertices(FaceId(f));
    flipped.push_back(std::vector<int>(p.begin(), p.end()));
    std::reverse(flipped.back().begin(), flipped.back().end());
  }
  const MeshTopology t = MeshTopology::FromPolygons(8, flipped);
  EXPECT_NEAR(SignedVolume(t, cube.positions), -1.0, kTol);
  EXPECT_NEAR(OutwardFacingFraction(t, cube.positions), 0.0, kTol);
}

TEST(Geometry, IcosphereApproachesTheSphere) {
  const Mesh s = test::MakeIcosphere(4);
  // Inscribed polyhedron: area and volume slightly below 4π and 4π/3.
  const double area = SurfaceArea(s.topology, s.positions);
  const double volume = SignedVolume(s.topology, s.positions);
  EXPECT_LT(area, 4 * M_PI);
  EXPECT_GT(area, 0.99 * 4 * M_PI);
  EXPECT_LT(volume, 4 * M_PI / 3);
  EXPECT_GT(volume, 0.985 * 4 * M_PI / 3);
  // Area-weighted vertex normals of a sphere point radially.
  const Vertices vn = VertexNormals(s.topology, s.positions);
  double worst = 0;
  for (int v = 0; v < s.num_vertices(); ++v)
    worst = std::max(worst, (vn.row(v) - s.positions.row(v)).norm());
  EXPECT_LT(worst, 1e-2);
}

TEST(Geometry, BoundingBoxAndCentroid) {
  const Mesh cube = test::MakeCube();
  const Box3 box = BoundingBox(cube.positions);
  EXPECT_TRUE(box.min().isApprox(Vec3(0, 0, 0)));
  EXPECT_TRUE(box.max().isApprox(Vec3(1, 1, 1)));
  const Box3 sub = BoundingBox(cube.positions, {0, 1});
  EXPECT_TRUE(sub.max().isApprox(Vec3(1, 0, 0)));
  EXPECT_TRUE(Centroid(cube.positions).isApprox(Vec3(0.5, 0.5, 0.5)));
}

TEST(Geometry, FindsDuplicatedVertexGroups) {
  Vertices p(6, 3);
  p << 0, 0, 0,  //
      1, 0, 0,   //
      0, 0, 1e-9,  // duplicate of 0 within the tolerance
      2, 0, 0,   //
      1, 0, 0,   // exact duplicate of 1
      1, 0, 0;   // and another
  const auto groups = DuplicateVertexGroups(p, 1e-6);
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[0], (std::vector<VertexId>{VertexId(0), VertexId(2)}));
  EXPECT_EQ(groups[1],
            (std::vector<VertexId>{VertexId(1), VertexId(4), VertexId(5)}));
  EXPECT_TRUE(DuplicateVertexGroups(p, 0.0).size() == 1u);  // exact only
}

// The grid search against brute force: connected components of the graph
// "closer than the tolerance", on points clustered around cell corners
// (where a search of too few neighbour cells would miss pairs) and chains.
TEST(Geometry, DuplicateGroupsEqualBruteForceComponents) {
  const double tol = 1e-3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.9 * tol, 0.9 * tol);
  std::uniform_int_distribution<int> corner(-3, 3);
  const int n = 600;
  Vertices p(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d)
      p(i, d) = corner(rng) * 2 * tol + (i % 3 == 0 ? 0.0 : jitter(rng));
  }
  std::vector<int> parent(n);
  for (int i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i];
    return i;
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j)
      if ((p.row(i) - p.row(j)).squaredNorm() <= tol * tol)
        parent[find(i)] = find(j);
  std::map<int, std::vector<VertexId>> expected_by_root;
  for (int i = 0; i < n; ++i) expected_by_root[find(i)].push_back(VertexId(i));
  std::vector<std::vector<VertexId>> expected;
  for (auto& [root, g] : expected_by_root)
    if (g.size() >= 2) expected.push_back(g);
  std::sort(expected.begin(), expected.end());
  ASSERT_GT(expected.size(), 10u);  // the test data does have groups
  EXPECT_EQ(DuplicateVertexGroups(p, tol), expected);
}

TEST(Geometry, MidpointSubdivisionKeepsTheSurfaceAndAddsOneVertexPerEdge) {
  // A cube's 12 triangles have 18 edges: V' = 8 + 18, F' = 4 · 12; the new
  // vertices lie on the old triangles, so area, volume and orientation are
  // unchanged, and an edge midpoint is the mean of its two ends.
  const Mesh cube = test::MakeCube();
  const Mesh s = SubdivideMidpoint(cube);
  ASSERT_EQ(s.num_vertices(), 8 + 18);
  ASSERT_EQ(s.topology.triangles().rows(), 48);
  EXPECT_TRUE(s.positions.topRows(8).isApprox(cube.positions));
  EXPECT_NEAR(SurfaceArea(s.topology, s.positions), 6.0, kTol);
  EXPECT_NEAR(SignedVolume(s.topology, s.positions), 1.0, kTol);
  EXPECT_TRUE(s.topology.BoundaryLoops().empty());
  const Triangles& t = cube.topology.triangles();
  const Triangles& u = s.topology.triangles();
  for (Eigen::Index k = 0; k < t.rows(); ++k) {
    // Corner a of triangle k keeps its corner in child 4k; its neighbours
    // there are the midpoints of ab and ca.
    EXPECT_EQ(u(4 * k, 0), t(k, 0));
    const Vec3 ab = 0.5 * (cube.positions.row(t(k, 0)) +
                           cube.positions.row(t(k, 1))).transpose();
    EXPECT_TRUE(test::MatrixNear(s.positions.row(u(4 * k, 1)),
                                 ab.transpose(), kTol));
  }
  // Twice: 26 + 72 edges' midpoints (48 triangles have 72 edges).
  const Mesh s2 = SubdivideMidpoint(s);
  EXPECT_EQ(s2.num_vertices(), 26 + 72);
  EXPECT_NEAR(SignedVolume(s2.topology, s2.positions), 1.0, kTol);
}

}  // namespace
}  // namespace exclone
