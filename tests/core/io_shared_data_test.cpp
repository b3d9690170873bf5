// The readers on the real meshes in ../shared/data (skipped when absent):
// counts stated in the data READMEs, vertex order of the ICT expression
// files against the neutral (via the per-shape maximum displacement that
// expressions/STATS.tsv records), and a PLY round trip of a real mesh.
#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone {
namespace {
namespace fs = std::filesystem;
using test::SharedData;

// Number of polygons of each size.
std::map<int, int> FaceSizes(const MeshTopology& t) {
  std::map<int, int> sizes;
  for (int f = 0; f < t.num_faces(); ++f) ++sizes[t.FaceSize(FaceId(f))];
  return sizes;
}

// name -> max displacement column of a STATS.tsv (header line first).
std::map<std::string, double> ReadStats(const fs::path& path, int column) {
  std::ifstream in(path);
  std::map<std::string, double> stats;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string name, field;
    std::getline(fields, name, '\t');
    for (int c = 1; c <= column; ++c) std::getline(fields, field, '\t');
    stats[name] = std::stod(field);
  }
  return stats;
}

double MaxDisplacement(const Vertices& delta) {
  return delta.rowwise().norm().maxCoeff();
}

class IctData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (SharedData("faces").empty()) return;
    neutral_ = new Mesh(ReadObj(SharedData("faces/ict_facekit/neutral.obj")));
  }
  static void TearDownTestSuite() {
    delete neutral_;
    neutral_ = nullptr;
  }
  void SetUp() override {
    if (neutral_ == nullptr) {
      GTEST_SKIP() << "../shared/data is absent (set EXCLONE_SHARED_DATA)";
    }
  }
  static Mesh* neutral_;
};
Mesh* IctData::neutral_ = nullptr;

// ICT files print coordinates with 6 significant digits (README), i.e. at
// most 5e-5 cm off for |x| < 100; a displacement between two such files is
// then off by at most 2·√3·5e-5 ≈ 1.8e-4 cm, and STATS.tsv rounds to 4
// decimals (5e-5 more).
constexpr double kIctDisplacementTolerance = 2.3e-4;

TEST_F(IctData, NeutralCounts) {
  const Mesh& mesh = *neutral_;
  EXPECT_EQ(mesh.num_vertices(), 11248);
  EXPECT_EQ(mesh.topology.num_vertices(), 11248);
  EXPECT_EQ(mesh.num_faces(), 11144);
  EXPECT_EQ(FaceSizes(mesh.topology), (std::map<int, int>{{4, 11144}}));
  // First v line and first f line of the file, read by eye.
  EXPECT_EQ(mesh.positions(0, 0), 0.0);
  EXPECT_EQ(mesh.positions(0, 1), -2.48251);
  EXPECT_EQ(mesh.positions(0, 2), 11.8387);
  const IndexRange f0 = mesh.topology.FaceVertices(FaceId(0));
  EXPECT_EQ(std::vector<int>(f0.begin(), f0.end()),
            (std::vector<int>{873, 11, 870, 872}));
  // Bounding box from the ICT README (cm, two decimals).
  const Eigen::RowVector3d lo = mesh.positions.colwise().minCoeff();
  const Eigen::RowVector3d hi = mesh.positions.colwise().maxCoeff();
  EXPECT_NEAR(lo.x(), -12.42, 0.005);
  EXPECT_NEAR(hi.x(), 12.42, 0.005);
  EXPECT_NEAR(lo.y(), -19.31, 0.005);
  EXPECT_NEAR(hi.y(), 14.50, 0.005);
  EXPECT_NEAR(lo.z(), -9.23, 0.005);
  EXPECT_NEAR(hi.z(), 13.09, 0.005);
}

TEST_F(IctData, ExpressionFileMatchesTheNeutralVertexOrder) {
  const fs::path file = SharedData("faces/ict_facekit/expressions/jawOpen.obj");
  const Vertices jaw = ReadObjPositions(file, 11248);
  ASSERT_EQ(jaw.rows(), neutral_->num_vertices());
  EXPECT_EQ(jaw(0, 1), -2.71799);  // first v line of the file
  // README: jawOpen moves up to 4.20 cm. A shuffled vertex order would give
  // displacements of the size of the head (~30 cm).
  const double max_move = MaxDisplacement(jaw - neutral_->positions);
  EXPECT_NEAR(max_move, 4.20, 0.005 + kIctDisplacementTolerance);
  EXPECT_THROW(ReadObjPositions(file, 11247), IoError);
}

TEST_F(IctData, BlendshapeFolderHas55ShapesMatchingStats) {
  const fs::path folder = SharedData("faces/ict_facekit/expressions");
  const BlendshapeSet set = ReadBlendshapeFolder(folder, neutral_->positions);
  ASSERT_EQ(set.size(), 55);
  EXPECT_TRUE(std::is_sorted(set.names.begin(), set.names.end()));
  EXPECT_GE(set.Find("jawOpen"), 0);
  EXPECT_GE(set.Find("mouthSmile_L"), 0);
  EXPECT_EQ(set.Find("STATS"), -1);
  const std::map<std::string, double> stats =
      ReadStats(folder / "STATS.tsv", 2);
  ASSERT_EQ(stats.size(), 55u);
  for (int i = 0; i < set.size(); ++i) {
    SCOPED_TRACE(set.names[i]);
    ASSERT_EQ(stats.count(set.names[i]), 1u);
    EXPECT_NEAR(MaxDisplacement(set.deltas[i]), stats.at(set.names[i]),
                kIctDisplacementTolerance);
  }
}

TEST_F(IctData, IdentityHasTheSameTopology) {
  const Mesh identity =
      ReadObj(SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  ASSERT_EQ(identity.num_vertices(), 11248);
  ASSERT_EQ(identity.num_faces(), neutral_->num_faces());
  for (int f = 0; f < identity.num_faces(); ++f) {
    const IndexRange a = identity.topology.FaceVertices(FaceId(f));
    const IndexRange b = neutral_->topology.FaceVertices(FaceId(f));
    ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << f;
  }
}

TEST_F(IctData, PlyAndObjRoundTripOfTheNeutral) {
  const fs::path dir = test::CreateTestDir();
  WritePly(dir / "n.ply", *neutral_, PlyFormat::kBinaryBigEndian,
           /*double_precision=*/true);
  const Mesh ply = ReadPly(dir / "n.ply");
  EXPECT_TRUE(test::MatrixNear(ply.positions, neutral_->positions, 0.0));
  ObjWriteOptions options;
  options.precision = 0;
  WriteObj(dir / "n.obj", *neutral_, options);
  const Mesh obj = ReadObj(dir / "n.obj");
  EXPECT_TRUE(test::MatrixNear(obj.positions, neutral_->positions, 0.0));
  for (const Mesh* m : {&ply, &obj}) {
    ASSERT_EQ(m->num_faces(), 11144);
    for (int f = 0; f < m->num_faces(); ++f) {
      const IndexRange a = m->topology.FaceVertices(FaceId(f));
      const IndexRange b = neutral_->topology.FaceVertices(FaceId(f));
      ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << f;
    }
  }
}

struct MeshCounts {
  const char* file;
  int vertices;
  std::map<int, int> face_sizes;  // polygon size -> count (README)
};

TEST(SharedMeshes, CountsMatchTheReadmes) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const MeshCounts meshes[] = {
      {"faces/makehuman_hm08/head_closed_mouth.obj", 4326, {{4, 4304}}},
      {"faces/makehuman_hm08/head_open_mouth.obj", 3870, {{4, 3830}}},
      {"faces/mediapipe_canonical_face/canonical_face_model.obj",
       468,
       {{3, 898}}},
      {"faces/mediapipe_canonical_face/canonical_face_open_mouth_eyes.obj",
       468,
       {{3, 852}}},
      {"faces/suzanne/suzanne_original.obj", 507, {{3, 32}, {4, 468}}},
      {"faces/suzanne/suzanne_head_only.obj", 441, {{3, 16}, {4, 420}}},
      {"faces/lee_perry_smith_head/lee_perry_smith_head.obj",
       8844,
       {{4, 8842}}},
      {"faces/demosthenes/demosthenes-low-res.obj", 8394, {{3, 16719}}},
  };
  for (const MeshCounts& c : meshes) {
    SCOPED_TRACE(c.file);
    const Mesh mesh = ReadMesh(SharedData(c.file));
    EXPECT_EQ(mesh.num_vertices(), c.vertices);
    EXPECT_EQ(mesh.topology.num_vertices(), c.vertices);
    EXPECT_EQ(FaceSizes(mesh.topology), c.face_sizes);
  }
}

TEST(SharedMeshes, MakeHumanExpressionFolder) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh head =
      ReadObj(SharedData("faces/makehuman_hm08/head_open_mouth.obj"));
  const fs::path folder = SharedData("faces/makehuman_hm08/expressions");
  const BlendshapeSet set = ReadBlendshapeFolder(folder, head.positions);
  ASSERT_EQ(set.size(), 34);
  const std::map<std::string, double> stats =
      ReadStats(folder / "STATS.tsv", 4);
  ASSERT_EQ(stats.size(), 34u);
  for (int i = 0; i < set.size(); ++i) {
    SCOPED_TRACE(set.names[i]);
    ASSERT_EQ(stats.count(set.names[i]), 1u);
    // STATS counts target vertices outside the kept head too, so the
    // maximum over the head can only be smaller or equal (up to the
    // 4-decimal rounding of the table and the files' printed digits).
    EXPECT_LE(MaxDisplacement(set.deltas[i]), stats.at(set.names[i]) + 1e-4);
  }
}

// The MakeHuman expression files are head_open_mouth.obj plus the original
// sparse .target offsets (base.obj indices, mapped to head vertices by
// vertex_map_open_mouth.txt). Rebuilding each delta from those files checks
// the vertex order of our reader against an independent source.
TEST(SharedMeshes, MakeHumanExpressionsEqualTheirTargets) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const fs::path dir = SharedData("faces/makehuman_hm08");
  const Mesh head = ReadObj(dir / "head_open_mouth.obj");
  std::map<int, int> head_of_base;
  {
    std::ifstream in(dir / "vertex_map_open_mouth.txt");
    std::string line;
    int k = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      head_of_base[std::stoi(line)] = k++;
    }
    ASSERT_EQ(k, head.num_vertices());
  }
  const BlendshapeSet set =
      ReadBlendshapeFolder(dir / "expressions", head.positions);
  for (int i = 0; i < set.size(); ++i) {
    SCOPED_TRACE(set.names[i]);
    Vertices expected = Vertices::Zero(head.num_vertices(), 3);
    std::ifstream in(dir / "expression_targets_original" /
                     (set.names[i] + ".target"));
    ASSERT_TRUE(in.good());
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      int base;
      double dx, dy, dz;
      fields >> base >> dx >> dy >> dz;
      const auto it = head_of_base.find(base);
      if (it != head_of_base.end()) expected.row(it->second) << dx, dy, dz;
    }
    // Head positions have 4 decimals and offsets at most 3, and the
    // expression files print the sums with 5: the decimal arithmetic is
    // exact, only binary rounding of values below 10 dm (~1e-15) remains.
    EXPECT_TRUE(test::MatrixNear(set.deltas[i], expected, 1e-9));
  }
}

}  // namespace
}  // namespace exclone
