#include "exclone/core/geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace exclone {
namespace {

Vec3 Row(const Vertices& p, int i) { return p.row(i).transpose(); }

}  // namespace

Vertices FaceAreaVectors(const MeshTopology& topology,
                         const Vertices& positions) {
  Vertices out(topology.num_faces(), 3);
  for (int f = 0; f < topology.num_faces(); ++f) {
    // Newell's method: exact for planar polygons, a robust average normal
    // for slightly warped quads.
    const IndexRange poly = topology.FaceVertices(FaceId(f));
    Vec3 n = Vec3::Zero();
    const std::size_t k = poly.size();
    for (std::size_t i = 0; i < k; ++i) {
      n += Row(positions, poly[i]).cross(Row(positions, poly[(i + 1) % k]));
    }
    out.row(f) = n.transpose();
  }
  return out;
}

Vertices FaceNormals(const MeshTopology& topology, const Vertices& positions) {
  Vertices n = FaceAreaVectors(topology, positions);
  for (Eigen::Index f = 0; f < n.rows(); ++f) {
    const double len = n.row(f).norm();
    if (len > 0) n.row(f) /= len;
  }
  return n;
}

Eigen::VectorXd FaceAreas(const MeshTopology& topology,
                          const Vertices& positions) {
  return 0.5 * FaceAreaVectors(topology, positions).rowwise().norm();
}

Vertices VertexNormals(const MeshTopology& topology, const Vertices& positions) {
  const Vertices fa = FaceAreaVectors(topology, positions);
  Vertices n = Vertices::Zero(topology.num_vertices(), 3);
  for (int f = 0; f < topology.num_faces(); ++f) {
    for (int v : topology.FaceVertices(FaceId(f))) n.row(v) += fa.row(f);
  }
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
  }
  return n;
}

Vertices TriangleNormals(const MeshTopology& topology,
                         const Vertices& positions) {
  const Triangles& t = topology.triangles();
  Vertices n(t.rows(), 3);
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    const Vec3 a = Row(positions, t(i, 0));
    Vec3 c = (Row(positions, t(i, 1)) - a).cross(Row(positions, t(i, 2)) - a);
    const double len = c.norm();
    if (len > 0) c /= len;
    n.row(i) = c.transpose();
  }
  return n;
}

double SurfaceArea(const MeshTopology& topology, const Vertices& positions) {
  return FaceAreas(topology, positions).sum();
}

Box3 BoundingBox(const Vertices& positions) {
  Box3 box;
  for (Eigen::Index i = 0; i < positions.rows(); ++i)
    box.extend(positions.row(i).transpose());
  return box;
}

Box3 BoundingBox(const Vertices& positions, const std::vector<int>& vertices) {
  Box3 box;
  for (int v : vertices) box.extend(positions.row(v).transpose());
  return box;
}

Vec3 Centroid(const Vertices& positions) {
  if (positions.rows() == 0) return Vec3::Zero();
  return positions.colwise().mean().transpose();
}

std::vector<std::vector<VertexId>> DuplicateVertexGroups(
    const Vertices& positions, double tolerance) {
  // Grid of cell size 2·tolerance: a point within `tolerance` of p lies in
  // p's cell or, per axis, in the neighbour on the side of the cell p is
  // nearer to, so 2×2×2 cells are searched, not 27. The cells live in one
  // open-addressing table (key → first point, points chained through
  // `next`), so there is no allocation per point; union-find joins chains
  // of near points.
  const double cell = std::max(2.0 * tolerance, 1e-12);
  const int n = static_cast<int>(positions.rows());
  using Key = std::array<long long, 3>;
  std::size_t capacity = 16;
  while (capacity < 2 * static_cast<std::size_t>(n)) capacity *= 2;
  std::vector<Key> keys(capacity);
  std::vector<int> head(capacity, -1);  // -1: empty slot
  std::vector<int> next(n, -1);
  auto slot_of = [&](const Key& k) {
    std::size_t h = static_cast<std::size_t>(k[0]) * 0x9E3779B97F4A7C15ull ^
                    static_cast<std::size_t>(k[1]) * 0xC2B2AE3D27D4EB4Full ^
                    static_cast<std::size_t>(k[2]) * 0x165667B19E3779F9ull;
    h ^= h >> 29;
    std::size_t i = h & (capacity - 1);
    while (head[i] != -1 && keys[i] != k) i = (i + 1) & (capacity - 1);
    return i;
  };
  std::vector<int> parent(n);
  for (int i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // Coordinates beyond this many cells from the origin cannot be keyed
  // exactly in a long long; such points (absurd for a mesh) are skipped
  // like non-finite ones.
  const double max_cells = 4.0e18;
  const double tol2 = tolerance * tolerance;
  for (int i = 0; i < n; ++i) {
    if (!positions.row(i).allFinite()) continue;
    Key k;
    Key side;
    bool keyable = true;
    for (int d = 0; d < 3; ++d) {
      const double c = positions(i, d) / cell;
      if (!(std::abs(c) < max_cells)) keyable = false;
      const double f = std::floor(c);
      k[d] = static_cast<long long>(f);
      side[d] = c - f < 0.5 ? -1 : 1;
    }
    if (!keyable) continue;
    for (int m = 0; m < 8; ++m) {
      const Key q = {k[0] + ((m & 1) ? side[0] : 0),
                     k[1] + ((m & 2) ? side[1] : 0),
                     k[2] + ((m & 4) ? side[2] : 0)};
      const std::size_t s = slot_of(q);
      for (int j = head[s]; j != -1; j = next[j]) {
        if ((positions.row(i) - positions.row(j)).squaredNorm() <= tol2)
          parent[find(i)] = find(j);
      }
    }
    const std::size_t s = slot_of(k);
    keys[s] = k;
    next[i] = head[s];
    head[s] = i;
  }
  // Groups in order of their smallest id, members sorted; single points
  // (nearly all of them) get no vector.
  std::vector<int> count(n, 0);
  for (int i = 0; i < n; ++i) ++count[find(i)];
  std::vector<int> group_of_root(n, -1);
  std::vector<std::vector<VertexId>> out;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (count[r] < 2) continue;
    if (group_of_root[r] < 0) {
      group_of_root[r] = static_cast<int>(out.size());
      out.emplace_back();
      out.back().reserve(count[r]);
    }
    out[group_of_root[r]].push_back(VertexId(i));
  }
  return out;
}

double SignedVolume(const MeshTopology& topology, const Vertices& positions) {
  const Triangles& t = topology.triangles();
  double v = 0;
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    v += Row(positions, t(i, 0))
             .dot(Row(positions, t(i, 1)).cross(Row(positions, t(i, 2))));
  }
  return v / 6.0;
}

double OutwardFacingFraction(const MeshTopology& topology,
                             const Vertices& positions) {
  const Vec3 c = Centroid(positions);
  const Vertices fa = FaceAreaVectors(topology, positions);
  double out = 0, total = 0;
  for (int f = 0; f < topology.num_faces(); ++f) {
    const IndexRange poly = topology.FaceVertices(FaceId(f));
    Vec3 fc = Vec3::Zero();
    for (int v : poly) fc += Row(positions, v);
    fc /= static_cast<double>(poly.size());
    const double area = fa.row(f).norm();
    if (!(area > 0)) continue;
    total += area;
    if (fa.row(f).dot((fc - c).transpose()) > 0) out += area;
  }
  return total > 0 ? out / total : 1.0;
}

Mesh SubdivideMidpoint(const Mesh& mesh) {
  const Triangles& tris = mesh.topology.triangles();
  const Eigen::Index n = mesh.positions.rows();
  // Edge (lo, hi) -> midpoint id; the key packs both ids in 64 bits.
  std::unordered_map<std::uint64_t, int> midpoint;
  midpoint.reserve(static_cast<std::size_t>(2 * tris.rows()));
  std::vector<Vec3> added;
  auto mid = [&](int a, int b) {
    const auto [lo, hi] = std::minmax(a, b);
    const std::uint64_t key =
        (static_cast<std::uint64_t>(lo) << 32) | static_cast<std::uint32_t>(hi);
    const auto [it, inserted] =
        midpoint.emplace(key, static_cast<int>(n + added.size()));
    if (inserted) added.push_back(0.5 * (Row(mesh.positions, a) +
                                         Row(mesh.positions, b)));
    return it->second;
  };
  Triangles out(4 * tris.rows(), 3);
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const int a = tris(t, 0), b = tris(t, 1), c = tris(t, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.row(4 * t) << a, ab, ca;
    out.row(4 * t + 1) << ab, b, bc;
    out.row(4 * t + 2) << ca, bc, c;
    out.row(4 * t + 3) << ab, bc, ca;
  }
  Mesh result;
  result.positions.resize(n + static_cast<Eigen::Index>(added.size()), 3);
  result.positions.topRows(n) = mesh.positions;
  for (std::size_t i = 0; i < added.size(); ++i) {
    result.positions.row(n + static_cast<Eigen::Index>(i)) =
        added[i].transpose();
  }
  result.topology = MeshTopology::FromTriangles(
      static_cast<int>(result.positions.rows()), out);
  return result;
}

}  // namespace exclone
