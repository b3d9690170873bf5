#include "true_marker_map.h"

namespace exclone::test {

solve::MarkerMap TrueMarkerMap(const synth::SyntheticRecording& recording) {
  solve::MarkerMap map;
  for (const synth::MarkerBinding& b : recording.marker_map) {
    solve::MarkerMapEntry e;
    e.label = b.label;
    e.role = b.rigid ? solve::MarkerRole::kRigid : solve::MarkerRole::kFace;
    e.binding = solve::MarkerBinding::AtSurface(b.point);
    map.markers.push_back(e);
  }
  return map;
}

}  // namespace exclone::test
