#include "exclone/capture/recording_io.h"

#include "exclone/core/errors.h"

#include "text_util.h"

namespace exclone::capture {

const char* ToString(RecordingFormat format) {
  switch (format) {
    case RecordingFormat::kC3d:
      return "c3d";
    case RecordingFormat::kTrc:
      return "trc";
    case RecordingFormat::kCsv:
      return "csv";
  }
  return "unknown";
}

std::optional<RecordingFormat> FormatFromPath(
    const std::filesystem::path& path) {
  const std::string ext = internal::Lower(path.extension().string());
  if (ext == ".c3d") return RecordingFormat::kC3d;
  if (ext == ".trc") return RecordingFormat::kTrc;
  if (ext == ".csv") return RecordingFormat::kCsv;
  return std::nullopt;
}

bool RecordingReadOptions::Check(std::string* why) const {
  return c3d.Check(why) && trc.Check(why) && csv.Check(why);
}

namespace {
[[noreturn]] void UnknownFormat(const std::filesystem::path& path) {
  throw IoError(path.string() +
                ": unknown recording format (extension must be .c3d, .trc "
                "or .csv)");
}
}  // namespace

RecordingReadResult ReadRecording(const std::filesystem::path& path,
                                  const RecordingReadOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw InvalidInputError("read options: " + why);
  const auto format = FormatFromPath(path);
  if (!format) UnknownFormat(path);
  RecordingReadResult result;
  result.format = *format;
  switch (*format) {
    case RecordingFormat::kC3d: {
      C3dRecording rec = ReadC3d(path, options.c3d);
      result.sequence = std::move(rec.sequence);
      result.warnings = rec.file.warnings;
      result.c3d = std::move(rec.file);
      break;
    }
    case RecordingFormat::kTrc:
      result.sequence = ReadTrc(path, options.trc, &result.warnings);
      break;
    case RecordingFormat::kCsv:
      result.sequence = ReadCsv(path, options.csv, &result.warnings);
      break;
  }
  return result;
}

void WriteRecording(const std::filesystem::path& path,
                    const MarkerSequence& sequence) {
  const auto format = FormatFromPath(path);
  if (!format) UnknownFormat(path);
  switch (*format) {
    case RecordingFormat::kC3d:
      WriteC3d(path, sequence);
      break;
    case RecordingFormat::kTrc:
      WriteTrc(path, sequence);
      break;
    case RecordingFormat::kCsv:
      WriteCsv(path, sequence);
      break;
  }
}

}  // namespace exclone::capture
