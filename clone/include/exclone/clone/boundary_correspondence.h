// Boundary-loop correspondences (not in the paper; it generalises §2.3's
// lip contact line to every open boundary): the neck cut, the eye openings
// and an open mouth slit are curves both faces have, so points along each
// source loop are paired with the matching target loop at the same
// normalised arc length and added to the RBF correspondences. Away from the
// 70 face landmarks (neck, eyelid margins) this is what pins the morph
// tangentially.
#pragma once

#include <string>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

struct BoundaryCorrespondenceOptions {
  /// Loop points are kept at least this far from every other RBF centre
  /// (landmarks and earlier loop points), as a fraction of the source's
  /// bounding-box diagonal: closely spaced centres with slightly
  /// inconsistent targets make the multiquadrics oscillate.
  double spacing = 0.02;
  /// A source loop (morphed) and a target loop match when their centroids
  /// are closer than this fraction of the target's box diagonal, their
  /// lengths within a factor 2, and each is the other's nearest.
  double max_centroid_distance = 0.1;

  bool Check(std::string* why = nullptr) const;
};

struct BoundaryPairs {
  Vertices source;  ///< #k×3 source points (loop vertices)
  Vertices target;  ///< #k×3 matching target points (on target loops)
  std::vector<std::string> names;  ///< "loop<l>_<i>"
  int loops_matched = 0;
};

/// Pairs points of the source's boundary loops with the target's.
/// \param morphed_source the source vertices after the landmark morph
///        (#V_source×3), used to match loops and to align each pair of loops
///        (cyclic shift and direction with the least squared distance).
/// \param skip_source per source vertex, 1 to leave it out (e.g. lip-line
///        vertices already paired by eq. 19); empty: none.
/// \param existing_centres the RBF centres already used (#c×3, source frame).
BoundaryPairs MatchBoundaryLoops(const Mesh& source,
                                 const Vertices& morphed_source,
                                 const Mesh& target,
                                 const std::vector<char>& skip_source,
                                 const Vertices& existing_centres,
                                 const BoundaryCorrespondenceOptions& options = {});

}  // namespace exclone::clone
