// The paper's §3 landmark rules applied to the analytic surface (internal).
#pragma once

#include "exclone/synth/procedural_head.h"

#include <vector>

namespace exclone::synth::internal {

/// LandmarkNames() order; needs head.mesh, parameters and lip data filled.
std::vector<SynthLandmark> ComputeLandmarks(const SynthHead& head);

}  // namespace exclone::synth::internal
