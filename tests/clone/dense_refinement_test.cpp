// Dense refinement of the deformed source (dense_refinement.h) on a plane,
// where the answer is known: a deformed copy offset along the normal lands
// on the target (the offset is a constant displacement, free under the
// membrane), fixed vertices stay, far vertices are rejected.
#include "exclone/clone/dense_refinement.h"

#include <cmath>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "shapes.h"

namespace exclone::clone {
namespace {

// n×n squares on [0, 1]² (z = 0), each split along one diagonal (the
// diagonal is an edge: the membrane runs over the triangles' edges).
Mesh Grid(int n) {
  Mesh m = test::MakeGrid(n, n);
  m.topology = MeshTopology::FromTriangles(m.num_vertices(), m.topology.triangles());
  return m;
}

struct Plane {
  Mesh target = Grid(10);
  AabbTree tree{target.topology, target.positions};
  Vertices normals = VertexNormals(target.topology, target.positions);
};

TEST(DenseRefinement, OffsetCopyLandsOnThePlane) {
  const Plane p;
  const Mesh source = Grid(7);  // another tessellation of the same square
  Vertices deformed = source.positions;
  deformed.col(2).array() += 0.01;
  DenseRefinementOptions o;
  o.iterations = 3;
  o.max_distance = 0.02;  // × the diagonal (≈ 1.41): 0.028, above 0.01
  DenseRefinementSummary s;
  const Vertices out = RefineDeformedSource(source.topology, deformed, p.target.topology,
                                            p.tree, p.normals, {}, o, &s);
  // Every closest point is straight below: the goal is a constant
  // displacement, which the membrane does not resist (only the 1e-6 anchor).
  EXPECT_LT(out.col(2).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((out.leftCols(2) - deformed.leftCols(2)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(s.iterations, 3);
  EXPECT_EQ(s.rejected, 0);
  EXPECT_NEAR(s.mean_distance_before, 0.01, 1e-12);
  EXPECT_LT(s.mean_distance_after, 1e-6);
}

TEST(DenseRefinement, FixedVerticesAndZeroIterationsKeepThePositions) {
  const Plane p;
  const Mesh source = Grid(5);
  Vertices deformed = source.positions;
  deformed.col(2).array() += 0.02;
  DenseRefinementOptions o;
  o.max_distance = 0.05;
  const Vertices same = RefineDeformedSource(source.topology, deformed, p.target.topology,
                                             p.tree, p.normals, {}, o);
  EXPECT_EQ(same, deformed);  // iterations = 0: off
  o.iterations = 2;
  const std::vector<char> all(source.num_vertices(), 1);
  const Vertices kept = RefineDeformedSource(source.topology, deformed, p.target.topology,
                                             p.tree, p.normals, all, o);
  EXPECT_LT((kept - deformed).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(DenseRefinement, FarVertexIsLeftToTheMembrane) {
  const Plane p;
  const Mesh source = Grid(6);
  Vertices deformed = source.positions;
  deformed.col(2).array() += 0.01;
  const int spike = 3 * 7 + 3;  // an interior vertex
  deformed(spike, 2) = 0.06;    // 0.05 above the rest, normals < 30° off
  DenseRefinementOptions o;
  o.iterations = 1;
  o.max_distance = 0.03 / std::sqrt(2.0);  // × the diagonal √2: 0.03
  DenseRefinementSummary s;
  const Vertices out = RefineDeformedSource(source.topology, deformed, p.target.topology,
                                            p.tree, p.normals, {}, o, &s);
  EXPECT_EQ(s.rejected, 1);
  // Its displacement is its neighbours' (−0.01): the membrane carries it.
  EXPECT_NEAR(out(spike, 2), 0.06 - 0.01, 1e-4);
}

TEST(DenseRefinement, BadOptionsAndSizesThrow) {
  const Plane p;
  DenseRefinementOptions o;
  o.iterations = -1;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_THROW(RefineDeformedSource(p.target.topology, p.target.positions, p.target.topology,
                                    p.tree, p.normals, {}, o),
               InvalidInputError);
  o.iterations = 1;
  o.stiffness_end = 0;
  EXPECT_FALSE(o.Check());
  o.stiffness_end = 1;
  EXPECT_THROW(RefineDeformedSource(p.target.topology, p.target.positions.topRows(3),
                                    p.target.topology, p.tree, p.normals, {}, o),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::clone
