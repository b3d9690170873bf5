// JSON files for the expression controls: landmarks (the synth
// landmarks.json layout) and regions (vertex groups or weight maps).
#pragma once

#include "exclone/controls/intensity.h"

#include <filesystem>
#include <vector>

namespace exclone::interchange {

/// Reads {"landmarks": [{"name": "...", "position": [x, y, z]}, ...]} (the
/// layout synth's WriteHeadFolder writes; other keys are ignored) or a flat
/// object {"nose_tip": [x, y, z], ...}.
/// \throws IoError naming the file on bad JSON or a bad entry.
controls::LandmarkMap ReadLandmarksJson(const std::filesystem::path& path);

/// Reads {"regions": {"mouth": {"vertices": [i, ...]},
///                    "jaw": {"weights": [w0, ..., w_{V−1}]}}}:
/// a vertex group (weight 1 on the listed vertices) or a weight map.
/// \throws IoError naming the file and region on bad JSON, an index out of
///         range, a weight count other than num_vertices or a weight
///         outside [0, 1].
std::vector<controls::Region> ReadRegionsJson(const std::filesystem::path& path,
                                              int num_vertices);

}  // namespace exclone::interchange
