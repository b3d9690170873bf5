// Inverted triangles of a deformed mesh (a solved frame, a cloned
// expression), and their local repair. Units: the mesh's own; positions
// #V×3 in the mesh's frame.
//
// A dense field interpolated from ~40 markers (the solve), or motion copied
// onto a chin shorter than the source's (the clone), can turn triangles of a
// crease (mouth corners, lids, under the chin) inside out. The
// repair re-solves a few rings of vertices around the inverted triangles as
// an as-rigid-as-possible deformation of the neutral with the rings' border
// held: the field keeps its values outside, and inside every 1-ring keeps
// its rest shape as well as it can, which folds a crease back the right way;
// where the field has squeezed the region so much that a rigid relaxation
// buckles, every 1-ring may also scale (as similar as possible). "Inside
// out" is judged against the surface on the triangle's own side of a fold,
// so a mouth corner's hinge that opens or closes is not counted.
#pragma once

#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone {

/// Triangles of `positions` whose normal turned more than 90° from
/// `reference_normals` (`*turned`, if given) and, of those, the ones turned
/// inside out relative to the surface around them on their side of any
/// fold: the triangle's normal against its reference normal rotated by the
/// best-fit rotation (Kabsch), reference → positions, of the vertices of
/// its corners' 1-rings that belong to a triangle at one of its corners
/// whose reference normal is within 90° of its own. On a smooth sheet that
/// is the whole ring; where the ring wraps around a fold (a mouth corner
/// turning into the mouth) the other side, facing the other way, is left
/// out, so a hinge triangle that follows its own side as the fold opens or
/// closes is not counted. Returns the inverted ones.
/// \pre reference, positions #V×3 of `topology`; reference_normals #T×3 the
///      unit triangle normals of `reference`.
std::vector<int> InvertedTriangles(const MeshTopology& topology,
                                   const Vertices& reference,
                                   const Vertices& reference_normals,
                                   const Vertices& positions,
                                   int* turned = nullptr);

/// The local energy of RelaxRegion: every 1-ring of the reference moved
/// rigidly (Sorkine & Alexa 2007), or rigidly and scaled uniformly (as
/// similar as possible).
enum class RelaxEnergy { kAsRigidAsPossible, kAsSimilarAsPossible };

/// Re-solves the vertices flagged in `region` with every other vertex held
/// where it is: the uniform-weight harmonic interpolation of the border's
/// displacement from `reference`, then local/global steps of `energy`
/// (uniform weights, Σ over each region vertex's 1-ring edges of
/// |(x_i − x_j) − ½(T_i + T_j)(x̄_i − x̄_j)|², T a rotation or a scaled
/// rotation per vertex) until no vertex moves by more than 1e-6 of the
/// region's mean reference edge, at most 40 steps. Exact answers: a border
/// moved rigidly (kAsRigidAsPossible) or by a similarity
/// (kAsSimilarAsPossible) gives that motion inside. Region vertices with no
/// path to the border inside the region keep their position. Returns the
/// number of vertices solved for, 0 if the solve failed (positions then
/// partly changed: pass a copy).
/// \pre reference, *positions #V×3 of `topology`; region #V flags.
int RelaxRegion(const MeshTopology& topology,
                const Vertices& reference,
                std::vector<char> region,
                RelaxEnergy energy,
                Vertices* positions);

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
/// deformation of the reference with the region's border held where it is
/// (RelaxRegion), or, if that leaves triangles inverted, the
/// as-similar-as-possible one when it leaves fewer (a border compressed by
/// the field encloses less surface than the rest shape, and a rigid
/// relaxation buckles). Triangles inverted by an attempt join the seed of
/// the next; two attempts in a row without fewer inverted triangles end it.
/// Keeps the attempt with the fewest; positions are unchanged if none is
/// better than the input.
/// \pre as InvertedTriangles; max_rings >= 1.
FlipRepairResult RepairInvertedTriangles(const MeshTopology& topology,
                                         const Vertices& reference,
                                         const Vertices& reference_normals,
                                         Vertices* positions,
                                         int max_rings);

}  // namespace exclone
