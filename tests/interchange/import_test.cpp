#include "exclone/interchange/import.h"

#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/gltf_export.h"

#include <fstream>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::interchange {
namespace {

Mesh Quads() {
  Mesh m;
  m.positions.resize(6, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1, 0.5, 2, 1, 0;
  m.topology = MeshTopology::FromPolygons(6, {{0, 1, 4, 3}, {1, 2, 5, 4}});
  return m;
}

TEST(Import, GlbRoundTripThroughAssimpKeepsPositionsAndNamedMorphs) {
  if (!HaveAssimp() || !HaveGltfExport()) GTEST_SKIP() << "no Assimp/tinygltf";
  const auto dir = test::CreateTestDir();
  GlbContent c;
  c.neutral = Quads();
  c.blendshapes.names = {"jawOpen", "mouthSmile_L"};
  Vertices d0 = Vertices::Zero(6, 3), d1 = Vertices::Zero(6, 3);
  d0(4, 1) = -0.75;
  d1.col(2).setLinSpaced(6, 0.0, 0.5);
  c.blendshapes.deltas = {d0, d1};
  WriteGlb(dir / "m.glb", c);
  const ImportedMesh m = ImportMesh(dir / "m.glb");
  EXPECT_EQ(m.summary.reader, "assimp");
  EXPECT_FALSE(m.summary.split_per_corner);
  ASSERT_EQ(m.mesh.num_vertices(), 6);  // vertex identity kept
  EXPECT_TRUE(test::MatrixNear(m.mesh.positions, c.neutral.positions, 1e-7));
  ASSERT_EQ(m.blendshapes.size(), 2);
  EXPECT_EQ(m.blendshapes.names, c.blendshapes.names);
  for (int i = 0; i < 2; ++i)
    EXPECT_TRUE(test::MatrixNear(m.blendshapes.deltas[i],
                                 c.blendshapes.deltas[i], 1e-6));
  // Triangles come back as written (the fan triangulation of the quads).
  EXPECT_EQ(m.mesh.topology.triangles(), c.neutral.topology.triangles());
}

TEST(Import, AssimpObjSplitIsDetectedAndOnlyWeldedWhenAsked) {
  if (!HaveAssimp()) GTEST_SKIP() << "no Assimp";
  const auto dir = test::CreateTestDir();
  const Mesh q = Quads();
  WriteObj(dir / "q.obj", q);
  ImportOptions o;
  o.prefer_core_readers = false;
  const ImportedMesh split = ImportMesh(dir / "q.obj", o);
  EXPECT_EQ(split.summary.reader, "assimp");
  EXPECT_TRUE(split.summary.split_per_corner);
  EXPECT_EQ(split.mesh.num_vertices(), 8);  // 2 quads × 4 corners
  EXPECT_FALSE(split.summary.notes.empty());
  o.weld_split_corners = true;
  const ImportedMesh welded = ImportMesh(dir / "q.obj", o);
  EXPECT_TRUE(welded.summary.welded);
  EXPECT_EQ(welded.summary.file_vertices, 8);
  ASSERT_EQ(welded.mesh.num_vertices(), 6);
  EXPECT_EQ(welded.mesh.num_faces(), 2);
  // The core reader keeps the file's own order.
  const ImportedMesh core = ImportMesh(dir / "q.obj");
  EXPECT_EQ(core.summary.reader, "core-obj");
  EXPECT_EQ(core.mesh.positions, q.positions);
}

TEST(Import, AssimpPlyKeepsVertexCount) {
  if (!HaveAssimp()) GTEST_SKIP() << "no Assimp";
  const auto dir = test::CreateTestDir();
  WritePly(dir / "q.ply", Quads());
  ImportOptions o;
  o.prefer_core_readers = false;
  const ImportedMesh m = ImportMesh(dir / "q.ply", o);
  // Report either way; when Assimp keeps the indexed vertices they must be
  // the file's.
  if (!m.summary.split_per_corner) {
    ASSERT_EQ(m.mesh.num_vertices(), 6);
    EXPECT_TRUE(test::MatrixNear(m.mesh.positions, Quads().positions, 1e-7));
  } else {
    EXPECT_EQ(m.mesh.num_vertices(), 8);
  }
}

TEST(Import, MissingAndUnreadableFilesThrowIoError) {
  const auto dir = test::CreateTestDir();
  EXPECT_THROW(ImportMesh(dir / "none.fbx"), IoError);
  std::ofstream(dir / "junk.fbx") << "not an fbx";
  EXPECT_THROW(ImportMesh(dir / "junk.fbx"), IoError);
}

}  // namespace
}  // namespace exclone::interchange
