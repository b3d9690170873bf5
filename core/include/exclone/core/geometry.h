// Geometric queries on a MeshTopology + positions: normals, areas, boxes,
// duplicated vertices. Positions are #V×3 in mesh units; normals are unit
// length and point outward for counter-clockwise polygons.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone {

using Box3 = Eigen::AlignedBox3d;

/// Newell normal of every polygon, scaled to twice its (vector) area:
/// #F×3. For planar polygons |n| = 2·area.
Vertices FaceAreaVectors(const MeshTopology& topology,
                         const Vertices& positions);
/// Unit polygon normals, #F×3 (zero rows for degenerate polygons).
Vertices FaceNormals(const MeshTopology& topology, const Vertices& positions);
/// Polygon areas (#F), from the Newell vector (exact for planar polygons).
Eigen::VectorXd FaceAreas(const MeshTopology& topology,
                          const Vertices& positions);
/// Area-weighted vertex normals, #V×3, unit length (zero for isolated
/// vertices).
Vertices VertexNormals(const MeshTopology& topology, const Vertices& positions);
/// Unit normals of the triangulation's triangles, #T×3.
Vertices TriangleNormals(const MeshTopology& topology,
                         const Vertices& positions);
/// Total surface area.
double SurfaceArea(const MeshTopology& topology, const Vertices& positions);

/// Axis-aligned bounding box of all positions (empty box for none).
Box3 BoundingBox(const Vertices& positions);
/// Bounding box of a subset of vertices (e.g. a face region).
Box3 BoundingBox(const Vertices& positions, const std::vector<int>& vertices);
/// Mean of the positions.
Vec3 Centroid(const Vertices& positions);

/// Groups of vertices that share a position within `tolerance` (mesh
/// units): each group has ≥ 2 ids, sorted. These are the paper's lip contact
/// line vertices on closed-mouth meshes. Runs in O(V) expected time (grid
/// hashing).
std::vector<std::vector<VertexId>> DuplicateVertexGroups(
    const Vertices& positions, double tolerance = 1e-6);

/// Signed volume enclosed by the mesh (divergence theorem over the
/// triangulation); positive when a closed mesh is oriented outward.
double SignedVolume(const MeshTopology& topology, const Vertices& positions);

/// Fraction of surface area whose normal points away from the centroid:
/// close to 1 for a star-shaped mesh (head, face mask) oriented outward,
/// close to 0 for an inward one. Works for open meshes.
double OutwardFacingFraction(const MeshTopology& topology,
                             const Vertices& positions);

/// One 1→4 midpoint subdivision of the mesh's triangulation (polygons are
/// split as `topology.triangles()` splits them). Vertices 0..V−1 keep their
/// ids and positions; every edge's midpoint is appended once, in the order
/// the edges are first met (triangle by triangle, edges ab, bc, ca). Triangle
/// t = (a, b, c) becomes 4t..4t+3 = (a, ab, ca), (ab, b, bc), (ca, bc, c),
/// (ab, bc, ca), so orientation and the piecewise-linear surface are kept
/// exactly (the new vertices lie on the old triangles).
/// \pre mesh.positions is #V×3 and matches mesh.topology.
Mesh SubdivideMidpoint(const Mesh& mesh);

}  // namespace exclone
