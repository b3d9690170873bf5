// Cylindrical projection of points onto a mesh surface (Noh & Neumann 2001,
// §2.1.2, eq. 10), used twice: the morphed source vertices onto the target
// (dense surface match), and the target vertices onto the deformed source
// (the enclosing source triangle and barycentric weights of eq. 18).
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>  // aabb_tree.h uses AlignedBox3d without including it

#include "exclone/core/aabb_tree.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

/// The projection centre line: a line through `point` along `direction`.
struct ProjectionAxis {
  Vec3 point = Vec3::Zero();            ///< mesh units
  Vec3 direction = Vec3::UnitY();       ///< need not be unit length
};

struct CylindricalProjectionOptions {
  /// Axis direction; the paper's is vertical (+Y up in exclone).
  Vec3 axis_direction = Vec3::UnitY();
  /// true: the axis passes through the centroid of the mesh projected onto
  /// (the paper's "centroid of the head"); false: through axis_point.
  bool axis_through_centroid = true;
  Vec3 axis_point = Vec3::Zero();
  /// A ray hit counts while every barycentric weight is in
  /// [−tolerance, 1 + tolerance] (the paper: 0.005). The returned weights
  /// are clamped to the triangle and renormalised.
  double barycentric_tolerance = 0.005;
  /// Fallback rule: when the ray along the radial line misses, or its nearest
  /// hit is farther than max(max_hit_distance_ratio × the closest-point
  /// distance, max_hit_distance_floor × the surface's bounding-box
  /// diagonal), the closest surface point is used instead and counted in
  /// `misses` / `far_hits`. Where the surface runs nearly along the ray (the
  /// top of the head, ears, lip and eyelid rims) a radial ray grazes past the
  /// nearby surface and hits a far part of the head; this rule keeps such
  /// points local. Infinity keeps every ray hit (the paper's rule).
  double max_hit_distance_ratio = 4.0;
  double max_hit_distance_floor = 0.01;  ///< fraction of the box diagonal
  /// Threads for the per-point queries (0: one per hardware thread). The
  /// result does not depend on it.
  int num_threads = 0;
  /// Limit the ray and closest-point searches to the distances that can
  /// change the answer (the same answer, found faster); false runs the
  /// plain unlimited queries (the reference the tests compare against).
  bool bounded_queries = true;

  bool Check(std::string* why = nullptr) const;
};

/// A triangle mesh surface to project onto, optionally restricted to a
/// subset of the triangles of a topology's triangulation (the lip-side
/// restriction of §2.3). Triangle ids reported are those of the full
/// triangulation.
class ProjectionSurface {
 public:
  /// \param allowed empty (all) or one flag per triangle of the topology.
  ProjectionSurface(const MeshTopology& topology, const Vertices& positions,
                    const std::vector<char>& allowed = {});

  const AabbTree& tree() const { return tree_; }
  /// Full-triangulation id of the subset's triangle t.
  TriangleId FullTriangle(TriangleId t) const {
    return map_.empty() ? t : TriangleId(map_[t.value()]);
  }
  int num_triangles() const { return tree_.num_triangles(); }
  /// Bounding-box diagonal of the surface's vertices (mesh units).
  double diagonal() const { return diagonal_; }

 private:
  AabbTree tree_;
  std::vector<int> map_;
  std::unique_ptr<MeshTopology> sub_;
  double diagonal_ = 0;
};

struct ProjectionResult {
  std::vector<SurfacePoint> points;  ///< per input point, full triangulation
  Vertices positions;                ///< #p×3 projected positions
  int num_ray_hits = 0;
  int num_misses = 0;    ///< rays that hit nothing: closest point used
  int num_far_hits = 0;  ///< hits rejected by the distance rule: closest point
};

/// Projects every point (#p×3) onto the surface along the ray perpendicular
/// to the axis through it (both directions; the nearest valid hit is kept).
/// Points on the axis have no radial direction and use the closest point
/// (counted as misses).
/// \throws InvalidInputError for non-finite points or an empty surface.
ProjectionResult ProjectCylindrical(const Vertices& points,
                                    const ProjectionSurface& surface,
                                    const ProjectionAxis& axis,
                                    const CylindricalProjectionOptions& options);
/// Same, for only the listed point indices (others get an invalid triangle).
ProjectionResult ProjectCylindrical(const Vertices& points,
                                    const std::vector<int>& which,
                                    const ProjectionSurface& surface,
                                    const ProjectionAxis& axis,
                                    const CylindricalProjectionOptions& options);

/// The closest surface point of each listed point (others get an invalid
/// triangle): the default reverse binding (eq. 18 by closest point). No
/// rays: a ray hit accepted within the barycentric tolerance lies on the
/// plane beyond its triangle and can be nearer than the true closest point,
/// which made the old ray-then-compare route pick between the two by
/// rounding. Counts nothing (no hits, misses or far hits).
/// \param num_threads 0: one per hardware thread; the result does not
///        depend on it.
/// \throws InvalidInputError for non-finite points.
ProjectionResult ProjectClosest(const Vertices& points, const std::vector<int>& which,
                                const ProjectionSurface& surface, int num_threads = 0);

/// The axis the options describe for a mesh with these positions.
ProjectionAxis MakeAxis(const CylindricalProjectionOptions& options,
                        const Vertices& mesh_positions);

}  // namespace exclone::clone
