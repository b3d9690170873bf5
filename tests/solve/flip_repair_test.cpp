// The repair of inverted triangles (core/flip_repair.h) against the
// answers an as-rigid-as-possible relaxation must give: with the border at
// rest, the rest shape; with the border moved rigidly, that rigid motion.
// The inversion test at a fold (a strip folded like a mouth corner, its two
// sides facing opposite ways) against rigid motions of each side, where
// nothing is inside out by construction.
#include "exclone/core/flip_repair.h"

#include "exclone/core/geometry.h"
#include "exclone/solve/take.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "synthetic_face.h"
#include "test_support.h"
#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace exclone::solve::internal {
namespace {

// Where the answer is the fixed point of the local/global iteration: it
// stops once no vertex moves by more than 1e-6 of the mean edge (≈ 0.5-1 cm
// here) in a step, and converges linearly, so a few steps' worth is left.
constexpr double kRelaxedTolerance = 1e-5;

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
          (face_.mesh.positions.row(v) - Eigen::RowVector3d(4, 2, 0))
              .head<2>()
              .norm();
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
    const Vec3 direction =
        (x.row(toward) - x.row(spike_)).transpose().normalized();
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
  ASSERT_FALSE(
      InvertedTriangles(face_.mesh.topology, rest, normals_, x).empty())
      << "the spike must invert triangles for this test to mean anything";
  const FlipRepairResult r =
      RepairInvertedTriangles(face_.mesh.topology, rest, normals_, &x, 6);
  EXPECT_GT(r.inverted_before, 0);
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_EQ(r.rings, 1);
  EXPECT_TRUE(test::MatrixNear(x, rest, 1e-9));
  EXPECT_NEAR(r.max_change, (Spiked(rest) - rest).rowwise().norm().maxCoeff(),
              1e-9);
}

TEST_F(FlipRepairTest, BorderMovedRigidlyGivesThatRigidMotion) {
  const Vertices& rest = face_.mesh.positions;
  const Mat3 rotation = Eigen::AngleAxisd(0.5, Vec3(0.3, 1.0, 0.2).normalized())
                            .toRotationMatrix();
  const Vec3 translation(1.0, -2.0, 0.5);
  Vertices moved =
      (rest * rotation.transpose()).rowwise() + translation.transpose();
  Vertices x = Spiked(rest);
  x = (x * rotation.transpose()).rowwise() + translation.transpose();
  ASSERT_FALSE(
      InvertedTriangles(face_.mesh.topology, rest, normals_, x).empty());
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

// A strip folded like a mouth corner turning into the mouth: a profile in
// the x-z plane extruded along y (kRows rows of quads, split by the
// topology). Side A: 4 unit segments along +x; a 0.12-long hinge segment
// turned 38°; side B: 4 unit segments turned 155° from A, so A and B face
// opposite ways (normals 155° apart) and the rings of the hinge's corners
// hold both. Profile point i of row j is vertex j * kPoints + i; the hinge
// is the segment from point 4 to point 5.
class HingeStripTest : public ::testing::Test {
 protected:
  static constexpr int kPoints = 10;
  static constexpr int kRows = 7;
  static constexpr int kHingeStart = 4;  // last point of side A
  static constexpr int kHingeEnd = 5;    // first point of side B

  void SetUp() override {
    const double kPi = std::acos(-1.0);
    std::vector<double> angle_deg = {0, 0, 0, 0, 38, 155, 155, 155, 155};
    std::vector<double> length = {1, 1, 1, 1, 0.12, 1, 1, 1, 1};
    std::vector<Eigen::Vector2d> profile = {Eigen::Vector2d::Zero()};
    for (std::size_t k = 0; k < length.size(); ++k) {
      const double a = angle_deg[k] * kPi / 180;
      profile.push_back(profile.back() +
                        length[k] * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
    rest_.resize(kPoints * kRows, 3);
    for (int j = 0; j < kRows; ++j) {
      for (int i = 0; i < kPoints; ++i) {
        rest_.row(j * kPoints + i) << profile[i].x(), j, profile[i].y();
      }
    }
    std::vector<std::vector<int>> quads;
    for (int j = 0; j + 1 < kRows; ++j) {
      for (int i = 0; i + 1 < kPoints; ++i) {
        const int a = j * kPoints + i;
        quads.push_back({a, a + 1, a + 1 + kPoints, a + kPoints});
      }
    }
    topo_ = MeshTopology::FromPolygons(kPoints * kRows, quads);
    normals_ = TriangleNormals(topo_, rest_);
  }

  // Points 0 … kHingeStart (side A and the hinge's first row) rotated by
  // `degrees` in the profile plane about the line of the hinge's far end
  // (point kHingeEnd): side A and the hinge move rigidly, side B stays,
  // and only the dihedral angle at the hinge's edge with B changes.
  // Positive angles open the fold (the profile turns less at the hinge).
  Vertices SideARotated(double degrees) const {
    const double a = degrees * std::acos(-1.0) / 180;
    Vertices x = rest_;
    for (int v = 0; v < x.rows(); ++v) {
      if (v % kPoints > kHingeStart) continue;
      const Vec3 pivot =
          rest_.row((v / kPoints) * kPoints + kHingeEnd).transpose();
      const Vec3 d = rest_.row(v).transpose() - pivot;
      x.row(v) << pivot.x() + d.x() * std::cos(a) - d.z() * std::sin(a),
          rest_(v, 1), pivot.z() + d.x() * std::sin(a) + d.z() * std::cos(a);
    }
    return x;
  }

  // Triangles of side A and the hinge (every triangle of a quad left of
  // point kHingeEnd).
  int NumSideAAndHingeTriangles() const { return 2 * kHingeEnd * (kRows - 1); }

  MeshTopology topo_;
  Vertices rest_;
  Vertices normals_;
};

TEST_F(HingeStripTest, RestFacesAreFolded) {
  // The premise: the hinge's corner rings hold triangles facing both ways.
  double most = 0;
  for (int t = 0; t < topo_.num_triangles(); ++t) {
    most = std::max(
        most,
        std::acos(std::clamp(normals_.row(0).dot(normals_.row(t)), -1.0, 1.0)));
  }
  EXPECT_NEAR(most * 180 / std::acos(-1.0), 155, 1e-9);
}

TEST_F(HingeStripTest, RigidMotionInvertsNothing) {
  // Turned by 150° about a skew axis: every normal turns more than 90°.
  const Mat3 rotation = Eigen::AngleAxisd(150 * std::acos(-1.0) / 180,
                                          Vec3(0.2, 1.0, -0.4).normalized())
                            .toRotationMatrix();
  const Vertices x =
      (rest_ * rotation.transpose()).rowwise() + Vec3(1, 2, 3).transpose();
  int turned = 0;
  EXPECT_TRUE(InvertedTriangles(topo_, rest_, normals_, x, &turned).empty());
  EXPECT_EQ(turned, topo_.num_triangles());
}

TEST_F(HingeStripTest, FoldOpenedFlatInvertsNothing) {
  // Side A and the hinge rotated rigidly by 130° and 160° about the hinge's
  // edge with B: the fold opens through flat (the hinge's dihedral with B
  // goes 117° → −13° / −43°, never through folded shut), every triangle of
  // A and the hinge turns by that angle and nothing is inside out. The
  // whole-ring rotation of session 6 mixed both sides here and counted the
  // hinge triangles of 1 / 5 rows as inverted.
  for (double degrees : {130.0, 160.0}) {
    int turned = 0;
    EXPECT_TRUE(InvertedTriangles(topo_, rest_, normals_, SideARotated(degrees),
                                  &turned)
                    .empty())
        << degrees;
    EXPECT_EQ(turned, NumSideAAndHingeTriangles()) << degrees;
  }
}

TEST_F(HingeStripTest, FoldClosedPastShutIsNotAnInversion) {
  // The other way, side A and the hinge rotated rigidly by −130° until they
  // pass through B (the hinge's dihedral with B goes 117° → 247°, through
  // folded shut): the two sheets intersect, but each moved rigidly and no
  // triangle is inside out relative to its own sheet. This is what the
  // mouth-corner hinge of Facial-Sing onto ICT does (its quad's two halves
  // 105° → 247°). Session 6's test counted the hinge triangle of row 0.
  int turned = 0;
  EXPECT_TRUE(
      InvertedTriangles(topo_, rest_, normals_, SideARotated(-130), &turned)
          .empty());
  EXPECT_EQ(turned, NumSideAAndHingeTriangles());
}

TEST_F(HingeStripTest, HingeTrianglePushedThroughIsInvertedAndRepaired) {
  // The hinge's far-end vertex of row 3 moved inside the hinge's plane to
  // 0.06 past its near end (1.5 × the hinge's length back along it): the
  // hinge triangles at it reverse within their plane (normal · rest normal
  // = −1: inside out by construction); B's triangles at it only bend.
  const int v = 3 * kPoints + kHingeEnd;
  const Vec3 along = (rest_.row(v) - rest_.row(v - 1)).transpose();
  Vertices x = rest_;
  x.row(v) -= 1.5 * along.transpose();
  const Vertices normals = TriangleNormals(topo_, x);
  std::vector<int> truth;
  for (int t = 0; t < topo_.num_triangles(); ++t) {
    if (normals.row(t).dot(normals_.row(t)) < -1 + 1e-9) truth.push_back(t);
  }
  ASSERT_FALSE(truth.empty());
  EXPECT_EQ(InvertedTriangles(topo_, rest_, normals_, x), truth);
  // Border at rest: the rest shape; the strip moved rigidly: that motion.
  Vertices repaired = x;
  const FlipRepairResult r =
      RepairInvertedTriangles(topo_, rest_, normals_, &repaired, 6);
  EXPECT_EQ(r.inverted_before, static_cast<int>(truth.size()));
  EXPECT_EQ(r.inverted_after, 0);
  EXPECT_TRUE(test::MatrixNear(repaired, rest_, 1e-9));
  const Mat3 rotation =
      Eigen::AngleAxisd(0.7, Vec3(1.0, 0.3, -0.5).normalized())
          .toRotationMatrix();
  const Vec3 translation(-1, 0.5, 2);
  const Vertices moved =
      (rest_ * rotation.transpose()).rowwise() + translation.transpose();
  repaired = (x * rotation.transpose()).rowwise() + translation.transpose();
  EXPECT_EQ(RepairInvertedTriangles(topo_, rest_, normals_, &repaired, 6)
                .inverted_after,
            0);
  EXPECT_TRUE(test::MatrixNear(repaired, moved, kRelaxedTolerance));
}

TEST_F(FlipRepairTest, SimilarityRelaxationReproducesASimilarity) {
  // Border moved by a similarity (scale 0.6, rotated, translated), inside
  // spiked: as similar as possible gives the similarity exactly (energy 0);
  // as rigid as possible cannot (its 1-rings keep their rest size).
  const MeshTopology& topo = face_.mesh.topology;
  const Vertices& rest = face_.mesh.positions;
  const Mat3 similarity =
      0.6 * Eigen::AngleAxisd(0.4, Vec3(0.1, 0.2, 1.0).normalized())
                .toRotationMatrix();
  const Vec3 translation(0.5, -1.0, 2.0);
  const Vertices truth =
      (rest * similarity.transpose()).rowwise() + translation.transpose();
  const Vertices spiked = (Spiked(rest) * similarity.transpose()).rowwise() +
                          translation.transpose();
  std::vector<char> region(topo.num_vertices(), 0);
  region[spike_] = 1;
  for (int k = 0; k < 3; ++k) {
    std::vector<char> grown = region;
    for (int v = 0; v < topo.num_vertices(); ++v) {
      if (!region[v]) continue;
      for (int u : topo.VertexNeighbors(VertexId(v))) grown[u] = 1;
    }
    region.swap(grown);
  }
  Vertices x = spiked;
  EXPECT_GT(
      RelaxRegion(topo, rest, region, RelaxEnergy::kAsSimilarAsPossible, &x),
      0);
  EXPECT_TRUE(test::MatrixNear(x, truth, kRelaxedTolerance));
  x = spiked;
  EXPECT_GT(
      RelaxRegion(topo, rest, region, RelaxEnergy::kAsRigidAsPossible, &x), 0);
  EXPECT_GT((x - truth).rowwise().norm().maxCoeff(), 1e-3);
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
