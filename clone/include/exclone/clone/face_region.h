// Where the face is on a mesh that may be more than a face (a bust, a whole
// head with neck and shoulders): the vertices within a ball around the nose
// tip that the automatic landmark search (landmark_search.h) finds, sized by
// the head. For binding markers onto any source mesh without a vertex range
// (`exclone bind`, the pipeline): the marker cloud is then aligned to the
// face, not to whatever part of the mesh its principal axes match.
//
// Frame and units: the mesh's own (any unit); the landmark search needs the
// mesh near the +Y up / +Z forward convention or the axes named in the
// options, as FindLandmarks does.
#pragma once

#include <string>
#include <vector>

#include "exclone/clone/landmark_search.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

struct FaceRegionOptions {
  FindLandmarksOptions landmarks;
  /// Radius of the ball around the nose tip, as a fraction of the distance
  /// from the nose tip to the head top (rules 1 and 2: on ICT 19.6 cm, so
  /// 0.7 gives 13.7 cm, the face from hairline to throat and ear to ear;
  /// on a bust the chest stays outside).
  double radius_per_nose_to_head_top = 0.7;
};

struct FaceRegion {
  bool found = false;
  /// Sorted vertex ids inside the ball (empty when !found), of the mesh's
  /// largest connected part only (the one the search runs on).
  std::vector<int> vertices;
  Vec3 centre = Vec3::Zero();  ///< the nose tip, mesh units
  double radius = 0;           ///< mesh units
  /// One line for the user: what was found, or why not (then the caller
  /// uses the whole mesh).
  std::string report;
};

/// Finds the face region. Never throws for a mesh the search cannot read
/// (refused orientation, no nose tip or head top): found = false and the
/// report says why.
/// \throws InvalidInputError for options out of range (radius ≤ 0).
FaceRegion FindFaceRegion(const Mesh& mesh, const FaceRegionOptions& options = {});

}  // namespace exclone::clone
