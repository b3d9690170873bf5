#include "exclone/core/mesh_topology.h"

#include <set>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "shapes.h"

namespace exclone {
namespace {

TEST(MeshTopology, CubeCountsFollowEuler) {
  const Mesh cube = test::MakeCube();
  const MeshTopology& t = cube.topology;
  EXPECT_EQ(t.num_vertices(), 8);
  EXPECT_EQ(t.num_faces(), 6);
  EXPECT_EQ(t.num_triangles(), 12);
  EXPECT_EQ(t.edges().size(), 12u);  // V − E + F = 2
  for (const Edge& e : t.edges()) EXPECT_EQ(e.num_faces, 2);
  EXPECT_TRUE(t.BoundaryLoops().empty());
  EXPECT_EQ(t.ConnectedComponents(nullptr), 1);
  for (int v = 0; v < 8; ++v) {
    EXPECT_EQ(t.VertexNeighbors(VertexId(v)).size(), 3u);
    EXPECT_EQ(t.VertexFaces(VertexId(v)).size(), 3u);
  }
}

TEST(MeshTopology, TriangulationRemembersItsPolygon) {
  const MeshTopology t =
      MeshTopology::FromPolygons(7, {{0, 1, 2}, {1, 3, 4, 2}, {2, 4, 5, 6, 0}});
  ASSERT_EQ(t.num_triangles(), 1 + 2 + 3);
  const int expected_face[] = {0, 1, 1, 2, 2, 2};
  for (int i = 0; i < 6; ++i)
    EXPECT_EQ(t.TriangleFace(TriangleId(i)).value(), expected_face[i]);
  for (int f = 0; f < 3; ++f) {
    const TriangleId first = t.FaceFirstTriangle(FaceId(f));
    EXPECT_EQ(t.TriangleFace(first).value(), f);
    // The fan starts at the polygon's first vertex.
    EXPECT_EQ(t.triangles()(first.value(), 0),
              t.FaceVertices(FaceId(f))[0]);
  }
  EXPECT_FALSE(t.IsTriangleMesh());
}

TEST(MeshTopology, GridBoundaryIsOneOrderedLoop) {
  const Mesh g = test::MakeGrid(4, 3);
  const auto loops = g.topology.BoundaryLoops();
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 2u * (4 + 3));
  // Consecutive loop vertices share a boundary edge.
  for (std::size_t i = 0; i < loops[0].size(); ++i) {
    const int a = loops[0][i].value();
    const int b = loops[0][(i + 1) % loops[0].size()].value();
    const int e = g.topology.FindEdge(a, b);
    ASSERT_GE(e, 0) << a << "-" << b;
    EXPECT_EQ(g.topology.edges()[e].num_faces, 1);
  }
  std::set<int> unique;
  for (VertexId v : loops[0]) unique.insert(v.value());
  EXPECT_EQ(unique.size(), loops[0].size());
}

TEST(MeshTopology, CountsComponentsAndIsolatedVertices) {
  const MeshTopology t =
      MeshTopology::FromPolygons(7, {{0, 1, 2}, {3, 4, 5}});
  std::vector<int> label;
  EXPECT_EQ(t.ConnectedComponents(&label), 3);  // two triangles + vertex 6
  EXPECT_EQ(label[0], label[2]);
  EXPECT_NE(label[0], label[3]);
  ASSERT_EQ(t.IsolatedVertices().size(), 1u);
  EXPECT_EQ(t.IsolatedVertices()[0].value(), 6);
}

TEST(MeshTopology, RejectsBadPolygons) {
  EXPECT_THROW(MeshTopology::FromPolygons(3, {{0, 1}}), InvalidInputError);
  EXPECT_THROW(MeshTopology::FromPolygons(3, {{0, 1, 3}}), InvalidInputError);
  EXPECT_THROW(MeshTopology::FromPolygons(3, {{0, 1, 1}}), InvalidInputError);
  EXPECT_THROW(MeshTopology::FromPolygons(3, {{0, -1, 2}}), InvalidInputError);
}

TEST(MeshTopology, EvaluatesSurfacePoints) {
  const Mesh g = test::MakeGrid(1, 1);
  SurfacePoint p{TriangleId(0), Vec3(0.2, 0.3, 0.5)};
  const auto tri = g.topology.triangles().row(0);
  const Vec3 expected = 0.2 * g.positions.row(tri[0]).transpose() +
                        0.3 * g.positions.row(tri[1]).transpose() +
                        0.5 * g.positions.row(tri[2]).transpose();
  EXPECT_TRUE(Evaluate(g.topology, g.positions, p).isApprox(expected));
}

}  // namespace
}  // namespace exclone
