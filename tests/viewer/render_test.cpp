// Offscreen rendering: known scenes, assertions on the pixels.
#include <cmath>
#include <filesystem>
#include <memory>

#include <gtest/gtest.h>

#include "exclone/viewer/offscreen_renderer.h"
#include "shapes.h"
#include "test_support.h"
#include "viewer_test_util.h"

namespace exclone::viewer {
namespace {

using test::ProjectToPixel;

SceneMesh GridMesh(int n, const std::string& name, int view = 0) {
  const Mesh grid = exclone::test::MakeGrid(n, n);
  SceneMesh m;
  m.name = name;
  m.topology = grid.topology;
  m.rest_positions = grid.positions;
  m.view = view;
  m.color = {0.5, 0.5, 0.5};
  return m;
}

int VertexAt(int n, int i, int j) { return j * (n + 1) + i; }

RenderOptions SmallOptions() {
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.view_titles = false;
  return o;
}

TEST(Render, LandmarkSphereAppearsAtItsProjectedPixel) {
  EXCLONE_REQUIRE_DISPLAY();
  constexpr int kN = 20;
  Scene scene;
  SceneMesh m = GridMesh(kN, "grid");
  const int v = VertexAt(kN, 5, 14);  // (0.25, 0.7, 0)
  m.landmarks.push_back({"probe", VertexId(v), m.rest_positions.row(v)});
  scene.meshes.push_back(m);
  RenderOptions options = SmallOptions();
  options.overlays.landmark_labels = false;
  OffscreenRenderer renderer(scene, options);
  const Image image = renderer.Render(0);
  ASSERT_EQ(image.width, 400);
  ASSERT_EQ(image.height, 300);

  const Eigen::Vector2d px = ProjectToPixel(
      renderer.WorldToNdc(0), renderer.ViewRect(0),
      m.rest_positions.row(v).transpose());
  EXPECT_TRUE(test::IsMagenta(image.At(int(px.x()), int(px.y()))))
      << "at " << px.transpose();
  // The magenta blob is centred on the projection (sphere centred on the
  // vertex; the camera looks straight at it, so no parallax to speak of).
  double sx = 0, sy = 0;
  int count = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (!test::IsMagenta(image.At(x, y))) continue;
      sx += x + 0.5;
      sy += y + 0.5;
      ++count;
    }
  }
  ASSERT_GT(count, 10);
  EXPECT_NEAR(sx / count, px.x(), 1.0);
  EXPECT_NEAR(sy / count, px.y(), 1.0);
  // The mirrored spot (no landmark) shows the grey grid.
  const Eigen::Vector2d mirror = ProjectToPixel(
      renderer.WorldToNdc(0), renderer.ViewRect(0), Vec3(0.75, 0.3, 0));
  const auto grey = image.At(int(mirror.x()), int(mirror.y()));
  EXPECT_NEAR(grey[0], 128, 6);
  EXPECT_NEAR(grey[1], 128, 6);
  EXPECT_NEAR(grey[2], 128, 6);
}

// A target in other units and elsewhere (a dm mesh at (5, 3, 0) beside a
// unit grid): the views share one camera, so view 1 is drawn scaled and
// moved onto view 0's box. It must fill its view as view 0 does, and its
// landmark must land where WorldToNdc(1) projects the mesh-unit position.
TEST(Render, ViewInOtherUnitsAndPlaceIsFramedLikeTheFirst) {
  EXCLONE_REQUIRE_DISPLAY();
  constexpr int kN = 20;
  Scene scene;
  scene.view_titles = {"cm", "dm"};
  scene.meshes.push_back(GridMesh(kN, "cm", 0));
  SceneMesh small = GridMesh(kN, "dm", 1);
  small.rest_positions *= 0.1;
  small.rest_positions.rowwise() += Eigen::RowVector3d(5, 3, 0);
  const int v = VertexAt(kN, 5, 14);
  small.landmarks.push_back({"probe", VertexId(v), small.rest_positions.row(v)});
  scene.meshes.push_back(small);
  RenderOptions options = SmallOptions();
  options.width = 800;
  options.overlays.landmark_labels = false;
  OffscreenRenderer renderer(scene, options);
  const Image image = renderer.Render(0);
  // Grey columns of each view: the same width within 2 pixels.
  auto grey_extent = [&](int view) {
    const PixelRect r = renderer.ViewRect(view);
    int lo = r.width, hi = -1;  // columns relative to the view
    for (int y = r.y; y < r.y + r.height; ++y) {
      for (int x = r.x; x < r.x + r.width; ++x) {
        const auto c = image.At(x, y);
        if (std::abs(c[0] - 128) < 20 && std::abs(c[1] - 128) < 20 &&
            std::abs(c[2] - 128) < 20) {
          lo = std::min(lo, x - r.x);
          hi = std::max(hi, x - r.x);
        }
      }
    }
    return std::make_pair(lo, hi);
  };
  const auto e0 = grey_extent(0), e1 = grey_extent(1);
  ASSERT_GT(e0.second - e0.first, 100);
  EXPECT_NEAR(e1.first, e0.first, 2);
  EXPECT_NEAR(e1.second, e0.second, 2);
  const Eigen::Vector2d px =
      ProjectToPixel(renderer.WorldToNdc(1), renderer.ViewRect(1),
                     small.rest_positions.row(v).transpose());
  EXPECT_TRUE(test::IsMagenta(image.At(int(px.x()), int(px.y()))))
      << "at " << px.transpose();
}

TEST(Render, CameraFramesTheFaceFromPlusZWithYUp) {
  EXCLONE_REQUIRE_DISPLAY();
  Scene scene;
  scene.meshes.push_back(GridMesh(4, "grid"));
  OffscreenRenderer renderer(scene, SmallOptions());
  renderer.Render(0);
  const Camera c = renderer.camera();
  EXPECT_GT(c.position.z(), 0.5);
  EXPECT_NEAR(c.position.x(), 0.5, 1e-9);
  EXPECT_NEAR(c.view_up.y(), 1.0, 1e-9);
  // +Y world goes up the image, +X to the right, and the whole grid fits.
  const auto M = renderer.WorldToNdc(0);
  const PixelRect r = renderer.ViewRect(0);
  const auto p00 = ProjectToPixel(M, r, Vec3(0, 0, 0));
  const auto p11 = ProjectToPixel(M, r, Vec3(1, 1, 0));
  EXPECT_LT(p11.y(), p00.y());
  EXPECT_GT(p11.x(), p00.x());
  for (const auto& p : {p00, p11}) {
    EXPECT_GT(p.x(), 0);
    EXPECT_LT(p.x(), r.width);
    EXPECT_GT(p.y(), 0);
    EXPECT_LT(p.y(), r.height);
  }
}

// A flat grid whose reference moves every vertex by 0.1 along +Z; the shown
// positions differ from the reference by 0 %, 5 % and 20 % of that motion in
// three vertical bands, and the fourth band has no reference motion.
TEST(Render, ErrorColourMapShowsFigure10Colours) {
  EXCLONE_REQUIRE_DISPLAY();
  constexpr int kN = 40;
  Scene scene;
  SceneMesh m = GridMesh(kN, "target");
  const Vertices rest = m.rest_positions;
  Vertices reference = rest, shown = rest;
  const double kMotion = 0.1;
  for (int v = 0; v < rest.rows(); ++v) {
    const double x = rest(v, 0);
    if (x > 0.76) continue;  // no motion: reference == rest == shown
    reference(v, 2) += kMotion;
    const double error = x < 0.26 ? 0.0 : x < 0.51 ? 0.05 : 0.2;
    shown(v, 2) = reference(v, 2) + error * kMotion;
  }
  auto ref = std::make_shared<Animation>();
  ref->frames.resize(1, 3 * rest.rows());
  auto anim = std::make_shared<Animation>();
  anim->frames.resize(1, 3 * rest.rows());
  for (int k = 0; k < 3 * rest.rows(); ++k) {
    ref->frames(0, k) = float(reference.data()[k]);
    anim->frames(0, k) = float(shown.data()[k]);
  }
  m.reference = ref;
  m.animation = anim;
  scene.meshes.push_back(m);
  RenderOptions options = SmallOptions();
  OffscreenRenderer renderer(scene, options);
  const Image image = renderer.Render(0);
  const auto M = renderer.WorldToNdc(0);
  const PixelRect r = renderer.ViewRect(0);
  struct Probe {
    double x, z;
    int rgb[3];
  };
  // Band centres (away from the band edges where colours interpolate).
  const Probe probes[] = {{0.13, kMotion, {255, 255, 0}},
                          {0.38, kMotion * 1.05, {255, 128, 0}},
                          {0.63, kMotion * 1.2, {255, 0, 0}},
                          {0.88, 0.0, {0, 0, 255}}};
  for (const Probe& p : probes) {
    const auto px = ProjectToPixel(M, r, Vec3(p.x, 0.5, p.z));
    const auto c = image.At(int(px.x()), int(px.y()));
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(c[k], p.rgb[k], 6) << "band x=" << p.x << " channel " << k;
    }
  }
  // The legend is drawn: its bar (right edge of the image) runs from yellow
  // at the bottom to red at the top.
  bool legend_yellow = false, legend_red = false;
  for (int y = 0; y < image.height; ++y) {
    for (int x = int(0.9 * image.width); x < image.width; ++x) {
      const auto c = image.At(x, y);
      legend_yellow |= c[0] > 240 && c[1] > 240 && c[2] < 30;
      legend_red |= c[0] > 240 && c[1] < 30 && c[2] < 30;
    }
  }
  EXPECT_TRUE(legend_yellow);
  EXPECT_TRUE(legend_red);
  // Under the bar, the "blue: no motion" note in its light blue
  // (0.4, 0.55, 1.0): not the mesh's pure blue, not the background.
  int note = 0;
  for (int y = int(0.75 * image.height); y < image.height; ++y) {
    for (int x = int(0.6 * image.width); x < image.width; ++x) {
      const auto c = image.At(x, y);
      note += c[0] > 80 && c[0] < 125 && c[1] > 120 && c[1] < 160 && c[2] > 230;
    }
  }
  EXPECT_GT(note, 10) << "no legend note pixels";
  // Without a colour map (key e off) neither bar nor note is drawn.
  options.overlays.error_map = false;
  OffscreenRenderer plain(scene, options);
  const Image off = plain.Render(0);
  int legend_pixels = 0;
  for (int y = 0; y < off.height; ++y) {
    for (int x = int(0.9 * off.width); x < off.width; ++x) {
      const auto c = off.At(x, y);
      legend_pixels += (c[0] > 240 && c[2] < 30) ||
                       (c[0] > 80 && c[0] < 125 && c[1] > 120 && c[2] > 230);
    }
  }
  EXPECT_EQ(legend_pixels, 0);
}

TEST(Render, ContactSheetHasTheRequestedGrid) {
  EXCLONE_REQUIRE_DISPLAY();
  constexpr int kN = 6;
  constexpr int kFrames = 5;
  Scene scene;
  scene.view_titles = {"source", "target"};
  SceneMesh source = GridMesh(kN, "source", 0);
  SceneMesh target = GridMesh(kN, "target", 1);
  // The source slides right by 0.1 per frame; the target follows through a
  // live mapping (so the sheet exercises derivation too).
  auto anim = std::make_shared<Animation>();
  anim->frames.resize(kFrames, 3 * source.num_vertices());
  for (int f = 0; f < kFrames; ++f) {
    for (int v = 0; v < source.num_vertices(); ++v) {
      anim->frames(f, 3 * v) = float(source.rest_positions(v, 0) + 0.1 * f);
      anim->frames(f, 3 * v + 1) = float(source.rest_positions(v, 1));
      anim->frames(f, 3 * v + 2) = 0.0f;
    }
  }
  source.animation = anim;
  target.derived_from = 0;
  target.derive = [](const Vertices& s) { return s; };
  scene.meshes = {source, target};

  ContactSheetOptions options;
  options.frames = {0, 1, 2, 3, 4};
  options.columns = 3;
  options.tile_width = 160;
  options.tile_height = 240;
  options.gap = 6;
  options.title_height = 30;
  options.title = "contact sheet";
  options.render.background = {0, 0, 0};
  const Image sheet = RenderContactSheet(scene, options);
  EXPECT_EQ(sheet.width, 3 * 160 + 2 * 6);
  EXPECT_EQ(sheet.height, 30 + 2 * 240 + 6);

  auto non_background = [&](int x0, int y0, int w, int h) {
    int n = 0;
    for (int y = y0; y < y0 + h; ++y) {
      for (int x = x0; x < x0 + w; ++x) {
        const auto c = sheet.At(x, y);
        n += (c[0] + c[1] + c[2]) > 60;
      }
    }
    return n;
  };
  // Every used tile shows a mesh in its upper (source) and lower (target)
  // half; the sixth cell is empty; the gaps are background.
  std::vector<double> mesh_centre_x;
  for (int i = 0; i < 6; ++i) {
    const PixelRect t = ContactSheetTile(options, i);
    const int upper = non_background(t.x, t.y, t.width, t.height / 2);
    const int lower =
        non_background(t.x, t.y + t.height / 2, t.width, t.height / 2);
    if (i < kFrames) {
      EXPECT_GT(upper, 500) << "tile " << i;
      EXPECT_GT(lower, 500) << "tile " << i;
      // Grey mesh pixels' mean x inside the tile moves right with the frame.
      double sx = 0;
      int n = 0;
      for (int y = t.y + t.height / 8; y < t.y + t.height * 3 / 8; ++y) {
        for (int x = t.x; x < t.x + t.width; ++x) {
          const auto c = sheet.At(x, y);
          if (c[0] > 60 && std::abs(c[0] - c[2]) < 30) {
            sx += x - t.x;
            ++n;
          }
        }
      }
      mesh_centre_x.push_back(n ? sx / n : 0);
    } else {
      EXPECT_EQ(upper + lower, 0) << "empty cell " << i;
    }
  }
  for (std::size_t k = 1; k < mesh_centre_x.size(); ++k) {
    EXPECT_GT(mesh_centre_x[k], mesh_centre_x[k - 1] + 1.0) << "tile " << k;
  }
  EXPECT_EQ(non_background(160, 30, 6, 2 * 240 + 6), 0) << "column gap";
  EXPECT_EQ(non_background(0, 30 + 240, sheet.width, 6), 0) << "row gap";
  EXPECT_GT(non_background(0, 0, sheet.width, 30), 20) << "title strip";

  const auto dir = exclone::test::CreateTestDir();
  WritePng(dir / "sheet.png", sheet);
  const Image back = ReadPng(dir / "sheet.png");
  EXPECT_EQ(back.width, sheet.width);
  EXPECT_EQ(back.height, sheet.height);
  EXPECT_EQ(back.rgb, sheet.rgb);
  if (const char* keep = std::getenv("EXCLONE_KEEP_RENDERS")) {
    WritePng(std::filesystem::path(keep) / "contact_sheet.png", sheet);
  }
}

TEST(Render, RejectsBadOptionsAndScenes) {
  Scene scene;
  std::string why;
  EXPECT_FALSE(scene.Check(&why));
  RenderOptions bad;
  bad.width = 2;
  EXPECT_FALSE(bad.Check(&why));
  EXPECT_NE(why.find("size"), std::string::npos);
  ContactSheetOptions sheet;
  EXPECT_FALSE(sheet.Check(&why));
}

}  // namespace
}  // namespace exclone::viewer
