// Scene helpers that need no display: colours, errors, framing, landmark
// files, checks and live derivation.
#include <cmath>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "exclone/viewer/scene.h"
#include "shapes.h"
#include "test_support.h"

namespace exclone::viewer {
namespace {

TEST(ErrorColor, FollowsFigure10) {
  const Rgb zero = ErrorColor(0.0);
  EXPECT_DOUBLE_EQ(zero.r, 1);
  EXPECT_DOUBLE_EQ(zero.g, 1);
  EXPECT_DOUBLE_EQ(zero.b, 0);
  const Rgb half = ErrorColor(5.0);
  EXPECT_DOUBLE_EQ(half.r, 1);
  EXPECT_DOUBLE_EQ(half.g, 0.5);
  EXPECT_DOUBLE_EQ(half.b, 0);
  for (double e : {10.0, 25.0, 1e9}) {
    const Rgb red = ErrorColor(e);
    EXPECT_DOUBLE_EQ(red.g, 0) << e;
    EXPECT_DOUBLE_EQ(red.r, 1) << e;
  }
  const Rgb none = ErrorColor(std::numeric_limits<double>::quiet_NaN());
  EXPECT_DOUBLE_EQ(none.b, 1);
  EXPECT_DOUBLE_EQ(none.r + none.g, 0);
}

TEST(RelativeErrorPercent, IsErrorOverReferenceMotion) {
  Vertices rest(3, 3), ref(3, 3), p(3, 3);
  rest.setZero();
  ref << 2, 0, 0, 0, 0, 0, 0, 4, 0;  // vertex 1 does not move
  p << 2, 0.2, 0, 1, 1, 1, 0, 4, 3;
  const Eigen::VectorXd e = RelativeErrorPercent(p, ref, rest, 1e-9);
  EXPECT_NEAR(e[0], 10.0, 1e-12);  // 0.2 / 2
  EXPECT_TRUE(std::isnan(e[1]));
  EXPECT_NEAR(e[2], 75.0, 1e-12);  // 3 / 4
  EXPECT_THROW(RelativeErrorPercent(p.topRows(2), ref, rest, 0),
               InvalidInputError);
}

// Independent pinhole check: every box corner projects inside the viewport.
TEST(FrameFace, LooksFromPlusZAndFitsTheBox) {
  Box3 box(Vec3(-8, -12, -5), Vec3(8, 10, 6));
  for (double aspect : {0.5, 1.0, 16.0 / 9.0}) {
    const Camera c = FrameFace(box, aspect, 30.0);
    EXPECT_TRUE(c.focal_point.isApprox(box.center()));
    EXPECT_GT(c.position.z(), box.max().z());
    EXPECT_NEAR(c.position.x(), box.center().x(), 1e-12);
    EXPECT_NEAR(c.position.y(), box.center().y(), 1e-12);
    const double t = std::tan(15.0 * M_PI / 180.0);
    double max_u = 0, max_v = 0;
    for (int k = 0; k < 8; ++k) {
      const Vec3 corner = box.corner(static_cast<Box3::CornerType>(k));
      const Vec3 d = corner - c.position;  // camera looks along -Z
      const double u = d.x() / (-d.z() * t * aspect);
      const double v = d.y() / (-d.z() * t);
      max_u = std::max(max_u, std::abs(u));
      max_v = std::max(max_v, std::abs(v));
    }
    EXPECT_LE(max_u, 1.0) << aspect;
    EXPECT_LE(max_v, 1.0) << aspect;
    EXPECT_GT(std::max(max_u, max_v), 0.7) << "framed too loosely " << aspect;
  }
  EXPECT_THROW(FrameFace(Box3(), 1.0), InvalidInputError);
}

TEST(Landmarks, RoundTripAndSnapping) {
  const Mesh grid = exclone::test::MakeGrid(4, 4);
  const auto dir = exclone::test::CreateTestDir();
  std::vector<Landmark> lms = {
      {"nose_tip", VertexId(7), grid.positions.row(7)},
      {"chin", VertexId(2), grid.positions.row(2)}};
  WriteLandmarks(dir / "l.json", lms);
  const auto back = ReadLandmarks(dir / "l.json", grid.positions);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].name, "nose_tip");
  EXPECT_EQ(back[0].vertex, VertexId(7));
  EXPECT_TRUE(back[0].position.isApprox(grid.positions.row(7).transpose()));
  EXPECT_EQ(back[1].vertex, VertexId(2));

  std::ofstream(dir / "p.json")
      << R"({"landmarks":[{"name":"a","position":[0.74,0.26,0.1]}]})";
  const auto snapped = ReadLandmarks(dir / "p.json", grid.positions);
  ASSERT_EQ(snapped.size(), 1u);
  EXPECT_EQ(snapped[0].vertex, VertexId(1 * 5 + 3));  // (0.75, 0.25)

  // A surface-point entry as clone's WriteLandmarks writes it (face +
  // barycentric, plus "position_hint"): the nearest vertex to the hint.
  std::ofstream(dir / "clone.json")
      << R"({"landmarks":[{"name":"b","face":3,"barycentric":[0.1,0.1,0.8],)"
      << R"("position_hint":[0.49,0.76,0.0]}]})";
  const auto hinted = ReadLandmarks(dir / "clone.json", grid.positions);
  ASSERT_EQ(hinted.size(), 1u);
  EXPECT_EQ(hinted[0].vertex, VertexId(3 * 5 + 2));  // (0.5, 0.75)

  std::ofstream(dir / "bad.json")
      << R"({"landmarks":[{"name":"a","vertex":99}]})";
  try {
    ReadLandmarks(dir / "bad.json", grid.positions);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("99"), std::string::npos);
  }
  std::ofstream(dir / "broken.json") << R"({"landmarks":[{"name":)";
  EXPECT_THROW(ReadLandmarks(dir / "broken.json", grid.positions), IoError);
}

TEST(Scene, ChecksIndicesAndResolvesLiveDerivation) {
  const Mesh grid = exclone::test::MakeGrid(2, 2);
  Scene scene;
  scene.view_titles = {"source", "target"};
  SceneMesh source;
  source.name = "source";
  source.topology = grid.topology;
  source.rest_positions = grid.positions;
  auto anim = std::make_shared<Animation>();
  anim->frames.setZero(3, 3 * grid.num_vertices());
  for (int f = 0; f < 3; ++f) {
    for (int k = 0; k < 3 * grid.num_vertices(); ++k) {
      anim->frames(f, k) = float(grid.positions.data()[k] + f);
    }
  }
  source.animation = anim;
  SceneMesh target = source;
  target.name = "target";
  target.animation = nullptr;
  target.view = 1;
  target.derived_from = 0;
  target.derive = [](const Vertices& s) -> Vertices { return 2.0 * s; };
  scene.meshes = {source, target};
  std::string why;
  ASSERT_TRUE(scene.Check(&why)) << why;
  EXPECT_EQ(scene.num_frames(), 3);
  const auto p = ScenePositions(scene, 2);
  EXPECT_TRUE(exclone::test::MatrixNear(
      p[1], 2.0 * (grid.positions.array() + 2.0).matrix(), 1e-6));
  // Frames past the end show the last frame.
  EXPECT_TRUE(exclone::test::MatrixNear(ScenePositions(scene, 10)[0], p[0], 0));

  Scene bad = scene;
  bad.meshes[1].view = 2;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("view"), std::string::npos);
  bad = scene;
  bad.meshes[0].derived_from = 1;
  bad.meshes[0].derive = [](const Vertices& s) { return s; };
  EXPECT_FALSE(bad.Check(&why));
  bad = scene;
  bad.meshes[0].landmarks.push_back({"x", VertexId(100), Vec3::Zero()});
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("100"), std::string::npos);
}

}  // namespace
}  // namespace exclone::viewer
