// exclone solve-monocular: one camera's 2D tracks (or a plain face video,
// markerless) drive the source face (solve/monocular_fit.h). Writes
//   DIR/animation.pc2     dense source animation (head-fixed)
//   DIR/head_pose.csv     world_from_head per frame (mm)
//   DIR/summary.json      per-frame reprojection residuals (px), the
//                         per-actor neutral used
//   DIR/tracks2d.csv      the 2D tracks used (markerless: the landmarks)
#include "solve_monocular.h"

#include "exclone/capture_video/camera.h"
#include "exclone/capture_video/face_landmarks.h"
#include "exclone/capture_video/marker_tracking.h"
#include "exclone/capture_video/video_io.h"
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/monocular_fit.h"

#include <cmath>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {

struct SolveMonocularCommandOptions {
  std::string tracks2d;  ///< 2D tracks CSV (exclone track)
  std::string video;     ///< or: a face video, tracked markerless
  std::string camera;    ///< OpenCV YAML (one camera, or --camera-index)
  int camera_index = 0;
  double focal_px = 0;  ///< no calibration: this focal length, centred
  std::string source, map;
  std::string landmarks;  ///< ICT regions_and_landmarks.txt (markerless)
  std::string out;
  double depth_weight = 1.0;
  double displacement_weight = 0.05;
  double temporal_weight = 0.0;
  double max_site_motion_mm = 30.0;
  double lambda = 1e-3;
  double mesh_units_per_mm = 0.1;
  int max_frames = 0;
  /// Per-actor neutral: auto | median | frame | off (--neutral-frame N
  /// alone means frame).
  std::string neutral = "auto";
  int neutral_frame = -1;
  bool no_recentre = false;
  bool progress = true;
};

solve::PinholeCamera ToPinhole(const Camera& c) {
  solve::PinholeCamera p;
  p.image_width = c.image_width;
  p.image_height = c.image_height;
  p.fx = c.camera_matrix(0, 0);
  p.fy = c.camera_matrix(1, 1);
  p.cx = c.camera_matrix(0, 2);
  p.cy = c.camera_matrix(1, 2);
  for (int i = 0; i < c.distortion.size() && i < 8; ++i) {
    p.distortion[i] = c.distortion[i];
  }
  p.rotation = c.rotation;
  p.translation = c.translation;
  return p;
}

int RunSolveMonocularImpl(const SolveMonocularCommandOptions& o) {
  namespace fs = std::filesystem;
  if (o.tracks2d.empty() == o.video.empty()) {
    throw InvalidInputError("give exactly one of --tracks2d and --video");
  }
  if (o.map.empty() == o.landmarks.empty()) {
    throw InvalidInputError(
        "give exactly one of --map (marker map JSON) and --landmarks (ICT "
        "regions_and_landmarks.txt, for dlib's 68 landmarks)");
  }
  MarkerSequence tracks;
  int video_width = 0, video_height = 0;
  if (!o.video.empty() && !o.camera.empty()) {
    // Check the frame size against the calibration before tracking.
    const RgbFrame first = ReadVideoFrame(o.video, 0);
    const CameraRig rig = ReadCameraRig(o.camera);
    if (o.camera_index >= 0 && o.camera_index < rig.num_cameras()) {
      const Camera& c = rig.cameras[o.camera_index];
      if (c.image_width != first.width || c.image_height != first.height) {
        throw InvalidInputError(
            o.camera + ": camera is " + std::to_string(c.image_width) + "x" +
            std::to_string(c.image_height) + " but the video is " +
            std::to_string(first.width) + "x" + std::to_string(first.height));
      }
    }
  }
  if (!o.video.empty()) {
    FaceTrackerOptions fo;
    fo.max_frames = o.max_frames;
    FaceTrackingSummary fs_summary;
    ProgressBar bar("landmarks", /*force=*/false);
    tracks = TrackFaceLandmarksInVideo(
        o.video, fo, o.progress ? bar.Callback() : ProgressCallback{},
        &fs_summary);
    bar.Finish();
    video_width = fs_summary.image_width;
    video_height = fs_summary.image_height;
    std::cout << "landmarks: face in " << fs_summary.frames_with_face << " of "
              << fs_summary.num_frames << " frames, " << fs_summary.cuts
              << " cuts\n";
  } else {
    tracks = ReadTracksCsv(o.tracks2d);
  }

  solve::PinholeCamera camera;
  if (!o.camera.empty()) {
    const CameraRig rig = ReadCameraRig(o.camera);
    if (o.camera_index < 0 || o.camera_index >= rig.num_cameras()) {
      throw InvalidInputError(o.camera + ": has " +
                              std::to_string(rig.num_cameras()) +
                              " cameras, --camera-index " +
                              std::to_string(o.camera_index) + " asked for");
    }
    const Camera& c = rig.cameras[o.camera_index];
    if (video_width > 0 &&
        (c.image_width != video_width || c.image_height != video_height)) {
      throw InvalidInputError(
          o.camera + ": camera is " + std::to_string(c.image_width) + "x" +
          std::to_string(c.image_height) + " but the video is " +
          std::to_string(video_width) + "x" + std::to_string(video_height));
    }
    camera = ToPinhole(c);
  } else if (o.focal_px > 0 && video_width > 0) {
    // An uncalibrated video: a pinhole with the given focal length, the
    // principal point at the image centre, no distortion.
    camera.image_width = video_width;
    camera.image_height = video_height;
    camera.fx = camera.fy = o.focal_px;
    camera.cx = 0.5 * (video_width - 1);
    camera.cy = 0.5 * (video_height - 1);
  } else {
    throw InvalidInputError(
        "no camera: give --camera CAM.yml (or, with --video, --focal PX)");
  }

  const Mesh source = ReadMesh(o.source);
  solve::MarkerMap map;
  if (!o.map.empty()) {
    map = solve::ReadMarkerMap(o.map);
  } else {
    map = solve::LandmarkMarkerMap(
        solve::ReadMultiPieLandmarkVertices(o.landmarks), source.topology,
        source.positions);
  }
  solve::MonocularFitOptions mo;
  mo.depth_weight = o.depth_weight;
  mo.displacement_weight = o.displacement_weight;
  mo.temporal_weight = o.temporal_weight;
  mo.max_site_motion_mm = o.max_site_motion_mm;
  mo.fit.regularization = o.lambda;
  mo.mesh_units_per_mm = o.mesh_units_per_mm;
  mo.recentre_priors = !o.no_recentre;
  mo.neutral_frame = o.neutral_frame;
  if (o.neutral_frame >= 0 && o.neutral != "auto" && o.neutral != "frame") {
    throw InvalidInputError("--neutral-frame " +
                            std::to_string(o.neutral_frame) +
                            " conflicts with --neutral " + o.neutral);
  }
  if (o.neutral == "frame" || o.neutral_frame >= 0) {
    if (o.neutral_frame < 0) {
      throw InvalidInputError("--neutral frame needs --neutral-frame N");
    }
    mo.neutral = solve::MonocularNeutral::kFrame;
  } else if (o.neutral == "auto") {
    mo.neutral = solve::MonocularNeutral::kAuto;
  } else if (o.neutral == "median") {
    mo.neutral = solve::MonocularNeutral::kMedian;
  } else if (o.neutral == "off") {
    mo.neutral = solve::MonocularNeutral::kOff;
  } else {
    throw InvalidInputError("--neutral " + o.neutral +
                            ": expected auto, median, frame or off");
  }
  ProgressBar bar("solve", /*force=*/false);
  const solve::MonocularSolution sol =
      solve::SolveMonocular(tracks, source, map, camera, mo,
                            o.progress ? bar.Callback() : ProgressCallback{});
  bar.Finish();

  const fs::path dir(o.out);
  fs::create_directories(dir);
  WritePc2(dir / "animation.pc2", sol.animation);
  WriteFileAtomically(
      dir / "head_pose.csv",
      [&](std::ostream& os) {
        os << "frame,solved,qw,qx,qy,qz,tx,ty,tz\n";
        os.precision(9);
        for (std::size_t f = 0; f < sol.world_from_head.size(); ++f) {
          const Rigid3& p = sol.world_from_head[f];
          os << f << ',' << (sol.frames[f].solved ? 1 : 0) << ','
             << p.rotation.w() << ',' << p.rotation.x() << ',' << p.rotation.y()
             << ',' << p.rotation.z() << ',' << p.translation.x() << ','
             << p.translation.y() << ',' << p.translation.z() << '\n';
        }
      },
      false);
  const std::string summary = solve::MonocularSummaryJson(sol);
  WriteFileAtomically(
      dir / "summary.json", [&](std::ostream& os) { os << summary; }, false);
  WriteTracksCsv(dir / "tracks2d.csv", tracks);
  for (const std::string& w : sol.warnings) {
    std::cerr << "warning: " << w << "\n";
  }
  if (!sol.unmapped_labels.empty()) {
    std::cerr << "warning: " << sol.unmapped_labels.size()
              << " tracked labels are not in the map (first: "
              << sol.unmapped_labels.front() << ")\n";
  }
  std::cout << sol.frames.size() << " frames, " << sol.labels.size()
            << " markers, " << sol.num_unsolved_frames << " frames unsolved, "
            << sol.num_poor_frames << " poor fits, " << sol.num_rejected_samples
            << " samples rejected\nreprojection RMS " << sol.rms_reprojection_px
            << " px, solve " << sol.solve_seconds << " s\nper-actor neutral: "
            << solve::MonocularNeutralName(sol.neutral_mode);
  if (sol.neutral_frame >= 0)
    std::cout << " (frame " << sol.neutral_frame << ")";
  std::cout << ", RMS offset " << sol.rms_neutral_offset_mm << " mm\nwrote "
            << dir.string() << "\n";
  return 0;
}

namespace {

int RunSolveMonocular(int argc, char** argv) {
  CLI::App app(
      "Solve one camera's 2D tracks (or a face video, markerless with dlib's "
      "68 landmarks) onto the source face: head pose and deformation by "
      "reprojection residuals, depth regularised by the neutral face");
  SolveMonocularCommandOptions o;
  app.add_option("--tracks2d", o.tracks2d, "2D tracks CSV (exclone track)")
      ->check(CLI::ExistingFile);
  app.add_option("--video", o.video, "face video (markerless landmarks)")
      ->check(CLI::ExistingFile);
  app.add_option("--camera", o.camera, "OpenCV YAML calibration")
      ->check(CLI::ExistingFile);
  app.add_option("--camera-index", o.camera_index, "camera of a rig file")
      ->capture_default_str();
  app.add_option("--focal", o.focal_px,
                 "uncalibrated --video: focal length in px (centred)");
  app.add_option("--source", o.source, "source face mesh (OBJ/PLY)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--map", o.map, "marker map JSON")->check(CLI::ExistingFile);
  app.add_option("--landmarks", o.landmarks,
                 "ICT regions_and_landmarks.txt: map lm00..lm67 to its "
                 "landmarks_multipie68 vertices")
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "output folder")->required();
  app.add_option("--depth-weight", o.depth_weight,
                 "px per mm of motion along the view ray")
      ->capture_default_str();
  app.add_option("--displacement-weight", o.displacement_weight,
                 "px per mm of any motion from neutral")
      ->capture_default_str();
  app.add_option("--temporal", o.temporal_weight,
                 "px per mm of motion since the previous frame")
      ->capture_default_str();
  app.add_option("--max-site-motion", o.max_site_motion_mm,
                 "mm; sites bent further are tracking errors (dropped)")
      ->capture_default_str();
  app.add_option("--lambda", o.lambda, "dense fit smoothness")
      ->capture_default_str();
  app.add_option("--mesh-units-per-mm", o.mesh_units_per_mm,
                 "when the map has no source_from_capture (0.1: cm mesh)")
      ->capture_default_str();
  app.add_option("--max-frames", o.max_frames, "markerless: stop after N");
  app.add_option("--neutral", o.neutral,
                 "per-actor neutral: auto (the take's densest configuration), "
                 "median (per-site median), frame (--neutral-frame), off")
      ->check(CLI::IsMember({"auto", "median", "frame", "off"}))
      ->capture_default_str();
  app.add_option("--neutral-frame", o.neutral_frame,
                 "0-based frame where the actor is at rest: its shape is the "
                 "actor's neutral (implies --neutral frame)");
  app.add_flag("--no-recentre", o.no_recentre,
               "subtract the neutral without refitting with the priors "
               "centred on it (one pass)");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return RunSolveMonocularImpl(o);
}

EXCLONE_REGISTER_COMMAND("solve-monocular",
                         "solve one camera's 2D tracks or a face video onto "
                         "the source face",
                         RunSolveMonocular);

}  // namespace
}  // namespace exclone::cli
