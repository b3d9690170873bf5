#include "exclone/interchange/gltf_export.h"

#include "exclone/core/errors.h"

#include "glb_test_util.h"
#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::interchange {
namespace {

// An n×n grid of quads in the XY plane (cm), vertex (i, j) = i·n + j.
Mesh Grid(int n) {
  Mesh m;
  m.positions.resize(n * n, 3);
  std::vector<std::vector<int>> quads;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m.positions.row(i * n + j) << j, i, 0.1 * i * j;
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j + 1 < n; ++j)
      quads.push_back(
          {i * n + j, i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j});
  m.topology = MeshTopology::FromPolygons(n * n, quads);
  return m;
}

GlbContent WithShapes(int n) {
  GlbContent c;
  c.neutral = Grid(n);
  c.blendshapes.names = {"jawOpen", "eyeBlink_L"};
  Vertices d0 = Vertices::Zero(n * n, 3), d1 = Vertices::Zero(n * n, 3);
  for (int v = 0; v < n * n; ++v) {
    d0(v, 1) = -0.5 * c.neutral.positions(v, 1);
    d1(v, 2) = 0.25 * std::sin(v);
  }
  c.blendshapes.deltas = {d0, d1};
  return c;
}

Animation Dense(const Mesh& m, int frames) {
  Animation a;
  a.frame_rate = 30;
  a.Resize(frames, m.num_vertices());
  for (int t = 0; t < frames; ++t) {
    Vertices p = m.positions;
    for (int v = 0; v < m.num_vertices(); ++v) {
      p(v, 2) += std::sin(0.2 * t + 0.1 * p(v, 0)) * 0.3;
      p(v, 1) += 0.02 * t * std::cos(p(v, 0));
    }
    a.SetFrame(t, p);
  }
  return a;
}

void ExpectValid(const std::filesystem::path& file) {
  nlohmann::json report;
  std::string why;
  if (!test::RunGltfValidator(file, &report, &why)) {
    GTEST_SKIP() << why;
  }
  EXPECT_EQ(report["numErrors"], 0) << report.dump(1);
}

TEST(GlbExport, NamedMorphTargetsAreStoredAsTheSpecSays) {
  const auto dir = test::CreateTestDir();
  const GlbContent c = WithShapes(5);
  const GlbExportSummary s = WriteGlb(dir / "a.glb", c);
  EXPECT_EQ(s.num_vertices, 25);
  EXPECT_EQ(s.num_triangles, 32);
  const test::Glb g(dir / "a.glb");
  const auto& mesh = g.json["meshes"][0];
  EXPECT_EQ(mesh["extras"]["targetNames"],
            nlohmann::json::array({"jawOpen", "eyeBlink_L"}));
  const auto& prim = mesh["primitives"][0];
  const auto pos = g.Accessor(prim["attributes"]["POSITION"]);
  ASSERT_EQ(pos.size(), 75u);
  for (int v = 0; v < 25; ++v)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(pos[3 * v + k], float(c.neutral.positions(v, k)));
  for (int t = 0; t < 2; ++t) {
    const auto d = g.Accessor(prim["targets"][t]["POSITION"]);
    for (int v = 0; v < 25; ++v)
      for (int k = 0; k < 3; ++k)
        EXPECT_EQ(d[3 * v + k], float(c.blendshapes.deltas[t](v, k)));
  }
  // Indices are the fan triangulation of the quads, vertex order untouched.
  const auto idx = g.Accessor(prim["indices"]);
  const Triangles& tris = c.neutral.topology.triangles();
  for (int i = 0; i < tris.rows(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(idx[3 * i + k], tris(i, k));
  ExpectValid(dir / "a.glb");
}

TEST(GlbExport, BlendshapeWeightAnimationIsValid) {
  const auto dir = test::CreateTestDir();
  GlbContent c = WithShapes(4);
  c.blendshape_weights.resize(10, 2);
  for (int f = 0; f < 10; ++f)
    c.blendshape_weights.row(f) << f / 9.0, 1 - f / 9.0;
  const GlbExportSummary s = WriteGlb(dir / "w.glb", c);
  EXPECT_EQ(s.num_frames, 10);
  const test::Glb g(dir / "w.glb");
  const auto& sampler = g.json["animations"][0]["samplers"][0];
  const auto times = g.Accessor(sampler["input"]);
  const auto values = g.Accessor(sampler["output"]);
  ASSERT_EQ(times.size(), 10u);
  ASSERT_EQ(values.size(), 20u);
  EXPECT_NEAR(times[9], 9 / 30.0, 1e-6);
  EXPECT_NEAR(values[2 * 3 + 0], 3 / 9.0, 1e-6);
  ExpectValid(dir / "w.glb");
}

// Decodes frame t of the glb: base + Σ w·target (independent of exclone).
Vertices DecodeFrame(const test::Glb& g, int t) {
  const auto& prim = g.json["meshes"][0]["primitives"][0];
  const auto base = g.Accessor(prim["attributes"]["POSITION"]);
  const auto& sampler = g.json["animations"][0]["samplers"][0];
  const auto w = g.Accessor(sampler["output"]);
  const size_t nt = prim["targets"].size();
  Vertices p(base.size() / 3, 3);
  for (size_t i = 0; i < base.size(); ++i) p.data()[i] = base[i];
  for (size_t k = 0; k < nt; ++k) {
    const double wk = w[t * nt + k];
    if (wk == 0) continue;
    const auto d = g.Accessor(prim["targets"][k]["POSITION"]);
    for (size_t i = 0; i < d.size(); ++i) p.data()[i] += wk * d[i];
  }
  return p;
}

TEST(GlbExport, DenseAnimationAsPcaBasisMeetsTheStatedBound) {
  const auto dir = test::CreateTestDir();
  GlbContent c;
  c.neutral = Grid(12);
  c.dense = Dense(c.neutral, 60);
  DenseAnimationOptions o;
  o.max_error = 1e-3;
  const GlbExportSummary s = WriteGlb(dir / "d.glb", c, o);
  EXPECT_TRUE(s.dense_met_tolerance);
  EXPECT_LE(s.dense_max_error, 1e-3);
  EXPECT_LT(s.num_dense_targets, 60);
  const test::Glb g(dir / "d.glb");
  EXPECT_EQ(g.json["asset"]["extras"]["exclone_dense"]["scheme"], "pca_basis");
  EXPECT_EQ(g.json["animations"][0]["samplers"][0]["interpolation"], "LINEAR");
  double worst = 0;
  for (int t = 0; t < 60; ++t) {
    const Vertices p = DecodeFrame(g, t);
    worst = std::max(worst, (p - c.dense.Frame(t)).rowwise().norm().maxCoeff());
  }
  // The bound is on float values; the base mesh's own float rounding adds
  // at most ~1e-6 here (coordinates < 20 cm).
  EXPECT_LE(worst, 1e-3 + 1e-5);
  ExpectValid(dir / "d.glb");
}

TEST(GlbExport, DenseAnimationAsPerFrameMorphsIsExactWithStepWeights) {
  const auto dir = test::CreateTestDir();
  GlbContent c = WithShapes(6);
  c.dense = Dense(c.neutral, 8);
  DenseAnimationOptions o;
  o.scheme = DenseScheme::kPerFrameMorphs;
  const GlbExportSummary s = WriteGlb(dir / "f.glb", c, o);
  EXPECT_EQ(s.num_dense_targets, 8);
  EXPECT_EQ(s.num_blendshape_targets, 2);
  const test::Glb g(dir / "f.glb");
  EXPECT_EQ(g.json["animations"][0]["samplers"][0]["interpolation"], "STEP");
  EXPECT_EQ(g.json["meshes"][0]["extras"]["targetNames"][2], "frame_0000");
  for (int t = 0; t < 8; ++t) {
    EXPECT_TRUE(test::MatrixNear(DecodeFrame(g, t), c.dense.Frame(t), 1e-5));
  }
  ExpectValid(dir / "f.glb");
}

TEST(GlbExport, RejectsMismatchedInputs) {
  const auto dir = test::CreateTestDir();
  GlbContent c = WithShapes(4);
  c.blendshapes.deltas[1] = Vertices::Zero(3, 3);
  EXPECT_THROW(WriteGlb(dir / "x.glb", c), InvalidInputError);
  GlbContent e;
  e.neutral.positions = Vertices::Zero(3, 3);
  EXPECT_THROW(WriteGlb(dir / "x.glb", e), InvalidInputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.glb"));
}

}  // namespace
}  // namespace exclone::interchange
