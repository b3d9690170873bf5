// exclone view: the interactive viewer (source and target side by side,
// playback, overlays, landmark editing). Needs an X display.
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/viewer/scene_files.h"
#include "exclone/viewer/viewer.h"
#include "view_scene.h"

namespace exclone::cli {
namespace {

int RunView(int argc, char** argv) {
  CLI::App app("Play source and target animations side by side with linked "
               "cameras; toggle overlays, edit landmarks by picking (press h "
               "in the window for the keys)");
  ViewSceneOptions inputs;
  viewer::SceneFiles& files = inputs.files;
  viewer::ViewerOptions options;
  std::filesystem::path save_source, save_target, events;
  bool paused = false;
  app.add_option("--source", files.source, "source mesh (OBJ/PLY)")->required();
  app.add_option("--source-animation", files.source_animation, "source PC2");
  app.add_option("--source-landmarks,--landmarks", files.source_landmarks,
                 "source landmarks JSON");
  app.add_option("--target", files.target, "target mesh (OBJ/PLY)");
  app.add_option("--target-animation", files.target_animation, "target PC2");
  app.add_option("--target-landmarks", files.target_landmarks,
                 "target landmarks JSON");
  app.add_option("--reference", files.target_reference,
                 "expected target motion (PC2): error colour map");
  app.add_option("--operator", inputs.operator_path,
                 "saved clone operator: compute each target frame from the "
                 "source frame while playing (live cloning)");
  app.add_flag("--clone", inputs.build_operator,
               "build the clone operator from the two landmark files at "
               "start, then clone live");
  app.add_option("--deformed-source", inputs.deformed_source,
                 "mesh of the deformed source (figure 12) for --operator");
  app.add_flag("--deformed-overlay", inputs.deformed_source_overlay,
               "deformed source as a wireframe over the target (key w) "
               "instead of a third view");
  app.add_option("--recording", inputs.recording,
                 "marker recording (C3D/TRC/CSV): markers and their bound "
                 "positions on the source (key k)");
  app.add_option("--map", inputs.marker_map,
                 "marker map JSON of the recording (exclone bind)");
  app.add_option("--fps", files.frame_rate, "frames per second")
      ->capture_default_str();
  app.add_option("--speed", options.speed, "playback speed factor")
      ->capture_default_str();
  app.add_option("--save-source-landmarks", save_source,
                 "where `s` saves the source landmarks (default: the "
                 "--source-landmarks file)");
  app.add_option("--save-target-landmarks", save_target,
                 "where `s` saves the target landmarks (default: the "
                 "--target-landmarks file)");
  app.add_option("--screenshots", options.screenshot_dir,
                 "folder for screenshots (key p)");
  app.add_option("--width", options.width, "window width")->capture_default_str();
  app.add_option("--height", options.height, "window height")
      ->capture_default_str();
  app.add_flag("--paused", paused, "start paused");
  app.add_option("--playback-lod", options.playback_lod_vertices,
                 "while playing, draw meshes with more vertices as a proxy "
                 "of about this many (0: always full detail)")
      ->capture_default_str();
  app.add_option("--events", events,
                 "play a vtkInteractorEventRecorder log then quit (scripted "
                 "sessions)");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  options.start_playing = !paused;
  options.landmark_files = {save_source.empty() ? files.source_landmarks
                                                : save_source,
                            save_target.empty() ? files.target_landmarks
                                                : save_target};
  // Without a file to save to, `s` writes beside the mesh.
  if (options.landmark_files[0].empty()) {
    options.landmark_files[0] = files.source.parent_path() /
                                (files.source.stem().string() + "_landmarks.json");
  }
  if (!files.target.empty() && options.landmark_files[1].empty()) {
    options.landmark_files[1] = files.target.parent_path() /
                                (files.target.stem().string() + "_landmarks.json");
  }
  ViewScene setup = BuildViewScene(inputs);
  for (const auto& note : setup.notes) std::cout << note << "\n";
  options.reclone = setup.reclone;
  viewer::Viewer view(std::move(setup.scene), options);
  viewer::ViewerSummary summary;
  if (!events.empty()) {
    view.ShowFrame(0);
    view.PlayEvents(ReadFileToString(events));
    summary = view.summary();
  } else {
    summary = view.Run();
  }
  std::cout << "shown " << summary.frames_shown << " frames";
  if (summary.mean_fps > 0) std::cout << " at " << summary.mean_fps << " fps";
  std::cout << "; landmarks added " << summary.landmarks_added << ", moved "
            << summary.landmarks_moved << ", deleted "
            << summary.landmarks_deleted << "; re-cloned "
            << summary.reclones << "\n";
  for (const auto& f : summary.files_written) {
    std::cout << "wrote " << f.string() << "\n";
  }
  return 0;
}

EXCLONE_REGISTER_COMMAND("view", "interactive viewer: play, compare, edit "
                                 "landmarks",
                         RunView);

}  // namespace
}  // namespace exclone::cli
