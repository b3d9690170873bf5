// Scenes from files and batch rendering to PNG files (what `exclone render`
// runs).
#include <filesystem>

#include <gtest/gtest.h>

#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/viewer/scene_files.h"
#include "shapes.h"
#include "test_support.h"
#include "viewer_test_util.h"

namespace exclone::viewer {
namespace {

// A grid mesh and a 4-frame PC2 in which it rises along +Y.
SceneFiles WriteInputs(const std::filesystem::path& dir) {
  const Mesh grid = exclone::test::MakeGrid(8, 8);
  WriteObj(dir / "grid.obj", grid);
  Animation a;
  a.frames.resize(4, 3 * grid.num_vertices());
  for (int f = 0; f < 4; ++f) {
    Vertices p = grid.positions;
    p.col(1).array() += 0.1 * f;
    for (int k = 0; k < p.size(); ++k) a.frames(f, k) = float(p.data()[k]);
  }
  WritePc2(dir / "grid.pc2", a);
  SceneFiles files;
  files.source = dir / "grid.obj";
  files.source_animation = dir / "grid.pc2";
  files.target = dir / "grid.obj";
  return files;
}

TEST(SceneFiles, LoadsMeshesAndAnimations) {
  const auto dir = exclone::test::CreateTestDir();
  SceneFiles files = WriteInputs(dir);
  const Scene scene = LoadScene(files);
  ASSERT_EQ(scene.meshes.size(), 2u);
  EXPECT_EQ(scene.num_views(), 2);
  EXPECT_EQ(scene.num_frames(), 4);
  EXPECT_EQ(scene.meshes[1].view, 1);
  const auto p = ScenePositions(scene, 3);
  EXPECT_NEAR(p[0](0, 1) - scene.meshes[0].rest_positions(0, 1), 0.3, 1e-6);

  files.target_animation = files.source_animation;
  const Mesh other = exclone::test::MakeGrid(2, 2);
  WriteObj(dir / "small.obj", other);
  files.target = dir / "small.obj";
  try {
    LoadScene(files);
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("grid.pc2"), std::string::npos);
  }
  files.target.clear();
  std::string why;
  EXPECT_FALSE(files.Check(&why));
}

TEST(SceneFiles, RenderToFilesWritesFramesAndAContactSheet) {
  EXCLONE_REQUIRE_DISPLAY();
  const auto dir = exclone::test::CreateTestDir();
  const Scene scene = LoadScene(WriteInputs(dir));
  RenderJob job;
  job.output_dir = dir / "out";
  job.frames = {0, 3};
  job.render.width = 320;
  job.render.height = 200;
  job.sheet.columns = 2;
  job.sheet.tile_width = 100;
  job.sheet.tile_height = 160;
  job.sheet.title_height = 20;
  job.sheet.gap = 4;
  int seen = 0;
  const RenderSummary summary =
      RenderToFiles(scene, job, [&](int, const Image&) { ++seen; });
  EXPECT_EQ(summary.frames_written, 2);
  EXPECT_EQ(seen, 2);
  for (const char* name : {"frame_0000.png", "frame_0003.png"}) {
    const Image image = ReadPng(job.output_dir / name);
    EXPECT_EQ(image.width, 320) << name;
    EXPECT_EQ(image.height, 200) << name;
  }
  // Default sheet frames: all 4 (≤ 8), 2 columns → 2 rows.
  const Image sheet = ReadPng(job.output_dir / "contact_sheet.png");
  EXPECT_EQ(sheet.width, 2 * 100 + 4);
  EXPECT_EQ(sheet.height, 20 + 2 * 160 + 4);
  // No temporary files are left behind (atomic writes).
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(job.output_dir)) {
    ++files;
    EXPECT_EQ(e.path().extension(), ".png") << e.path();
  }
  EXPECT_EQ(files, 3);
}

}  // namespace
}  // namespace exclone::viewer
