#include "exclone/solve/surface_distance.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <queue>
#include <utility>

#include "exclone/core/errors.h"

namespace exclone::solve {
namespace {

void CheckSource(const MeshTopology& topology, const SurfacePoint& p, int i) {
  if (!p.triangle.is_valid() || p.triangle.value() >= topology.num_triangles()) {
    throw InvalidInputError("surface distance: source " + std::to_string(i) +
                            " has triangle " +
                            std::to_string(p.triangle.value()) +
                            " outside the mesh's " +
                            std::to_string(topology.num_triangles()) +
                            " triangles");
  }
}

// The graph Dijkstra walks: every pair of vertices of a polygon (polygon
// edges and, for quads and n-gons, their diagonals), so on a quad grid
// paths may cut across cells (8-neighbour metric, ≤ 8 % longer than the
// straight line) instead of the 41 % of a Manhattan walk along the edges.
struct Graph {
  std::vector<int> offsets;
  std::vector<int> neighbours;
  std::vector<double> lengths;
};

Graph BuildGraph(const MeshTopology& topology, const Vertices& positions) {
  const int nv = topology.num_vertices();
  std::vector<std::vector<int>> adj(nv);
  for (int f = 0; f < topology.num_faces(); ++f) {
    const IndexRange poly = topology.FaceVertices(FaceId(f));
    for (std::size_t a = 0; a < poly.size(); ++a) {
      for (std::size_t b = a + 1; b < poly.size(); ++b) {
        adj[poly[a]].push_back(poly[b]);
        adj[poly[b]].push_back(poly[a]);
      }
    }
  }
  Graph g;
  g.offsets.assign(nv + 1, 0);
  for (int v = 0; v < nv; ++v) {
    std::sort(adj[v].begin(), adj[v].end());
    adj[v].erase(std::unique(adj[v].begin(), adj[v].end()), adj[v].end());
    g.offsets[v + 1] = g.offsets[v] + static_cast<int>(adj[v].size());
  }
  g.neighbours.reserve(g.offsets[nv]);
  g.lengths.reserve(g.offsets[nv]);
  for (int v = 0; v < nv; ++v) {
    for (int w : adj[v]) {
      g.neighbours.push_back(w);
      g.lengths.push_back((positions.row(v) - positions.row(w)).norm());
    }
  }
  return g;
}

// One Dijkstra run over the graph. `dist` holds the seeds on entry.
void Dijkstra(const Graph& g, double max_distance, std::vector<double>& dist) {
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (int v = 0; v < static_cast<int>(dist.size()); ++v) {
    if (std::isfinite(dist[v])) queue.emplace(dist[v], v);
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;  // stale entry
    for (int k = g.offsets[v]; k < g.offsets[v + 1]; ++k) {
      const int w = g.neighbours[k];
      const double nd = d + g.lengths[k];
      if (nd < dist[w] && nd <= max_distance) {
        dist[w] = nd;
        queue.emplace(nd, w);
      }
    }
  }
}

}  // namespace

Eigen::MatrixXd SurfaceDistancesToVertices(
    const MeshTopology& topology, const Vertices& positions,
    const std::vector<SurfacePoint>& sources, double max_distance) {
  if (!positions.allFinite()) {
    throw InvalidInputError("surface distance: non-finite vertex positions");
  }
  const int nv = static_cast<int>(positions.rows());
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd out(nv, static_cast<int>(sources.size()));
  std::vector<double> dist(nv);
  const Graph graph = BuildGraph(topology, positions);
  for (std::size_t s = 0; s < sources.size(); ++s) {
    CheckSource(topology, sources[s], static_cast<int>(s));
    std::fill(dist.begin(), dist.end(), inf);
    const Vec3 p = Evaluate(topology, positions, sources[s]);
    for (int c = 0; c < 3; ++c) {
      const int v = topology.triangles()(sources[s].triangle.value(), c);
      dist[v] = std::min(dist[v], (positions.row(v).transpose() - p).norm());
    }
    Dijkstra(graph, max_distance, dist);
    for (int v = 0; v < nv; ++v) out(v, static_cast<int>(s)) = dist[v];
  }
  return out;
}

Eigen::MatrixXd SurfaceDistancesBetween(
    const MeshTopology& topology, const Vertices& positions,
    const std::vector<SurfacePoint>& sources,
    const Eigen::MatrixXd& vertex_distances) {
  const int n = static_cast<int>(sources.size());
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(
      n, n, std::numeric_limits<double>::infinity());
  for (int j = 0; j < n; ++j) {
    CheckSource(topology, sources[j], j);
    const Vec3 pj = Evaluate(topology, positions, sources[j]);
    for (int c = 0; c < 3; ++c) {
      const int v = topology.triangles()(sources[j].triangle.value(), c);
      const double to_corner = (positions.row(v).transpose() - pj).norm();
      for (int i = 0; i < n; ++i) {
        d(i, j) = std::min(d(i, j), vertex_distances(v, i) + to_corner);
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    d(i, i) = 0;
    for (int j = i + 1; j < n; ++j) {
      const double m = std::min(d(i, j), d(j, i));
      d(i, j) = d(j, i) = m;
    }
  }
  return d;
}

}  // namespace exclone::solve
