#include "exclone/core/validation.h"

#include <limits>

#include <gtest/gtest.h>

#include "shapes.h"

namespace exclone {
namespace {

TEST(Validation, CleanMeshesAreValid) {
  for (const Mesh& m : {test::MakeCube(), test::MakeIcosphere(2),
                        test::MakeGrid(3, 3)}) {
    const ValidationReport r = ValidateMesh(m.topology, m.positions);
    EXPECT_TRUE(r.IsValid()) << r.Summary();
    EXPECT_TRUE(r.non_manifold_vertices.empty());
    EXPECT_TRUE(r.short_edge_faces.empty());
  }
}

TEST(Validation, FindsNonManifoldEdge) {
  // Three triangles on the edge 0-1.
  Vertices p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  const MeshTopology t =
      MeshTopology::FromPolygons(5, {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  const ValidationReport r = ValidateMesh(t, p);
  ASSERT_EQ(r.non_manifold_edges.size(), 1u);
  EXPECT_EQ(r.non_manifold_edges[0], std::make_pair(0, 1));
  EXPECT_FALSE(r.IsValid());
}

TEST(Validation, FindsNonManifoldVertex) {
  // Two triangles touching only at vertex 0 (a bow tie).
  Vertices p(5, 3);
  p << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  const MeshTopology t = MeshTopology::FromPolygons(5, {{0, 1, 2}, {0, 3, 4}});
  const ValidationReport r = ValidateMesh(t, p);
  EXPECT_EQ(r.non_manifold_vertices, std::vector<int>{0});
  EXPECT_TRUE(r.non_manifold_edges.empty());
  EXPECT_FALSE(r.IsValid());
}

TEST(Validation, FindsDegenerateAndShortEdgeFaces) {
  Vertices p(6, 3);
  p << 0, 0, 0, 1, 0, 0, 2, 0, 0,  // collinear: zero area
      0, 1, 0, 1, 1, 0, 1, 1 + 1e-6, 0;
  const MeshTopology t = MeshTopology::FromPolygons(
      6, {{0, 1, 2}, {0, 1, 3}, {1, 4, 3}, {3, 4, 5}});
  ValidationOptions opt;
  const ValidationReport r = ValidateMesh(t, p, opt);
  EXPECT_EQ(r.degenerate_faces, std::vector<int>{0});
  // Face 3 has a 1e-6 edge next to ~1 long ones.
  EXPECT_EQ(r.short_edge_faces, std::vector<int>{3});
}

TEST(Validation, FindsInconsistentOrientation) {
  const Mesh g = test::MakeGrid(2, 1);
  // Flip the second quad.
  std::vector<std::vector<int>> polys;
  for (int f = 0; f < 2; ++f) {
    const IndexRange q = g.topology.FaceVertices(FaceId(f));
    polys.emplace_back(q.begin(), q.end());
  }
  std::reverse(polys[1].begin(), polys[1].end());
  const MeshTopology t = MeshTopology::FromPolygons(g.num_vertices(), polys);
  const ValidationReport r = ValidateMesh(t, g.positions);
  ASSERT_EQ(r.inconsistent_orientation_edges.size(), 1u);
  EXPECT_EQ(r.inconsistent_orientation_edges[0], std::make_pair(1, 4));
  EXPECT_FALSE(r.IsValid());
}

TEST(Validation, FindsIsolatedAndNonFiniteVertices) {
  Mesh cube = test::MakeCube();
  Vertices p(9, 3);
  p.topRows(8) = cube.positions;
  p.row(8) << 5, 5, 5;
  const MeshTopology t = [&] {
    std::vector<std::vector<int>> polys;
    for (int f = 0; f < 6; ++f) {
      const IndexRange q = cube.topology.FaceVertices(FaceId(f));
      polys.emplace_back(q.begin(), q.end());
    }
    return MeshTopology::FromPolygons(9, polys);
  }();
  ValidationReport r = ValidateMesh(t, p);
  EXPECT_EQ(r.isolated_vertices, std::vector<int>{8});
  EXPECT_TRUE(r.IsValid());  // isolated vertices are reported, not fatal
  p(3, 1) = std::numeric_limits<double>::quiet_NaN();
  r = ValidateMesh(t, p);
  EXPECT_EQ(r.non_finite_vertices, std::vector<int>{3});
  EXPECT_FALSE(r.IsValid());
  EXPECT_NE(r.Summary().find("non-finite vertices (NaN/Inf): 1"),
            std::string::npos);
}

TEST(Validation, ReportsInwardOrientation) {
  Mesh s = test::MakeIcosphere(1);
  Triangles flipped = s.topology.triangles();
  flipped.col(1).swap(flipped.col(2));
  const MeshTopology t = MeshTopology::FromTriangles(s.num_vertices(), flipped);
  const ValidationReport r = ValidateMesh(t, s.positions);
  EXPECT_TRUE(r.SeemsInward());
  EXPECT_NE(r.Summary().find("inward"), std::string::npos);
}

}  // namespace
}  // namespace exclone
