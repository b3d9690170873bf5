#include "exclone/core/mesh_parts.h"

#include <algorithm>

namespace exclone {

std::vector<std::vector<int>> MeshParts(const MeshTopology& topology) {
  std::vector<int> label;
  const int n = topology.ConnectedComponents(&label);
  std::vector<std::vector<int>> parts(n);
  for (int v = 0; v < topology.num_vertices(); ++v) {
    if (topology.VertexFaces(VertexId(v)).size() > 0) parts[label[v]].push_back(v);
  }
  parts.erase(std::remove_if(parts.begin(), parts.end(),
                             [](const std::vector<int>& p) { return p.empty(); }),
              parts.end());
  // Vertices were visited in increasing order, so each list is sorted and
  // its front is its lowest id.
  std::stable_sort(parts.begin(), parts.end(),
                   [](const std::vector<int>& a, const std::vector<int>& b) {
                     if (a.size() != b.size()) return a.size() > b.size();
                     return a.front() < b.front();
                   });
  return parts;
}

MeshTopology PartTopology(const MeshTopology& topology, const std::vector<int>& part) {
  std::vector<char> in(topology.num_vertices(), 0);
  for (int v : part) in[v] = 1;
  std::vector<int> offsets{0}, indices;
  for (int f = 0; f < topology.num_faces(); ++f) {
    const IndexRange face = topology.FaceVertices(FaceId(f));
    // A connected part holds all of a polygon's vertices or none.
    if (!in[*face.begin()]) continue;
    indices.insert(indices.end(), face.begin(), face.end());
    offsets.push_back(static_cast<int>(indices.size()));
  }
  return MeshTopology(topology.num_vertices(), std::move(offsets), std::move(indices));
}

PartMesh ExtractPart(const Mesh& mesh, const std::vector<int>& part) {
  PartMesh out;
  out.vertex_of = part;
  std::vector<int> new_id(mesh.num_vertices(), -1);
  out.mesh.positions.resize(static_cast<Eigen::Index>(part.size()), 3);
  for (std::size_t i = 0; i < part.size(); ++i) {
    new_id[part[i]] = static_cast<int>(i);
    out.mesh.positions.row(i) = mesh.positions.row(part[i]);
  }
  std::vector<int> offsets{0}, indices;
  for (int f = 0; f < mesh.topology.num_faces(); ++f) {
    const IndexRange face = mesh.topology.FaceVertices(FaceId(f));
    if (new_id[*face.begin()] < 0) continue;
    for (int v : face) indices.push_back(new_id[v]);
    offsets.push_back(static_cast<int>(indices.size()));
    out.face_of.push_back(f);
  }
  out.mesh.topology = MeshTopology(static_cast<int>(part.size()), std::move(offsets),
                                   std::move(indices));
  return out;
}

TriangleId WholeMeshTriangle(const PartMesh& part, const MeshTopology& whole,
                             TriangleId t) {
  const FaceId f = part.mesh.topology.TriangleFace(t);
  const int k = t.value() - part.mesh.topology.FaceFirstTriangle(f).value();
  return TriangleId(whole.FaceFirstTriangle(FaceId(part.face_of[f.value()])).value() + k);
}

}  // namespace exclone
