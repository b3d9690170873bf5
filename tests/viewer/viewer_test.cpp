// The interactive viewer driven by recorded interactor events: pick a vertex
// under the cursor, add / move / delete landmarks, save the file.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "exclone/viewer/viewer.h"
#include "shapes.h"
#include "test_support.h"
#include "viewer_test_util.h"

namespace exclone::viewer {
namespace {

constexpr int kN = 16;

SceneMesh Grid(const std::string& name, int view) {
  const Mesh grid = exclone::test::MakeGrid(kN, kN);
  SceneMesh m;
  m.name = name;
  m.topology = grid.topology;
  m.rest_positions = grid.positions;
  m.view = view;
  return m;
}

int VertexAt(int i, int j) { return j * (kN + 1) + i; }

class ViewerEvents : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!DisplayAvailable(&why)) {
      GTEST_SKIP() << "no display, viewer test skipped: " << why;
    }
    dir_ = exclone::test::CreateTestDir();
    Scene scene;
    scene.view_titles = {"source", "target"};
    SceneMesh source = Grid("source", 0);
    source.landmarks.push_back(
        {"nose_tip", VertexId(VertexAt(8, 8)), source.rest_positions.row(VertexAt(8, 8))});
    source.landmarks.push_back(
        {"chin", VertexId(VertexAt(8, 1)), source.rest_positions.row(VertexAt(8, 1))});
    scene.meshes = {source, Grid("target", 1)};
    ViewerOptions options;
    options.width = 800;
    options.height = 400;
    options.offscreen = true;
    options.start_playing = false;
    options.landmark_files = {dir_ / "source.json", dir_ / "target.json"};
    options.screenshot_dir = dir_;
    viewer_ = std::make_unique<Viewer>(std::move(scene), options);
    viewer_->ShowFrame(0);
  }

  // VTK display coordinates (origin bottom-left) of a vertex of a mesh.
  std::pair<int, int> DisplayOf(int mesh, int vertex) const {
    const SceneMesh& m = viewer_->scene().meshes[mesh];
    const Eigen::Vector2d px = test::ProjectToPixel(
        viewer_->WorldToNdc(m.view), viewer_->ViewRect(m.view),
        m.rest_positions.row(vertex).transpose());
    return {int(std::floor(px.x())), 400 - 1 - int(std::floor(px.y()))};
  }

  static std::string Key(std::pair<int, int> at, char key) {
    std::ostringstream os;
    const int code = static_cast<unsigned char>(key);
    os << "MouseMoveEvent " << at.first << " " << at.second << " 0 0 0 0\n"
       << "KeyPressEvent " << at.first << " " << at.second << " 0 " << code
       << " 1 " << key << "\n"
       << "CharEvent " << at.first << " " << at.second << " 0 " << code
       << " 1 " << key << "\n"
       << "KeyReleaseEvent " << at.first << " " << at.second << " 0 " << code
       << " 1 " << key << "\n";
    return os.str();
  }

  static std::string Events(const std::string& body) {
    return "# StreamVersion 1.1\n" + body;
  }

  std::filesystem::path dir_;
  std::unique_ptr<Viewer> viewer_;
};

TEST_F(ViewerEvents, PickAddsALandmarkNamedFromTheOtherViewAndSaves) {
  const int v = VertexAt(4, 11);
  viewer_->PlayEvents(Events(Key(DisplayOf(1, v), 'a') + Key({10, 10}, 's')));
  const auto& target = viewer_->scene().meshes[1];
  ASSERT_EQ(target.landmarks.size(), 1u);
  EXPECT_EQ(target.landmarks[0].vertex, VertexId(v));
  EXPECT_EQ(target.landmarks[0].name, "nose_tip");  // first the target lacks

  ASSERT_TRUE(std::filesystem::exists(dir_ / "target.json"));
  const auto saved =
      ReadLandmarks(dir_ / "target.json", target.rest_positions);
  ASSERT_EQ(saved.size(), 1u);
  EXPECT_EQ(saved[0].name, "nose_tip");
  EXPECT_EQ(saved[0].vertex, VertexId(v));
  EXPECT_TRUE(saved[0].position.isApprox(
      target.rest_positions.row(v).transpose()));
  const auto source = ReadLandmarks(dir_ / "source.json",
                                    viewer_->scene().meshes[0].rest_positions);
  EXPECT_EQ(source.size(), 2u);
  EXPECT_EQ(viewer_->summary().landmarks_added, 1);

  // The second landmark added takes the next missing name.
  viewer_->PlayEvents(Events(Key(DisplayOf(1, VertexAt(12, 3)), 'a')));
  ASSERT_EQ(viewer_->scene().meshes[1].landmarks.size(), 2u);
  EXPECT_EQ(viewer_->scene().meshes[1].landmarks[1].name, "chin");
  EXPECT_EQ(viewer_->scene().meshes[1].landmarks[1].vertex,
            VertexId(VertexAt(12, 3)));
}

TEST_F(ViewerEvents, GrabMovesAndDeleteRemovesTheNearestLandmark) {
  // Move the source's "chin" (8, 1) to (2, 2), then delete "nose_tip".
  viewer_->PlayEvents(Events(Key(DisplayOf(0, VertexAt(8, 2)), 'g') +
                             Key(DisplayOf(0, VertexAt(2, 2)), 'g')));
  const auto& lms = viewer_->scene().meshes[0].landmarks;
  ASSERT_EQ(lms.size(), 2u);
  EXPECT_EQ(lms[1].name, "chin");
  EXPECT_EQ(lms[1].vertex, VertexId(VertexAt(2, 2)));
  viewer_->PlayEvents(Events(Key(DisplayOf(0, VertexAt(9, 9)), 'd')));
  ASSERT_EQ(viewer_->scene().meshes[0].landmarks.size(), 1u);
  EXPECT_EQ(viewer_->scene().meshes[0].landmarks[0].name, "chin");
  EXPECT_EQ(viewer_->summary().landmarks_moved, 1);
  EXPECT_EQ(viewer_->summary().landmarks_deleted, 1);
}

TEST_F(ViewerEvents, KeysStepFramesToggleOverlaysAndTakeScreenshots) {
  viewer_->PlayEvents(Events(Key({10, 10}, 'p')));
  ASSERT_EQ(viewer_->summary().files_written.size(), 1u);
  const Image shot = ReadPng(viewer_->summary().files_written[0]);
  EXPECT_EQ(shot.width, 800);
  EXPECT_EQ(shot.height, 400);
  // Landmarks drawn (magenta) in the source view, then hidden with 'm'.
  auto magenta = [](const Image& im) {
    int n = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) n += test::IsMagenta(im.At(x, y));
    return n;
  };
  EXPECT_GT(magenta(viewer_->Capture()), 20);
  viewer_->PlayEvents(Events(Key({10, 10}, 'm')));
  EXPECT_EQ(magenta(viewer_->Capture()), 0);
}

// 'h' draws the help text (white on a dark box over the views) and a second
// 'h' removes it again, pixel for pixel.
TEST_F(ViewerEvents, HelpKeyTogglesTheHelpOverlay) {
  const Image plain = viewer_->Capture();
  viewer_->PlayEvents(Events(Key({10, 10}, 'h')));
  const Image help = viewer_->Capture();
  int white_before = 0, white_after = 0, changed = 0;
  for (int y = 0; y < plain.height; ++y) {
    for (int x = 0; x < plain.width; ++x) {
      const auto a = plain.At(x, y), b = help.At(x, y);
      white_before += a[0] > 230 && a[1] > 230 && a[2] > 230;
      white_after += b[0] > 230 && b[1] > 230 && b[2] > 230;
      changed += a != b;
    }
  }
  EXPECT_GT(white_after, white_before + 300) << "no help text drawn";
  EXPECT_GT(changed, plain.width * plain.height / 10) << "no help box";
  viewer_->PlayEvents(Events(Key({10, 10}, 'h')));
  const Image again = viewer_->Capture();
  EXPECT_EQ(again.rgb, plain.rgb);
}

// 'u' without a re-clone callback says so and changes nothing; with one it
// runs it, and a failing rebuild keeps the old mappers.
TEST_F(ViewerEvents, RecloneKeyRunsTheCallbackAndKeepsMappersOnFailure) {
  viewer_->PlayEvents(Events(Key({10, 10}, 'u')));
  EXPECT_EQ(viewer_->summary().reclones, 0);

  Scene scene = viewer_->scene();
  scene.meshes[1].derived_from = 0;
  scene.meshes[1].derive = [](const Vertices& s) -> Vertices { return s; };
  int calls = 0;
  ViewerOptions options;
  options.width = 400;
  options.height = 300;
  options.offscreen = true;
  options.start_playing = false;
  options.reclone = [&calls](Scene* s) -> std::string {
    if (++calls == 2) {
      s->meshes[1].derive = nullptr;  // half-done, then fails
      throw InvalidInputError("not enough landmarks");
    }
    s->meshes[1].derive = [](const Vertices& v) -> Vertices {
      Vertices out = v;
      out.col(2).array() += 0.25;
      return out;
    };
    return "rebuilt";
  };
  Viewer view(std::move(scene), options);
  view.ShowFrame(0);
  view.PlayEvents(Events(Key({10, 10}, 'u')));
  EXPECT_EQ(view.summary().reclones, 1);
  auto p = ScenePositions(view.scene(), 0);
  EXPECT_NEAR(p[1](0, 2), view.scene().meshes[0].rest_positions(0, 2) + 0.25,
              1e-12);
  view.PlayEvents(Events(Key({10, 10}, 'u')));
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(view.summary().reclones, 1);
  ASSERT_TRUE(view.scene().meshes[1].derive);  // the old mapper is back
  p = ScenePositions(view.scene(), 0);
  EXPECT_NEAR(p[1](0, 2), view.scene().meshes[0].rest_positions(0, 2) + 0.25,
              1e-12);
}

}  // namespace
}  // namespace exclone::viewer

namespace exclone::viewer {
namespace {

// Pixels of a view that are not the background.
int MeshPixels(const Image& image, const PixelRect& r) {
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y) {
    for (int x = r.x; x < r.x + r.width; ++x) {
      const auto c = image.At(x, y);
      n += c[0] > 80 || c[1] > 80 || c[2] > 80;
    }
  }
  return n;
}

// While playing, a big mesh is drawn as a proxy of its own vertices that
// covers the same surface; paused frames show it in full again.
TEST(ViewerPlayback, LevelOfDetailProxyCoversTheSameSurface) {
  EXCLONE_REQUIRE_DISPLAY();
  constexpr int kGrid = 40;
  const Mesh grid = exclone::test::MakeGrid(kGrid, kGrid);
  Scene scene;
  SceneMesh m;
  m.name = "grid";
  m.topology = grid.topology;
  m.rest_positions = grid.positions;
  scene.meshes = {m};
  ViewerOptions options;
  options.width = 400;
  options.height = 400;
  options.offscreen = true;
  options.start_playing = false;
  options.playback_lod_vertices = 400;  // of 1681
  Viewer view(std::move(scene), options);
  EXPECT_LE(view.PlaybackVertices(0), 400);
  EXPECT_GT(view.PlaybackVertices(0), 100);
  view.ShowFrame(0);
  const Image full = view.Capture();
  view.PlayFrame(0);
  const Image proxy = view.Capture();
  view.ShowFrame(0);
  const Image again = view.Capture();
  const PixelRect r = view.ViewRect(0);
  const int a = MeshPixels(full, r), b = MeshPixels(proxy, r);
  ASSERT_GT(a, 1000);
  // The proxy's border runs through kept vertices, up to a cluster inside
  // the square's edge: a few percent of the area.
  EXPECT_NEAR(b, a, 0.08 * a);
  EXPECT_EQ(again.rgb, full.rgb);
}

}  // namespace
}  // namespace exclone::viewer
