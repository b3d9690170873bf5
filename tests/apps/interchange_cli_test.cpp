// exclone export / import / controls end to end on a built-in head.
#include "exclone/controls/intensity.h"
#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/gltf_export.h"
#include "exclone/interchange/import.h"
#include "exclone/interchange/mdd.h"
#include "exclone/interchange/region_io.h"

#include <filesystem>
#include <string>
#include <vector>

#include "command_registry.h"
#include "run_command.h"
#include "test_support.h"
#include <gtest/gtest.h>
#include <unistd.h>

namespace exclone::cli {
namespace {



class InterchangeCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // CreateTestDir() needs a running test; the suite shares one folder per
    // process (ctest runs the tests in parallel processes, each setting the
    // suite up: one shared folder would race).
    dir_ = new std::filesystem::path(
        std::filesystem::temp_directory_path() / "exclone_tests" /
        ("InterchangeCli.suite-" + std::to_string(::getpid())));
    std::filesystem::remove_all(*dir_);
    std::filesystem::create_directories(*dir_);
    ::testing::internal::CaptureStdout();
    ASSERT_EQ(RunCommand("synth head", {"--resolution", "40", "--out",
                                        (*dir_ / "head").string()}),
              0);
    ::testing::internal::GetCapturedStdout();
    // An animation: jaw opening 0 → 1 over 12 frames.
    const Mesh head = ReadObj(*dir_ / "head" / "head.obj");
    const Vertices jaw =
        ReadObjPositions(*dir_ / "head" / "expressions" / "jaw_open.obj");
    Animation a;
    a.Resize(12, head.num_vertices());
    for (int t = 0; t < 12; ++t)
      a.SetFrame(t, head.positions + (t / 11.0) * (jaw - head.positions));
    WritePc2(*dir_ / "jaw.pc2", a);
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (dir_) std::filesystem::remove_all(*dir_, ec);
    delete dir_;
    dir_ = nullptr;
  }
  static std::filesystem::path* dir_;
};
std::filesystem::path* InterchangeCli::dir_ = nullptr;

TEST_F(InterchangeCli, ExportGlbThenImportGivesTheBlendshapesBack) {
  if (!interchange::HaveGltfExport() || !interchange::HaveAssimp())
    GTEST_SKIP() << "built without tinygltf or Assimp";
  const auto& d = *dir_;
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(
      RunCommand("export", {"--mesh", (d / "head/head.obj").string(),
                            "--blendshapes", (d / "head/expressions").string(),
                            "--animation", (d / "jaw.pc2").string(), "--out",
                            (d / "head.glb").string()}),
      0);
  ASSERT_EQ(RunCommand("import", {(d / "head.glb").string(), "--out",
                                  (d / "imported").string()}),
            0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  const Mesh head = ReadObj(d / "head/head.obj");
  const Mesh back = ReadObj(d / "imported/mesh.obj");
  ASSERT_EQ(back.num_vertices(), head.num_vertices()) << out;
  EXPECT_TRUE(test::MatrixNear(back.positions, head.positions, 1e-5));
  const BlendshapeSet orig =
      ReadBlendshapeFolder(d / "head/expressions", head.positions);
  const BlendshapeSet got =
      ReadBlendshapeFolder(d / "imported/blendshapes", back.positions);
  // The imported folder also holds the dense animation's pca_* targets.
  for (int i = 0; i < orig.size(); ++i) {
    const int j = got.Find(orig.names[i]);
    ASSERT_GE(j, 0) << orig.names[i];
    EXPECT_TRUE(test::MatrixNear(got.deltas[j], orig.deltas[i], 1e-5));
  }
}

TEST_F(InterchangeCli, ControlsMouthRegionZeroFreezesTheMouthOnly) {
  const auto& d = *dir_;
  ::testing::internal::CaptureStdout();
  ASSERT_EQ(
      RunCommand("controls",
                 {"--mesh", (d / "head/head.obj").string(), "--animation",
                  (d / "jaw.pc2").string(), "--landmarks",
                  (d / "head/landmarks.json").string(), "--region", "mouth=0",
                  "--speed", "0.5", "--out", (d / "b.mdd").string()}),
      0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("12 -> 23 frames"), std::string::npos) << out;
  const Mesh head = ReadObj(d / "head/head.obj");
  const Animation in = ReadPc2(d / "jaw.pc2");
  const Animation b = interchange::ReadMdd(d / "b.mdd");
  ASSERT_EQ(b.num_frames(), 23);
  const auto regions = controls::DefaultFaceRegions(
      head.positions,
      interchange::ReadLandmarksJson(d / "head/landmarks.json"));
  const Eigen::VectorXd& mouth = regions[3].weights;
  int inside = 0, outside = 0;
  for (int v = 0; v < head.num_vertices(); ++v) {
    // Frame 22 at half speed is input frame 11.
    const Vec3 moved = b.Frame(22).row(v).transpose();
    if (mouth[v] == 1.0) {
      ++inside;
      EXPECT_LT((moved - head.positions.row(v).transpose()).norm(), 1e-5);
    } else if (mouth[v] == 0.0) {
      ++outside;
      EXPECT_LT((moved - in.Frame(11).row(v).transpose()).norm(), 1e-5);
    }
  }
  EXPECT_GT(inside, 0);
  EXPECT_GT(outside, 0);
  EXPECT_EQ(RunCommand("controls",
                       {"--mesh", (d / "head/head.obj").string(), "--animation",
                        (d / "jaw.pc2").string(), "--region", "mouth", "--out",
                        (d / "c.pc2").string()}),
            2);
}

}  // namespace
}  // namespace exclone::cli
