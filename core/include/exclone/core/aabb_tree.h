// AabbTree: a bounding-volume hierarchy over the triangles of a mesh for
// closest-point and ray queries, O(log T) per query instead of the paper's
// O(n·m) search. Built once per mesh (O(T log T)); Refit() updates the boxes
// for new positions of the same topology (deformed frames) in O(T).
#pragma once

#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone {

struct ClosestPointHit {
  TriangleId triangle;          ///< triangle of the topology's triangulation
  Vec3 barycentric;             ///< of `point` on that triangle, sums to 1
  Vec3 point;                   ///< closest point on the surface
  double squared_distance = 0;  ///< from the query, mesh units²
};

struct RayHit {
  TriangleId triangle;
  Vec3 barycentric;  ///< may lie up to the tolerance outside [0, 1]
  Vec3 point;        ///< origin + t·direction
  double t = 0;      ///< signed ray parameter (negative: behind the origin)
};

struct RayOptions {
  /// Accept hits behind the origin too (the line through the origin), and
  /// return the one with the smallest |t|.
  bool both_directions = false;
  /// A hit counts while every barycentric coordinate is in
  /// [−tolerance, 1 + tolerance] (the paper uses 0.005).
  double barycentric_tolerance = 0.0;
  /// Ignore hits with |t| above this (direction units).
  double max_distance = std::numeric_limits<double>::infinity();
};

class AabbTree {
 public:
  AabbTree() = default;
  /// \pre positions has topology.num_vertices() rows.
  AabbTree(const MeshTopology& topology, const Vertices& positions);

  /// New positions for the same triangles; the tree shape is kept.
  void Refit(const Vertices& positions);

  bool empty() const { return nodes_.empty(); }
  int num_triangles() const { return static_cast<int>(tris_.rows()); }

  /// The closest surface point to p within max_distance, or nullopt.
  std::optional<ClosestPointHit> ClosestPoint(
      const Vec3& p,
      double max_distance = std::numeric_limits<double>::infinity()) const;

  /// The nearest intersection of the ray origin + t·direction (t ≥ 0, or any
  /// t with both_directions) with the triangles, or nullopt.
  /// \pre direction is non-zero (need not be unit length).
  std::optional<RayHit> Raycast(const Vec3& origin, const Vec3& direction,
                                const RayOptions& options = {}) const;

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int left = -1;   ///< child index, or -1 for a leaf
    int right = -1;
    int begin = 0;   ///< leaf: range into order_
    int end = 0;
  };
  int Build(int begin, int end, std::vector<Vec3>& centroids, int depth);
  Eigen::AlignedBox3d TriangleBox(int t) const;
  void RefitNode(int node);

  Triangles tris_;
  Vertices positions_;
  double box_inflation_ = 0.0;
  std::vector<int> order_;  ///< triangle ids, leaves are ranges
  std::vector<Node> nodes_;
};

}  // namespace exclone
