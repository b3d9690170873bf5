// Helpers shared by the C3D reader and writer (not installed).
#pragma once

#include "exclone/capture/c3d.h"

#include <cstdint>

namespace exclone::capture::internal {

/// Decodes one 4-byte float stored in `processor`'s format (DEC VAX F,
/// big-endian IEEE or little-endian IEEE).
float DecodeFloat(const std::uint8_t* p, C3dProcessor processor);

}  // namespace exclone::capture::internal
