// MDD point caches (LightWave / Blender "Import/Export MDD"), next to core's
// PC2 (animation.h). Layout, all big-endian:
//   int32 #frames F, int32 #points P,
//   float32 time[F] (seconds),
//   float32 xyz[F][P][3].
// File size = 8 + 4·F + 12·F·P bytes exactly. Coordinates are written as
// they are (no axis swap; Blender's importer applies none either).
#pragma once

#include "exclone/core/animation.h"

#include <filesystem>

namespace exclone::interchange {

/// Reads an MDD. The frame rate is 1/(time[1] − time[0]) when F ≥ 2 and the
/// times are increasing, else `frame_rate`; start_frame = time[0]·rate.
/// Files that hold one frame more than the header says (Blender's exporter
/// writes the rest pose first) are read with that leading frame dropped and
/// a warning logged.
/// \throws IoError naming the file if it is shorter than its header, its
///         size does not match F and P, counts are negative, or a value is
///         not finite (with its byte offset).
Animation ReadMdd(const std::filesystem::path& path, double frame_rate = 30.0);

/// Writes an MDD atomically, time[f] = (start_frame + f) / frame_rate.
/// \throws InvalidInputError if the frame rate is not positive or a value is
///         not finite.
void WriteMdd(const std::filesystem::path& path, const Animation& animation);

}  // namespace exclone::interchange
