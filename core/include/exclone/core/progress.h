// Progress reporting for long computations (after Ceres' IterationCallback):
// a callback receives the progress and returns false to cancel.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace exclone {

struct Progress {
  std::string stage;      ///< what is being done, e.g. "solve frames"
  std::size_t done = 0;   ///< items finished
  std::size_t total = 0;  ///< items in all (0 if unknown)
};

/// Returns false to ask the computation to stop; the computation then throws
/// exclone::Cancelled or returns early as its documentation says.
using ProgressCallback = std::function<bool(const Progress&)>;

}  // namespace exclone
