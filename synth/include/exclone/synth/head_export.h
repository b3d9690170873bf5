// Writing a procedural head to a folder: the files `exclone synth head`
// produces, in a layout the rest of exclone reads back.
#pragma once

#include "exclone/synth/procedural_head.h"

#include <filesystem>
#include <string>
#include <vector>

namespace exclone::synth {

/// What WriteHeadFolder wrote.
struct HeadExportSummary {
  std::vector<std::filesystem::path> files;  ///< in the order written
  int num_vertices = 0;
  int num_faces = 0;
  int num_expressions = 0;
  int num_lip_pairs = 0;
};

/// Writes, each atomically:
///  - <dir>/head.obj: the neutral mesh (cm, polygons as generated);
///  - <dir>/expressions/<name>.obj: neutral + delta of every expression at
///    weight 1, with the head's faces and vertex order (ICT layout, so
///    ReadBlendshapeFolder reads them back);
///  - <dir>/landmarks.json:
///    {"landmarks": [{"name", "vertex", "position": [x, y, z],
///                    "surface_position": [x, y, z], "parameter": [u, v]}],
///     "lip_pairs": [[upper, lower], ...], "style": "...",
///     "units": "cm"}
///    with `position` the vertex's position and `surface_position` the exact
///    analytic landmark.
/// Creates `dir` and `dir/expressions` if needed.
/// \throws IoError naming the file that cannot be written.
HeadExportSummary WriteHeadFolder(const std::filesystem::path& dir,
                                  const SynthHead& head);

/// The landmarks.json text WriteHeadFolder writes.
std::string LandmarksJson(const SynthHead& head);

}  // namespace exclone::synth
