// Rendering through a calibrated pinhole (PinholeView): a flat-colour dot
// must appear where the OpenCV pinhole formula puts it, for an off-centre
// principal point and a rotated camera.
#include "exclone/core/errors.h"
#include "exclone/viewer/offscreen_renderer.h"

#include <cmath>

#include "shapes.h"
#include "viewer_test_util.h"
#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace exclone::viewer {
namespace {

// u = fx X/Z + cx, v = fy Y/Z + cy with p_cam = R p + t (independent of VTK).
Eigen::Vector2d Pinhole(const PinholeView& v, const Vec3& p) {
  const Vec3 c = v.rotation * p + v.translation;
  return {v.fx * c.x() / c.z() + v.cx, v.fy * c.y() / c.z() + v.cy};
}

// Centroid of the pixels close to pure red (pixel centres at integer
// coordinates, OpenCV's convention).
Eigen::Vector2d RedCentroid(const Image& image, int* count) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  *count = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const auto c = image.At(x, y);
      if (c[0] > 200 && c[1] < 60 && c[2] < 60) {
        sum += Eigen::Vector2d(x, y);
        ++*count;
      }
    }
  }
  return *count ? Eigen::Vector2d(sum / *count) : sum;
}

TEST(Pinhole, DotLandsAtTheOpenCvProjection) {
  EXCLONE_REQUIRE_DISPLAY();
  const Mesh grid = exclone::test::MakeGrid(10, 10);  // [0,1]², z = 0
  Scene scene;
  SceneMesh m;
  m.name = "grid";
  m.topology = grid.topology;
  m.rest_positions = grid.positions;
  m.color = {0.5, 0.5, 0.5};
  scene.meshes.push_back(m);

  PinholeView view;
  view.width = 320;
  view.height = 240;
  view.fx = view.fy = 400;
  view.cx = 140.25;  // off centre, so the window-centre shift is tested
  view.cy = 131.5;
  // Camera 2.5 units in front of the grid (+Z), looking back at it, turned
  // 12° about its vertical axis.
  const Mat3 look_back = Eigen::Vector3d(1, -1, -1).asDiagonal();
  view.rotation =
      Eigen::AngleAxisd(12.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix() *
      look_back;
  const Vec3 centre(0.8, 0.4, 2.5);
  view.translation = -view.rotation * centre;

  const std::vector<Vec3> probes = {
      {0.3, 0.6, 0.0}, {0.7, 0.2, 0.0}, {0.5, 0.5, 0.0}};
  for (const Vec3& p : probes) {
    Scene s = scene;
    MarkerSet dot;
    dot.name = "dot";
    dot.frames = {Vertices(p.transpose())};
    dot.color = {1, 0, 0};
    dot.radius = 0.02;
    dot.lighting = false;
    s.markers.push_back(dot);
    RenderOptions o;
    o.width = view.width;
    o.height = view.height;
    o.view_titles = false;
    o.legend = false;
    OffscreenRenderer renderer(s, o);
    renderer.SetPinholeCamera(view);
    const Image image = renderer.Render(0);
    int count = 0;
    const Eigen::Vector2d found = RedCentroid(image, &count);
    const Eigen::Vector2d truth = Pinhole(view, p);
    // A 0.02-unit sphere at ~2.5 units is ~3.2 px in radius (≈ 30 pixels).
    ASSERT_GT(count, 15) << "dot not visible at " << truth.transpose();
    // Rasterisation of a ~30-pixel disc: its centroid is within a few
    // tenths of a pixel of the true centre (a half-pixel convention error
    // would give 0.5 px, a principal-point error far more).
    EXPECT_LT((found - truth).norm(), 0.25)
        << "found " << found.transpose() << " expected " << truth.transpose();
  }
}

TEST(Pinhole, RejectsMismatchedSizeAndNonSquarePixels) {
  EXCLONE_REQUIRE_DISPLAY();
  const Mesh grid = exclone::test::MakeGrid(2, 2);
  Scene scene;
  SceneMesh m;
  m.topology = grid.topology;
  m.rest_positions = grid.positions;
  scene.meshes.push_back(m);
  RenderOptions o;
  o.width = 200;
  o.height = 100;
  OffscreenRenderer renderer(scene, o);
  PinholeView view;  // 640×480
  EXPECT_THROW(renderer.SetPinholeCamera(view), InvalidInputError);
  view.width = 200;
  view.height = 100;
  view.fy = view.fx * 1.1;
  std::string why;
  EXPECT_FALSE(view.Check(&why));
  EXPECT_THROW(renderer.SetPinholeCamera(view), InvalidInputError);
}

}  // namespace
}  // namespace exclone::viewer
