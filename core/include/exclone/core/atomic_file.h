// Atomic file output: write to a temporary file beside the target, flush,
// then rename over the target, so a failure (exception, full disk, crash)
// never leaves a partial file under the final name.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <string>

namespace exclone {

/// Calls `write(stream)` on a temporary file in the same folder as `path`
/// and renames it to `path` on success. Creates missing parent folders.
/// \throws IoError naming `path` if the file cannot be created, written or
///         renamed; the temporary file is removed. Exceptions thrown by
///         `write` propagate after the temporary file is removed.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary = true);

/// An output file written in pieces and published atomically: the bytes go
/// to a temporary file beside `path`, which Commit() renames to `path`.
/// Destroying the writer without a successful Commit() (an exception, a
/// cancelled job) removes the temporary file, so nothing appears under
/// `path`. For outputs too large to build in memory first (streamed
/// animations); WriteFileAtomically is the one-call form.
class AtomicFileWriter {
 public:
  /// Creates missing parent folders and the temporary file.
  /// \throws IoError naming `path` if either cannot be created.
  explicit AtomicFileWriter(std::filesystem::path path, bool binary = true);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  /// The temporary file's stream. \pre Commit() has not been called.
  std::ostream& stream();
  /// Flushes, closes and renames the temporary file to `path`.
  /// \throws IoError naming `path` if a write failed (disk full) or the
  ///         rename fails; the temporary file is removed.
  void Commit();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

/// Reads a whole file into memory. \throws IoError naming `path`.
std::string ReadFileToString(const std::filesystem::path& path);

}  // namespace exclone
