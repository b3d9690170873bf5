// Writing a head folder: the OBJs read back with vertex identity and the
// blendshape layout, and landmarks.json parses with the right content.
#include "exclone/synth/head_export.h"

#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/expressions.h"

#include <fstream>
#include <sstream>

#include "test_support.h"
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::synth {
namespace {

TEST(HeadExport, WritesHeadExpressionsAndLandmarks) {
  HeadOptions o;
  o.resolution = 48;
  o.tessellation = Tessellation::kJittered;
  const SynthHead head = MakeHead(o);
  const auto dir = test::CreateTestDir() / "out";
  const HeadExportSummary s = WriteHeadFolder(dir, head);
  EXPECT_EQ(s.files.size(), 2 + ExpressionNames().size());
  EXPECT_EQ(s.num_vertices, head.mesh.num_vertices());

  const Mesh read = ReadObj(dir / "head.obj");
  ASSERT_EQ(read.num_vertices(), head.mesh.num_vertices());
  ASSERT_EQ(read.num_faces(), head.mesh.num_faces());
  // 9 significant digits of coordinates below 20 cm: error below 1e-7 cm.
  EXPECT_TRUE(test::MatrixNear(read.positions, head.mesh.positions, 1e-7));
  EXPECT_EQ(read.topology.triangles(), head.mesh.topology.triangles());

  const BlendshapeSet shapes =
      ReadBlendshapeFolder(dir / "expressions", read.positions);
  ASSERT_EQ(shapes.size(), head.expressions.size());
  for (int i = 0; i < shapes.size(); ++i) {
    const int k = head.expressions.Find(shapes.names[i]);
    ASSERT_GE(k, 0) << shapes.names[i];
    EXPECT_TRUE(
        test::MatrixNear(shapes.deltas[i], head.expressions.deltas[k], 2e-7));
  }

  std::ifstream in(dir / "landmarks.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["units"], "cm");
  ASSERT_EQ(j["landmarks"].size(), LandmarkNames().size());
  for (std::size_t i = 0; i < LandmarkNames().size(); ++i) {
    const auto& l = j["landmarks"][i];
    EXPECT_EQ(l["name"], LandmarkNames()[i]);
    const int v = l["vertex"];
    EXPECT_EQ(v, head.landmarks[i].vertex.value());
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(double(l["position"][k]), head.mesh.positions(v, k), 1e-8);
    }
  }
  EXPECT_EQ(j["lip_pairs"].size(), head.lip_pairs.size());
}

}  // namespace
}  // namespace exclone::synth
