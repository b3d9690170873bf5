#include "exclone/core/geometry.h"

#include <cmath>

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

}  // namespace
}  // namespace exclone
