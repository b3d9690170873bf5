// End-to-end file job behind `exclone clone` / `exclone evaluate`.
#include "exclone/clone/clone_job.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "test_heads.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

TEST(CloneJob, BlendshapesToTranslatedTargetAndScore) {
  const auto dir = test::CreateTestDir();
  const test::TestHead head = test::MakeTestHead(14, 18, false);
  const Vec3 shift(2, 0, -1);
  Mesh target = head.mesh;
  target.positions.rowwise() += shift.transpose();
  WriteObj(dir / "s.obj", head.mesh);
  WriteObj(dir / "t.obj", target);
  WriteLandmarks(dir / "s.json", test::TestHeadLandmarks(head.mesh));
  WriteLandmarks(dir / "t.json", test::TestHeadLandmarks(
                                     target, Eigen::Matrix3d::Identity(), shift));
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
