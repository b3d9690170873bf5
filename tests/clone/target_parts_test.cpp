// Targets made of several parts (target_parts.h): the parts found, the
// per-frame rules checked against the closed-form rigid fit of core
// (FitRigid, Umeyama) and against invariants (a rigid motion keeps every
// distance), and the whole operator: the skin's clone does not depend on
// the parts, each part moves by its rule, Save/Load keeps the rules.
#include "exclone/clone/target_parts.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "exclone/clone/clone_operator.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/core/transform.h"
#include "test_heads.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

// `head` with octahedral parts appended after its vertices (so the head
// keeps its ids).
Mesh WithParts(const Mesh& head, const std::vector<std::pair<Vec3, double>>& octahedra) {
  std::vector<test::Octahedron> o;
  for (const auto& [c, r] : octahedra) o.push_back({c, r, Mat3::Identity()});
  return test::WithOctahedra(head, o);
}

TEST(TargetParts, PartsAreListedLargestFirstWithoutIsolatedVertices) {
  // Octahedron (6), triangle (3), an isolated vertex, octahedron (6).
  const Mesh octahedron = WithParts(Mesh{}, {{Vec3(0, 0, 0), 1.0}});
  Mesh middle;
  middle.positions.resize(10, 3);
  middle.positions.topRows(6) = octahedron.positions;
  middle.positions.bottomRows(4) << 5, 0, 0, 6, 0, 0, 5, 1, 0, 9, 9, 9;  // 9: isolated
  std::vector<std::vector<int>> polygons;
  for (int f = 0; f < octahedron.topology.num_faces(); ++f) {
    const IndexRange face = octahedron.topology.FaceVertices(FaceId(f));
    polygons.emplace_back(face.begin(), face.end());
  }
  polygons.push_back({6, 7, 8});
  middle.topology = MeshTopology::FromPolygons(10, polygons);
  const MeshTopology topo = WithParts(middle, {{Vec3(0, 5, 0), 1.0}}).topology;
  const std::vector<std::vector<int>> parts = MeshParts(topo);
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_EQ(parts[0], (std::vector<int>{0, 1, 2, 3, 4, 5}));  // equal size: lower id first
  EXPECT_EQ(parts[1], (std::vector<int>{10, 11, 12, 13, 14, 15}));
  EXPECT_EQ(parts[2], (std::vector<int>{6, 7, 8}));
  const MeshTopology first = PartTopology(topo, parts[1]);
  EXPECT_EQ(first.num_vertices(), topo.num_vertices());
  EXPECT_EQ(first.num_faces(), 8);
  for (int f = 0; f < first.num_faces(); ++f) {
    for (int v : first.FaceVertices(FaceId(f))) EXPECT_GE(v, 10);
  }
}

TEST(TargetParts, RulesNamesRoundTrip) {
  for (PartMotion m : {PartMotion::kFollow, PartMotion::kStill, PartMotion::kRigid}) {
    EXPECT_EQ(ParsePartMotion(PartMotionName(m)), m);
  }
  EXPECT_FALSE(ParsePartMotion("Rigid").has_value());
  EXPECT_FALSE(ParsePartMotion("").has_value());
}

// The rigid rule against core's Umeyama fit, on an exactly rigid motion (kept)
// and on a rigid motion plus a non-rigid one (made rigid: every distance
// within the part kept); the still rule; entries outside the parts untouched.
TEST(TargetParts, RigidRuleIsTheLeastSquaresRigidFit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 60;
  Vertices neutral(n, 3);
  for (int i = 0; i < n; ++i) neutral.row(i) = Eigen::RowVector3d(u(rng), u(rng), u(rng)) * 2;
  std::vector<int> rigid_part, still_part;
  for (int i = 0; i < 40; ++i) rigid_part.push_back(i);
  for (int i = 40; i < 50; ++i) still_part.push_back(i);
  const PartMotionRules rules({{rigid_part, PartMotion::kRigid}, {still_part, PartMotion::kStill}},
                              neutral);
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.6, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 shift(0.3, -0.2, 0.5);
  for (double bend : {0.0, 0.25}) {
    std::vector<float> motion(3 * n);
    Vertices moved(40, 3), rest(40, 3);
    for (int i = 0; i < n; ++i) {
      const Vec3 x = neutral.row(i).transpose();
      Vec3 m = rot * x + shift - x;
      m += bend * Vec3(std::sin(2 * x.y()), x.x() * x.z(), std::cos(x.x()));
      for (int c = 0; c < 3; ++c) motion[3 * i + c] = static_cast<float>(m(c));
      if (i < 40) {
        rest.row(i) = x.transpose();
        moved.row(i) = (x + Vec3(motion[3 * i], motion[3 * i + 1], motion[3 * i + 2])).transpose();
      }
    }
    const std::vector<float> before = motion;
    rules.Apply(motion.data());
    const Rigid3 fit = FitRigid(rest, moved);
    double worst = 0, worst_distance = 0;
    for (int i = 0; i < 40; ++i) {
      const Vec3 x = neutral.row(i).transpose();
      const Vec3 got = x + Vec3(motion[3 * i], motion[3 * i + 1], motion[3 * i + 2]);
      worst = std::max(worst, (got - fit.Apply(x)).norm());
      for (int j = 0; j < i; ++j) {
        const Vec3 y = neutral.row(j).transpose();
        const Vec3 gy = y + Vec3(motion[3 * j], motion[3 * j + 1], motion[3 * j + 2]);
        worst_distance = std::max(worst_distance, std::abs((got - gy).norm() - (x - y).norm()));
      }
    }
    EXPECT_LT(worst, 1e-5) << "bend " << bend;
    EXPECT_LT(worst_distance, 1e-5) << "bend " << bend;
    if (bend == 0) {
      // An exactly rigid motion is the fit itself.
      const Eigen::Matrix3d r = fit.rotation.toRotationMatrix();
      EXPECT_LT((r - rot).norm(), 1e-5);
    }
    for (int i = 40; i < 50; ++i) {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(motion[3 * i + c], 0.0f);
    }
    for (int i = 50; i < n; ++i) {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(motion[3 * i + c], before[3 * i + c]);
    }
  }
}

// A part whose neutral is a line has no defined rotation: it is translated
// by its mean motion.
TEST(TargetParts, RigidRuleOnALineTranslates) {
  Vertices neutral(4, 3);
  for (int i = 0; i < 4; ++i) neutral.row(i) = Eigen::RowVector3d(i, 0, 0);
  const PartMotionRules rules({{{0, 1, 2, 3}, PartMotion::kRigid}}, neutral);
  std::vector<float> motion = {0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0};
  rules.Apply(motion.data());
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(motion[3 * i + 0], 0.0f, 1e-6);
    EXPECT_NEAR(motion[3 * i + 1], 2.5f, 1e-6);
    EXPECT_NEAR(motion[3 * i + 2], 0.0f, 1e-6);
  }
}

TEST(TargetParts, BadPartsAreRefused) {
  const Vertices neutral = Vertices::Zero(5, 3);
  EXPECT_THROW(PartMotionRules({{{0, 7}, PartMotion::kRigid}}, neutral), InvalidInputError);
  EXPECT_THROW(PartMotionRules({{{0, 1}, PartMotion::kRigid}, {{1, 2}, PartMotion::kStill}},
                               neutral),
               InvalidInputError);
  EXPECT_THROW(PartMotionRules({{{}, PartMotion::kRigid}}, neutral), InvalidInputError);
}

// The built-in test head with an "eyeball" poking out of the surface in
// front (where the ICP samples of the morph would be drawn to it) and a
// smaller part inside the head.
TEST(CloneOperator, SecondaryPartsMoveByTheirRuleAndLeaveTheSkinAlone) {
  const test::TestHead src = test::MakeTestHead(16, 20, false);
  const test::TestHead dst = test::MakeTestHead(18, 24, false, 0, 8.5, 10.5, 9.2);
  const LandmarkSet sl = test::TestHeadLandmarks(src.mesh);
  const LandmarkSet tl = test::TestHeadLandmarks(dst.mesh);
  const Vec3 eye = test::TestHeadPoint(1.2, 0.35, 8.5, 10.5, 9.2);
  const Mesh target = WithParts(dst.mesh, {{eye, 0.9}, {Vec3(0, -2, 2), 0.6}});
  const int n = dst.mesh.num_vertices();
  const Vertices motion = test::SmoothMotion(src.mesh.positions);

  CloneOptions options;
  options.num_threads = 1;
  const CloneOperator alone = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, options);
  CloneSummary summary;
  const CloneOperator rigid = CloneOperator::Build(src.mesh, sl, target, tl, options, &summary);
  ASSERT_EQ(summary.parts.size(), 2u);
  EXPECT_EQ(summary.parts[0].vertices, 6);
  EXPECT_EQ(summary.parts[0].motion, PartMotion::kRigid);
  bool warned = false;
  for (const std::string& w : summary.warnings) {
    warned |= w.find("3 separate parts (" + std::to_string(n) + ", 6, 6 vertices)") !=
              std::string::npos;
  }
  EXPECT_TRUE(warned);

  // The skin: the same clone as onto the head alone (the correspondence is
  // computed on it alone).
  const Vertices m_alone = alone.ApplyMotion(motion);
  const Vertices m_rigid = rigid.ApplyMotion(motion);
  const double scale = m_alone.cwiseAbs().maxCoeff();
  EXPECT_LT((m_rigid.topRows(n) - m_alone).cwiseAbs().maxCoeff(), 1e-6 * scale);

  // The parts: the rigid fit of what following would give them.
  CloneOptions follow_options = options;
  follow_options.part_motion = PartMotion::kFollow;
  const Vertices m_follow =
      CloneOperator::Build(src.mesh, sl, target, tl, follow_options).ApplyMotion(motion);
  EXPECT_LT((m_follow.topRows(n) - m_alone).cwiseAbs().maxCoeff(), 1e-6 * scale);
  for (int part = 0; part < 2; ++part) {
    const int first = n + 6 * part;
    Vertices rest = target.positions.middleRows(first, 6);
    const Vertices followed = rest + m_follow.middleRows(first, 6);
    const Rigid3 fit = FitRigid(rest, followed);
    const Vertices expected = fit.Apply(rest);
    const Vertices got = rest + m_rigid.middleRows(first, 6);
    EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-5 * scale) << "part " << part + 1;
    // Following deforms the part; the rule does not.
    double stretch_follow = 0, stretch_rigid = 0;
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < i; ++j) {
        const double d0 = (rest.row(i) - rest.row(j)).norm();
        stretch_follow = std::max(stretch_follow,
                                  std::abs((followed.row(i) - followed.row(j)).norm() - d0));
        stretch_rigid =
            std::max(stretch_rigid, std::abs((got.row(i) - got.row(j)).norm() - d0));
      }
    }
    EXPECT_GT(stretch_follow, 1e-3) << "part " << part + 1;
    EXPECT_LT(stretch_rigid, 1e-5) << "part " << part + 1;
  }

  // Per-part rules; Save/Load keeps them.
  CloneOptions mixed = options;
  mixed.part_motion_overrides = {{1, PartMotion::kStill}};
  const CloneOperator op = CloneOperator::Build(src.mesh, sl, target, tl, mixed);
  const Vertices m_mixed = op.ApplyMotion(motion);
  EXPECT_EQ(m_mixed.middleRows(n, 6).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT((m_mixed.middleRows(n + 6, 6) - m_rigid.middleRows(n + 6, 6)).cwiseAbs().maxCoeff(),
            1e-6 * scale);
  const auto dir = test::CreateTestDir();
  op.Save(dir / "op.bin");
  const CloneOperator loaded = CloneOperator::Load(dir / "op.bin");
  ASSERT_EQ(loaded.part_rules().parts().size(), 2u);
  EXPECT_EQ(loaded.part_rules().parts()[0].motion, PartMotion::kStill);
  EXPECT_EQ(loaded.part_rules().parts()[1].motion, PartMotion::kRigid);
  EXPECT_LT((loaded.ApplyMotion(motion) - m_mixed).cwiseAbs().maxCoeff(), 1e-6 * scale);
  // ApplyAnimation runs the rules too.
  Animation anim;
  anim.Resize(1, src.mesh.num_vertices());
  anim.SetFrame(0, src.mesh.positions + motion);
  const Animation out = op.ApplyAnimation(anim);
  for (int v = n; v < n + 6; ++v) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(out.frames(0, 3 * v + c), static_cast<float>(target.positions(v, c)));
    }
  }

  // A part number the target does not have is refused by name.
  CloneOptions wrong = options;
  wrong.part_motion_overrides = {{3, PartMotion::kStill}};
  try {
    CloneOperator::Build(src.mesh, sl, target, tl, wrong);
    ADD_FAILURE() << "part 3 of 2 was accepted";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("part 3"), std::string::npos) << e.what();
  }
}

// A source with a separate part (an eyeball poking out of the head): the
// target is bound to the source's skin alone, so its clone is the clone
// from the head alone, whatever the part does.
TEST(CloneOperator, ASourcePartDrivesNothing) {
  const test::TestHead src = test::MakeTestHead(16, 20, false);
  const test::TestHead dst = test::MakeTestHead(18, 24, false, 0, 8.5, 10.5, 9.2);
  const LandmarkSet sl = test::TestHeadLandmarks(src.mesh);
  const LandmarkSet tl = test::TestHeadLandmarks(dst.mesh);
  const Mesh source = WithParts(src.mesh, {{test::TestHeadPoint(1.2, 0.35), 0.9}});
  const int n = src.mesh.num_vertices();
  CloneOptions o;
  o.num_threads = 1;
  CloneSummary summary;
  const CloneOperator with_part = CloneOperator::Build(source, sl, dst.mesh, tl, o, &summary);
  const CloneOperator alone = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o);
  Vertices motion = Vertices::Zero(n + 6, 3);
  motion.topRows(n) = test::SmoothMotion(src.mesh.positions);
  const Vertices expected = alone.ApplyMotion(motion.topRows(n));
  const double scale = expected.cwiseAbs().maxCoeff();
  EXPECT_LT((with_part.ApplyMotion(motion) - expected).cwiseAbs().maxCoeff(), 1e-6 * scale);
  motion.bottomRows(6).setConstant(5.0);  // the part flies off: nothing follows
  EXPECT_LT((with_part.ApplyMotion(motion) - expected).cwiseAbs().maxCoeff(), 1e-6 * scale);
  bool warned = false;
  for (const std::string& w : summary.warnings) {
    warned |= w.find("source mesh has 2 separate parts") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

// Suzanne as shipped (a head and two eye shells) against her head alone
// (the shared data's suzanne_head_only.obj, the largest component with the
// vertex map back): the automatic landmarks and the skin's clone of ICT's
// jawOpen are the head-only ones, and the eyes keep their shape.
TEST(CloneOperator, SuzannesSkinClonesAsHerHeadAlone) {
  const auto dir = test::SharedData("faces/suzanne");
  const auto ict = test::SharedData("faces/ict_facekit");
  if (dir.empty() || !std::filesystem::exists(dir / "suzanne_original.obj")) {
    GTEST_SKIP() << "../shared/data/faces/suzanne is absent (set EXCLONE_SHARED_DATA to the "
                    "shared data folder to run this test)";
  }
  const Mesh source = ReadMesh(ict / "neutral.obj");
  const Mesh whole = ReadMesh(dir / "suzanne_original.obj");
  const Mesh head = ReadMesh(dir / "suzanne_head_only.obj");
  std::vector<int> map;  // head vertex k → whole vertex map[k]
  {
    std::ifstream in(dir / "suzanne_head_only_vertex_map.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] != '#') map.push_back(std::stoi(line));
    }
  }
  ASSERT_EQ(static_cast<int>(map.size()), head.num_vertices());
  const Vertices motion =
      ReadObjPositions(ict / "expressions/jawOpen.obj", source.num_vertices()) -
      source.positions;
  CloneOptions o;
  o.num_threads = 1;
  const AutomaticCorrespondences c_whole = FindCorrespondences(source, whole);
  const AutomaticCorrespondences c_head = FindCorrespondences(source, head);
  ASSERT_EQ(c_whole.target.landmarks.size(), c_head.target.landmarks.size());
  for (std::size_t k = 0; k < c_head.target.landmarks.size(); ++k) {
    EXPECT_LT((c_whole.target.landmarks[k].position - c_head.target.landmarks[k].position).norm(),
              1e-12)
        << c_head.target.landmarks[k].name;
  }
  const Vertices m_whole =
      CloneOperator::Build(source, c_whole.source, whole, c_whole.target, o).ApplyMotion(motion);
  const Vertices m_head =
      CloneOperator::Build(source, c_head.source, head, c_head.target, o).ApplyMotion(motion);
  const double scale = m_head.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0.05);  // jawOpen moves Suzanne's chin ≈ 0.24 units
  double worst = 0;
  std::vector<char> on_head(whole.num_vertices(), 0);
  for (int k = 0; k < head.num_vertices(); ++k) {
    worst = std::max(worst, (m_whole.row(map[k]) - m_head.row(k)).cwiseAbs().maxCoeff());
    on_head[map[k]] = 1;
  }
  EXPECT_LT(worst, 1e-6 * scale);
  // The eyes (default rule: rigid) keep every edge length.
  double stretch = 0;
  const Vertices moved = whole.positions + m_whole;
  for (const Edge& e : whole.topology.edges()) {
    if (on_head[e.v0]) continue;
    stretch = std::max(stretch, std::abs((moved.row(e.v0) - moved.row(e.v1)).norm() -
                                         (whole.positions.row(e.v0) -
                                          whole.positions.row(e.v1)).norm()));
  }
  EXPECT_LT(stretch, 1e-5 * scale);
}

// A landmark given as a position snaps onto the skin, not onto an eyeball
// that is closer to it.
TEST(TargetParts, LandmarkPositionsSnapOntoTheSkin) {
  const test::TestHead head = test::MakeTestHead(16, 20, false);
  const Vec3 on_skin = test::TestHeadPoint(1.2, 0.35);
  const Vec3 out = on_skin.normalized();
  const Mesh mesh = WithParts(head.mesh, {{on_skin + 0.6 * out, 0.5}});
  const int n = head.mesh.num_vertices();
  const Vec3 tip = on_skin + 1.1 * out;  // 0.5 from the centre: ≤ 0.21 from the octahedron
  const LandmarkSet set = ParseLandmarks(
      "{\"landmarks\": [{\"name\": \"eye\", \"position\": [" + std::to_string(tip.x()) +
          ", " + std::to_string(tip.y()) + ", " + std::to_string(tip.z()) + "]}]}",
      "lm.json", mesh);
  ASSERT_EQ(set.size(), 1);
  const SurfacePoint& p = set.landmarks[0].point;
  for (int k = 0; k < 3; ++k) EXPECT_LT(mesh.topology.triangles()(p.triangle.value(), k), n);
  EXPECT_LT((Evaluate(mesh.topology, mesh.positions, p) - set.landmarks[0].position).norm(), 1e-12);
  EXPECT_GT((set.landmarks[0].position - tip).norm(), 0.3);  // the skin is ≈ 1.1 away
}

// A corrupt parts section of a saved operator is refused, naming the file.
TEST(CloneOperator, LoadRefusesACorruptPartsSection) {
  const test::TestHead head = test::MakeTestHead(12, 16, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  const Mesh target = WithParts(head.mesh, {{Vec3(0, 0, 0), 1.0}});
  CloneOptions o;
  o.num_threads = 1;
  o.icp_iterations = 0;
  o.interpolation = MotionInterpolation::kLinear;
  const CloneOperator op = CloneOperator::Build(head.mesh, lm, target, lm, o);
  const auto dir = test::CreateTestDir();
  const auto path = dir / "op.bin";
  op.Save(path);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::size_t at = bytes.rfind("PART");
  ASSERT_NE(at, std::string::npos);
  // The first vertex id of the part (after tag, count, rule, size).
  const std::int32_t bad = 1 << 30;
  std::memcpy(&bytes[at + 16], &bad, 4);
  std::ofstream(dir / "bad.bin", std::ios::binary) << bytes;
  try {
    CloneOperator::Load(dir / "bad.bin");
    ADD_FAILURE() << "a vertex id out of range was accepted";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.bin"), std::string::npos) << m;
    EXPECT_NE(m.find("outside the target"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace exclone::clone
