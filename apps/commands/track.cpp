// exclone track --video CAM0 [--video CAM1 ...] --calibration RIG.yml
//               [--labels L.json | --map MAP.json] --out REC.c3d
// Tracks painted or retro-reflective markers in one or more synchronised
// videos (or, with --markerless, one face's 68 landmarks), triangulates them
// through the calibrated rig and writes the recording plus the 2D tracks of
// every video as CSV beside it.
#include <array>
#include <cstdio>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/capture/recording_io.h"
#include "exclone/capture_video/track_session.h"
#include "exclone/core/errors.h"

namespace exclone::cli {
namespace {

std::array<double, 3> ParseTriple(const std::string& text, const char* what) {
  std::array<double, 3> v{};
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf", &v[0], &v[1], &v[2]) != 3) {
    throw InvalidInputError(std::string(what) + " must be H,S,V, got '" +
                            text + "'");
  }
  return v;
}

int RunTrack(int argc, char** argv) {
  CLI::App app(
      "Track markers (or, with --markerless, 68 face landmarks) in video and "
      "write a recording: 3D markers in mm from two or more calibrated "
      "cameras, 2D tracks in pixels from one; 2D tracks of every video are "
      "written beside it as <out>.video<i>.tracks2d.csv");
  TrackSessionOptions o;
  std::string out, polarity = "bright", detector = "dlib", hsv_min, hsv_max;
  bool no_smoothing = false, progress_always = false;
  app.add_option("--video", o.videos,
                 "video file, one per camera in calibration order")
      ->required();
  app.add_option("--calibration", o.calibration,
                 "OpenCV YAML camera rig (see capture_video/camera.h)");
  auto* labels = app.add_option("--labels", o.labels,
                                "JSON: frame-0 label -> pixel position");
  auto* map = app.add_option("--map", o.marker_map,
                             "JSON: label -> 3D position (mm, rig frame)");
  labels->excludes(map);
  app.add_option("--out", out, "recording to write (.c3d, .trc or .csv)")
      ->required();
  app.add_flag("--markerless", o.markerless,
               "follow one face's 68 dlib landmarks instead of markers");
  app.add_option("--polarity", polarity, "marker blobs: bright, dark, colour")
      ->check(CLI::IsMember({"bright", "dark", "colour", "color"}));
  app.add_option("--threshold", o.tracker.detector.threshold,
                 "grey threshold 0..255 for bright/dark blobs");
  app.add_option("--hsv-min", hsv_min, "colour blobs: H,S,V lower bound");
  app.add_option("--hsv-max", hsv_max, "colour blobs: H,S,V upper bound");
  app.add_option("--min-area", o.tracker.detector.min_area_px,
                 "smallest blob (px^2)");
  app.add_option("--max-area", o.tracker.detector.max_area_px,
                 "largest blob (px^2)");
  app.add_option("--gate", o.tracker.gate_px,
                 "largest frame-to-frame match distance (px)");
  app.add_option("--gate-growth", o.tracker.gate_growth_px_per_frame,
                 "a lost marker's gate grows by this per frame (px)");
  app.add_option("--max-gate", o.tracker.max_gate_px,
                 "largest gate of a lost marker (px)");
  app.add_option("--max-reprojection-error",
                 o.triangulation.max_reprojection_error_px,
                 "views beyond this (px) are outliers");
  app.add_option("--max-frames", o.tracker.max_frames, "stop after N frames");
  app.add_option("--detector", detector, "markerless face detector")
      ->check(CLI::IsMember({"dlib", "haar"}));
  app.add_option("--shape-predictor", o.face.shape_predictor,
                 "dlib 68-landmark model");
  app.add_option("--redetect-interval", o.face.redetect_interval,
                 "markerless: run the face detector every N frames");
  app.add_flag("--no-smoothing", no_smoothing,
               "markerless: raw landmarks, no One-Euro filter");
  app.add_flag("--progress", progress_always,
               "draw the progress bar even when stderr is not a terminal");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  if (o.markerless && !MarkerlessAvailable()) {
    std::cerr << "exclone track: --markerless needs dlib, and this exclone "
                 "was built without it: install libdlib-dev and libdlib-data "
                 "(scripts/install-deps), re-run cmake and rebuild\n";
    return 1;
  }
  const std::filesystem::path out_path(out);
  if (!capture::FormatFromPath(out_path)) {
    std::cerr << "exclone track: --out must end in .c3d, .trc or .csv\n";
    return 2;
  }
  o.tracker.detector.polarity = polarity == "bright" ? BlobPolarity::kBright
                                : polarity == "dark" ? BlobPolarity::kDark
                                                     : BlobPolarity::kColour;
  if (!hsv_min.empty()) o.tracker.detector.hsv_min = ParseTriple(hsv_min, "--hsv-min");
  if (!hsv_max.empty()) o.tracker.detector.hsv_max = ParseTriple(hsv_max, "--hsv-max");
  o.face.detector = detector == "haar" ? FaceDetectorKind::kOpenCvHaar
                                       : FaceDetectorKind::kDlibHog;
  o.face.smoothing = !no_smoothing;
  o.face.max_frames = o.tracker.max_frames;
  std::string why;
  if (!o.Check(&why)) {
    std::cerr << "exclone track: " << why << "\n";
    return 2;
  }

  ProgressBar bar("exclone", progress_always);
  const TrackSessionResult result = RunTrackSession(o, bar.Callback());
  bar.Finish();
  if (!result.is_3d) {
    std::cerr << "exclone track: note: one camera, so " << out_path.string()
              << " holds 2D tracks in pixels (z = 0), not millimetres\n";
  }
  capture::WriteRecording(out_path, result.recording);
  for (std::size_t v = 0; v < result.tracks_2d.size(); ++v) {
    const std::string name = "video" + std::to_string(v);
    std::filesystem::path csv = out_path;
    csv.replace_extension("." + name + ".tracks2d.csv");
    WriteTracksCsv(csv, result.tracks_2d[v]);
  }
  std::cout << result.BriefReport();
  std::cout << "wrote " << out_path.string()
            << (result.is_3d ? " (3D markers, mm)" : " (2D tracks, px, z = 0)")
            << " and " << result.tracks_2d.size() << " 2D track file(s)\n";
  return 0;
}

#if EXCLONE_HAVE_OPENCV
EXCLONE_REGISTER_COMMAND("track",
                         "track markers or face landmarks in video, "
                         "triangulate, write a recording",
                         RunTrack);
#endif

}  // namespace
}  // namespace exclone::cli
