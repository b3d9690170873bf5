#include "test_heads.h"

#include <cmath>
#include <cstdlib>
#include <random>

#include <nlohmann/json.hpp>

namespace exclone::test {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

Vec3 TestHeadPoint(double theta, double phi, double ax, double ay, double az) {
  const Vec3 dir(std::sin(theta) * std::sin(phi), std::cos(theta),
                 std::sin(theta) * std::cos(phi));
  // A nose: radial bump around θ = 70°, φ = 0.
  const double dt = theta - 70.0 * kPi / 180.0, dp = phi;
  const double bump = 1.0 + 0.25 * std::exp(-(dt * dt + dp * dp) / 0.04);
  return Vec3(ax * dir.x(), ay * dir.y(), az * dir.z()) * bump;
}

int TestHead::Id(int i, int j) const {
  return 1 + (i - 1) * sectors + ((j % sectors) + sectors) % sectors;
}
int TestHead::SignedSector(int j) const {
  int s = ((j % sectors) + sectors) % sectors;
  return s > sectors / 2 ? s - sectors : s;
}

int TestHead::LipSide(int v) const {
  if (v >= num_original_vertices) return -1;  // a lower-lip copy
  if (v == 0 || v == num_original_vertices - 1) return 0;
  const int i = 1 + (v - 1) / sectors, j = (v - 1) % sectors;
  if (std::abs(SignedSector(j)) > mouth_half_width - 1) return 0;
  if (i >= mouth_ring - 1 && i <= mouth_ring) return 1;
  if (i > mouth_ring && i <= mouth_ring + 2) return -1;
  return 0;
}

TestHead MakeTestHead(int nu, int nv, bool mouth, int half, double ax,
                      double ay, double az) {
  TestHead h;
  h.rings = nu;
  h.sectors = nv;
  h.mouth_half_width = half;
  const int n_grid = 2 + (nu - 1) * nv;
  std::vector<Vec3> p(n_grid);
  p[0] = Vec3(0, ay, 0);
  p[n_grid - 1] = Vec3(0, -ay, 0);
  for (int i = 1; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      // φ centred so that sector 0 is the front.
      p[h.Id(i, j)] = TestHeadPoint(kPi * i / nu, 2 * kPi * j / nv, ax, ay, az);
    }
  }
  h.num_original_vertices = n_grid;
  std::vector<int> dup(n_grid, -1);
  if (mouth) {
    h.mouth_ring = nu / 2;
    for (int j = -half + 1; j <= half - 1; ++j) {
      const int v = h.Id(h.mouth_ring, j);
      dup[v] = static_cast<int>(p.size());
      p.push_back(p[v]);
    }
  }
  std::vector<std::vector<int>> polys;
  auto below = [&](int v, int ring_of_triangle_top) {
    // Triangles of the band under the mouth ring use the copies.
    return (ring_of_triangle_top == h.mouth_ring && dup[v] >= 0) ? dup[v] : v;
  };
  for (int j = 0; j < nv; ++j) {
    polys.push_back({0, h.Id(1, j), h.Id(1, j + 1)});
    polys.push_back({n_grid - 1, h.Id(nu - 1, j + 1), h.Id(nu - 1, j)});
  }
  for (int i = 1; i < nu - 1; ++i) {
    for (int j = 0; j < nv; ++j) {
      const int a = below(h.Id(i, j), i), b = below(h.Id(i, j + 1), i);
      const int c = h.Id(i + 1, j + 1), d = h.Id(i + 1, j);
      polys.push_back({a, d, c});
      polys.push_back({a, c, b});
    }
  }
  h.mesh.positions.resize(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) h.mesh.positions.row(i) = p[i].transpose();
  h.mesh.topology =
      MeshTopology::FromPolygons(static_cast<int>(p.size()), polys);
  return h;
}

clone::LandmarkSet TestHeadLandmarks(const Mesh& mesh,
                                     const Eigen::Matrix3d& linear,
                                     const Vec3& offset) {
  nlohmann::json list = nlohmann::json::array();
  auto add = [&](const std::string& name, double theta_deg, double phi_deg) {
    const Vec3 q = linear * TestHeadPoint(theta_deg * kPi / 180.0,
                                          phi_deg * kPi / 180.0) + offset;
    list.push_back({{"name", name}, {"position", {q.x(), q.y(), q.z()}}});
  };
  int k = 0;
  for (double t : {30.0, 60.0, 75.0, 115.0, 130.0, 150.0}) {
    for (double f : {-90.0, -40.0, 0.0, 40.0, 90.0, 180.0}) {
      add("p" + std::to_string(k++), t, f);
    }
  }
  add("nose", 70.0, 0.0);
  add("mouth_corner_right", 90.0, -45.0);
  add("mouth_corner_left", 90.0, 45.0);
  nlohmann::json doc;
  doc["landmarks"] = list;
  return clone::ParseLandmarks(doc.dump(), "test", mesh);
}

std::vector<float> RandomMotion(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  std::vector<float> x(3 * static_cast<std::size_t>(n));
  for (float& v : x) v = u(rng);
  return x;
}

Vertices SmoothMotion(const Vertices& p) {
  Vertices m(p.rows(), 3);
  for (int i = 0; i < p.rows(); ++i) {
    const double x = p(i, 0), y = p(i, 1), z = p(i, 2);
    m.row(i) = Eigen::RowVector3d(0.3 * std::sin(0.3 * y), 0.2 * std::cos(0.2 * x),
                                  0.1 + 0.05 * std::sin(0.4 * z));
  }
  return m;
}

}  // namespace exclone::test
