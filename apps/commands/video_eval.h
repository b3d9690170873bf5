// Accuracy of video capture against known truth (synthetic recordings):
// marker tracks against their truth, and dense animations against theirs.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/types.h"

#include <string>

namespace exclone::cli {

struct TrackError {
  std::int64_t samples = 0;  ///< (frame, label) pairs valid in both
  double rms = 0, median = 0, p95 = 0, max = 0;  ///< same unit as the input
  int labels = 0;                                ///< labels present in both
};

/// Distances between same-labelled, same-frame valid samples of two
/// sequences (first `dims` coordinates: 2 for pixels, 3 for mm). Frames are
/// matched by index.
TrackError CompareTracks(const MarkerSequence& measured,
                         const MarkerSequence& truth,
                         int dims);

/// RMS over vertices that move in the truth (> min_motion) of
/// ‖solved − truth‖, divided by the RMS of ‖truth − rest‖ over them (the
/// solve issue's dense error). \throws InvalidInputError on size mismatch.
double DenseRelativeError(const Animation& solved,
                          const Animation& truth,
                          const Vertices& rest,
                          double min_motion = 1e-3);

}  // namespace exclone::cli
