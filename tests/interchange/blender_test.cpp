// Headless Blender (Debian's `blender`, if installed) reads our .glb (its
// glTF importer) and our PC2 (its Mesh Cache modifier): an independent
// consumer of both formats. Skips with a message without Blender.
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/interchange/gltf_export.h"

#include <cstdlib>

#include "test_support.h"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::interchange {
namespace {

TEST(Blender, ImportsTheGlbWithNamedShapeKeysAndPlaysThePc2) {
  if (std::system("blender --version > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "blender not found (apt-get install blender python3-numpy "
                    "to run this test)";
  }
  if (!HaveGltfExport()) GTEST_SKIP() << "built without tinygltf";
  const auto dir = test::CreateTestDir();
  const int n = 6;
  GlbContent c;
  c.neutral.positions.resize(n * n, 3);
  std::vector<std::vector<int>> quads;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      c.neutral.positions.row(i * n + j) << j, i, 0.2 * i - 0.1 * j;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j)
      quads.push_back(
          {i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j});
  c.neutral.topology = MeshTopology::FromPolygons(n * n, quads);
  c.blendshapes.names = {"jawOpen", "mouthSmile_L"};
  c.blendshapes.deltas = {Vertices::Constant(n * n, 3, 0.5),
                          Vertices::Constant(n * n, 3, -0.25)};
  WriteGlb(dir / "m.glb", c);
  Animation a;
  a.Resize(6, n * n);
  for (int t = 0; t < 6; ++t) {
    Vertices p = c.neutral.positions;
    for (int v = 0; v < n * n; ++v) p(v, 2) += 0.1 * t * v;
    a.SetFrame(t, p);
  }
  WritePc2(dir / "a.pc2", a);
  const auto out = dir / "blender.json";
  const std::string cmd =
      "blender -b --factory-startup --python tests/interchange/blender_check.py"
      " -- '" +
      (dir / "m.glb").string() + "' '" + (dir / "a.pc2").string() + "' 3 '" +
      out.string() + "' > '" + (dir / "blender.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0)
      << ReadFileToString(dir / "blender.log");
  ASSERT_TRUE(std::filesystem::exists(out))
      << ReadFileToString(dir / "blender.log");
  const auto r = nlohmann::json::parse(ReadFileToString(out));
  ASSERT_EQ(r["num_vertices"], n * n);  // no welding or splitting
  EXPECT_EQ(r["shape_keys"],
            nlohmann::json::array({"Basis", "jawOpen", "mouthSmile_L"}));
  Vertices rest(n * n, 3), cached(n * n, 3);
  for (int v = 0; v < n * n; ++v)
    for (int k = 0; k < 3; ++k) {
      rest(v, k) = r["rest"][v][k];
      cached(v, k) = r["cached"][v][k];
    }
  EXPECT_TRUE(test::MatrixNear(rest, c.neutral.positions, 1e-5));
  EXPECT_TRUE(test::MatrixNear(cached, a.Frame(3), 1e-5));
}

}  // namespace
}  // namespace exclone::interchange
