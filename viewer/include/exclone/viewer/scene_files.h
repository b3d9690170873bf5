// Building a Scene from files (the inputs of `exclone view` / `exclone
// render`), and batch rendering of a Scene to PNG files.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "exclone/core/progress.h"
#include "exclone/viewer/offscreen_renderer.h"
#include "exclone/viewer/scene.h"

namespace exclone::viewer {

/// Input files; only `source` is required. Meshes are OBJ or PLY, animations
/// PC2 (in the mesh's vertex order), landmarks JSON (see ReadLandmarks).
struct SceneFiles {
  std::filesystem::path source;
  std::filesystem::path source_animation;
  std::filesystem::path source_landmarks;
  std::filesystem::path target;
  std::filesystem::path target_animation;
  std::filesystem::path target_landmarks;
  /// Expected target motion (PC2): the target is coloured by its error
  /// against it (figure 10).
  std::filesystem::path target_reference;
  double frame_rate = 30.0;  ///< frames per second (PC2 does not store it)

  bool Check(std::string* why) const;
};

/// Reads the files: view 0 shows the source, view 1 (if a target is given)
/// the target, titled with the file names.
/// \throws IoError naming the file that cannot be read; InvalidInputError
///         when an animation's vertex count differs from its mesh's.
Scene LoadScene(const SceneFiles& files);

/// A batch render.
struct RenderJob {
  std::filesystem::path output_dir;  ///< created if missing
  /// Frames to write as PNG (empty: every frame).
  std::vector<int> frames;
  bool write_frames = true;
  std::string frame_prefix = "frame_";  ///< frame_0000.png ...
  /// Contact sheet (contact_sheet.png) of `sheet.frames` (empty: up to 8
  /// frames evenly spread over the animation).
  bool contact_sheet = true;
  ContactSheetOptions sheet;
  RenderOptions render;
  ProgressCallback progress;  ///< returns false to stop early

  bool Check(std::string* why) const;
};

struct RenderSummary {
  int frames_written = 0;
  std::vector<std::filesystem::path> files;
  bool cancelled = false;
  double seconds = 0.0;
};

/// Renders the job: PNG frames (each written atomically), then the contact
/// sheet. `on_frame`, if set, receives every rendered frame (in order) —
/// e.g. to encode a video — even when write_frames is false.
/// \throws InvalidInputError if the job fails Check(); IoError on write
///         failures; Error when no display is available.
RenderSummary RenderToFiles(
    const Scene& scene, const RenderJob& job,
    const std::function<void(int frame, const Image& image)>& on_frame = {});

}  // namespace exclone::viewer
