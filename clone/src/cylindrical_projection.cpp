// §2.1.2 Cylindrical projection, eq. 10 (Noh & Neumann 2001).
//
// A ray perpendicular to the vertical centre line through each point is
// intersected with the surface's triangles; the barycentric test of eq. 10
// accepts hits within 0.005 of the triangle. The paper keeps "the first
// intersection found"; we keep the nearest one along the line (both
// directions), which is the same choice made deterministic. The paper's
// O(n·m) search is replaced by the core AabbTree.
//
// Fallback (not in the paper, which reports no misses): a point whose ray
// misses (at the mouth slit, the eye openings, the neck cut, or a point on
// the axis) takes the closest surface point instead. It is counted, never
// dropped.
#include "exclone/clone/cylindrical_projection.h"

#include <algorithm>
#include <cmath>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "parallel.h"

namespace exclone::clone {
namespace {

Vec3 ClampBarycentric(const Vec3& b) {
  Vec3 c = b.cwiseMax(0.0);
  const double s = c.sum();
  return s > 0 ? Vec3(c / s) : Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3);
}

}  // namespace

bool CylindricalProjectionOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!axis_direction.allFinite() || axis_direction.norm() < 1e-12) {
    return fail("axis_direction must be finite and non-zero");
  }
  if (!axis_point.allFinite()) return fail("axis_point must be finite");
  if (!(barycentric_tolerance >= 0) || barycentric_tolerance > 0.5) {
    return fail("barycentric_tolerance must be in [0, 0.5]");
  }
  if (!(max_hit_distance_ratio >= 1)) {
    return fail("max_hit_distance_ratio must be >= 1 (or infinity)");
  }
  if (!(max_hit_distance_floor >= 0)) {
    return fail("max_hit_distance_floor must be >= 0");
  }
  if (num_threads < 0) return fail("num_threads must be >= 0");
  return true;
}

ProjectionSurface::ProjectionSurface(const MeshTopology& topology,
                                     const Vertices& positions,
                                     const std::vector<char>& allowed) {
  diagonal_ = BoundingBox(positions).diagonal().norm();
  if (allowed.empty()) {
    tree_ = AabbTree(topology, positions);
    return;
  }
  const Triangles& all = topology.triangles();
  std::vector<int> keep;
  for (int t = 0; t < all.rows(); ++t) {
    if (allowed[t]) keep.push_back(t);
  }
  Triangles tris(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t i = 0; i < keep.size(); ++i) tris.row(i) = all.row(keep[i]);
  map_ = keep;
  sub_ = std::make_unique<MeshTopology>(
      MeshTopology::FromTriangles(topology.num_vertices(), tris));
  tree_ = AabbTree(*sub_, positions);
}

ProjectionAxis MakeAxis(const CylindricalProjectionOptions& options,
                        const Vertices& mesh_positions) {
  ProjectionAxis axis;
  axis.direction = options.axis_direction.normalized();
  axis.point = options.axis_through_centroid ? Centroid(mesh_positions)
                                             : options.axis_point;
  return axis;
}

ProjectionResult ProjectCylindrical(const Vertices& points,
                                    const std::vector<int>& which,
                                    const ProjectionSurface& surface,
                                    const ProjectionAxis& axis,
                                    const CylindricalProjectionOptions& options) {
  if (surface.num_triangles() == 0) {
    throw InvalidInputError("cylindrical projection: empty surface");
  }
  ProjectionResult result;
  result.points.resize(points.rows());
  result.positions = points;
  const Vec3 a = axis.direction.normalized();
  RayOptions ray;
  ray.both_directions = true;
  ray.barycentric_tolerance = options.barycentric_tolerance;
  const double floor = options.max_hit_distance_floor * surface.diagonal();
  // The points are independent: chunks of `which` run on their own threads,
  // each writing only its points' slots and counting in its own counters
  // (summed in chunk order), so the result does not depend on the thread
  // count.
  struct Counts {
    int hits = 0, misses = 0, far = 0;
  };
  std::vector<Counts> counts(
      static_cast<std::size_t>(internal::ResolveThreads(options.num_threads)));
  const int used = internal::ParallelChunks(
      static_cast<int>(which.size()), options.num_threads, 256,
      [&](int chunk, int begin, int end) {
        Counts& n = counts[chunk];
        for (int w = begin; w < end; ++w) {
          const int i = which[w];
          const Vec3 p = points.row(i).transpose();
          if (!p.allFinite()) {
            throw InvalidInputError("cylindrical projection: point " +
                                    std::to_string(i) + " is not finite");
          }
          Vec3 radial = p - axis.point;
          radial -= radial.dot(a) * a;
          std::optional<RayHit> hit;
          const double radial_norm = radial.norm();
          if (radial_norm > 1e-12) {
            // Bounded queries (same answers, less traversal): the nearest
            // hit is the same whether or not the search is limited to
            // |t| <= D, as long as a hit lies within D (the tree keeps the
            // nearest |t|; ties go to the first hit in its fixed traversal
            // order, and limiting only prunes subtrees that cannot hold
            // it). Most points lie within the floor distance of the
            // surface, so that limit is tried first.
            if (options.bounded_queries && floor > 0) {
              RayOptions near = ray;
              near.max_distance = floor / radial_norm;
              hit = surface.tree().Raycast(p, radial, near);
            }
            if (!hit) hit = surface.tree().Raycast(p, radial, ray);
          }
          bool use_closest = !hit.has_value();
          std::optional<ClosestPointHit> closest;
          // Hits within the floor distance are always kept: no closest-point
          // query is needed for them (most points).
          if (hit && std::isfinite(options.max_hit_distance_ratio) &&
              (hit->point - p).norm() > floor) {
            const double hit_dist = (hit->point - p).norm();
            // Only a closest point nearer than hit_dist / ratio can reject
            // the hit; a search limited to (a hair beyond) that distance
            // returns the same point when there is one (as for rays), and
            // nothing when the hit is kept.
            closest = options.bounded_queries
                          ? surface.tree().ClosestPoint(
                                p, hit_dist / options.max_hit_distance_ratio *
                                       (1 + 1e-9))
                          : surface.tree().ClosestPoint(p);
            if (closest) {
              const double limit =
                  std::max(options.max_hit_distance_ratio *
                               std::sqrt(closest->squared_distance),
                           floor);
              if (hit_dist > limit) {
                use_closest = true;
                ++n.far;
              }
            }
          } else if (!hit) {
            ++n.misses;
          }
          SurfacePoint sp;
          if (use_closest) {
            if (!closest) closest = surface.tree().ClosestPoint(p);
            sp.triangle = surface.FullTriangle(closest->triangle);
            sp.barycentric = ClampBarycentric(closest->barycentric);
            result.positions.row(i) = closest->point.transpose();
          } else {
            ++n.hits;
            sp.triangle = surface.FullTriangle(hit->triangle);
            sp.barycentric = ClampBarycentric(hit->barycentric);
            result.positions.row(i) = hit->point.transpose();
          }
          result.points[i] = sp;
        }
      });
  for (int c = 0; c < used; ++c) {
    result.num_ray_hits += counts[c].hits;
    result.num_misses += counts[c].misses;
    result.num_far_hits += counts[c].far;
  }
  return result;
}

ProjectionResult ProjectClosest(const Vertices& points, const std::vector<int>& which,
                                const ProjectionSurface& surface, int num_threads) {
  ProjectionResult result;
  result.points.resize(points.rows());
  result.positions = points;
  internal::ParallelChunks(
      static_cast<int>(which.size()), num_threads, 256, [&](int, int begin, int end) {
        for (int w = begin; w < end; ++w) {
          const int i = which[w];
          const Vec3 p = points.row(i).transpose();
          if (!p.allFinite()) {
            throw InvalidInputError("closest-point projection: point " + std::to_string(i) +
                                    " is not finite");
          }
          const std::optional<ClosestPointHit> c = surface.tree().ClosestPoint(p);
          if (!c) throw InvalidInputError("closest-point projection: empty surface");
          result.points[i] = {surface.FullTriangle(c->triangle), ClampBarycentric(c->barycentric)};
          result.positions.row(i) = c->point.transpose();
        }
      });
  return result;
}

ProjectionResult ProjectCylindrical(const Vertices& points,
                                    const ProjectionSurface& surface,
                                    const ProjectionAxis& axis,
                                    const CylindricalProjectionOptions& options) {
  std::vector<int> all(points.rows());
  for (int i = 0; i < static_cast<int>(all.size()); ++i) all[i] = i;
  return ProjectCylindrical(points, all, surface, axis, options);
}

}  // namespace exclone::clone
