// Private helper of exclone::solve: a recording's numbers taken in another
// unit (BindMarkers detects it, MarkerMap::capture_mm_per_unit records it).
#pragma once

#include "exclone/core/markers.h"

namespace exclone::solve::internal {

/// Multiplies the positions and the known (> 0) residuals by mm_per_unit;
/// unknown (0) and invalid (−1) residuals keep their meaning.
inline void ScaleToMm(MarkerSequence* s, double mm_per_unit) {
  if (mm_per_unit == 1.0) return;
  s->positions *= mm_per_unit;
  const float k = static_cast<float>(mm_per_unit);
  s->residuals = (s->residuals.array() > 0).select(s->residuals * k, s->residuals);
}

}  // namespace exclone::solve::internal
