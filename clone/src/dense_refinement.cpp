// Dense refinement of the deformed source (dense_refinement.h).
#include "exclone/clone/dense_refinement.h"

#include <cmath>
#include <vector>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "parallel.h"

namespace exclone::clone {

bool DenseRefinementOptions::Check(std::string* why) const {
  if (iterations < 0) {
    if (why) *why = "dense refinement iterations must be >= 0";
    return false;
  }
  if (!(stiffness_start > 0) || !std::isfinite(stiffness_start) ||
      !(stiffness_end > 0) || !std::isfinite(stiffness_end)) {
    if (why) *why = "dense refinement stiffness must be finite and > 0";
    return false;
  }
  if (!(max_distance > 0) || !(max_normal_angle_degrees > 0) ||
      !(max_normal_angle_degrees <= 180)) {
    if (why) *why = "dense refinement rejection limits must be > 0 (angle <= 180)";
    return false;
  }
  return true;
}

Vertices RefineDeformedSource(const MeshTopology& topology,
                              const Vertices& deformed,
                              const MeshTopology& target_topology,
                              const AabbTree& target_tree,
                              const Vertices& target_normals,
                              const std::vector<char>& fixed,
                              const DenseRefinementOptions& o,
                              DenseRefinementSummary* summary) {
  std::string why;
  if (!o.Check(&why)) throw InvalidInputError("dense refinement: " + why);
  const int n = topology.num_vertices();
  if (deformed.rows() != n || (!fixed.empty() && static_cast<int>(fixed.size()) != n)) {
    throw InvalidInputError("dense refinement: sizes do not match the topology");
  }
  DenseRefinementSummary s;
  Vertices x = deformed;
  if (o.iterations == 0 || n == 0) {
    if (summary) *summary = s;
    return x;
  }
  // The uniform graph Laplacian of the source edges (the membrane).
  std::vector<Eigen::Triplet<double>> lap;
  for (const Edge& e : topology.edges()) {
    lap.emplace_back(e.v0, e.v0, 1.0);
    lap.emplace_back(e.v1, e.v1, 1.0);
    lap.emplace_back(e.v0, e.v1, -1.0);
    lap.emplace_back(e.v1, e.v0, -1.0);
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(lap.begin(), lap.end());
  // A small pull of every displacement towards 0 keeps components
  // without data (all rejected) determined; it also puts every diagonal
  // entry in the pattern.
  constexpr double kAnchor = 1e-6;
  Eigen::SparseMatrix<double> diagonal(n, n);
  diagonal.setIdentity();
  diagonal *= kAnchor;
  const double cos_limit = std::cos(o.max_normal_angle_degrees * M_PI / 180.0);
  const Triangles& tt = target_topology.triangles();
  std::vector<Vec3> goal(static_cast<std::size_t>(n));
  std::vector<double> dist(static_cast<std::size_t>(n));
  const double limit = o.max_distance * BoundingBox(deformed).diagonal().norm();
  Eigen::VectorXd w(n);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  for (int it = 0; it < o.iterations; ++it) {
    const Vertices normals = VertexNormals(topology, x);
    // Independent queries, each into its own slot.
    internal::ParallelChunks(n, o.num_threads, 256, [&](int, int begin, int end) {
    for (int v = begin; v < end; ++v) {
      const Vec3 p = x.row(v).transpose();
      const auto hit = target_tree.ClosestPoint(p);
      goal[v] = hit ? hit->point : p;
      dist[v] = hit ? std::sqrt(hit->squared_distance) : 0.0;
      w(v) = hit ? 1.0 : 0.0;
      if (hit) {
        Vec3 tn = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          tn += hit->barycentric[k] *
                target_normals.row(tt(hit->triangle.value(), k)).transpose();
        }
        if (o.point_to_plane && tn.norm() > 0) {
          const Vec3 u = tn.normalized();
          goal[v] = p + (hit->point - p).dot(u) * u;
        }
        const Vec3 sn = normals.row(v).transpose();
        if (tn.norm() > 0 && sn.norm() > 0 &&
            tn.normalized().dot(sn.normalized()) < cos_limit) {
          w(v) = 0.0;
        }
      }
      if (!fixed.empty() && fixed[v]) {
        goal[v] = deformed.row(v).transpose();
        w(v) = 1.0;
      }
    }
    });
    double sum = 0;
    s.rejected = 0;
    for (int v = 0; v < n; ++v) {
      sum += dist[v];
      if ((fixed.empty() || !fixed[v]) && dist[v] > limit) w(v) = 0.0;
      s.rejected += w(v) == 0.0;
    }
    if (it == 0) s.mean_distance_before = sum / n;
    const int last = o.iterations - 1;
    const double frac = last > 0 ? static_cast<double>(it) / last : 1.0;
    const double alpha = std::pow(o.stiffness_start, 1.0 - frac) *
                         std::pow(o.stiffness_end, frac);
    // (W + αL + εI) d = W (c − x0): the displacement d from the morph.
    Eigen::SparseMatrix<double> A = alpha * L + diagonal;
    for (int v = 0; v < n; ++v) A.coeffRef(v, v) += w(v);
    // The pattern (the source's edges) is the same in every iteration.
    if (it == 0) ldlt.analyzePattern(A);
    ldlt.factorize(A);
    if (ldlt.info() != Eigen::Success) {
      throw SolverError("dense refinement: the membrane system is singular");
    }
    Eigen::MatrixXd rhs(n, 3);
    for (int v = 0; v < n; ++v) {
      rhs.row(v) = w(v) * (goal[v] - deformed.row(v).transpose()).transpose();
    }
    const Eigen::MatrixXd d = ldlt.solve(rhs);
    x = deformed + d;
    ++s.iterations;
  }
  double sum = 0;
  for (int v = 0; v < n; ++v) {
    const auto hit = target_tree.ClosestPoint(x.row(v).transpose());
    sum += hit ? std::sqrt(hit->squared_distance) : 0.0;
  }
  s.mean_distance_after = sum / n;
  if (!x.allFinite()) throw SolverError("dense refinement: non-finite positions");
  if (summary) *summary = s;
  return x;
}

}  // namespace exclone::clone
