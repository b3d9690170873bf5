#include "exclone/interchange/jobs.h"

#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/mdd.h"

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::interchange {
namespace {

struct Files {
  std::filesystem::path dir, mesh, pc2;
  Mesh m;
  Animation a;
};

Files Make() {
  Files f;
  f.dir = test::CreateTestDir();
  f.m.positions.resize(4, 3);
  f.m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  f.m.topology = MeshTopology::FromPolygons(4, {{0, 1, 2, 3}});
  f.mesh = f.dir / "n.obj";
  WriteObj(f.mesh, f.m, ObjWriteOptions{0, true, ""});
  f.a.Resize(5, 4);
  for (int t = 0; t < 5; ++t) {
    Vertices p = f.m.positions;
    p.col(2).setConstant(0.1 * t);
    f.a.SetFrame(t, p);
  }
  f.pc2 = f.dir / "a.pc2";
  WritePc2(f.pc2, f.a);
  return f;
}

TEST(Jobs, ExportToEachFormat) {
  const Files f = Make();
  ExportJob j;
  j.mesh = f.mesh;
  j.animation = f.pc2;
  j.out = f.dir / "a.mdd";
  EXPECT_EQ(RunExportJob(j).format, "mdd");
  EXPECT_EQ(ReadMdd(j.out).frames, f.a.frames);
  j.out = f.dir / "seq";
  EXPECT_EQ(RunExportJob(j).num_frames, 5);
  EXPECT_TRUE(std::filesystem::exists(f.dir / "seq" / "frame_0004.obj"));
  if (HaveGltfExport()) {
    j.out = f.dir / "a.glb";
    const auto s = RunExportJob(j);
    EXPECT_EQ(s.glb.num_frames, 5);
    EXPECT_GT(s.bytes, 0u);
  }
}

TEST(Jobs, ControlsIntensityZeroGivesNeutralAndHalfSpeedDoubles) {
  const Files f = Make();
  ControlsJob j;
  j.mesh = f.mesh;
  j.animation = f.pc2;
  j.intensity = 0;
  j.speed = 0.5;
  j.out = f.dir / "b.pc2";
  const auto s = RunControlsJob(j);
  EXPECT_EQ(s.frames_out, 9);
  const Animation b = ReadPc2(j.out);
  for (int t = 0; t < 9; ++t)
    EXPECT_TRUE(test::MatrixNear(b.Frame(t), f.m.positions, 1e-7));
  j.region_gains = {{"mouth", 2.0}};
  EXPECT_THROW(RunControlsJob(j), InvalidInputError);  // no regions given
}

}  // namespace
}  // namespace exclone::interchange
