// exclone render: PNG frames, a contact sheet and (with OpenCV) a video of a
// source / target animation, rendered offscreen (needs an X display: run
// under `xvfb-run -a` on a headless machine).
#include <cstdio>
#include <iostream>
#include <sstream>

#ifdef EXCLONE_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#endif

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/viewer/scene_files.h"
#include "view_scene.h"

namespace exclone::cli {
namespace {

std::vector<int> ParseFrameList(const std::string& text) {
  // "0,10,20" or "0:100:10" (start:end:step, end exclusive).
  std::vector<int> frames;
  if (text.empty()) return frames;
  if (text.find(':') != std::string::npos) {
    int a = 0, b = 0, step = 1;
    char c1 = 0, c2 = 0;
    std::istringstream is(text);
    is >> a >> c1 >> b;
    if (is >> c2) is >> step;
    if (!is.eof() && is.fail()) step = 0;
    if (step <= 0 || b < a) {
      throw InvalidInputError("--frames '" + text + "': expected start:end[:step]");
    }
    for (int f = a; f < b; f += step) frames.push_back(f);
    return frames;
  }
  std::istringstream is(text);
  std::string item;
  while (std::getline(is, item, ',')) {
    try {
      frames.push_back(std::stoi(item));
    } catch (const std::exception&) {
      throw InvalidInputError("--frames '" + text + "': '" + item +
                              "' is not a frame number");
    }
  }
  return frames;
}

#ifdef EXCLONE_HAVE_OPENCV
// Encodes frames to a temporary file beside `path`, renamed on Close().
class VideoOut {
 public:
  VideoOut(std::filesystem::path path, double fps)
      : path_(std::move(path)), fps_(fps) {
    temp_ = path_;
    temp_ += ".partial" + path_.extension().string();
  }
  void Add(const viewer::Image& image) {
    if (!writer_.isOpened()) {
      const int fourcc = path_.extension() == ".avi"
                             ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                             : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
      if (!writer_.open(temp_.string(), fourcc, fps_,
                        cv::Size(image.width, image.height))) {
        throw IoError(path_.string() + ": OpenCV cannot open a video writer");
      }
    }
    cv::Mat rgb(image.height, image.width, CV_8UC3,
                const_cast<std::uint8_t*>(image.rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    writer_.write(bgr);
  }
  void Close() {
    writer_.release();
    std::error_code ec;
    std::filesystem::rename(temp_, path_, ec);
    if (ec) throw IoError(path_.string() + ": cannot rename: " + ec.message());
  }
  ~VideoOut() {
    if (writer_.isOpened()) {
      writer_.release();
      std::error_code ec;
      std::filesystem::remove(temp_, ec);
    }
  }

 private:
  std::filesystem::path path_, temp_;
  double fps_;
  cv::VideoWriter writer_;
};
#endif

int RunRender(int argc, char** argv) {
  CLI::App app("Render a source (and target) animation offscreen: PNG frames, "
               "a contact sheet (source over target) and, with OpenCV, a "
               "video. Needs an X display (xvfb-run -a on a headless machine).");
  ViewSceneOptions inputs;
  viewer::SceneFiles& files = inputs.files;
  viewer::RenderJob job;
  std::string frames, sheet_frames, video;
  bool no_frames = false, no_sheet = false;
  app.add_option("--source", files.source, "source mesh (OBJ/PLY)")->required();
  app.add_option("--source-animation", files.source_animation, "source PC2");
  app.add_option("--source-landmarks", files.source_landmarks, "landmarks JSON");
  app.add_option("--target", files.target, "target mesh (OBJ/PLY)");
  app.add_option("--target-animation", files.target_animation, "target PC2");
  app.add_option("--target-landmarks", files.target_landmarks, "landmarks JSON");
  app.add_option("--reference", files.target_reference,
                 "expected target motion (PC2): colour the target by its error");
  app.add_option("--operator", inputs.operator_path,
                 "saved clone operator: target frames computed from the "
                 "source frames (live cloning)");
  app.add_flag("--clone", inputs.build_operator,
               "build the clone operator from the two landmark files first");
  app.add_option("--deformed-source", inputs.deformed_source,
                 "mesh of the deformed source (figure 12) for --operator");
  app.add_flag("--deformed-overlay", inputs.deformed_source_overlay,
               "deformed source as a wireframe over the target");
  app.add_option("--recording", inputs.recording,
                 "marker recording (C3D/TRC/CSV): markers and bound positions");
  app.add_option("--map", inputs.marker_map, "marker map JSON of the recording");
  app.add_option("--fps", files.frame_rate, "frames per second")
      ->capture_default_str();
  app.add_option("--out", job.output_dir, "output folder")->required();
  app.add_option("--frames", frames, "frames to write: 0,5,9 or 0:100:10 "
                                     "(default: all)");
  app.add_option("--sheet-frames", sheet_frames,
                 "contact sheet frames (default: 8 evenly spread)");
  app.add_option("--columns", job.sheet.columns, "contact sheet columns")
      ->capture_default_str();
  app.add_option("--title", job.sheet.title, "contact sheet title");
  app.add_option("--width", job.render.width, "frame width")->capture_default_str();
  app.add_option("--height", job.render.height, "frame height")
      ->capture_default_str();
  app.add_flag("--no-frames", no_frames, "do not write PNG frames");
  app.add_flag("--no-sheet", no_sheet, "do not write the contact sheet");
  app.add_flag("--wireframe-off", [&](std::int64_t) {
    job.render.overlays.wireframe = false;
  }, "hide overlay wireframes");
  app.add_flag("--vectors", job.render.overlays.motion_vectors,
               "draw motion vectors");
  app.add_flag("--lines", job.render.overlays.correspondence_lines,
               "draw landmark correspondence lines");
  app.add_option("--video", video,
                 "also write a video (.mp4 / .avi; needs OpenCV)");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  job.frames = ParseFrameList(frames);
  job.sheet.frames = ParseFrameList(sheet_frames);
  job.write_frames = !no_frames;
  job.contact_sheet = !no_sheet;
  const ViewScene setup = BuildViewScene(inputs);
  for (const auto& note : setup.notes) std::cout << note << "\n";
  const viewer::Scene& scene = setup.scene;
  job.sheet.tile_width = 320;
  job.sheet.tile_height = 300 * scene.num_views();
  ProgressBar bar("render");
  job.progress = bar.Callback();
  std::function<void(int, const viewer::Image&)> on_frame;
#ifdef EXCLONE_HAVE_OPENCV
  std::unique_ptr<VideoOut> out;
  if (!video.empty()) {
    out = std::make_unique<VideoOut>(video, files.frame_rate);
    on_frame = [&](int, const viewer::Image& image) { out->Add(image); };
  }
#else
  if (!video.empty()) {
    throw InvalidInputError("--video needs OpenCV, which this build lacks");
  }
#endif
  const viewer::RenderSummary summary = viewer::RenderToFiles(scene, job, on_frame);
#ifdef EXCLONE_HAVE_OPENCV
  if (out) out->Close();
#endif
  bar.Finish();
  std::cout << "rendered " << summary.frames_written << " frame(s)";
  if (job.contact_sheet) std::cout << " and a contact sheet";
  if (!video.empty()) std::cout << " and " << video;
  std::cout << " into " << job.output_dir.string() << " in " << summary.seconds
            << " s\n";
  return summary.cancelled ? 1 : 0;
}

EXCLONE_REGISTER_COMMAND("render",
                         "render animations offscreen: PNG frames, contact "
                         "sheet, video",
                         RunRender);

}  // namespace
}  // namespace exclone::cli
