// Small meshes with known answers for tests (after pmp's tests/helpers.h).
#pragma once

#include "exclone/core/mesh_topology.h"

namespace exclone::test {

/// Axis-aligned cube [0,1]³ as 6 outward CCW quads (8 vertices).
Mesh MakeCube();
/// Unit icosphere (radius 1, centred at 0), `subdivisions` Loop-style
/// midpoint refinements projected to the sphere; outward triangles.
Mesh MakeIcosphere(int subdivisions);
/// n×m grid of quads in the z = 0 plane spanning [0,1]², normals +Z.
Mesh MakeGrid(int n, int m);

}  // namespace exclone::test
