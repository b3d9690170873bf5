// One entry point for marker recordings in any supported format, chosen by
// the file extension (.c3d, .trc, .csv, any case).
#pragma once

#include "exclone/capture/c3d.h"
#include "exclone/capture/csv.h"
#include "exclone/capture/trc.h"
#include "exclone/core/markers.h"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace exclone::capture {

enum class RecordingFormat { kC3d, kTrc, kCsv };

/// "c3d", "trc" or "csv".
const char* ToString(RecordingFormat format);

/// The format implied by the extension of `path`, or nullopt.
std::optional<RecordingFormat> FormatFromPath(
    const std::filesystem::path& path);

struct RecordingReadOptions {
  C3dReadOptions c3d;
  TrcReadOptions trc;
  CsvReadOptions csv;
  bool Check(std::string* why = nullptr) const;
};

struct RecordingReadResult {
  MarkerSequence sequence;  ///< positions in mm
  RecordingFormat format = RecordingFormat::kC3d;
  std::vector<std::string> warnings;  ///< problems that did not stop the read
  std::optional<C3dFile> c3d;         ///< header and parameters of a C3D file
};

/// Reads a recording, dispatching on the extension.
/// \throws IoError for an unknown extension or an unreadable file (see the
///         format readers); InvalidInputError for invalid options.
RecordingReadResult ReadRecording(const std::filesystem::path& path,
                                  const RecordingReadOptions& options = {});

/// Writes a recording (atomically), dispatching on the extension.
/// \throws IoError for an unknown extension or a write failure;
///         InvalidInputError if the sequence is invalid.
void WriteRecording(const std::filesystem::path& path,
                    const MarkerSequence& sequence);

}  // namespace exclone::capture
