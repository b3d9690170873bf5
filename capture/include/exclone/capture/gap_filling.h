// Gaps in marker trajectories: finding them, and filling the short ones with
// a cubic Hermite segment whose end tangents come from the valid samples on
// each side (second-order one-sided differences where two neighbours are
// valid, so quadratic motion is reproduced exactly; first-order otherwise).
// Long gaps, and gaps touching the first or last frame (nothing to
// interpolate towards), are left invalid.
#pragma once

#include "exclone/core/markers.h"

#include <cstdint>
#include <string>
#include <vector>

namespace exclone::capture {

/// A run of consecutive invalid frames of one marker.
struct Gap {
  MarkerId marker;
  int first_frame = 0;  ///< 0-based frame index of the first missing frame
  int length = 0;       ///< number of missing frames
};

/// Every gap of `marker`, in frame order (leading and trailing ones too).
std::vector<Gap> FindGaps(const MarkerSequence& sequence, MarkerId marker);

struct GapFillOptions {
  /// Longest gap (in frames) that is filled; longer ones stay invalid.
  int max_gap_frames = 10;
  bool Check(std::string* why = nullptr) const;
};

struct GapFillSummary {
  std::vector<Gap> filled;          ///< gaps that were interpolated
  std::vector<Gap> left;            ///< gaps left invalid
  std::int64_t samples_filled = 0;  ///< (frame, marker) samples filled
  std::int64_t samples_left = 0;    ///< samples still invalid
  /// One line, e.g. "filled 12 gaps (40 samples), left 2 gaps (300 samples)".
  std::string BriefReport() const;
};

/// Fills the gaps of at most options.max_gap_frames frames in place.
/// Filled samples become valid with residual 0 (the C3D convention for
/// interpolated points) and camera mask 0.
/// \pre sequence->Check()
/// \throws InvalidInputError if the options or the sequence are invalid.
GapFillSummary FillGaps(const GapFillOptions& options,
                        MarkerSequence* sequence);

}  // namespace exclone::capture
