// Surface gradients of motion fields over the 1-ring and the
// gradient-corrected interpolation (motion_gradient.h).
#include "exclone/clone/motion_gradient.h"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::clone {

bool GradientStencilOptions::Check(std::string* why) const {
  if (!(min_eigenvalue_ratio >= 0 && min_eigenvalue_ratio < 1)) {
    if (why) *why = "min_eigenvalue_ratio must be in [0, 1)";
    return false;
  }
  return true;
}

Mat3 GradientStencil::Gradient(const Vertices& motion, int i) const {
  Mat3 g = Mat3::Zero();
  const Vec3 mi = motion.row(i).transpose();
  for (int k = offset[i]; k < offset[i + 1]; ++k) {
    g += (motion.row(neighbor[k]).transpose() - mi) * weight[k].transpose();
  }
  return g;
}

GradientStencil ComputeGradientStencil(const MeshTopology& topology,
                                       const Vertices& positions,
                                       const GradientStencilOptions& options,
                                       const std::vector<int>& side_labels) {
  std::string why;
  if (!options.Check(&why)) {
    throw InvalidInputError("gradient stencil: " + why);
  }
  const int n = topology.num_vertices();
  if (positions.rows() != n) {
    throw InvalidInputError("gradient stencil: " +
                            std::to_string(positions.rows()) +
                            " positions for " + std::to_string(n) +
                            " vertices");
  }
  if (!side_labels.empty() && static_cast<int>(side_labels.size()) != n) {
    throw InvalidInputError("gradient stencil: " +
                            std::to_string(side_labels.size()) +
                            " side labels for " + std::to_string(n) +
                            " vertices");
  }
  const Vertices normals = VertexNormals(topology, positions);
  GradientStencil s;
  s.offset.reserve(static_cast<std::size_t>(n) + 1);
  const std::vector<char> boundary = options.boundary_vertices
                                         ? std::vector<char>(static_cast<std::size_t>(n), 0)
                                         : topology.BoundaryVertexMask();
  std::vector<Eigen::Vector2d> a;
  std::vector<int> ring;
  for (int i = 0; i < n; ++i) {
    ring.clear();
    bool upper = false, lower = false;
    const int side = side_labels.empty() ? 0 : side_labels[i];
    for (int j : topology.VertexNeighbors(VertexId(i))) {
      const int sj = side_labels.empty() ? 0 : side_labels[j];
      upper |= sj > 0;
      lower |= sj < 0;
      if (side * sj >= 0) ring.push_back(j);
    }
    const Vec3 xi = positions.row(i).transpose();
    Vec3 nrm = normals.row(i).transpose();
    if (!(nrm.norm() > 0) || ring.size() < 2 || boundary[i] ||
        (side == 0 && upper && lower)) {
      s.offset.push_back(static_cast<int>(s.neighbor.size()));
      continue;
    }
    nrm.normalize();
    // Any orthonormal tangent basis: the stencil does not depend on it.
    const Vec3 t1 = nrm.unitOrthogonal();
    const Vec3 t2 = nrm.cross(t1);
    a.clear();
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (int j : ring) {
      const Vec3 e = positions.row(j).transpose() - xi;
      a.emplace_back(t1.dot(e), t2.dot(e));
      scatter += a.back() * a.back().transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    const Eigen::Vector2d ev = eig.eigenvalues();  // ascending
    if (!(ev(1) > 0) || ev(0) < options.min_eigenvalue_ratio * ev(1)) {
      s.offset.push_back(static_cast<int>(s.neighbor.size()));
      continue;
    }
    // G (2-D tangent coordinates) = Σ_j Δm_j a_jᵀ A⁻¹, A = Σ a aᵀ; in 3-D
    // G = Σ_j Δm_j ([t1 t2] A⁻¹ a_j)ᵀ.
    const Eigen::Matrix2d inv = scatter.inverse();
    for (std::size_t q = 0; q < ring.size(); ++q) {
      const Eigen::Vector2d c = inv * a[q];
      s.neighbor.push_back(ring[q]);
      s.weight.push_back(c.x() * t1 + c.y() * t2);
    }
    s.offset.push_back(static_cast<int>(s.neighbor.size()));
  }
  return s;
}

void GradientCorrectedCornerWeights(const GradientStencil& stencil,
                                    const Vertices& positions, int corner,
                                    double b, const Vec3& p,
                                    std::vector<std::pair<int, double>>* out) {
  out->clear();
  out->emplace_back(corner, b);
  if (b == 0.0) return;
  const Vec3 d = p - positions.row(corner).transpose();
  double sum = 0;
  for (int k = stencil.offset[corner]; k < stencil.offset[corner + 1]; ++k) {
    const double w = 0.5 * b * stencil.weight[k].dot(d);
    out->emplace_back(stencil.neighbor[k], w);
    sum += w;
  }
  (*out)[0].second -= sum;
}

void GradientCorrectedWeights(const GradientStencil& stencil,
                              const Vertices& positions,
                              const std::array<int, 3>& corners,
                              const Vec3& barycentric,
                              std::vector<std::pair<int, double>>* out) {
  Vec3 p = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    p += barycentric[k] * positions.row(corners[k]).transpose();
  }
  std::vector<std::pair<int, double>> corner;
  for (int k = 0; k < 3; ++k) {
    GradientCorrectedCornerWeights(stencil, positions, corners[k],
                                   barycentric[k], p, &corner);
    out->insert(out->end(), corner.begin(), corner.end());
  }
}

}  // namespace exclone::clone
