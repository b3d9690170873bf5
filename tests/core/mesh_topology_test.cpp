#include "exclone/core/mesh_topology.h"

#include <set>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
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
// Reversing the winding keeps every polygon's first corner, so the fan
// triangulation has the same triangles (corners swapped: normals flipped)
// and surface points carry over exactly, both ways.
TEST(MeshTopology, ReversedWindingKeepsTheTrianglesAndFlipsTheNormals) {
  // A pentagon, a quad and a triangle, non-planar.
  Vertices p(8, 3);
  p << 0, 0, 0, 1, 0, 0.2, 1.5, 1, 0, 0.5, 1.6, 0.3, -0.4, 1, 0, 1, -1, 0.4, 0, -1.2, 0.1,
      2.2, 0.3, 0.5;
  const MeshTopology t =
      MeshTopology::FromPolygons(8, {{0, 1, 2, 3, 4}, {0, 6, 5, 1}, {1, 7, 2}});
  const MeshTopology r = ReversedWinding(t);
  ASSERT_EQ(r.num_faces(), t.num_faces());
  ASSERT_EQ(r.num_triangles(), t.num_triangles());
  EXPECT_EQ(r.FaceVertices(FaceId(0))[0], 0);
  EXPECT_EQ(r.FaceVertices(FaceId(0))[1], 4);
  const Vertices nt = TriangleNormals(t, p), nr = TriangleNormals(r, p);
  for (int k = 0; k < t.num_triangles(); ++k) {
    const SurfacePoint a{TriangleId(k), Vec3(0.2, 0.3, 0.5)};
    const SurfacePoint b = ReversedWindingPoint(t, a);
    EXPECT_EQ(r.TriangleFace(b.triangle).value(), t.TriangleFace(a.triangle).value());
    EXPECT_LT((Evaluate(r, p, b) - Evaluate(t, p, a)).norm(), 1e-15) << "triangle " << k;
    // The same triangle, wound the other way.
    EXPECT_LT((nr.row(b.triangle.value()) + nt.row(k)).norm(), 1e-12) << "triangle " << k;
    const SurfacePoint back = ReversedWindingPoint(r, b);
    EXPECT_EQ(back.triangle.value(), k);
    EXPECT_EQ(back.barycentric, a.barycentric);
  }
  // Twice is the original.
  const MeshTopology rr = ReversedWinding(r);
  for (int f = 0; f < t.num_faces(); ++f) {
    const IndexRange x = t.FaceVertices(FaceId(f)), y = rr.FaceVertices(FaceId(f));
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t k = 0; k < x.size(); ++k) EXPECT_EQ(x[k], y[k]);
  }
}

}  // namespace exclone
