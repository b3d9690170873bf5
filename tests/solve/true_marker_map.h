// The marker map of a built-in recording (synth::MakeRecording) with every
// marker bound to its true surface point and given its true role (rigid or
// face), without frame or unit information: SolveTake has to find
// source_from_capture itself, as it does for the committed recordings.
#pragma once

#include "exclone/solve/marker_map.h"
#include "exclone/synth/synthetic_recording.h"

namespace exclone::test {

solve::MarkerMap TrueMarkerMap(const synth::SyntheticRecording& recording);

}  // namespace exclone::test
