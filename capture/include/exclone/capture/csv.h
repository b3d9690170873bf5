// CSV marker tables.
//
// Reading is header-driven:
//  - one header row with `<label>_x`, `<label>_y`, `<label>_z` columns
//    (also `.x` or ` X` suffixes, any case), e.g. our own files and the
//    blenderFace tables;
//  - or a Vicon-style two-row header: a row of labels, each over the first
//    of its three columns, then a row of X/Y/Z component names; optionally
//    preceded by "Trajectories" and a frame-rate line and followed by a
//    units row (mm, m...);
//  - or an OptiTrack Motive export (first line "Format Version,…": its
//    Type / Name / ID / [Parent] / component rows and the
//    "Frame,Time (Seconds),X,Y,Z" axis row; markers are the Position
//    triples of type Marker, labelled or "Unlabeled N", with the rigid-body
//    and bone markers used only when there is no Marker column; units from
//    "Length Units", the rate from "Export Frame Rate" or "Capture Frame
//    Rate"; metadata "csv_layout" = "optitrack-motive <version>");
//  - `Frame` (or `Frame#`) and `Time` (or `Time (Seconds)`) columns are
//    recognised; other columns are ignored;
//  - cells that are empty or match `missing_tokens` (NA by default) make
//    that marker invalid in that frame.
// Our own layout (WriteCsv): `frame,time,<label>_x,<label>_y,<label>_z,...`,
// one row per frame, millimetres, empty cells for invalid samples, numbers
// in shortest round-trip form so ReadCsv gives them back exactly.
#pragma once

#include "exclone/core/markers.h"

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace exclone::capture {

struct CsvReadOptions {
  /// Field separator; '\0' = detect from the header (',', ';' or tab).
  char separator = '\0';
  /// Unit of the coordinates: "mm", "cm", "dm", "m", "in", "ft"; empty =
  /// the file's units row if any, else mm.
  std::string units;
  /// If > 0, multiplies coordinates to get mm and overrides `units` (for
  /// tables in arbitrary units, e.g. Blender units).
  double scale_to_mm = 0.0;
  /// Frame rate in Hz; 0 = the file's rate line or its time column, else
  /// unknown (0, with a warning).
  double frame_rate = 0.0;
  /// Cell values meaning "missing" (compared case-insensitively, after
  /// trimming blanks); empty cells are always missing.
  std::vector<std::string> missing_tokens = {"NA", "NaN", "N/A", "null"};

  bool Check(std::string* why = nullptr) const;
};

/// Reads a CSV marker table.
/// \param warnings  if not null, receives problems that did not stop the
///                  read (also sent to LogWarning).
/// \throws IoError naming the file, line and column if no marker columns are
///         found or a cell is neither a number nor a missing token.
MarkerSequence ReadCsv(const std::filesystem::path& path,
                       const CsvReadOptions& options = {},
                       std::vector<std::string>* warnings = nullptr);

/// Same as ReadCsv on text held in memory (`name` is used in messages).
MarkerSequence ParseCsv(std::string_view text,
                        const std::string& name,
                        const CsvReadOptions& options = {},
                        std::vector<std::string>* warnings = nullptr);

/// Writes our CSV layout (atomically). Labels containing the separator or
/// quotes are quoted.
/// \pre sequence.Check()
/// \throws InvalidInputError for an invalid sequence; IoError on write
///         failure.
void WriteCsv(const std::filesystem::path& path,
              const MarkerSequence& sequence);

/// Same as WriteCsv, into a string.
std::string EncodeCsv(const MarkerSequence& sequence);

}  // namespace exclone::capture
