// Distances along the surface of a mesh from a few source points (marker
// sites) to every vertex: Dijkstra on the graph joining every two vertices
// of a polygon (edges plus quad diagonals), seeded at the corners of each
// source's triangle with their straight-line distance to the point.
//
// Distances follow the mesh's connectivity, so an open mouth slit, eye
// openings or duplicated lip-contact vertices separate the surface: a point
// on the lower lip is far from the upper lip (around the mouth corner) even
// when the lips touch in space. This is what keeps lower-lip markers from
// dragging the upper lip in the RBF fit (marker_fit.h).
//
// Graph distances overestimate true geodesics by up to ~8 % on regular
// quad meshes (paths zig-zag along edges and diagonals); for RBF kernel
// widths of several edge lengths this is harmless.
#pragma once

#include <limits>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::solve {

/// Surface distances from each source point to every vertex: #V×#S, mesh
/// units; +inf beyond `max_distance` or in another connected component.
/// \pre every source's triangle index is valid for the topology.
/// \throws InvalidInputError on an invalid triangle or non-finite positions.
Eigen::MatrixXd SurfaceDistancesToVertices(
    const MeshTopology& topology, const Vertices& positions,
    const std::vector<SurfacePoint>& sources,
    double max_distance = std::numeric_limits<double>::infinity());

/// Surface distances between the source points themselves (#S×#S,
/// symmetric, zero diagonal), from the vertex distances of
/// SurfaceDistancesToVertices (#V×#S): d(i, j) = min over the corners c of
/// j's triangle of D(c, i) + ‖c − p_j‖, symmetrised by the minimum.
Eigen::MatrixXd SurfaceDistancesBetween(
    const MeshTopology& topology, const Vertices& positions,
    const std::vector<SurfacePoint>& sources,
    const Eigen::MatrixXd& vertex_distances);

}  // namespace exclone::solve
