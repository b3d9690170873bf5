// Wall-clock timing of the pipeline's stages (internal).
#pragma once

#include <chrono>

namespace exclone::pipeline::internal {

using Clock = std::chrono::steady_clock;

/// Wall-clock seconds since `t`.
inline double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace exclone::pipeline::internal
