#include "shapes.h"

#include <array>
#include <cmath>
#include <map>

namespace exclone::test {

Mesh MakeCube() {
  Mesh m;
  m.positions.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.positions.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  // Vertex i = (x, y, z) bits; each quad CCW seen from outside.
  m.topology = MeshTopology::FromPolygons(8, {{0, 2, 3, 1},   // z = 0
                                              {4, 5, 7, 6},   // z = 1
                                              {0, 1, 5, 4},   // y = 0
                                              {2, 6, 7, 3},   // y = 1
                                              {0, 4, 6, 2},   // x = 0
                                              {1, 3, 7, 5}}); // x = 1
  return m;
}

Mesh MakeIcosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3> v = {{-1, t, 0}, {1, t, 0},  {-1, -t, 0}, {1, -t, 0},
                         {0, -1, t}, {0, 1, t},  {0, -1, -t}, {0, 1, -t},
                         {t, 0, -1}, {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<std::array<int, 3>> f = {
      {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
      {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
      {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
      {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      next.push_back({tri[0], a, c});
      next.push_back({tri[1], b, a});
      next.push_back({tri[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  Mesh m;
  m.positions.resize(static_cast<int>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.positions.row(i) = v[i];
  Triangles tris(static_cast<int>(f.size()), 3);
  for (std::size_t i = 0; i < f.size(); ++i)
    tris.row(i) << f[i][0], f[i][1], f[i][2];
  m.topology = MeshTopology::FromTriangles(static_cast<int>(v.size()), tris);
  return m;
}

Mesh MakeGrid(int n, int m) {
  Mesh g;
  g.positions.resize((n + 1) * (m + 1), 3);
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= n; ++i)
      g.positions.row(j * (n + 1) + i) << double(i) / n, double(j) / m, 0.0;
  std::vector<std::vector<int>> quads;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      quads.push_back({a, a + 1, a + n + 2, a + n + 1});
    }
  g.topology = MeshTopology::FromPolygons((n + 1) * (m + 1), quads);
  return g;
}

Mesh WithOctahedra(const Mesh& mesh, const std::vector<Octahedron>& octahedra) {
  const int n = mesh.num_vertices();
  std::vector<std::vector<int>> polygons;
  for (int f = 0; f < mesh.topology.num_faces(); ++f) {
    const IndexRange face = mesh.topology.FaceVertices(FaceId(f));
    polygons.emplace_back(face.begin(), face.end());
  }
  Mesh out;
  out.positions.resize(n + 6 * static_cast<Eigen::Index>(octahedra.size()), 3);
  out.positions.topRows(n) = mesh.positions;
  // Outward with a right-handed frame: (+a0, +a1, +a2) is counter-clockwise.
  const int tris[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                          {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (std::size_t k = 0; k < octahedra.size(); ++k) {
    const Octahedron& o = octahedra[k];
    const int first = n + 6 * static_cast<int>(k);
    for (int i = 0; i < 6; ++i) {
      const double sign = i % 2 == 0 ? 1.0 : -1.0;
      out.positions.row(first + i) =
          (o.centre + sign * o.radius * o.axes.col(i / 2)).transpose();
    }
    for (const auto& t : tris) polygons.push_back({first + t[0], first + t[1], first + t[2]});
  }
  out.topology = MeshTopology::FromPolygons(static_cast<int>(out.positions.rows()), polygons);
  return out;
}

}  // namespace exclone::test
