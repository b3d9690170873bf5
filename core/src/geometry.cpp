#include "exclone/core/geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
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
  // Hash every vertex into a grid of cell size 2·tolerance and compare with
  // the 27 neighbouring cells; union-find joins chains of near points.
  const double cell = std::max(2.0 * tolerance, 1e-12);
  struct KeyHash {
    std::size_t operator()(const std::array<long long, 3>& k) const {
      return std::size_t(k[0] * 73856093LL ^ k[1] * 19349663LL ^
                         k[2] * 83492791LL);
    }
  };
  std::unordered_map<std::array<long long, 3>, std::vector<int>, KeyHash> grid;
  const int n = static_cast<int>(positions.rows());
  grid.reserve(n);
  auto key_of = [&](int i) {
    std::array<long long, 3> k;
    for (int d = 0; d < 3; ++d)
      k[d] = static_cast<long long>(std::floor(positions(i, d) / cell));
    return k;
  };
  std::vector<int> parent(n);
  for (int i = 0; i < n; ++i) parent[i] = i;
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  const double tol2 = tolerance * tolerance;
  for (int i = 0; i < n; ++i) {
    if (!positions.row(i).allFinite()) continue;
    const auto k = key_of(i);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == grid.end()) continue;
          for (int j : it->second) {
            if ((positions.row(i) - positions.row(j)).squaredNorm() <= tol2)
              parent[find(i)] = find(j);
          }
        }
    grid[k].push_back(i);
  }
  std::unordered_map<int, std::vector<VertexId>> groups;
  for (int i = 0; i < n; ++i) {
    groups[find(i)].push_back(VertexId(i));
  }
  std::vector<std::vector<VertexId>> out;
  for (auto& [root, members] : groups) {
    if (members.size() >= 2) out.push_back(std::move(members));
  }
  std::sort(out.begin(), out.end(),
            [](const auto& a, const auto& b) { return a[0] < b[0]; });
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

}  // namespace exclone
