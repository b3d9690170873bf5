// §2.2 Motion vector adjustment, eqs 11–16 (Noh & Neumann 2001).
//
// Direction (§2.2.1): a local frame per vertex in the source and in the
// deformed source, X = the area-weighted vertex normal averaged with its
// neighbours' (noise filter), Y = the projection of the same incident edge
// onto the tangent plane, Z = X × Y. With F = [X Y Z] (local → world),
// ʷ_O R = F_src (11), ᴰ_W R = F_defᵀ (12) and the rotation that carries a
// world vector's relation to the source frame over to the deformed frame is
// F_def · F_srcᵀ (13; written in world axes so that m′ = R m holds with m in
// world axes).
//
// Magnitude (§2.2.2): the local bounding box of the polygons around the
// vertex; the source box's vertices are rotated by R (14) and the per-axis
// ratio of the deformed box to the rotated source box is the scale (15).
// Outliers beyond the global threshold are replaced by neighbour averages,
// then one smoothing pass runs over the whole face. T = S·R (16).
#include "exclone/clone/motion_adjustment.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/SVD>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::clone {
namespace {

// Per-vertex neighbourhoods with shared groups merged: every member of a
// group sees the union of the group's neighbours (minus the group).
struct Neighbourhoods {
  std::vector<int> representative;  // group representative or self
  std::vector<std::vector<int>> ring;  // 1-ring, merged for groups
};

Neighbourhoods BuildNeighbourhoods(const MeshTopology& topo,
                                   const std::vector<std::vector<int>>& shared) {
  const int n = topo.num_vertices();
  Neighbourhoods nb;
  nb.representative.resize(n);
  std::iota(nb.representative.begin(), nb.representative.end(), 0);
  for (const auto& g : shared) {
    for (int v : g) nb.representative[v] = g.front();
  }
  nb.ring.resize(n);
  for (int v = 0; v < n; ++v) {
    for (int u : topo.VertexNeighbors(VertexId(v))) nb.ring[v].push_back(u);
  }
  for (const auto& g : shared) {
    std::vector<int> merged;
    for (int v : g) {
      for (int u : nb.ring[v]) {
        if (nb.representative[u] != g.front()) merged.push_back(u);
      }
    }
    std::sort(merged.begin(), merged.end());
    merged.erase(std::unique(merged.begin(), merged.end()), merged.end());
    for (int v : g) nb.ring[v] = merged;
  }
  return nb;
}

// Vertices of the polygons within `rings` polygon rings of v (groups
// merged): the local bounding-box support.
std::vector<int> BoxSupport(const MeshTopology& topo, const Neighbourhoods& nb,
                            const std::vector<std::vector<int>>& group_members,
                            int v, int rings) {
  std::vector<int> seeds = group_members[nb.representative[v]].empty()
                               ? std::vector<int>{v}
                               : group_members[nb.representative[v]];
  std::vector<int> out = seeds;
  std::vector<int> frontier = seeds;
  for (int r = 0; r < rings; ++r) {
    std::vector<int> next;
    for (int s : frontier) {
      for (int f : topo.VertexFaces(VertexId(s))) {
        for (int u : topo.FaceVertices(FaceId(f))) next.push_back(u);
      }
    }
    std::sort(next.begin(), next.end());
    next.erase(std::unique(next.begin(), next.end()), next.end());
    std::vector<int> added;
    std::sort(out.begin(), out.end());
    std::set_difference(next.begin(), next.end(), out.begin(), out.end(),
                        std::back_inserter(added));
    out.insert(out.end(), added.begin(), added.end());
    frontier = added;
  }
  return out;
}

Vertices SmoothedNormals(const MeshTopology& topo, const Vertices& positions,
                         const Neighbourhoods& nb,
                         const std::vector<std::vector<int>>& shared,
                         int passes) {
  Vertices n = VertexNormals(topo, positions);
  // A shared group's members use their summed normal (upper and lower lips
  // "considered connected", §2.3).
  for (const auto& g : shared) {
    Vec3 sum = Vec3::Zero();
    for (int v : g) sum += n.row(v).transpose();
    for (int v : g) n.row(v) = sum.transpose();
  }
  for (int p = 0; p < passes; ++p) {
    Vertices next = n;
    for (int v = 0; v < n.rows(); ++v) {
      for (int u : nb.ring[v]) next.row(v) += n.row(u);
    }
    n = next;
  }
  for (int v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
  }
  return n;
}

// Replaces per-axis outliers by the mean of their non-outlier neighbours,
// then smooths. Returns the number of replaced factors.
int FilterScales(Vertices& scale, std::vector<Eigen::Array3i>& valid,
                 const Neighbourhoods& nb, const MotionAdjustmentOptions& o) {
  const int n = static_cast<int>(scale.rows());
  int replaced = 0;
  for (int c = 0; c < 3; ++c) {
    double sum = 0, sum2 = 0;
    int count = 0;
    for (int v = 0; v < n; ++v) {
      if (!valid[v][c]) continue;
      sum += scale(v, c);
      sum2 += scale(v, c) * scale(v, c);
      ++count;
    }
    const double mean = count ? sum / count : 1.0;
    const double sigma =
        count ? std::sqrt(std::max(0.0, sum2 / count - mean * mean)) : 0.0;
    std::vector<char> outlier(n);
    for (int v = 0; v < n; ++v) {
      outlier[v] = !valid[v][c] ||
                   std::abs(scale(v, c) - mean) > o.outlier_sigmas * sigma;
    }
    Eigen::VectorXd fixed = scale.col(c);
    for (int v = 0; v < n; ++v) {
      if (!outlier[v]) continue;
      double s = 0;
      int k = 0;
      for (int u : nb.ring[v]) {
        if (!outlier[u]) {
          s += scale(u, c);
          ++k;
        }
      }
      fixed[v] = k ? s / k : mean;
      ++replaced;
    }
    for (int p = 0; p < o.scale_smoothing_passes; ++p) {
      Eigen::VectorXd next = fixed;
      for (int v = 0; v < n; ++v) {
        double s = fixed[v];
        for (int u : nb.ring[v]) s += fixed[u];
        next[v] = s / static_cast<double>(nb.ring[v].size() + 1);
      }
      fixed = next;
    }
    scale.col(c) = fixed;
  }
  return replaced;
}

}  // namespace

bool MotionAdjustmentOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (normal_smoothing_passes < 0) return fail("normal_smoothing_passes < 0");
  if (bounding_box_rings < 1) return fail("bounding_box_rings must be >= 1");
  if (!(outlier_sigmas > 0)) return fail("outlier_sigmas must be > 0");
  if (scale_smoothing_passes < 0) return fail("scale_smoothing_passes < 0");
  return true;
}

Mat3 PolarRotation(const Mat3& J, Mat3* stretch) {
  Eigen::JacobiSVD<Mat3> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  Vec3 sigma = svd.singularValues();
  if ((U * V.transpose()).determinant() < 0) {
    U.col(2) *= -1;
    sigma[2] *= -1;
  }
  if (stretch) *stretch = U * sigma.asDiagonal() * U.transpose();
  return U * V.transpose();
}

Mat3 LocalFrame(const Vec3& normal, const Vec3& edge) {
  const Vec3 x = normal.normalized();
  const Vec3 y = (edge - edge.dot(x) * x).normalized();
  Mat3 f;
  f.col(0) = x;
  f.col(1) = y;
  f.col(2) = x.cross(y);
  return f;
}

std::vector<Mat3> ComputeMotionTransforms(
    const MeshTopology& topology, const Vertices& source,
    const Vertices& deformed, const std::vector<std::vector<int>>& shared,
    const MotionAdjustmentOptions& options, MotionAdjustmentSummary* summary) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("motion adjustment options: " + why);
  }
  const int n = topology.num_vertices();
  if (source.rows() != n || deformed.rows() != n) {
    throw InvalidInputError("motion adjustment: " +
                            std::to_string(source.rows()) + " source and " +
                            std::to_string(deformed.rows()) +
                            " deformed positions for a " + std::to_string(n) +
                            "-vertex topology");
  }
  if (!source.allFinite() || !deformed.allFinite()) {
    throw InvalidInputError("motion adjustment: non-finite positions");
  }
  MotionAdjustmentSummary s;
  const Neighbourhoods nb = BuildNeighbourhoods(topology, shared);
  std::vector<std::vector<int>> group_members(n);
  for (const auto& g : shared) group_members[g.front()] = g;

  // Direction (eqs 11–13).
  std::vector<Mat3> R(n, Mat3::Identity());
  if (options.adjust_direction) {
    const Vertices ns = SmoothedNormals(topology, source, nb, shared,
                                        options.normal_smoothing_passes);
    const Vertices nd = SmoothedNormals(topology, deformed, nb, shared,
                                        options.normal_smoothing_passes);
    for (int v = 0; v < n; ++v) {
      const Vec3 xs = ns.row(v).transpose(), xd = nd.row(v).transpose();
      if (xs.norm() < 0.5 || xd.norm() < 0.5) {
        ++s.num_degenerate_frames;
        continue;
      }
      // The same incident edge in both meshes: the first neighbour whose
      // edge is not (nearly) along the normal in either.
      bool done = false;
      for (int u : nb.ring[v]) {
        const Vec3 es = (source.row(u) - source.row(v)).transpose();
        const Vec3 ed = (deformed.row(u) - deformed.row(v)).transpose();
        const double ts = (es - es.dot(xs) * xs).norm();
        const double td = (ed - ed.dot(xd) * xd).norm();
        if (ts < 1e-3 * es.norm() || td < 1e-3 * ed.norm() || ts == 0 ||
            td == 0) {
          continue;
        }
        R[v] = LocalFrame(xd, ed) * LocalFrame(xs, es).transpose();
        done = true;
        break;
      }
      if (!done) ++s.num_degenerate_frames;
    }
    // One transform per shared group: its representative's.
    for (const auto& g : shared) {
      for (int v : g) R[v] = R[g.front()];
    }
  }

  // Magnitude (eqs 14–15).
  Vertices scale = Vertices::Ones(n, 3);
  if (options.adjust_magnitude) {
    std::vector<Eigen::Array3i> valid(n, Eigen::Array3i::Ones());
    Eigen::VectorXd extent_scale(n);
    for (int v = 0; v < n; ++v) {
      if (nb.representative[v] != v) continue;  // filled from the group below
      const std::vector<int> box =
          BoxSupport(topology, nb, group_members, v, options.bounding_box_rings);
      Vec3 smin = Vec3::Constant(1e300), smax = Vec3::Constant(-1e300);
      Vec3 dmin = smin, dmax = smax;
      const Vec3 ps = source.row(v).transpose(), pd = deformed.row(v).transpose();
      double diag = 0;
      for (int u : box) {
        const Vec3 a = R[v] * (source.row(u).transpose() - ps);  // (14)
        const Vec3 b = deformed.row(u).transpose() - pd;
        smin = smin.cwiseMin(a);
        smax = smax.cwiseMax(a);
        dmin = dmin.cwiseMin(b);
        dmax = dmax.cwiseMax(b);
        diag = std::max(diag, a.norm());
      }
      const Vec3 ssize = smax - smin, dsize = dmax - dmin;
      for (int c = 0; c < 3; ++c) {
        // A box that is flat along an axis (a patch facing that axis) gives
        // no usable ratio: treat it as an outlier, filled by neighbours.
        if (!(ssize[c] > 1e-3 * diag)) {
          valid[v][c] = 0;
          ++s.num_degenerate_boxes;
        } else {
          scale(v, c) = dsize[c] / ssize[c];  // (15)
        }
      }
    }
    for (int v = 0; v < n; ++v) {
      const int r = nb.representative[v];
      if (r != v) {
        scale.row(v) = scale.row(r);
        valid[v] = valid[r];
      }
    }
    s.num_outlier_factors = FilterScales(scale, valid, nb, options);
    for (const auto& g : shared) {
      for (int v : g) scale.row(v) = scale.row(g.front());
    }
    s.mean_scale = scale.colwise().mean().transpose();
  }

  std::vector<Mat3> T(n);
  for (int v = 0; v < n; ++v) {
    T[v] = scale.row(v).transpose().asDiagonal() * R[v];  // (16)
  }
  if (summary) *summary = s;
  return T;
}

}  // namespace exclone::clone
