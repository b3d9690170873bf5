// Small meshes with known answers for tests (after pmp's tests/helpers.h).
#pragma once

#include <vector>

#include "exclone/core/mesh_topology.h"

namespace exclone::test {

/// Axis-aligned cube [0,1]³ as 6 outward CCW quads (8 vertices).
Mesh MakeCube();
/// Unit icosphere (radius 1, centred at 0), `subdivisions` Loop-style
/// midpoint refinements projected to the sphere; outward triangles.
Mesh MakeIcosphere(int subdivisions);
/// n×m grid of quads in the z = 0 plane spanning [0,1]², normals +Z.
Mesh MakeGrid(int n, int m);

/// A closed octahedron added to a mesh as a part of its own (an eyeball or
/// a tooth in the tests of several-part meshes).
struct Octahedron {
  Vec3 centre = Vec3::Zero();
  double radius = 1;
  /// Columns: the directions of vertices 0/1 (±), 2/3, 4/5; orthonormal
  /// and right-handed.
  Mat3 axes = Mat3::Identity();
};
/// `mesh` with the octahedra appended after its vertices and polygons:
/// octahedron k has vertices #V + 6k … #V + 6k + 5 (centre ± radius·axes
/// column 0, 1, 2) and 8 outward triangles.
Mesh WithOctahedra(const Mesh& mesh, const std::vector<Octahedron>& octahedra);

}  // namespace exclone::test
