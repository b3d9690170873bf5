// The repair of inverted triangles (solve/src/flip_repair.h) against the
// answers an as-rigid-as-possible relaxation must give: with the border at
// rest, the rest shape; with the border moved rigidly, that rigid motion.
#include "flip_repair.h"

#include <cmath>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "exclone/core/geometry.h"
#include "exclone/solve/take.h"
#include "synthetic_face.h"
#include "test_support.h"

namespace exclone::solve::internal {
namespace {

class FlipRepairTest : public ::testing::Test {
 protected:
  void SetUp() override {
    face_ = test::MakeSyntheticFace(0.5);
    const MeshTopology& topo = face_.mesh.topology;
    normals_ = TriangleNormals(topo, face_.mesh.positions);
    // An interior vertex with no boundary within 4 rings, nearest the
    // centre of the cheek (x = 4 cm, y = 2 cm).
    std::vector<char> near_boundary(topo.num_vertices(), 0);
    for (const auto& loop : topo.BoundaryLoops()) {
      for (VertexId v : loop) near_boundary[v.value()] = 1;
    }
    for (int k = 0; k < 4; ++k) {
      std::vector<char> grown = near_boundary;
      for (int v = 0; v < topo.num_vertices(); ++v) {
        if (!near_boundary[v]) continue;
        for (int u : topo.VertexNeighbors(VertexId(v))) grown[u] = 1;
      }
      near_boundary.swap(grown);
    }
    double best = 1e30;
    for (int v = 0; v < topo.num_vertices(); ++v) {
      if (near_boundary[v]) continue;
      const double d =
          (face_.mesh.positions.row(v) - Eigen::RowVector3d(4, 2, 0)).head<2>().norm();
      if (d < best) {
        best = d;
        spike_ = v;
      }
    }
    ASSERT_GE(spike_, 0);
  }

  // The neutral with vertex spike_ pushed across its 1-ring in the tangent
  // plane, 1.5 × its mean edge length toward its first neighbour.
  Vertices Spiked(const Vertices& base) const {
    const MeshTopology& topo = face_.mesh.topology;
    const Vertices& x = face_.mesh.positions;
    double length = 0;
    int n = 0;
    for (int u : topo.VertexNeighbors(VertexId(spike_))) {
      length += (x.row(u) - x.row(spike_)).norm();
      ++n;
    }
    const int toward = *topo.VertexNeighbors(VertexId(spike_)).begin();
    const Vec3 direction = (x.row(toward) - x.row(spike_)).transpose().normalized();
    Vertices out = base;
    out.row(spike_) += 1.5 * (length / n) * direction.transpose();
    return out;
  }

  test::SyntheticFace face_;
  Vertices normals_;
  int spike_ = -1;
};

TEST_F(FlipRepairTest, BorderAtRestGivesTheRestShape) {
  const Vertices& rest = face_.mesh.positions;
  Vertices x = Spiked(rest);
  ASSERT_FALSE(InvertedTriangles(face_.mesh.topology, rest, normals_, x).empty())
      << "the spike must invert triangles for this test to mean anything";
  const FlipRepairResult r =
      RepairInvertedTriangles(face_.mesh.topology, rest, normals_, &x, 6);
  EXPECT_GT(r.inverted_before, 0);
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_EQ(r.rings, 1);
  EXPECT_TRUE(test::MatrixNear(x, rest, 1e-9));
  EXPECT_NEAR(r.max_change, (Spiked(rest) - rest).rowwise().norm().maxCoeff(), 1e-9);
}

TEST_F(FlipRepairTest, BorderMovedRigidlyGivesThatRigidMotion) {
  const Vertices& rest = face_.mesh.positions;
  const Mat3 rotation =
      Eigen::AngleAxisd(0.5, Vec3(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
  const Vec3 translation(1.0, -2.0, 0.5);
  Vertices moved = (rest * rotation.transpose()).rowwise() + translation.transpose();
  Vertices x = Spiked(rest);
  x = (x * rotation.transpose()).rowwise() + translation.transpose();
  ASSERT_FALSE(InvertedTriangles(face_.mesh.topology, rest, normals_, x).empty());
  const FlipRepairResult r =
      RepairInvertedTriangles(face_.mesh.topology, rest, normals_, &x, 6);
  EXPECT_EQ(r.inverted_after, 0);
  // Everything outside the relaxed region is untouched; inside, ARAP's
  // minimum (energy 0) is the rigid motion itself.
  EXPECT_TRUE(test::MatrixNear(x, moved, 1e-6));
}

TEST_F(FlipRepairTest, NothingInvertedChangesNothing) {
  const Vertices& rest = face_.mesh.positions;
  Vertices x = rest;
  x.col(2).array() += 0.3 * x.col(0).array().sin();  // smooth, no inversion
  const Vertices before = x;
  const FlipRepairResult r =
      RepairInvertedTriangles(face_.mesh.topology, rest, normals_, &x, 6);
  EXPECT_EQ(r.inverted_before, 0);
  EXPECT_EQ(r.rings, 0);
  EXPECT_TRUE(test::MatrixNear(x, before, 0.0));
}

TEST(FlipRepairOptions, NegativeRingsAreRefused) {
  SolveTakeOptions o;
  o.flip_repair_rings = -1;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("flip_repair_rings"), std::string::npos);
}

}  // namespace
}  // namespace exclone::solve::internal
