// exclone synth video: a performance of a built-in head with painted
// markers, rendered offscreen (VTK, needs an X display) from calibrated
// virtual cameras to video files, with the calibration, marker maps and the
// truth beside them. A test recording for `exclone track` and the solves.
#pragma once

#include "exclone/capture_video/camera.h"
#include "exclone/core/markers.h"
#include "exclone/synth/synthetic_recording.h"

#include <filesystem>
#include <string>
#include <vector>

namespace exclone::cli {

struct SynthVideoOptions {
  std::filesystem::path out;  ///< folder (created)
  std::string head = "human";
  int resolution = 96;  ///< head grid resolution
  int width = 640, height = 480;
  double frame_rate = 30.0;  ///< Hz
  /// Seconds; the default performance (a 4 s tour) is time-scaled to it.
  double duration = 2.5;
  int num_cameras = 2;
  /// Cameras on an arc around the head, `spread_deg` apart in yaw, looking
  /// at the head centre from `distance_mm`, focal length `focal_px`.
  double spread_deg = 30.0;
  double distance_mm = 650.0;
  double focal_px = 1000.0;
  double marker_radius_mm = 2.5;
  std::string extension = ".avi";  ///< ".avi" (MJPG) or ".mp4" (H.264)
  int quality = 90;                ///< MJPG quality
};

struct SynthVideoResult {
  std::vector<std::filesystem::path> videos;  ///< one per camera
  std::filesystem::path calibration;          ///< rig.yml
  std::filesystem::path labels_map;           ///< markers3d.json (track --map)
  std::filesystem::path solve_map;            ///< solve_map.json (solve --map)
  std::filesystem::path head;                 ///< truth/head.obj
  CameraRig rig;
  synth::SyntheticRecording recording;       ///< truth (markers in world mm)
  std::vector<std::filesystem::path> files;  ///< everything written
};

/// Renders a posed mesh animation with painted dots through every camera of
/// a rig into `out_dir`/cam<i><extension> (one video per camera).
/// \param world_mm #frames × #V mesh positions in the rig's world frame (mm).
/// \param markers_mm per frame #M×3 dot centres (world mm).
/// \throws as RunSynthVideoImpl.
std::vector<std::filesystem::path> RenderRigVideos(
    const MeshTopology& topology,
    const Animation& world_mm,
    const std::vector<Vertices>& markers_mm,
    const CameraRig& rig,
    const SynthVideoOptions& options,
    const std::filesystem::path& out_dir);

/// Cameras on a horizontal arc around `target` (world mm, +Y up, the face
/// toward +Z), options.spread_deg apart, options.distance_mm away.
CameraRig MakeArcRig(const SynthVideoOptions& options, const Vec3& target);

/// Renders and writes the session. \throws InvalidInputError on bad
/// options, Error without a display, IoError on write failures.
SynthVideoResult RunSynthVideoImpl(const SynthVideoOptions& options);

}  // namespace exclone::cli
