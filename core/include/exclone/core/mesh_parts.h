// The connected parts of a mesh (a head with eyeballs, teeth or lashes in
// one file), and one part taken out as a mesh of its own. Topology only:
// vertex ids, polygons, triangle ids of the fan triangulation.
#pragma once

#include <vector>

#include "exclone/core/mesh_topology.h"

namespace exclone {

/// The connected parts of a mesh (through polygons), each a sorted list of
/// vertex ids, largest first (equal sizes: the one with the lowest vertex
/// id first). Vertices used by no polygon belong to no part.
std::vector<std::vector<int>> MeshParts(const MeshTopology& topology);

/// The polygons of `topology` whose vertices are all in `part` (a sorted
/// vertex list of MeshParts), over the same vertex ids (#V unchanged; the
/// other vertices become isolated).
MeshTopology PartTopology(const MeshTopology& topology,
                          const std::vector<int>& part);

/// One part as a mesh of its own: vertex k is vertex vertex_of[k] of the
/// whole mesh (the part's sorted list), polygon f is its polygon face_of[f]
/// (same corner order, so the same fan triangulation).
struct PartMesh {
  Mesh mesh;
  std::vector<int> vertex_of;
  std::vector<int> face_of;
};
/// \pre part is a sorted vertex list of MeshParts(mesh.topology).
PartMesh ExtractPart(const Mesh& mesh, const std::vector<int>& part);
/// The whole mesh's triangle for triangle t of part.mesh's triangulation.
TriangleId WholeMeshTriangle(const PartMesh& part, const MeshTopology& whole,
                             TriangleId t);

}  // namespace exclone
