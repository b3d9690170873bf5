// exclone synth video (synth_video.h): renders a synthetic capture session.
//
// Layout of the output folder:
//   cam<i>.avi / .mp4        the videos (MJPG / H.264)
//   rig.yml                  OpenCV YAML calibration (capture_video/camera.h)
//   markers3d.json           frame-0 marker positions (world mm) for
//                            `exclone track --map` (labels by projection)
//   solve_map.json           marker map for `exclone solve` / solve-monocular
//                            (bindings on truth/head.obj, source_from_capture)
//   truth/                   head.obj, truth.pc2, head_poses.csv, weights.csv,
//                            markers.c3d (clean 3D markers, world mm),
//                            cam<i>.truth2d.csv (projected marker centres)
#include "synth_video.h"

#include "exclone/capture/recording_io.h"
#include "exclone/capture_video/marker_tracking.h"
#include "exclone/capture_video/video_io.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/solve/marker_map.h"
#include "exclone/synth/procedural_head.h"
#include "exclone/viewer/offscreen_renderer.h"

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Cameras on a horizontal arc around `target` (world mm), +Y up, the face
// looking toward +Z: camera i at yaw (i − (n−1)/2)·spread.
}  // namespace

CameraRig MakeArcRig(const SynthVideoOptions& o, const Vec3& target) {
  CameraRig rig;
  for (int i = 0; i < o.num_cameras; ++i) {
    const double yaw =
        (i - 0.5 * (o.num_cameras - 1)) * o.spread_deg * kPi / 180;
    const Vec3 centre =
        target + o.distance_mm * Vec3(std::sin(yaw), 0.0, std::cos(yaw));
    // Camera axes in the world: z toward the target, y down, x = y × z.
    const Vec3 z = (target - centre).normalized();
    const Vec3 y = (Vec3(0, -1, 0) - z * z.dot(Vec3(0, -1, 0))).normalized();
    const Vec3 x = y.cross(z);
    Camera c;
    c.name = "cam" + std::to_string(i);
    c.image_width = o.width;
    c.image_height = o.height;
    c.camera_matrix << o.focal_px, 0, 0.5 * (o.width - 1), 0, o.focal_px,
        0.5 * (o.height - 1), 0, 0, 1;
    c.distortion = Eigen::VectorXd::Zero(5);
    c.rotation.row(0) = x.transpose();
    c.rotation.row(1) = y.transpose();
    c.rotation.row(2) = z.transpose();
    c.translation = -c.rotation * centre;
    rig.cameras.push_back(c);
  }
  return rig;
}

namespace {

viewer::PinholeView ViewOf(const Camera& c) {
  viewer::PinholeView v;
  v.width = c.image_width;
  v.height = c.image_height;
  v.fx = c.camera_matrix(0, 0);
  v.fy = c.camera_matrix(1, 1);
  v.cx = c.camera_matrix(0, 2);
  v.cy = c.camera_matrix(1, 2);
  v.rotation = c.rotation;
  v.translation = c.translation;
  return v;
}

synth::Performance ScaledPerformance(double duration, double rate) {
  synth::Performance p = synth::DefaultPerformance();
  const double k = duration / p.duration;
  for (auto& key : p.weight_keys) key.time *= k;
  for (auto& key : p.pose_keys) key.time *= k;
  p.duration = duration;
  p.frame_rate = rate;
  return p;
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  WriteFileAtomically(
      path, [&](std::ostream& os) { os << text; }, false);
}

}  // namespace

std::vector<std::filesystem::path> RenderRigVideos(
    const MeshTopology& topology,
    const Animation& world_mm,
    const std::vector<Vertices>& markers_mm,
    const CameraRig& rig,
    const SynthVideoOptions& o,
    const std::filesystem::path& out_dir) {
  namespace fs = std::filesystem;
  const int nf = world_mm.num_frames();
  auto world = std::make_shared<Animation>(world_mm);
  viewer::Scene scene;
  viewer::SceneMesh mesh;
  mesh.name = "head";
  mesh.topology = topology;
  mesh.rest_positions = world->Frame(0);
  mesh.animation = world;
  mesh.color = {0.86, 0.70, 0.60};  // skin
  scene.meshes.push_back(mesh);
  viewer::MarkerSet dots;
  dots.name = "painted markers";
  dots.color = {0.04, 0.04, 0.05};  // black paint
  dots.radius = o.marker_radius_mm;
  dots.lighting = false;
  dots.frames = markers_mm;
  scene.markers.push_back(dots);
  scene.frame_rate = o.frame_rate;

  viewer::RenderOptions render;
  render.width = o.width;
  render.height = o.height;
  render.background = {0.55, 0.58, 0.62};
  render.view_titles = false;
  render.legend = false;
  render.multisamples = 0;
  viewer::OffscreenRenderer renderer(scene, render);
  std::vector<fs::path> videos;
  fs::create_directories(out_dir);
  for (int c = 0; c < rig.num_cameras(); ++c) {
    renderer.SetPinholeCamera(ViewOf(rig.cameras[c]));
    const fs::path video = out_dir / ("cam" + std::to_string(c) + o.extension);
    VideoFileWriter writer(video, o.frame_rate, o.width, o.height, o.quality);
    for (int f = 0; f < nf; ++f) {
      const viewer::Image image = renderer.Render(f);
      writer.Write(RgbFrame{image.width, image.height, image.rgb});
    }
    writer.Close();
    videos.push_back(video);
  }
  return videos;
}

SynthVideoResult RunSynthVideoImpl(const SynthVideoOptions& o) {
  namespace fs = std::filesystem;
  if (o.num_cameras < 1 || o.num_cameras > 8) {
    throw InvalidInputError("--cameras must be in [1, 8]");
  }
  if (!(o.frame_rate > 0) || !(o.duration > 0) || !(o.distance_mm > 0) ||
      !(o.focal_px > 0) || !(o.marker_radius_mm > 0)) {
    throw InvalidInputError(
        "frame rate, duration, distance, focal length and marker radius "
        "must be positive");
  }
  if (o.extension != ".avi" && o.extension != ".mp4") {
    throw InvalidInputError("--format must be avi or mp4");
  }
  SynthVideoResult r;
  synth::HeadOptions ho;
  ho.style = synth::ParseStyle(o.head);
  ho.resolution = o.resolution;
  const synth::SynthHead head = synth::MakeHead(ho);
  const synth::MarkerLayout layout = synth::DefaultMarkerLayout(head.style);
  synth::RecordingOptions ro;  // clean: the video is the measurement
  r.recording = synth::MakeRecording(
      head, layout, ScaledPerformance(o.duration, o.frame_rate), ro);
  const synth::SyntheticRecording& rec = r.recording;
  const int nf = rec.markers.num_frames();
  const int nv = head.mesh.num_vertices();

  // World = capture frame (mm). The head mesh per frame, posed in it.
  auto world = std::make_shared<Animation>();
  world->frame_rate = o.frame_rate;
  world->Resize(nf, nv);
  for (int f = 0; f < nf; ++f) {
    world->SetFrame(
        f, rec.capture_from_head[f].Apply(Vertices(10.0 * rec.dense.Frame(f))));
  }
  const Vec3 head_centre = rec.capture_from_head[0].translation;
  r.rig = MakeArcRig(o, head_centre);
  fs::create_directories(o.out);
  fs::create_directories(o.out / "truth");

  std::vector<Vertices> dots;
  for (int f = 0; f < nf; ++f) {
    Vertices m(rec.clean_markers.num_markers(), 3);
    for (int j = 0; j < m.rows(); ++j) {
      m.row(j) = rec.clean_markers.Position(f, MarkerId(j)).transpose();
    }
    dots.push_back(m);
  }
  r.videos = RenderRigVideos(head.mesh.topology, *world, dots, r.rig, o, o.out);
  r.files = r.videos;
  for (int c = 0; c < r.rig.num_cameras(); ++c) {
    // Projected truth of every marker centre (occluded ones included).
    MarkerSequence truth2d;
    truth2d.labels = rec.clean_markers.labels;
    truth2d.descriptions.assign(truth2d.labels.size(), "");
    truth2d.frame_rate = o.frame_rate;
    truth2d.Allocate(nf);
    for (int f = 0; f < nf; ++f) {
      for (int j = 0; j < truth2d.num_markers(); ++j) {
        const Vec2 px = ProjectPoint(
            r.rig.cameras[c], rec.clean_markers.Position(f, MarkerId(j)));
        truth2d.SetPosition(f, MarkerId(j), Vec3(px.x(), px.y(), 0));
      }
    }
    const fs::path t2 =
        o.out / "truth" / ("cam" + std::to_string(c) + ".truth2d.csv");
    WriteTracksCsv(t2, truth2d);
    r.files.push_back(t2);
  }

  r.calibration = o.out / "rig.yml";
  WriteCameraRig(r.calibration, r.rig);
  r.files.push_back(r.calibration);

  // Frame-0 markers for labelling the tracks.
  {
    std::ostringstream os;
    os.precision(10);
    os << "{\"markers\": {";
    for (int j = 0; j < rec.clean_markers.num_markers(); ++j) {
      const Vec3 p = rec.clean_markers.Position(0, MarkerId(j));
      os << (j ? ",\n  " : "\n  ") << '"' << rec.clean_markers.labels[j]
         << "\": [" << p.x() << ", " << p.y() << ", " << p.z() << "]";
    }
    os << "\n}}\n";
    r.labels_map = o.out / "markers3d.json";
    WriteText(r.labels_map, os.str());
    r.files.push_back(r.labels_map);
  }

  // The solve's marker map: bindings on the head, and the similarity from
  // the neutral (frame 0) capture mm onto the mesh (cm, head frame).
  {
    solve::MarkerMap map;
    for (const synth::MarkerBinding& b : rec.marker_map) {
      solve::MarkerMapEntry e;
      e.label = b.label;
      e.role = b.rigid ? solve::MarkerRole::kRigid : solve::MarkerRole::kFace;
      e.binding = solve::MarkerBinding::AtSurface(b.point);
      map.markers.push_back(e);
    }
    map.mesh =
        solve::MeshSignature::Of(head.mesh.topology, head.mesh.positions);
    const Rigid3 head_from_capture = rec.capture_from_head[0].Inverse();
    Sim3 s;
    s.scale = 0.1;
    s.rotation = head_from_capture.rotation;
    s.translation = 0.1 * head_from_capture.translation;
    map.source_from_capture = s;
    map.neutral_frame = 0;
    r.solve_map = o.out / "solve_map.json";
    solve::WriteMarkerMap(r.solve_map, map);
    r.files.push_back(r.solve_map);
  }

  for (const fs::path& p :
       synth::WriteRecordingTruth(o.out / "truth", head, rec)) {
    r.files.push_back(p);
  }
  r.head = o.out / "truth" / "head.obj";
  const fs::path c3d = o.out / "truth" / "markers.c3d";
  capture::WriteRecording(c3d, rec.clean_markers);
  r.files.push_back(c3d);
  return r;
}

namespace {

int RunSynthVideo(int argc, char** argv) {
  CLI::App app(
      "Render a performance of a built-in head with painted markers from "
      "calibrated virtual cameras to video files, with the calibration "
      "(OpenCV YAML), marker maps and the truth. Needs an X display "
      "(xvfb-run -a on a headless machine).");
  SynthVideoOptions o;
  std::string out, format = "avi";
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--head", o.head, "human | big-ears | wide-mouth | long-snout")
      ->capture_default_str();
  app.add_option("--resolution", o.resolution, "head grid resolution")
      ->capture_default_str();
  app.add_option("--width", o.width, "frame width (px)")->capture_default_str();
  app.add_option("--height", o.height, "frame height (px)")
      ->capture_default_str();
  app.add_option("--fps", o.frame_rate, "frames per second")
      ->capture_default_str();
  app.add_option("--duration", o.duration,
                 "seconds (the default 4 s performance is time-scaled)")
      ->capture_default_str();
  app.add_option("--cameras", o.num_cameras, "number of cameras")
      ->capture_default_str();
  app.add_option("--spread", o.spread_deg, "yaw between cameras (degrees)")
      ->capture_default_str();
  app.add_option("--distance", o.distance_mm, "camera distance (mm)")
      ->capture_default_str();
  app.add_option("--focal", o.focal_px, "focal length (px)")
      ->capture_default_str();
  app.add_option("--marker-radius", o.marker_radius_mm,
                 "painted dot radius (mm)")
      ->capture_default_str();
  app.add_option("--format", format, "avi (MJPG) or mp4 (H.264)")
      ->capture_default_str();
  app.add_option("--quality", o.quality, "MJPG quality 1..100")
      ->capture_default_str();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  o.out = out;
  o.extension = "." + format;
  const SynthVideoResult r = RunSynthVideoImpl(o);
  std::cout << r.videos.size() << " videos of "
            << r.recording.markers.num_frames() << " frames ("
            << r.recording.markers.num_markers() << " painted markers), "
            << o.width << "x" << o.height << " at " << o.frame_rate << " Hz\n";
  for (const auto& f : r.files) std::cout << "wrote " << f.string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("synth video",
                         "render a built-in head with painted markers from "
                         "calibrated virtual cameras to video files",
                         RunSynthVideo);

}  // namespace
}  // namespace exclone::cli
