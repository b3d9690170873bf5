// The interactive viewer: plays a Scene with its views side by side and
// linked cameras, overlays toggled by keys, and landmark editing by picking.
//
// Keys (also shown by `h`):
//   space play/pause   Right/Left step   Home/End first/last frame
//   l loop on/off      ] [ speed ×2 / ÷2   r reset camera
//   m landmarks        n labels          c correspondence lines
//   w deformed-source wireframe          v motion vectors
//   e error colour map (legend)          k markers
//   a add a landmark at the surface point under the cursor (nearest vertex)
//   g grab: first press selects the landmark nearest the cursor, the second
//     press moves it to the vertex under the cursor
//   d delete the landmark nearest the cursor
//   s save landmarks (every mesh that has a landmark file in the options)
//   u re-clone: rebuild the live derivations (the clone operator) from the
//     landmarks as edited (ViewerOptions::reclone) and continue playback
//   p screenshot (PNG)   h help overlay   q / Escape quit
// A new landmark is named after the first landmark of the other views' meshes
// that this mesh lacks (so correspondences are added in pairs), else
// ViewerOptions::name_prompt() if set, else "landmark_<n>".
//
// Needs an X display (see DisplayAvailable()).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/scene.h"

namespace exclone::viewer {

struct ViewerOptions {
  int width = 1280;  ///< window, pixels
  int height = 720;
  std::string window_title = "exclone view";
  Overlays overlays;
  double speed = 1.0;  ///< playback speed factor (× scene.frame_rate)
  bool loop = true;
  bool start_playing = true;
  /// Landmark file per mesh index (empty path: that mesh is not saved by
  /// `s`); missing entries mean "not saved".
  std::vector<std::filesystem::path> landmark_files;
  /// Folder for screenshots (`p`): screenshot_<n>.png.
  std::filesystem::path screenshot_dir = ".";
  /// Asked for a new landmark's name when no name can be taken from the
  /// other views; empty result or unset: "landmark_<n>".
  std::function<std::string()> name_prompt;
  /// Render into an offscreen buffer (tests, benchmarks); events can still be
  /// played with PlayEvents().
  bool offscreen = false;
  double landmark_radius = 0.012;  ///< fraction of the view-0 box diagonal
  /// Recompute vertex normals every frame. false keeps the rest normals:
  /// cheaper on big meshes, but the shading of strongly deformed parts
  /// (an open jaw) then lags the geometry.
  bool recompute_normals = true;
  /// Level of detail while playing: surface meshes with more vertices than
  /// this are drawn, during playback only, as a proxy of about this many of
  /// their own vertices (topological clustering: the frame's positions at
  /// the kept vertices; see viewer/README.md). Paused, stepped, scrubbed
  /// and picked frames show every vertex. 0: always full detail. Software
  /// GL (llvmpipe) cost grows with the triangle count, not the window size.
  int playback_lod_vertices = 40000;
  /// Re-clone (key u): called with the scene as edited so far (its
  /// landmarks); it replaces the `derive` mappers of the meshes that depend
  /// on the landmarks (e.g. rebuilds the clone operator) and returns a
  /// status line. Playback continues with the new mappers. If it throws
  /// exclone::Error, the message is shown and the old mappers are kept.
  /// Unset: `u` says that re-cloning is not available.
  std::function<std::string(Scene* scene)> reclone;

  bool Check(std::string* why) const;
};

/// Where the time of the frames shown so far went (sums over ShowFrame
/// calls, milliseconds). cpu: CPU time of the whole process (every thread,
/// Mesa llvmpipe's rasteriser threads included); wall: elapsed time (on a
/// loaded machine it also counts waiting for a core).
struct FrameStageTimes {
  int frames = 0;
  /// Positions of every mesh: animation frames and live derivations (the
  /// clone operator applied to the source frame).
  double positions_cpu_ms = 0, positions_wall_ms = 0;
  /// Positions into VTK points, normals, colours and overlays.
  double update_cpu_ms = 0, update_wall_ms = 0;
  /// Render() and WaitForCompletion(): buffer uploads and rasterisation.
  double render_cpu_ms = 0, render_wall_ms = 0;
};

/// What happened in the viewer (for the app to print and for tests).
struct ViewerSummary {
  int frames_shown = 0;
  double mean_fps = 0.0;  ///< rendered frames per second while playing
  int landmarks_added = 0;
  int landmarks_moved = 0;
  int landmarks_deleted = 0;
  int reclones = 0;  ///< successful re-clones (key u)
  FrameStageTimes times;
  std::vector<std::filesystem::path> files_written;  ///< landmarks, shots
};

class Viewer {
 public:
  /// Builds the window (not shown until Run() or the first render).
  /// \throws InvalidInputError if scene/options fail Check(); Error when no
  ///         display is available.
  Viewer(Scene scene, ViewerOptions options);
  ~Viewer();
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  /// Shows the window and runs the event loop until it is closed.
  ViewerSummary Run();

  /// Shows frame `frame` (clamped) now: updates geometry (running live
  /// derivations), overlays and HUD, renders and waits for the GPU.
  void ShowFrame(int frame);
  /// Shows a frame as playback does (with the playback level of detail).
  void PlayFrame(int frame);
  /// Vertices drawn for mesh i while playing (its own count without proxy).
  int PlaybackVertices(int mesh) const;
  int current_frame() const;

  /// Plays events recorded in vtkInteractorEventRecorder's text format
  /// ("# StreamVersion 1.1" then lines like "KeyPressEvent x y 0 97 1 a",
  /// x, y in VTK display pixels: origin bottom-left) through the
  /// interactor, as if typed. Used by tests and scripted sessions.
  void PlayEvents(const std::string& events);

  /// The scene with the landmarks as edited so far.
  const Scene& scene() const;
  const ViewerSummary& summary() const;
  /// World → NDC of a view's camera (see OffscreenRenderer::WorldToNdc).
  Eigen::Matrix4d WorldToNdc(int view) const;
  /// Where a view lies in the window, pixels, origin top-left.
  PixelRect ViewRect(int view) const;
  /// The window content as last rendered.
  Image Capture() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace exclone::viewer
