// Dense refinement of the deformed source (not in the paper): after the RBF
// morph, every source vertex gets its own displacement that pulls it onto
// the target surface, kept smooth by a membrane term over the source edges
// (a non-rigid ICP with one unknown per vertex, as in Amberg et al. 2007's
// optimal-step ICP with a translation per vertex). The morph's centres are
// ≈ 1 cm apart on a face, so it cannot follow features smaller than that
// (eyelid margins and creases, the alar groove): there the morphed source
// lies 0.2–0.8 mm off the target and slid tangentially by about as much,
// and so is every target vertex bound to it by closest point (eq. 18).
// Pulling each vertex onto the surface moves such a feature tangentially
// too, because a misplaced fold is a normal gap on its flanks.
#pragma once

#include <string>

#include "exclone/core/aabb_tree.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

struct DenseRefinementOptions {
  /// Iterations (closest points, then one sparse solve each); 0: off (the
  /// default, CloneOptions::dense). 10 is the measured setting (issue 3
  /// case 3 with T = I: 3.08 → 2.80 %; clone/README.md "Dense refinement").
  int iterations = 0;
  /// Membrane weight α of Σ_edges |d_i − d_j|² against Σ_i w_i
  /// |x_i + d_i − c_i|² (c_i the closest target point; dimensionless, the
  /// uniform graph Laplacian), annealed geometrically from stiffness_start
  /// to stiffness_end over the iterations.
  double stiffness_start = 10.0;
  double stiffness_end = 0.1;
  /// A vertex's closest point is left out (w_i = 0, the membrane carries
  /// it) when it is farther than max_distance × the deformed source's
  /// bounding-box diagonal (regions the target does not have: the back of
  /// the head on a face mask), or when the normals of the deformed source
  /// and the target there differ by more than max_normal_angle_degrees (a
  /// lip or eyelid reaching the facing surface). The refinement is for
  /// detail below the morph's resolution: larger gaps are real differences
  /// of shape (a shorter chin), where pulling the skin onto the closest
  /// surface folded it under the chin on jawOpen (built-in human: 0 → 25
  /// flipped triangles at 0.02; 0 at 0.002). (A limit relative to the
  /// median distance, 4 × median, was tried first: after the ICP the median
  /// is ≈ 0.1 mm, so it rejected the 15 % of the vertices that most need the
  /// refinement — eyelids, alar grooves — and gained 3× less.)
  double max_distance = 0.002;
  double max_normal_angle_degrees = 60.0;
  /// Pull each vertex only along the target normal at its closest point
  /// (point-to-plane) instead of onto the closest point.
  bool point_to_plane = false;
  /// Threads for the closest-point queries (0: one per hardware thread);
  /// the result does not depend on it.
  int num_threads = 0;

  bool Check(std::string* why = nullptr) const;
};

struct DenseRefinementSummary {
  int iterations = 0;
  int rejected = 0;                 ///< vertices without data, last iteration
  double mean_distance_before = 0;  ///< to the target, mesh units
  double mean_distance_after = 0;
};

/// Refines `deformed` (#V×3, a deformed source on the source topology)
/// towards the target surface. `fixed` (empty, or per vertex 1) keeps those
/// vertices' data term at their own position (e.g. lip lines already paired
/// by eq. 19): their displacement stays ≈ 0.
/// \param target_tree the target's triangles (AabbTree of the target).
/// \param target_normals per target vertex (VertexNormals).
/// \param target_topology the target's topology (for the normals' triangles).
/// \pre deformed.rows() == topology.num_vertices(), finite.
/// \throws InvalidInputError if the options are invalid or sizes differ.
Vertices RefineDeformedSource(const MeshTopology& topology,
                              const Vertices& deformed,
                              const MeshTopology& target_topology,
                              const AabbTree& target_tree,
                              const Vertices& target_normals,
                              const std::vector<char>& fixed,
                              const DenseRefinementOptions& options,
                              DenseRefinementSummary* summary = nullptr);

}  // namespace exclone::clone
