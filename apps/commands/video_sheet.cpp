// exclone video-sheet: a review sheet of a video-driven solve, one row per
// chosen frame: the video frame (with its 2D tracks drawn) | the solved
// source face | the cloned target, rendered offscreen (needs an X display).
#include "exclone/capture_video/marker_tracking.h"
#include "exclone/capture_video/video_io.h"
#include "exclone/core/animation.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/viewer/offscreen_renderer.h"

#include <algorithm>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

struct VideoSheetOptions {
  std::string video, tracks2d, source, source_animation, target,
      target_animation, out, frames;
  int tile_width = 360;
};

std::vector<int> ParseFrames(const std::string& text, int num_frames) {
  std::vector<int> frames;
  if (text.empty()) {
    for (int i = 0; i < 6; ++i) frames.push_back(i * (num_frames - 1) / 5);
    return frames;
  }
  std::istringstream is(text);
  std::string item;
  while (std::getline(is, item, ',')) {
    try {
      frames.push_back(std::stoi(item));
    } catch (const std::exception&) {
      throw InvalidInputError("--frames: '" + item + "' is not a frame");
    }
    if (frames.back() < 0 || frames.back() >= num_frames) {
      throw InvalidInputError("--frames: frame " + item + " outside [0, " +
                              std::to_string(num_frames) + ")");
    }
  }
  return frames;
}

viewer::Image ToImage(const RgbFrame& f) {
  viewer::Image im;
  im.width = f.width;
  im.height = f.height;
  im.rgb = f.rgb;
  return im;
}

int RunVideoSheetImpl(const VideoSheetOptions& o) {
  const Mesh source = ReadMesh(o.source);
  const Mesh target = ReadMesh(o.target);
  auto source_anim = std::make_shared<Animation>(ReadPc2(o.source_animation));
  auto target_anim = std::make_shared<Animation>(ReadPc2(o.target_animation));
  if (source_anim->num_vertices() != source.num_vertices() ||
      target_anim->num_vertices() != target.num_vertices()) {
    throw InvalidInputError(
        "animation vertex counts do not match the source/target meshes");
  }
  MarkerSequence tracks;
  if (!o.tracks2d.empty()) tracks = ReadTracksCsv(o.tracks2d);
  const int nf = source_anim->num_frames();
  const std::vector<int> frames = ParseFrames(o.frames, nf);

  const RgbFrame first = ReadVideoFrame(o.video, frames.front());
  const int tw = o.tile_width;
  const int th = std::max(16, tw * first.height / std::max(1, first.width));

  viewer::Scene scene;
  viewer::SceneMesh s;
  s.name = "solved source";
  s.topology = source.topology;
  s.rest_positions = source.positions;
  s.animation = source_anim;
  s.view = 0;
  viewer::SceneMesh t;
  t.name = "cloned target";
  t.topology = target.topology;
  t.rest_positions = target.positions;
  t.animation = target_anim;
  t.view = 1;
  t.color = {0.70, 0.78, 0.86};
  scene.meshes = {s, t};
  scene.view_titles = {"solved source", "cloned target"};
  viewer::RenderOptions ro;
  ro.width = 2 * tw;
  ro.height = th;
  ro.legend = false;
  viewer::OffscreenRenderer renderer(scene, ro);

  const int gap = 4;
  viewer::Image sheet(3 * tw + 2 * gap,
                      static_cast<int>(frames.size()) * (th + gap) - gap,
                      {0.1, 0.1, 0.1});
  for (std::size_t r = 0; r < frames.size(); ++r) {
    const int f = frames[r];
    RgbFrame video = ReadVideoFrame(o.video, f);
    if (f < tracks.num_frames()) {
      std::vector<std::pair<double, double>> pts;
      for (int m = 0; m < tracks.num_markers(); ++m) {
        if (!tracks.IsValid(f, MarkerId(m))) continue;
        const Vec3 p = tracks.Position(f, MarkerId(m));
        pts.emplace_back(p.x(), p.y());
      }
      DrawPoints(pts, std::max(1.5, video.width / 300.0), 40, 255, 80, &video);
    }
    const viewer::Image tile = ToImage(ResizeFrame(video, tw, th));
    const int y = static_cast<int>(r) * (th + gap);
    sheet.Paste(tile, 0, y);
    renderer.SetCaption("frame " + std::to_string(f));
    const viewer::Image faces = renderer.Render(f);
    viewer::Image left(tw, th), right(tw, th);
    for (int yy = 0; yy < th; ++yy) {
      std::copy_n(faces.rgb.begin() + (std::size_t(yy) * 2 * tw) * 3, tw * 3,
                  left.rgb.begin() + std::size_t(yy) * tw * 3);
      std::copy_n(faces.rgb.begin() + (std::size_t(yy) * 2 * tw + tw) * 3,
                  tw * 3, right.rgb.begin() + std::size_t(yy) * tw * 3);
    }
    sheet.Paste(left, tw + gap, y);
    sheet.Paste(right, 2 * (tw + gap), y);
  }
  viewer::WritePng(o.out, sheet);
  std::cout << "wrote " << o.out << " (" << frames.size() << " rows)\n";
  return 0;
}

int RunVideoSheet(int argc, char** argv) {
  CLI::App app(
      "Review sheet of a video-driven solve: video frame (with tracks) | "
      "solved source | cloned target, one row per frame (needs an X "
      "display: xvfb-run -a)");
  VideoSheetOptions o;
  app.add_option("--video", o.video, "the video")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--tracks2d", o.tracks2d, "2D tracks CSV to draw");
  app.add_option("--source", o.source, "source mesh")->required();
  app.add_option("--source-animation", o.source_animation, "solved PC2")
      ->required();
  app.add_option("--target", o.target, "target mesh")->required();
  app.add_option("--target-animation", o.target_animation, "cloned PC2")
      ->required();
  app.add_option("--frames", o.frames, "frames, e.g. 0,40,80 (default: 6)");
  app.add_option("--tile-width", o.tile_width, "tile width (px)")
      ->capture_default_str();
  app.add_option("--out", o.out, "PNG to write")->required();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return RunVideoSheetImpl(o);
}

EXCLONE_REGISTER_COMMAND("video-sheet",
                         "review sheet: video frame | solved source | cloned "
                         "target",
                         RunVideoSheet);

}  // namespace
}  // namespace exclone::cli
