// C3D motion-capture files (https://www.c3d.org), read and written from the
// format itself (no C3D library exists in Debian). The rules followed are
// summarised with their sources in ../shared/data/mocap/FORMAT_NOTES.md:
//  - 512-byte blocks; block 1 is the header, byte 0 points at the parameter
//    section, header word 9 / POINT:DATA_START at the data;
//  - processor type 84 Intel, 85 DEC (VAX F floats), 86 MIPS (big-endian);
//  - groups and parameters (locked = negative name length, group = negative
//    id), types char/byte/int16/float, 0..7 dimensions (0 allowed),
//    column-major arrays;
//  - the sign of POINT:SCALE selects int16 (> 0) or float (< 0) storage;
//    the 4th word: < 0 invalid, low byte residual × |scale|, high byte bits
//    0–6 the camera mask;
//  - analog samples (frame, sample, channel order) scaled as
//    (raw − OFFSET)·SCALE·GEN_SCALE;
//  - frame count from POINT:FRAMES, POINT:LONG_FRAMES or
//    TRIAL:ACTUAL_START/END_FIELD, clamped to the data present.
//
// Reading never trusts a count or an offset of the file: every one is
// bounded against the file size before anything is allocated.
#pragma once

#include "exclone/core/markers.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace exclone::capture {

/// Processor type byte of the parameter section (83 + type).
enum class C3dProcessor : std::uint8_t { kIntel = 84, kDec = 85, kMips = 86 };

/// "intel", "dec" or "mips".
const char* ToString(C3dProcessor processor);

/// Parameter element type as stored (the type byte).
enum class C3dType : std::int8_t {
  kChar = -1,
  kByte = 1,
  kInt16 = 2,
  kFloat = 4
};

/// One parameter record, values decoded to host order.
struct C3dParameter {
  std::string name;         ///< as stored (compare case-insensitively)
  std::string description;  ///< as stored (may be UTF-8)
  bool locked = false;      ///< negative name length in the file
  int group_id = 0;         ///< positive id of the owning group
  C3dType type = C3dType::kChar;
  std::vector<int> dims;  ///< 0..7 dimensions, first varies fastest
  /// kChar: the raw characters (product(dims) bytes).
  std::string chars;
  /// kByte/kInt16: values as signed integers; kFloat: empty.
  std::vector<std::int32_t> ints;
  /// kFloat: values; other types: empty.
  std::vector<float> floats;
  std::size_t file_offset = 0;  ///< byte offset of the record in the file

  /// Number of elements (product of dims; 1 for a scalar with no dims).
  std::size_t NumElements() const;
  /// Element i as a number (signed ints, floats), nullopt past the end or
  /// for char parameters.
  std::optional<double> Number(std::size_t i = 0) const;
  /// Element i as an unsigned count: int16 read as uint16, byte as uint8,
  /// floats rounded (negative floats give nullopt). For counts and block
  /// pointers (USED, FRAMES, DATA_START), which the format reads unsigned.
  std::optional<std::int64_t> Unsigned(std::size_t i = 0) const;
  /// All elements as doubles (empty for char).
  std::vector<double> Numbers() const;
  /// Char arrays as strings: dims [len, n, ...] give n·... strings of len
  /// characters each, trailing spaces and NULs trimmed. A 1-D char array is
  /// one string. A zero dimension gives empty strings or none.
  std::vector<std::string> Strings() const;
};

/// One group record and its parameters (in file order).
struct C3dGroup {
  std::string name;
  std::string description;
  bool locked = false;
  int id = 0;  ///< positive (the file stores −id)
  std::vector<C3dParameter> parameters;
  std::size_t file_offset = 0;

  /// Case-insensitive lookup; nullptr if absent.
  const C3dParameter* Find(const std::string& parameter) const;
};

/// The parameter section: every group record, parameters attached by id.
/// Parameters whose group id has no group record are kept in a group with
/// an empty name and that id.
struct C3dParameters {
  std::vector<C3dGroup> groups;  ///< in file order of the group records
  int num_group_records = 0;     ///< group records actually present

  /// First group with this name (case-insensitive); nullptr if absent.
  const C3dGroup* FindGroup(const std::string& group) const;
  /// GROUP:PARAMETER lookup; nullptr if either is absent.
  const C3dParameter* Find(const std::string& group,
                           const std::string& parameter) const;
};

/// Block 1 of the file, decoded in the file's byte order.
struct C3dHeader {
  /// The 256 16-bit words in file byte order (words[0] is word 1).
  std::array<std::uint16_t, 256> words{};
  std::uint8_t parameter_block = 0;     ///< byte 0
  std::uint8_t key = 0;                 ///< byte 1, 0x50 in every C3D file
  int num_points = 0;                   ///< word 2
  int analog_values_per_frame = 0;      ///< word 3 = channels × samples/frame
  int first_frame = 0;                  ///< word 4 (1-based, raw)
  int last_frame = 0;                   ///< word 5 (raw)
  int max_interpolation_gap = 0;        ///< word 6
  float scale = 0.0f;                   ///< words 7–8 (POINT:SCALE copy)
  int data_start = 0;                   ///< word 9, 1-based block number
  int analog_samples_per_frame = 0;     ///< word 10
  float frame_rate = 0.0f;              ///< words 11–12
  int event_label_key = 0;              ///< word 150 (12345: 4-char labels)
  int num_events = 0;                   ///< word 151
  std::array<float, 18> event_times{};  ///< seconds
  std::array<std::uint8_t, 18> event_status{};  ///< 1 = on
  std::array<std::string, 18> event_labels{};   ///< 4 characters, trimmed
};

/// Everything the file says, apart from the data section.
struct C3dFile {
  std::string path;  ///< as given, for messages
  std::size_t file_size = 0;
  C3dHeader header;
  C3dProcessor processor = C3dProcessor::kIntel;
  int parameter_block_count = 0;  ///< byte 2 of the parameter section
  C3dParameters parameters;

  // Layout of the data section as the reader resolved it.
  bool float_storage = false;        ///< POINT:SCALE < 0
  double point_scale = 1.0;          ///< POINT:SCALE (or header words 7–8)
  int num_points = 0;                ///< POINT:USED (or header word 2)
  int analog_channels = 0;           ///< ANALOG:USED (or word 3 / word 10)
  int analog_samples_per_frame = 0;  ///< header word 10
  double point_rate = 0.0;           ///< POINT:RATE (or header word 11)
  double analog_rate = 0.0;          ///< ANALOG:RATE (or point_rate · word 10)
  std::int64_t declared_frames = 0;  ///< §8 of FORMAT_NOTES
  std::int64_t frames = 0;           ///< frames actually read (≤ declared)
  std::int64_t first_frame = 1;
  std::size_t data_offset = 0;        ///< byte offset of the data section
  std::string point_units;            ///< POINT:UNITS as stored ("mm", "m"...)
  double units_to_mm = 1.0;           ///< factor applied to positions/residuals
  std::vector<std::string> warnings;  ///< also sent to LogWarning
};

struct C3dReadOptions {
  /// Decode the analog channels (off: analog.samples stays empty).
  bool read_analog = true;
  /// Convert POINT:UNITS to millimetres (off: values as stored).
  bool convert_units = true;
  /// On a corrupt parameter record, keep the records before it, warn and go
  /// on (off, the default: throw IoError). For salvaging damaged files.
  bool recover_parameters = false;

  bool Check(std::string* why = nullptr) const;
};

/// A C3D file read into memory: the raw file description and the data.
struct C3dRecording {
  C3dFile file;
  MarkerSequence sequence;  ///< positions in mm, analog scaled
};

/// Reads a C3D file.
/// \param path  file to read; its name is used in every message
/// \returns the parameter tree, the header and the marker data
/// \throws IoError naming the file and the byte offset (and group and
///         parameter where relevant) if the file is not a C3D file or its
///         header or parameter section is corrupt. A data section shorter
///         than declared is not an error: the frames present are read and a
///         warning is logged and stored in file.warnings.
C3dRecording ReadC3d(const std::filesystem::path& path,
                     const C3dReadOptions& options = {});

/// Reads a C3D file held in memory (`name` is used in messages).
/// \throws IoError as ReadC3d.
C3dRecording ParseC3d(const std::uint8_t* data,
                      std::size_t size,
                      const std::string& name,
                      const C3dReadOptions& options = {});

/// Reads the header and parameter section only (for inspection).
/// \throws IoError as ReadC3d (unless `recover_parameters`).
C3dFile ParseC3dParameters(const std::uint8_t* data,
                           std::size_t size,
                           const std::string& name,
                           bool recover_parameters = false);

/// One point sample exactly as stored: x, y, z multiplied by POINT:SCALE
/// for integer files (as stored for float files), in the file's units, and
/// the raw 4th word (as a signed int16 for integer files, the stored float
/// otherwise).
struct C3dPointRecord {
  double x = 0, y = 0, z = 0;
  double word4 = 0;
};

/// Decodes point `point` of frame `frame` (0-based) of `file`, whose bytes
/// are `data`. \pre frame < file.frames, point < file.num_points.
/// \throws InvalidInputError if the sample lies outside the data.
C3dPointRecord ReadC3dPointRecord(const std::uint8_t* data,
                                  std::size_t size,
                                  const C3dFile& file,
                                  std::int64_t frame,
                                  int point);

struct C3dWriteOptions {
  /// Software name stored in MANUFACTURER:SOFTWARE.
  std::string software = "exclone";
  bool Check(std::string* why = nullptr) const;
};

/// Writes `sequence` as an Intel, float-storage C3D file (atomically).
/// Positions are stored as float32 mm, residuals as a byte × |POINT:SCALE|,
/// camera masks (cameras 1–7) in the 4th word, invalid samples with a
/// negative 4th word; analog channels as float32 with SCALE 1, OFFSET 0;
/// events in the EVENT group (TIMES as [0 min, t s]); more than 255 labels
/// in LABELS2...; more than 65535 frames with POINT:LONG_FRAMES and
/// TRIAL:ACTUAL_START/END_FIELD.
/// \pre sequence.Check(); analog samples, if any, are a whole number per
///      frame (num_samples = frames × k).
/// \throws InvalidInputError if the sequence cannot be stored (labels longer
///         than 255 characters are truncated with a warning, not rejected);
///         IoError if the file cannot be written.
void WriteC3d(const std::filesystem::path& path,
              const MarkerSequence& sequence,
              const C3dWriteOptions& options = {});

/// Same as WriteC3d, into a byte buffer.
std::string EncodeC3d(const MarkerSequence& sequence,
                      const C3dWriteOptions& options = {});

}  // namespace exclone::capture
