// Contact sheets of a cloned performance: chosen frames, the source on top
// and each target below it in every tile, titled (viewer/offscreen_renderer.h).
// The viewer is optional (no VTK in the `minimal` preset) and needs an X
// display; without either the sheet is skipped and the reason reported.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"

namespace exclone::pipeline {

/// One stacked view of a sheet.
struct SheetView {
  std::string title;   ///< e.g. "source" or the target's name
  const Mesh* mesh = nullptr;             ///< rest pose
  const Animation* animation = nullptr;   ///< same vertex count as mesh
};

struct SheetLayout {
  std::vector<int> frames;  ///< tiles (frame numbers), non-empty
  int columns = 4;
  int tile_width = 220;   ///< pixels
  int view_height = 200;  ///< pixels per view in a tile
  std::string title;
};

/// True if this build has the viewer and a display can be opened; `why`
/// gets the reason otherwise.
bool ContactSheetAvailable(std::string* why = nullptr);

/// Renders the sheet to `path` (PNG, written atomically). Not thread-safe
/// (VTK): call from one thread at a time.
/// \throws Error if ContactSheetAvailable() is false; as the renderer.
void WriteContactSheet(const std::filesystem::path& path,
                       const std::vector<SheetView>& views,
                       const SheetLayout& layout);

}  // namespace exclone::pipeline
