// End-to-end file job behind `exclone clone` / `exclone evaluate`.
#include "exclone/clone/clone_job.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/flip_repair.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "test_heads.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

// The test head as source and a translated copy as target, written with
// their landmark files to dir/{s,t}.obj and dir/{s,t}.json.
struct TranslatedCase {
  std::filesystem::path dir = test::CreateTestDir();
  test::TestHead head = test::MakeTestHead(14, 18, false);
  Vec3 shift{2, 0, -1};
  Mesh target;
  TranslatedCase() {
    target = head.mesh;
    target.positions.rowwise() += shift.transpose();
    WriteObj(dir / "s.obj", head.mesh);
    WriteObj(dir / "t.obj", target);
    WriteLandmarks(dir / "s.json", test::TestHeadLandmarks(head.mesh));
    WriteLandmarks(dir / "t.json", test::TestHeadLandmarks(
                                       target, Eigen::Matrix3d::Identity(), shift));
  }
};

// A source shape that folds a patch of the face (one vertex pushed past its
// neighbour, turning its triangles inside out) cloned onto a translated
// copy: with the repair the outputs (a blendshape, an animation frame) have
// no inverted triangle and match the linear clone away from the fold; with
// --flip-repair-rings 0 they are the linear clone.
TEST(CloneJob, InvertedTrianglesOfTheOutputsAreRepaired) {
  const TranslatedCase c;
  const auto& dir = c.dir;
  const test::TestHead& head = c.head;
  const Mesh& target = c.target;
  // Vertex v pushed 1.6 times across to its neighbour u.
  const int v = head.Id(7, 0);
  const int u = head.Id(7, 1);
  Vertices fold = head.mesh.positions;
  fold.row(v) += 1.6 * (head.mesh.positions.row(u) - head.mesh.positions.row(v));
  const Vertices normals = TriangleNormals(head.mesh.topology, head.mesh.positions);
  ASSERT_FALSE(InvertedTriangles(head.mesh.topology, head.mesh.positions, normals, fold).empty());
  std::filesystem::create_directories(dir / "shapes");
  ObjWriteOptions v_only;
  v_only.write_faces = false;
  WriteObj(dir / "shapes/fold.obj", head.mesh.topology, fold, v_only);
  Animation anim;
  anim.Resize(2, head.mesh.num_vertices());
  anim.SetFrame(0, head.mesh.positions);
  anim.SetFrame(1, fold);
  WritePc2(dir / "anim.pc2", anim);
  auto run = [&](int rings, bool animation, const std::string& out) {
    CloneJobOptions o;
    o.source = dir / "s.obj";
    o.source_landmarks = dir / "s.json";
    o.target = dir / "t.obj";
    o.target_landmarks = dir / "t.json";
    if (animation) {
      o.animation = dir / "anim.pc2";
    } else {
      o.blendshapes = dir / "shapes";
    }
    o.out = dir / out;
    o.flip_repair_rings = rings;
    return RunCloneJob(o);
  };
  const Vertices tn = TriangleNormals(target.topology, target.positions);
  for (const bool animation : {false, true}) {
    const CloneJobResult linear = run(0, animation, animation ? "al" : "bl");
    const CloneJobResult repaired = run(6, animation, animation ? "ar" : "br");
    const Vertices a = animation ? ReadPc2(dir / "al/anim.pc2").Frame(1)
                                 : ReadObjPositions(dir / "bl/fold.obj", target.num_vertices());
    const Vertices b = animation ? ReadPc2(dir / "ar/anim.pc2").Frame(1)
                                 : ReadObjPositions(dir / "br/fold.obj", target.num_vertices());
    const std::size_t inverted_linear =
        InvertedTriangles(target.topology, target.positions, tn, a).size();
    EXPECT_GT(inverted_linear, 0u) << animation;
    EXPECT_EQ(linear.inverted_before, 0) << animation;  // off: not even counted
    EXPECT_EQ(repaired.inverted_before, static_cast<int>(inverted_linear)) << animation;
    EXPECT_EQ(repaired.inverted_after, 0) << animation;
    EXPECT_EQ(repaired.outputs_repaired, 1) << animation;
    EXPECT_TRUE(InvertedTriangles(target.topology, target.positions, tn, b).empty()) << animation;
    // Away from the fold (beyond 8 rings of v) nothing moved.
    std::vector<char> near(target.num_vertices(), 0);
    near[v] = 1;
    for (int ring = 0; ring < 8; ++ring) {
      std::vector<char> grown = near;
      for (int w = 0; w < target.num_vertices(); ++w) {
        if (!near[w]) continue;
        for (int x : target.topology.VertexNeighbors(VertexId(w))) grown[x] = 1;
      }
      near.swap(grown);
    }
    for (int w = 0; w < target.num_vertices(); ++w) {
      if (!near[w]) {
        EXPECT_EQ((a.row(w) - b.row(w)).norm(), 0.0) << w;
      }
    }
    std::ifstream in(repaired.summary_path);
    const nlohmann::json summary = nlohmann::json::parse(in);
    EXPECT_EQ(summary["flip_repair"]["inverted_after"], 0);
    EXPECT_EQ(summary["flip_repair"]["outputs_repaired"], 1);
  }
}

TEST(CloneJob, BlendshapesToTranslatedTargetAndScore) {
  const TranslatedCase c;
  const auto& dir = c.dir;
  const test::TestHead& head = c.head;
  const Vec3& shift = c.shift;
  const Mesh& target = c.target;
  // Two blendshapes: a uniform lift and a sideways shear.
  std::filesystem::create_directories(dir / "shapes");
  std::filesystem::create_directories(dir / "reference");
  Vertices lift = head.mesh.positions, shear = head.mesh.positions;
  lift.col(1).array() += 0.3;
  shear.col(0) += 0.05 * head.mesh.positions.col(1);
  ObjWriteOptions v_only;
  v_only.write_faces = false;
  WriteObj(dir / "shapes/lift.obj", head.mesh.topology, lift, v_only);
  WriteObj(dir / "shapes/shear.obj", head.mesh.topology, shear, v_only);
  WriteObj(dir / "reference/lift.obj", target.topology,
           Vertices(lift.rowwise() + shift.transpose()), v_only);
  WriteObj(dir / "reference/shear.obj", target.topology,
           Vertices(shear.rowwise() + shift.transpose()), v_only);

  CloneJobOptions o;
  o.source = dir / "s.obj";
  o.source_landmarks = dir / "s.json";
  o.target = dir / "t.obj";
  o.target_landmarks = dir / "t.json";
  o.blendshapes = dir / "shapes";
  o.out = dir / "out";
  o.save_operator = dir / "op.bin";
  o.clone.morph.affine = true;
  const CloneJobResult r = RunCloneJob(o);
  EXPECT_EQ(r.num_outputs, 2);
  ASSERT_TRUE(std::filesystem::exists(dir / "out/lift.obj"));
  ASSERT_TRUE(std::filesystem::exists(dir / "op.bin"));
  std::ifstream in(r.summary_path);
  const nlohmann::json summary = nlohmann::json::parse(in);
  EXPECT_EQ(summary["landmarks"], 39);
  EXPECT_TRUE(summary["rbf"]["lambda"].is_array());
  EXPECT_TRUE(summary["seconds"].contains("build_total"));

  EvaluateJobOptions e;
  e.result = dir / "out";
  e.reference = dir / "reference";
  e.mesh = dir / "t.obj";
  const EvaluationReport report = RunEvaluateJob(e);
  ASSERT_EQ(report.expressions.size(), 2u);
  // A translated target: the motion is copied exactly (float operator).
  EXPECT_LT(report.mean_percent_of_motion, 1e-3);

  // A saved operator applied to a PC2 animation of the source.
  Animation anim;
  anim.Resize(2, head.mesh.num_vertices());
  anim.SetFrame(0, head.mesh.positions);
  anim.SetFrame(1, lift);
  WritePc2(dir / "anim.pc2", anim);
  CloneJobOptions apply;
  apply.operator_path = dir / "op.bin";
  apply.animation = dir / "anim.pc2";
  apply.out = dir / "anim_out";
  EXPECT_EQ(RunCloneJob(apply).num_outputs, 2);
  const Animation cloned = ReadPc2(dir / "anim_out/anim.pc2");
  ASSERT_EQ(cloned.num_vertices(), target.num_vertices());
  EXPECT_TRUE(test::MatrixNear(cloned.Frame(0), target.positions, 1e-5));
  EXPECT_TRUE(test::MatrixNear(cloned.Frame(1),
                               Vertices(lift.rowwise() + shift.transpose()), 1e-5));
  // A PC2 whose vertex count differs from the operator's source.
  Animation wrong;
  wrong.Resize(1, head.mesh.num_vertices() - 1);
  WritePc2(dir / "wrong.pc2", wrong);
  apply.animation = dir / "wrong.pc2";
  EXPECT_THROW(RunCloneJob(apply), InvalidInputError);

  // Bad option combinations are reported, not run.
  CloneJobOptions bad = o;
  bad.animation = dir / "a.pc2";
  EXPECT_THROW(RunCloneJob(bad), InvalidInputError);
  bad = o;
  bad.operator_path = dir / "op.bin";
  EXPECT_THROW(RunCloneJob(bad), InvalidInputError);
  // A missing result file is named.
  std::filesystem::remove(dir / "out/shear.obj");
  try {
    RunEvaluateJob(e);
    FAIL() << "no error for a missing result";
  } catch (const IoError& err) {
    EXPECT_NE(std::string(err.what()).find("shear.obj"), std::string::npos);
  }
}

}  // namespace
}  // namespace exclone::clone
