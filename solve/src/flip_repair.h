// Inverted triangles of a solved frame, and their local repair.
//
// A dense field interpolated from ~40 markers can turn the tiny triangles of
// a crease (mouth corners, lids) inside out where its gradient is steep. The
// repair re-solves a few rings of vertices around the inverted triangles as
// an as-rigid-as-possible deformation of the neutral with the rings' border
// held: the field keeps its values outside, and inside every 1-ring keeps
// its rest shape as well as it can, which folds a crease back the right way.
#pragma once

#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::solve::internal {

/// Triangles of `positions` whose normal turned more than 90° from
/// `reference_normals` (`*turned`, if given) and, of those, the ones turned
/// inside out relative to the surface around them: the triangle's normal
/// against the reference normal rotated by the best-fit rotation (Kabsch) of
/// its corners' 1-rings, reference → positions. Returns the inverted ones.
/// \pre reference, positions #V×3 of `topology`; reference_normals #T×3 the
///      unit triangle normals of `reference`.
std::vector<int> InvertedTriangles(const MeshTopology& topology,
                                   const Vertices& reference,
                                   const Vertices& reference_normals,
                                   const Vertices& positions,
                                   int* turned = nullptr);

struct FlipRepairResult {
  int inverted_before = 0;  ///< inverted triangles given
  int inverted_after = 0;   ///< left (0 unless max_rings was not enough)
  int rings = 0;            ///< rings of the last region relaxed
  int vertices_moved = 0;   ///< vertices of that region
  double max_change = 0;    ///< largest vertex move, mesh units
};

/// Re-solves the region around the inverted triangles: their vertices grown
/// by r rings, r = 1 … max_rings, until no triangle of the mesh is
/// inverted. Inside it the positions become the as-rigid-as-possible
/// deformation of the reference (uniform weights, started from the harmonic
/// interpolation of the border's displacement) with the region's border
/// held where it is. Triangles inverted by an attempt join the seed of the
/// next; two attempts in a row without fewer inverted triangles end it.
/// Keeps the attempt with the fewest; positions are unchanged if none is
/// better than the input.
/// \pre as InvertedTriangles; max_rings >= 1.
FlipRepairResult RepairInvertedTriangles(const MeshTopology& topology,
                                         const Vertices& reference,
                                         const Vertices& reference_normals,
                                         Vertices* positions, int max_rings);

}  // namespace exclone::solve::internal
