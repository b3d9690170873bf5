// TRC marker files (Motion Analysis "PathFileType 4 (X/Y/Z)" tables): a
// tab-separated text format with a three-line preamble (keys and values:
// DataRate, CameraRate, NumFrames, NumMarkers, Units, OrigDataRate,
// OrigDataStartFrame, OrigNumFrames), a label row (Frame#, Time, one label
// per three columns), a component row (X1 Y1 Z1 ...), then one row per
// frame. Empty cells mean the marker is missing in that frame.
#pragma once

#include "exclone/core/markers.h"

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace exclone::capture {

struct TrcReadOptions {
  /// Frame rate in Hz overriding DataRate (0 = use the file's).
  double frame_rate = 0.0;
  bool Check(std::string* why = nullptr) const;
};

/// Reads a TRC file; positions converted from its Units (mm, cm, m, in) to
/// mm. `first_frame` is the Frame# of the first data row.
/// \param warnings  if not null, receives problems that did not stop the
///                  read (also sent to LogWarning): NumFrames/NumMarkers
///                  disagreeing with the table, unknown units.
/// \throws IoError naming the file and line if it is not a TRC file or a
///         cell is not a number.
MarkerSequence ReadTrc(const std::filesystem::path& path,
                       const TrcReadOptions& options = {},
                       std::vector<std::string>* warnings = nullptr);

/// Same as ReadTrc on text held in memory (`name` is used in messages).
MarkerSequence ParseTrc(std::string_view text,
                        const std::string& name,
                        const TrcReadOptions& options = {},
                        std::vector<std::string>* warnings = nullptr);

/// Writes `sequence` as TRC in mm (atomically), numbers in shortest
/// round-trip form, so ReadTrc gives back the same positions exactly.
/// \pre sequence.Check()
/// \throws InvalidInputError for an invalid sequence; IoError on write
///         failure.
void WriteTrc(const std::filesystem::path& path,
              const MarkerSequence& sequence);

/// Same as WriteTrc, into a string (`file_name` goes into line 1).
std::string EncodeTrc(const MarkerSequence& sequence,
                      const std::string& file_name = "");

}  // namespace exclone::capture
