#include "exclone/core/mesh_topology.h"

#include <algorithm>
#include <numeric>
#include <sstream>

#include "exclone/core/errors.h"

namespace exclone {

MeshTopology::MeshTopology(int num_vertices, std::vector<int> offsets,
                           std::vector<int> indices)
    : num_vertices_(num_vertices),
      offsets_(std::move(offsets)),
      indices_(std::move(indices)) {
  if (num_vertices_ < 0) throw InvalidInputError("negative vertex count");
  if (offsets_.empty() || offsets_.front() != 0 ||
      offsets_.back() != static_cast<int>(indices_.size())) {
    throw InvalidInputError("polygon offsets do not match the index list");
  }
  for (int f = 0; f + 1 < static_cast<int>(offsets_.size()); ++f) {
    const int n = offsets_[f + 1] - offsets_[f];
    if (n < 3) {
      std::ostringstream os;
      os << "polygon " << f << " has " << n << " vertices (at least 3 needed)";
      throw InvalidInputError(os.str());
    }
    for (int k = offsets_[f]; k < offsets_[f + 1]; ++k) {
      const int v = indices_[k];
      if (v < 0 || v >= num_vertices_) {
        std::ostringstream os;
        os << "polygon " << f << " uses vertex " << v << " of "
           << num_vertices_;
        throw InvalidInputError(os.str());
      }
      for (int j = offsets_[f]; j < k; ++j) {
        if (indices_[j] == v) {
          std::ostringstream os;
          os << "polygon " << f << " repeats vertex " << v;
          throw InvalidInputError(os.str());
        }
      }
    }
  }
  BuildDerived();
}

MeshTopology MeshTopology::FromPolygons(
    int num_vertices, const std::vector<std::vector<int>>& polys) {
  std::vector<int> offsets{0}, indices;
  for (const auto& p : polys) {
    indices.insert(indices.end(), p.begin(), p.end());
    offsets.push_back(static_cast<int>(indices.size()));
  }
  return MeshTopology(num_vertices, std::move(offsets), std::move(indices));
}

MeshTopology MeshTopology::FromTriangles(int num_vertices,
                                         const Triangles& tris) {
  std::vector<int> offsets(tris.rows() + 1), indices(tris.size());
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    offsets[t + 1] = static_cast<int>(3 * (t + 1));
    for (int k = 0; k < 3; ++k) indices[3 * t + k] = tris(t, k);
  }
  return MeshTopology(num_vertices, std::move(offsets), std::move(indices));
}

void MeshTopology::BuildDerived() {
  const int nf = num_faces();
  const int nv = num_vertices_;
  // Fan triangulation: polygon f with n corners gives n-2 triangles, so the
  // first triangle of f is offsets_[f] - 2f (FaceFirstTriangle relies on it).
  const int nt = static_cast<int>(indices_.size()) - 2 * nf;
  triangles_.resize(nt, 3);
  triangle_face_.resize(nt);
  int t = 0;
  for (int f = 0; f < nf; ++f) {
    const int b = offsets_[f];
    for (int k = b + 1; k + 1 < offsets_[f + 1]; ++k, ++t) {
      triangles_.row(t) << indices_[b], indices_[k], indices_[k + 1];
      triangle_face_[t] = f;
    }
  }

  // Vertex -> faces (CSR by counting sort).
  vf_offsets_.assign(nv + 1, 0);
  for (int v : indices_) ++vf_offsets_[v + 1];
  std::partial_sum(vf_offsets_.begin(), vf_offsets_.end(), vf_offsets_.begin());
  vf_indices_.resize(indices_.size());
  {
    std::vector<int> fill(vf_offsets_.begin(), vf_offsets_.end() - 1);
    for (int f = 0; f < nf; ++f)
      for (int k = offsets_[f]; k < offsets_[f + 1]; ++k)
        vf_indices_[fill[indices_[k]]++] = f;
  }

  // Edges: collect (min, max) pairs of every polygon side, sort, count.
  std::vector<std::pair<int, int>> sides;
  sides.reserve(indices_.size());
  for (int f = 0; f < nf; ++f) {
    const int b = offsets_[f], e = offsets_[f + 1];
    for (int k = b; k < e; ++k) {
      const int a = indices_[k], c = indices_[k + 1 < e ? k + 1 : b];
      sides.emplace_back(std::min(a, c), std::max(a, c));
    }
  }
  std::sort(sides.begin(), sides.end());
  edges_.clear();
  for (std::size_t i = 0; i < sides.size();) {
    std::size_t j = i;
    while (j < sides.size() && sides[j] == sides[i]) ++j;
    edges_.push_back({sides[i].first, sides[i].second, static_cast<int>(j - i)});
    i = j;
  }

  // Vertex -> vertex from the edges.
  vv_offsets_.assign(nv + 1, 0);
  for (const Edge& e : edges_) {
    ++vv_offsets_[e.v0 + 1];
    ++vv_offsets_[e.v1 + 1];
  }
  std::partial_sum(vv_offsets_.begin(), vv_offsets_.end(), vv_offsets_.begin());
  vv_indices_.resize(2 * edges_.size());
  {
    std::vector<int> fill(vv_offsets_.begin(), vv_offsets_.end() - 1);
    for (const Edge& e : edges_) {
      vv_indices_[fill[e.v0]++] = e.v1;
      vv_indices_[fill[e.v1]++] = e.v0;
    }
  }
}

int MeshTopology::FindEdge(int a, int b) const {
  const Edge key{std::min(a, b), std::max(a, b), 0};
  auto it = std::lower_bound(edges_.begin(), edges_.end(), key,
                             [](const Edge& x, const Edge& y) {
                               return x.v0 != y.v0 ? x.v0 < y.v0 : x.v1 < y.v1;
                             });
  if (it != edges_.end() && it->v0 == key.v0 && it->v1 == key.v1)
    return static_cast<int>(it - edges_.begin());
  return -1;
}

std::vector<char> MeshTopology::BoundaryVertexMask() const {
  std::vector<char> mask(static_cast<std::size_t>(num_vertices_), 0);
  for (const Edge& e : edges_) {
    if (e.num_faces == 1) mask[e.v0] = mask[e.v1] = 1;
  }
  return mask;
}

std::vector<std::vector<VertexId>> MeshTopology::BoundaryLoops() const {
  // Directed boundary half-edges a->b as the polygons traverse them.
  std::vector<int> next_offsets(num_vertices_ + 1, 0);
  std::vector<std::pair<int, int>> directed;
  for (int f = 0; f < num_faces(); ++f) {
    const int b = offsets_[f], e = offsets_[f + 1];
    for (int k = b; k < e; ++k) {
      const int a = indices_[k], c = indices_[k + 1 < e ? k + 1 : b];
      const int ei = FindEdge(a, c);
      if (ei >= 0 && edges_[ei].num_faces == 1) directed.emplace_back(a, c);
    }
  }
  std::sort(directed.begin(), directed.end());
  std::vector<char> used(directed.size(), 0);
  auto find_from = [&](int a) -> int {
    auto it = std::lower_bound(directed.begin(), directed.end(),
                               std::make_pair(a, -1));
    for (; it != directed.end() && it->first == a; ++it) {
      const auto i = static_cast<std::size_t>(it - directed.begin());
      if (!used[i]) return static_cast<int>(i);
    }
    return -1;
  };
  std::vector<std::vector<VertexId>> loops;
  for (std::size_t start = 0; start < directed.size(); ++start) {
    if (used[start]) continue;
    std::vector<VertexId> loop;
    int i = static_cast<int>(start);
    const int first = directed[start].first;
    while (i >= 0) {
      used[i] = 1;
      loop.push_back(VertexId(directed[i].first));
      const int b = directed[i].second;
      if (b == first) break;
      i = find_from(b);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

int MeshTopology::ConnectedComponents(std::vector<int>* vertex_component) const {
  std::vector<int> label(num_vertices_, -1);
  std::vector<int> stack;
  int count = 0;
  for (int s = 0; s < num_vertices_; ++s) {
    if (label[s] >= 0) continue;
    label[s] = count;
    stack.push_back(s);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int w : VertexNeighbors(VertexId(v))) {
        if (label[w] < 0) {
          label[w] = count;
          stack.push_back(w);
        }
      }
    }
    ++count;
  }
  if (vertex_component) *vertex_component = std::move(label);
  return count;
}

std::vector<VertexId> MeshTopology::IsolatedVertices() const {
  std::vector<VertexId> out;
  for (int v = 0; v < num_vertices_; ++v)
    if (vf_offsets_[v] == vf_offsets_[v + 1]) out.push_back(VertexId(v));
  return out;
}

MeshTopology ReversedWinding(const MeshTopology& topology) {
  std::vector<int> offsets(static_cast<std::size_t>(topology.num_faces()) + 1, 0);
  std::vector<int> indices;
  indices.reserve(static_cast<std::size_t>(topology.num_triangles()) +
                  2 * static_cast<std::size_t>(topology.num_faces()));
  for (int f = 0; f < topology.num_faces(); ++f) {
    const IndexRange c = topology.FaceVertices(FaceId(f));
    indices.push_back(c[0]);
    for (std::size_t k = c.size() - 1; k >= 1; --k) indices.push_back(c[k]);
    offsets[static_cast<std::size_t>(f) + 1] = static_cast<int>(indices.size());
  }
  return MeshTopology(topology.num_vertices(), std::move(offsets), std::move(indices));
}

SurfacePoint ReversedWindingPoint(const MeshTopology& topology,
                                  const SurfacePoint& point) {
  // Fan triangle k of polygon (v0 … v_{n−1}) is (v0, v_{k+1}, v_{k+2}); of
  // the reversed polygon, triangle n−3−k is (v0, v_{k+2}, v_{k+1}).
  const FaceId f = topology.TriangleFace(point.triangle);
  const int first = topology.FaceFirstTriangle(f).value();
  const int k = point.triangle.value() - first;
  SurfacePoint out;
  out.triangle = TriangleId(first + topology.FaceSize(f) - 3 - k);
  out.barycentric = Vec3(point.barycentric[0], point.barycentric[2], point.barycentric[1]);
  return out;
}

Vec3 Evaluate(const MeshTopology& topology, const Vertices& positions,
              const SurfacePoint& point) {
  const auto tri = topology.triangles().row(point.triangle.value());
  return point.barycentric[0] * positions.row(tri[0]).transpose() +
         point.barycentric[1] * positions.row(tri[1]).transpose() +
         point.barycentric[2] * positions.row(tri[2]).transpose();
}

}  // namespace exclone
