// Atomic file output: write to a temporary file beside the target, flush,
// then rename over the target, so a failure (exception, full disk, crash)
// never leaves a partial file under the final name.
#pragma once

#include <filesystem>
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

/// Reads a whole file into memory. \throws IoError naming `path`.
std::string ReadFileToString(const std::filesystem::path& path);

}  // namespace exclone
