#include "exclone/core/flip_repair.h"

#include <algorithm>
#include <utility>

#include <Eigen/SVD>
#include <Eigen/SparseCholesky>

#include "exclone/core/geometry.h"

namespace exclone {
namespace {

// ARAP steps until no region vertex moves by more than kArapTolerance ×
// the region's mean reference edge length (the iteration converges
// linearly), at most kArapMaxIterations.
constexpr int kArapMaxIterations = 40;
constexpr double kArapTolerance = 1e-6;

// The normal of triangle t turned by more than 90°: inverted only if the
// surface around it did not turn with it. "Around it" is the part of its
// corners' 1-rings on t's side of any fold: the ring vertices of the
// triangles at t's corners whose reference normal is within 90° of t's. A
// ring that wraps around a fold (a mouth corner turning into the mouth, a
// lid margin) has two sides facing opposite ways; when the fold opens they
// rotate in opposite directions, the Kabsch rotation of the whole ring is
// close to neither (≈ 11° where each side turned 16-26° on ICT's mouth
// corners) and a hinge triangle that simply follows its own side was
// counted inside out. On a smooth sheet every ring triangle faces t's way
// and this is the rotation of the whole ring.
bool IsInverted(const MeshTopology& topo,
                const Vertices& reference,
                const Vertices& reference_normals,
                const Vertices& positions,
                int t,
                const Vec3& normal) {
  const Vec3 reference_normal = reference_normals.row(t).transpose();
  std::vector<int> ring;
  for (int c = 0; c < 3; ++c) {
    const int v = topo.triangles()(t, c);
    ring.push_back(v);
    for (int w : topo.VertexNeighbors(VertexId(v))) ring.push_back(w);
  }
  std::sort(ring.begin(), ring.end());
  ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  std::vector<int> side;
  for (int c = 0; c < 3; ++c) {
    for (int f : topo.VertexFaces(VertexId(topo.triangles()(t, c)))) {
      const int first = topo.FaceFirstTriangle(FaceId(f)).value();
      for (int u = first; u < first + topo.FaceSize(FaceId(f)) - 2; ++u) {
        if (reference_normals.row(u).dot(reference_normal) < 0) continue;
        for (int k = 0; k < 3; ++k) {
          const int w = topo.triangles()(u, k);
          if (std::binary_search(ring.begin(), ring.end(), w))
            side.push_back(w);
        }
      }
    }
  }
  std::sort(side.begin(), side.end());
  side.erase(std::unique(side.begin(), side.end()), side.end());
  Vec3 c0 = Vec3::Zero(), c1 = Vec3::Zero();
  for (int v : side) {
    c0 += reference.row(v).transpose();
    c1 += positions.row(v).transpose();
  }
  c0 /= side.size();
  c1 /= side.size();
  Mat3 cov = Mat3::Zero();
  for (int v : side) {
    cov += (positions.row(v).transpose() - c1) *
           (reference.row(v).transpose() - c0).transpose();
  }
  const Eigen::JacobiSVD<Mat3> svd(cov,
                                   Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) =
      (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Mat3 rotation = svd.matrixU() * d * svd.matrixV().transpose();
  return normal.dot(rotation * reference_normal) < 0;
}

// Best rotation (Kabsch, det +1) taking the reference 1-ring edges of v
// onto the current ones.
Mat3 RingRotation(const MeshTopology& topo,
                  const Vertices& reference,
                  const Vertices& current,
                  int v) {
  Mat3 cov = Mat3::Zero();
  for (int u : topo.VertexNeighbors(VertexId(v))) {
    cov += (current.row(u) - current.row(v)).transpose() *
           (reference.row(u) - reference.row(v));
  }
  const Eigen::JacobiSVD<Mat3> svd(cov,
                                   Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) =
      (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// The scale s minimising Σ_u |e_u − s R ē_u|² over v's 1-ring edges (e
// current, ē reference): the similarity part of as-similar-as-possible.
// Never negative (R already has det +1).
double RingScale(const MeshTopology& topo,
                 const Vertices& reference,
                 const Vertices& current,
                 int v,
                 const Mat3& rotation) {
  double num = 0, den = 0;
  for (int u : topo.VertexNeighbors(VertexId(v))) {
    const Vec3 e0 = (reference.row(u) - reference.row(v)).transpose();
    num += (current.row(u) - current.row(v)).dot((rotation * e0).transpose());
    den += e0.squaredNorm();
  }
  return den > 0 ? std::max(num / den, 0.0) : 1.0;
}

}  // namespace

int RelaxRegion(const MeshTopology& topo,
                const Vertices& reference,
                std::vector<char> region,
                RelaxEnergy energy,
                Vertices* positions) {
  const int nv = topo.num_vertices();
  // Keep only what is connected to the border.
  std::vector<int> stack;
  std::vector<char> anchored(nv, 0);
  for (int v = 0; v < nv; ++v) {
    if (!region[v]) continue;
    for (int u : topo.VertexNeighbors(VertexId(v))) {
      if (!region[u]) {
        anchored[v] = 1;
        stack.push_back(v);
        break;
      }
    }
  }
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    for (int u : topo.VertexNeighbors(VertexId(v))) {
      if (region[u] && !anchored[u]) {
        anchored[u] = 1;
        stack.push_back(u);
      }
    }
  }
  std::vector<int> index(nv, -1), vertices;
  for (int v = 0; v < nv; ++v) {
    region[v] = region[v] && anchored[v];
    if (region[v]) {
      index[v] = static_cast<int>(vertices.size());
      vertices.push_back(v);
    }
  }
  const int n = static_cast<int>(vertices.size());
  if (n == 0) return 0;
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < n; ++i) {
    const int v = vertices[i];
    double degree = 0;
    for (int u : topo.VertexNeighbors(VertexId(v))) {
      degree += 1;
      if (region[u]) entries.emplace_back(i, index[u], -1.0);
    }
    entries.emplace_back(i, i, degree);
  }
  Eigen::SparseMatrix<double> laplacian(n, n);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(laplacian);
  if (ldlt.info() != Eigen::Success) return 0;
  Vertices& x = *positions;
  // Harmonic displacement: L d_R = Σ_border d.
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int u : topo.VertexNeighbors(VertexId(vertices[i]))) {
      if (!region[u]) rhs.row(i) += x.row(u) - reference.row(u);
    }
  }
  Eigen::MatrixXd solved = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !solved.allFinite()) return 0;
  for (int i = 0; i < n; ++i) {
    x.row(vertices[i]) = reference.row(vertices[i]) + solved.row(i);
  }
  // ARAP: rotations of the region and its border (the edge terms use both
  // ends), then L x_R = Σ_border x + Σ_j ½ (R_i + R_j)(x̄_i − x̄_j).
  std::vector<int> rotated = vertices;
  for (int v : vertices) {
    for (int u : topo.VertexNeighbors(VertexId(v))) {
      if (!region[u]) rotated.push_back(u);
    }
  }
  std::sort(rotated.begin(), rotated.end());
  rotated.erase(std::unique(rotated.begin(), rotated.end()), rotated.end());
  double edge_sum = 0;
  int edges = 0;
  for (int v : vertices) {
    for (int u : topo.VertexNeighbors(VertexId(v))) {
      edge_sum += (reference.row(u) - reference.row(v)).norm();
      ++edges;
    }
  }
  const double tolerance = kArapTolerance * edge_sum / std::max(edges, 1);
  std::vector<Mat3> rotation(nv);
  for (int it = 0; it < kArapMaxIterations; ++it) {
    for (int v : rotated) {
      rotation[v] = RingRotation(topo, reference, x, v);
      if (energy == RelaxEnergy::kAsSimilarAsPossible) {
        rotation[v] *= RingScale(topo, reference, x, v, rotation[v]);
      }
    }
    rhs.setZero();
    for (int i = 0; i < n; ++i) {
      const int v = vertices[i];
      for (int u : topo.VertexNeighbors(VertexId(v))) {
        if (!region[u]) rhs.row(i) += x.row(u);
        const Vec3 edge = (reference.row(v) - reference.row(u)).transpose();
        rhs.row(i) += (0.5 * (rotation[v] + rotation[u]) * edge).transpose();
      }
    }
    solved = ldlt.solve(rhs);
    if (ldlt.info() != Eigen::Success || !solved.allFinite()) return 0;
    double step = 0;
    for (int i = 0; i < n; ++i) {
      step = std::max(step, (x.row(vertices[i]) - solved.row(i)).norm());
      x.row(vertices[i]) = solved.row(i);
    }
    if (step <= tolerance) break;
  }
  return n;
}

namespace {

// Triangle t of `positions` inverted (see InvertedTriangles).
bool TriangleInverted(const MeshTopology& topo,
                      const Vertices& reference,
                      const Vertices& reference_normals,
                      const Vertices& positions,
                      int t) {
  const auto tri = topo.triangles().row(t);
  const Vec3 a = positions.row(tri[0]).transpose();
  const Vec3 n = (positions.row(tri[1]).transpose() - a)
                     .cross(positions.row(tri[2]).transpose() - a);
  if (n.dot(reference_normals.row(t).transpose()) >= 0) return false;
  return IsInverted(topo, reference, reference_normals, positions, t,
                    n.normalized());
}

// `flags` grown by r rings.
std::vector<char> Grown(const MeshTopology& topo,
                        std::vector<char> flags,
                        int r) {
  for (int k = 0; k < r; ++k) {
    std::vector<char> grown = flags;
    for (int v = 0; v < topo.num_vertices(); ++v) {
      if (!flags[v]) continue;
      for (int u : topo.VertexNeighbors(VertexId(v))) grown[u] = 1;
    }
    flags.swap(grown);
  }
  return flags;
}

// The inverted triangles of `candidate`, which differs from the input (with
// inverted triangles `inverted_input`) only inside `region`: only triangles
// with a corner in the region or next to it can have changed (the test uses
// the corners' 1-rings).
std::vector<int> InvertedAfter(const MeshTopology& topo,
                               const Vertices& reference,
                               const Vertices& reference_normals,
                               const std::vector<int>& inverted_input,
                               const std::vector<char>& region,
                               const Vertices& candidate) {
  const std::vector<char> near = Grown(topo, region, 1);
  std::vector<int> now;
  for (int t : inverted_input) {
    const auto tri = topo.triangles().row(t);
    if (!near[tri[0]] && !near[tri[1]] && !near[tri[2]]) now.push_back(t);
  }
  std::vector<int> affected;
  for (int v = 0; v < topo.num_vertices(); ++v) {
    if (!near[v]) continue;
    for (int f : topo.VertexFaces(VertexId(v))) {
      const int first = topo.FaceFirstTriangle(FaceId(f)).value();
      for (int k = 0; k < topo.FaceSize(FaceId(f)) - 2; ++k) {
        affected.push_back(first + k);
      }
    }
  }
  std::sort(affected.begin(), affected.end());
  affected.erase(std::unique(affected.begin(), affected.end()), affected.end());
  for (int t : affected) {
    if (TriangleInverted(topo, reference, reference_normals, candidate, t)) {
      now.push_back(t);
    }
  }
  std::sort(now.begin(), now.end());
  return now;
}

}  // namespace

std::vector<int> InvertedTriangles(const MeshTopology& topology,
                                   const Vertices& reference,
                                   const Vertices& reference_normals,
                                   const Vertices& positions,
                                   int* turned) {
  std::vector<int> inverted;
  int num_turned = 0;
  const Vertices normals = TriangleNormals(topology, positions);
  for (int t = 0; t < normals.rows(); ++t) {
    if (normals.row(t).dot(reference_normals.row(t)) >= 0) continue;
    ++num_turned;
    if (IsInverted(topology, reference, reference_normals, positions, t,
                   normals.row(t).transpose())) {
      inverted.push_back(t);
    }
  }
  if (turned) *turned = num_turned;
  return inverted;
}

FlipRepairResult RepairInvertedTriangles(const MeshTopology& topology,
                                         const Vertices& reference,
                                         const Vertices& reference_normals,
                                         Vertices* positions,
                                         int max_rings) {
  FlipRepairResult result;
  std::vector<int> inverted =
      InvertedTriangles(topology, reference, reference_normals, *positions);
  result.inverted_before = result.inverted_after =
      static_cast<int>(inverted.size());
  if (inverted.empty()) return result;
  const Vertices original = *positions;
  const std::vector<int> inverted_original = inverted;
  std::vector<char> seed(topology.num_vertices(), 0);
  int stale = 0;  // attempts in a row that did not improve
  for (int r = 1; r <= max_rings && result.inverted_after > 0; ++r) {
    for (int t : inverted) {
      for (int c = 0; c < 3; ++c) seed[topology.triangles()(t, c)] = 1;
    }
    const std::vector<char> region = Grown(topology, seed, r);
    // As rigid as possible first (it keeps a crease's rest shape); where
    // that leaves triangles inverted, as similar as possible: a border the
    // field has compressed (or stretched) encloses less (more) surface than
    // the rest shape, and a rigid relaxation buckles into new folds there
    // (Facial-Sing frame 857, beside the left eye) where a locally scaled one
    // does not.
    std::vector<int> best_inverted;
    Vertices best;
    int best_moved = 0;
    for (RelaxEnergy energy :
         {RelaxEnergy::kAsRigidAsPossible, RelaxEnergy::kAsSimilarAsPossible}) {
      Vertices candidate = original;
      const int moved =
          RelaxRegion(topology, reference, region, energy, &candidate);
      if (moved == 0) continue;
      std::vector<int> now =
          InvertedAfter(topology, reference, reference_normals,
                        inverted_original, region, candidate);
      if (best_moved == 0 || now.size() < best_inverted.size()) {
        best_inverted.swap(now);
        best = std::move(candidate);
        best_moved = moved;
      }
      if (best_inverted.empty()) break;
    }
    if (best_moved == 0) continue;
    inverted = best_inverted;
    if (static_cast<int>(inverted.size()) >= result.inverted_after) {
      // Two wider regions in a row that did not help: a wider one will not
      // either.
      if (++stale >= 2) break;
    } else {
      stale = 0;
      result.inverted_after = static_cast<int>(inverted.size());
      result.rings = r;
      result.vertices_moved = best_moved;
      result.max_change = (best - original).rowwise().norm().maxCoeff();
      *positions = best;
    }
  }
  return result;
}

}  // namespace exclone
