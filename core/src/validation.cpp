#include "exclone/core/validation.h"

#include <algorithm>
#include <sstream>

#include "exclone/core/geometry.h"

namespace exclone {
namespace {

// Number of fans around v: polygons incident to v are joined when they share
// an edge at v. A manifold vertex has exactly one fan.
int CountFans(const MeshTopology& topo, int v) {
  const IndexRange faces = topo.VertexFaces(VertexId(v));
  const int n = static_cast<int>(faces.size());
  if (n <= 1) return n;
  std::vector<int> parent(n);
  for (int i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // (other endpoint of an edge at v, local face index)
  std::vector<std::pair<int, int>> spokes;
  for (int i = 0; i < n; ++i) {
    const IndexRange poly = topo.FaceVertices(FaceId(faces[i]));
    const std::size_t k = poly.size();
    for (std::size_t j = 0; j < k; ++j) {
      if (poly[j] != v) continue;
      spokes.emplace_back(poly[(j + 1) % k], i);
      spokes.emplace_back(poly[(j + k - 1) % k], i);
    }
  }
  std::sort(spokes.begin(), spokes.end());
  for (std::size_t i = 1; i < spokes.size(); ++i) {
    if (spokes[i].first == spokes[i - 1].first)
      parent[find(spokes[i].second)] = find(spokes[i - 1].second);
  }
  int fans = 0;
  for (int i = 0; i < n; ++i) fans += find(i) == i;
  return fans;
}

template <typename T>
void AppendList(std::ostringstream& os, const char* what,
                const std::vector<T>& items) {
  os << what << ": " << items.size();
  if constexpr (std::is_same_v<T, int>) {
    if (!items.empty()) {
      os << " (first:";
      for (std::size_t i = 0; i < std::min<std::size_t>(5, items.size()); ++i)
        os << " " << items[i];
      os << ")";
    }
  } else {
    if (!items.empty()) {
      os << " (first:";
      for (std::size_t i = 0; i < std::min<std::size_t>(5, items.size()); ++i)
        os << " " << items[i].first << "-" << items[i].second;
      os << ")";
    }
  }
  os << "\n";
}

}  // namespace

bool ValidationReport::IsValid() const {
  return non_manifold_edges.empty() && non_manifold_vertices.empty() &&
         degenerate_faces.empty() && inconsistent_orientation_edges.empty() &&
         non_finite_vertices.empty() && num_faces > 0;
}

std::string ValidationReport::Summary() const {
  std::ostringstream os;
  os << "vertices: " << num_vertices << ", polygons: " << num_faces
     << ", triangles: " << num_triangles << ", components: " << num_components
     << ", boundary loops: " << num_boundary_loops << "\n";
  AppendList(os, "non-manifold edges", non_manifold_edges);
  AppendList(os, "non-manifold vertices", non_manifold_vertices);
  AppendList(os, "degenerate polygons (zero area)", degenerate_faces);
  AppendList(os, "polygons with one very short edge", short_edge_faces);
  os << "duplicated-vertex groups: " << duplicate_vertex_groups.size() << "\n";
  AppendList(os, "inconsistently oriented edges",
             inconsistent_orientation_edges);
  AppendList(os, "isolated vertices", isolated_vertices);
  AppendList(os, "non-finite vertices (NaN/Inf)", non_finite_vertices);
  os << "outward-facing area: " << 100.0 * outward_fraction << " %"
     << (SeemsInward() ? " (the mesh seems oriented inward)" : "") << "\n";
  os << (IsValid() ? "valid" : "NOT valid") << "\n";
  return os.str();
}

ValidationReport ValidateMesh(const MeshTopology& topology,
                              const Vertices& positions,
                              const ValidationOptions& options) {
  ValidationReport r;
  r.num_vertices = static_cast<int>(positions.rows());
  r.num_faces = topology.num_faces();
  r.num_triangles = topology.num_triangles();
  for (int v = 0; v < r.num_vertices; ++v)
    if (!positions.row(v).allFinite()) r.non_finite_vertices.push_back(v);
  if (topology.num_vertices() != r.num_vertices) {
    // Nothing below is meaningful with mismatched sizes; say so via counts.
    r.non_finite_vertices.push_back(-1);
    return r;
  }
  r.num_components = topology.ConnectedComponents(nullptr);
  r.num_boundary_loops = static_cast<int>(topology.BoundaryLoops().size());
  for (const Edge& e : topology.edges())
    if (e.num_faces > 2) r.non_manifold_edges.emplace_back(e.v0, e.v1);
  for (int v = 0; v < r.num_vertices; ++v)
    if (CountFans(topology, v) > 1) r.non_manifold_vertices.push_back(v);
  for (VertexId v : topology.IsolatedVertices())
    r.isolated_vertices.push_back(v.value());

  // Orientation: two polygons on a manifold edge must traverse it in opposite
  // directions; the same directed side twice means a flipped neighbour.
  std::vector<std::pair<int, int>> directed;
  for (int f = 0; f < topology.num_faces(); ++f) {
    const IndexRange poly = topology.FaceVertices(FaceId(f));
    const std::size_t k = poly.size();
    for (std::size_t j = 0; j < k; ++j)
      directed.emplace_back(poly[j], poly[(j + 1) % k]);
  }
  std::sort(directed.begin(), directed.end());
  for (std::size_t i = 1; i < directed.size(); ++i) {
    if (directed[i] != directed[i - 1]) continue;
    const int e = topology.FindEdge(directed[i].first, directed[i].second);
    if (e >= 0 && topology.edges()[e].num_faces == 2) {
      r.inconsistent_orientation_edges.emplace_back(
          std::min(directed[i].first, directed[i].second),
          std::max(directed[i].first, directed[i].second));
    }
  }

  if (r.non_finite_vertices.empty() && r.num_faces > 0) {
    const Eigen::VectorXd areas = FaceAreas(topology, positions);
    const double mean_area = areas.mean();
    for (int f = 0; f < r.num_faces; ++f) {
      if (!(areas[f] > options.min_relative_area * mean_area)) {
        r.degenerate_faces.push_back(f);
        continue;
      }
      const IndexRange poly = topology.FaceVertices(FaceId(f));
      const std::size_t k = poly.size();
      double lo = 1e300, hi = 0;
      for (std::size_t j = 0; j < k; ++j) {
        const double len =
            (positions.row(poly[j]) - positions.row(poly[(j + 1) % k])).norm();
        lo = std::min(lo, len);
        hi = std::max(hi, len);
      }
      if (lo < options.min_edge_ratio * hi) r.short_edge_faces.push_back(f);
    }
    r.outward_fraction = OutwardFacingFraction(topology, positions);
  }
  r.duplicate_vertex_groups =
      DuplicateVertexGroups(positions, options.duplicate_tolerance);
  return r;
}

}  // namespace exclone
