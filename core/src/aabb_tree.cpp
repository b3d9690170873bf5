#include "exclone/core/aabb_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "exclone/core/errors.h"

namespace exclone {
namespace {

constexpr int kLeafSize = 4;

// Closest point on triangle abc to p (Ericson, Real-Time Collision
// Detection, §5.1.5), with its barycentric coordinates.
Vec3 ClosestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b,
                       const Vec3& c, Vec3* bary) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) {
    *bary = Vec3(1, 0, 0);
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) {
    *bary = Vec3(0, 1, 0);
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0 && d1 - d3 > 0) {
    const double v = d1 / (d1 - d3);
    *bary = Vec3(1 - v, v, 0);
    return a + v * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) {
    *bary = Vec3(0, 0, 1);
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0 && d2 - d6 > 0) {
    const double w = d2 / (d2 - d6);
    *bary = Vec3(1 - w, 0, w);
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0 && (d4 - d3) + (d5 - d6) > 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *bary = Vec3(0, 1 - w, w);
    return b + w * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(std::abs(sum) > 0) || !std::isfinite(sum)) {
    // Degenerate (zero-area) triangle: the nearest of its corners.
    const double da = (p - a).squaredNorm(), db = (p - b).squaredNorm(),
                 dc = (p - c).squaredNorm();
    if (da <= db && da <= dc) {
      *bary = Vec3(1, 0, 0);
      return a;
    }
    if (db <= dc) {
      *bary = Vec3(0, 1, 0);
      return b;
    }
    *bary = Vec3(0, 0, 1);
    return c;
  }
  const double v = vb / sum, w = vc / sum;
  *bary = Vec3(1 - v - w, v, w);
  return a + ab * v + ac * w;
}

double BoxSquaredDistance(const Eigen::AlignedBox3d& box, const Vec3& p) {
  return box.squaredExteriorDistance(p);
}

// Slab test of the line o + t·d, t in [t0, t1], against the box.
bool RayHitsBox(const Eigen::AlignedBox3d& box, const Vec3& o,
                const Vec3& inv_d, double t0, double t1) {
  for (int k = 0; k < 3; ++k) {
    double a = (box.min()[k] - o[k]) * inv_d[k];
    double b = (box.max()[k] - o[k]) * inv_d[k];
    if (std::isnan(a) || std::isnan(b)) {
      // Direction 0 on this axis and origin on a slab plane: inside test.
      if (o[k] < box.min()[k] || o[k] > box.max()[k]) return false;
      continue;
    }
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

AabbTree::AabbTree(const MeshTopology& topology, const Vertices& positions)
    : tris_(topology.triangles()), positions_(positions) {
  if (positions.rows() != topology.num_vertices()) {
    throw InvalidInputError("AabbTree: positions do not match the topology");
  }
  const int n = num_triangles();
  if (n == 0) return;
  order_.resize(n);
  std::vector<Vec3> centroids(n);
  for (int t = 0; t < n; ++t) {
    order_[t] = t;
    centroids[t] = (positions_.row(tris_(t, 0)) + positions_.row(tris_(t, 1)) +
                    positions_.row(tris_(t, 2))).transpose() / 3.0;
  }
  nodes_.reserve(2 * (n / kLeafSize + 1));
  Build(0, n, centroids, 0);
  Refit(positions_);
}

Eigen::AlignedBox3d AabbTree::TriangleBox(int t) const {
  Eigen::AlignedBox3d box;
  for (int k = 0; k < 3; ++k) box.extend(positions_.row(tris_(t, k)).transpose());
  return box;
}

int AabbTree::Build(int begin, int end, std::vector<Vec3>& centroids,
                    int depth) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{});
  nodes_[index].begin = begin;
  nodes_[index].end = end;
  if (end - begin <= kLeafSize || depth > 60) return index;
  Eigen::AlignedBox3d cbox;
  for (int i = begin; i < end; ++i) cbox.extend(centroids[order_[i]]);
  int axis;
  cbox.sizes().maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid,
                   order_.begin() + end, [&](int a, int b) {
                     return centroids[a][axis] < centroids[b][axis];
                   });
  const int left = Build(begin, mid, centroids, depth + 1);
  const int right = Build(mid, end, centroids, depth + 1);
  nodes_[index].left = left;
  nodes_[index].right = right;
  return index;
}

void AabbTree::Refit(const Vertices& positions) {
  if (positions.rows() != positions_.rows()) {
    throw InvalidInputError("AabbTree::Refit: vertex count changed");
  }
  positions_ = positions;
  double max_diag = 0;
  for (int t = 0; t < num_triangles(); ++t)
    max_diag = std::max(max_diag, TriangleBox(t).diagonal().norm());
  // Barycentric tolerance τ lets hits lie slightly outside a triangle; every
  // such point is within 2τ·diag of its box, so boxes are queried inflated
  // by that much (box_inflation_ holds diag; the query multiplies by 2τ).
  box_inflation_ = max_diag;
  if (!nodes_.empty()) RefitNode(0);
}

void AabbTree::RefitNode(int node) {
  Node& n = nodes_[node];
  n.box.setEmpty();
  if (n.left < 0) {
    for (int i = n.begin; i < n.end; ++i) n.box.extend(TriangleBox(order_[i]));
    return;
  }
  RefitNode(n.left);
  RefitNode(n.right);
  n.box = nodes_[n.left].box.merged(nodes_[n.right].box);
}

std::optional<ClosestPointHit> AabbTree::ClosestPoint(
    const Vec3& p, double max_distance) const {
  if (nodes_.empty() || !p.allFinite()) return std::nullopt;
  double best = max_distance * max_distance;
  std::optional<ClosestPointHit> result;
  // Depth-first, nearer child first, pruned by box distance.
  std::pair<int, double> stack[128];
  int top = 0;
  stack[top++] = {0, BoxSquaredDistance(nodes_[0].box, p)};
  while (top > 0) {
    const auto [node, dist] = stack[--top];
    if (dist > best) continue;
    const Node& n = nodes_[node];
    if (n.left < 0) {
      for (int i = n.begin; i < n.end; ++i) {
        const int t = order_[i];
        Vec3 bary;
        const Vec3 q = ClosestOnTriangle(
            p, positions_.row(tris_(t, 0)).transpose(),
            positions_.row(tris_(t, 1)).transpose(),
            positions_.row(tris_(t, 2)).transpose(), &bary);
        const double d = (q - p).squaredNorm();
        if (d <= best) {
          best = d;
          result = ClosestPointHit{TriangleId(t), bary, q, d};
        }
      }
      continue;
    }
    const double dl = BoxSquaredDistance(nodes_[n.left].box, p);
    const double dr = BoxSquaredDistance(nodes_[n.right].box, p);
    if (top + 2 > 128) continue;  // unreachable for depth-limited trees
    if (dl < dr) {
      stack[top++] = {n.right, dr};
      stack[top++] = {n.left, dl};
    } else {
      stack[top++] = {n.left, dl};
      stack[top++] = {n.right, dr};
    }
  }
  return result;
}

std::optional<RayHit> AabbTree::Raycast(const Vec3& origin,
                                        const Vec3& direction,
                                        const RayOptions& options) const {
  if (nodes_.empty() || !origin.allFinite() || !direction.allFinite() ||
      direction.squaredNorm() == 0) {
    return std::nullopt;
  }
  const double tau = std::max(0.0, options.barycentric_tolerance);
  const double inflate = 2.0 * tau * box_inflation_ + 1e-12;
  const Vec3 inv_d = direction.cwiseInverse();
  const double t_lo = options.both_directions ? -options.max_distance : 0.0;
  double best_abs_t = options.max_distance;
  std::optional<RayHit> result;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    Eigen::AlignedBox3d box = n.box;
    box.min().array() -= inflate;
    box.max().array() += inflate;
    const double lo = options.both_directions ? std::max(t_lo, -best_abs_t) : 0;
    if (!RayHitsBox(box, origin, inv_d, lo, best_abs_t)) continue;
    if (n.left >= 0) {
      if (top + 2 <= 128) {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
      continue;
    }
    for (int i = n.begin; i < n.end; ++i) {
      const int t = order_[i];
      // Möller–Trumbore with barycentric tolerance.
      const Vec3 v0 = positions_.row(tris_(t, 0)).transpose();
      const Vec3 e1 = positions_.row(tris_(t, 1)).transpose() - v0;
      const Vec3 e2 = positions_.row(tris_(t, 2)).transpose() - v0;
      const Vec3 pvec = direction.cross(e2);
      const double det = e1.dot(pvec);
      if (std::abs(det) <=
          1e-14 * e1.norm() * e2.norm() * direction.norm()) {
        continue;  // parallel or degenerate
      }
      const double inv = 1.0 / det;
      const Vec3 tvec = origin - v0;
      const double u = tvec.dot(pvec) * inv;
      if (u < -tau || u > 1 + tau) continue;
      const Vec3 qvec = tvec.cross(e1);
      const double v = direction.dot(qvec) * inv;
      const double w0 = 1 - u - v;
      if (v < -tau || v > 1 + tau || w0 < -tau || w0 > 1 + tau) continue;
      const double tt = e2.dot(qvec) * inv;
      if (!options.both_directions && tt < 0) continue;
      if (std::abs(tt) >= best_abs_t && result) continue;
      if (std::abs(tt) > options.max_distance) continue;
      best_abs_t = std::abs(tt);
      result = RayHit{TriangleId(t), Vec3(w0, u, v), origin + tt * direction,
                      tt};
    }
  }
  return result;
}

}  // namespace exclone
