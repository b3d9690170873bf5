// Surface gradients of per-vertex motion fields and the gradient-corrected
// interpolation of a motion inside a triangle (not in the paper; refines the
// barycentric transfer of eq. 18).
//
// The gradient of a motion m (#V×3) at vertex i is the 3×3 matrix G_i that
// fits m_j − m_i ≈ G_i (x_j − x_i) over the vertex's 1-ring in least
// squares, the edges projected onto the tangent plane (normal component of
// G_i zero: G_i n_i = 0). It is linear in the motion:
//   G_i = Σ_j (m_j − m_i) g_ijᵀ,   j over the 1-ring of i,
// with fixed 3-vectors g_ij (the stencil) that depend on the neutral only.
//
// Gradient-corrected interpolation at p = Σ_k b_k x_k on triangle (v0, v1, v2):
//   m(p) = Σ_k b_k [ m_k + ½ G_k (p − x_k) ].
// Linear interpolation of a quadratic field errs by +½ Σ b_k d_kᵀ H d_k
// (d_k = p − x_k) and the first-order Taylor blend Σ b_k [m_k + G_k d_k] by
// −½ of the same, so their average is exact for quadratic fields (and
// linear fields) when G is exact.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

/// The g_ij of every vertex in CSR form: vertex i has the neighbours
/// neighbor[offset[i] .. offset[i+1]) with the vectors weight[...] (mesh
/// units⁻¹). A vertex whose 1-ring does not span two tangent directions
/// (isolated, or all neighbours on a line) has no entries: its gradient is
/// zero and the interpolation is linear there.
struct GradientStencil {
  std::vector<int> offset{0};  ///< #V + 1
  std::vector<int> neighbor;
  std::vector<Vec3> weight;

  int num_vertices() const { return static_cast<int>(offset.size()) - 1; }
  /// G_i for a motion (#V×3).
  Mat3 Gradient(const Vertices& motion, int i) const;
};

struct GradientStencilOptions {
  /// A 1-ring is degenerate (no stencil) when the smaller eigenvalue of
  /// its tangent-plane edge scatter Σ a aᵀ is below this fraction of the
  /// larger.
  double min_eigenvalue_ratio = 1e-3;
  /// Give boundary vertices (on an edge with one face: a neck cut, an eye
  /// opening, an open slit, a duplicated lip line) a stencil from their
  /// one-sided 1-ring. false (default): G = 0 there (linear interpolation;
  /// measured better on issue 3 cases 2–4: one-sided fits at eyelid margins
  /// and lip lines extrapolate).
  bool boundary_vertices = false;

  bool Check(std::string* why = nullptr) const;
};

/// The stencil of a mesh's neutral. Normals: VertexNormals (area weighted).
/// Each vertex uses the mesh's own 1-ring (VertexNeighbors), so gradients
/// never reach across an open slit or between the copies of a duplicated
/// vertex line.
/// \param side_labels empty, or per vertex +1 / −1 / 0 (the lip labels of
///        LabelLipRegions): a labelled vertex ignores neighbours with the
///        opposite label, and an unlabelled vertex with neighbours of both
///        labels (a mouth corner) gets no stencil, so no gradient mixes the
///        upper and the lower lip.
/// \pre positions.rows() == topology.num_vertices(), finite.
/// \throws InvalidInputError if the sizes differ or the options are invalid.
GradientStencil ComputeGradientStencil(const MeshTopology& topology,
                                       const Vertices& positions,
                                       const GradientStencilOptions& options = {},
                                       const std::vector<int>& side_labels = {});

/// Scalar weights w_v of the gradient-corrected interpolation at
/// p = Σ_k b_k x_k on triangle `corners`: m(p) = Σ_v w_v m_v. Appended to
/// `out` as (vertex, weight), one entry per (corner or neighbour) term,
/// not merged; they sum to Σ b_k (= 1 for barycentric weights).
/// \param positions the neutral the stencil was built on.
void GradientCorrectedWeights(const GradientStencil& stencil,
                              const Vertices& positions,
                              const std::array<int, 3>& corners,
                              const Vec3& barycentric,
                              std::vector<std::pair<int, double>>* out);

/// The same per corner: for corner k the weights of the term
/// b_k [m_k + ½ G_k (p − x_k)] (used with a per-corner transform T_k,
/// eq. 16). `out` is cleared; out[0] is (corner vertex, b_k − ½ b_k Σ s_j),
/// then (j, ½ b_k s_j) per neighbour, s_j = g_kj·(p − x_k).
void GradientCorrectedCornerWeights(const GradientStencil& stencil,
                                    const Vertices& positions, int corner,
                                    double b, const Vec3& p,
                                    std::vector<std::pair<int, double>>* out);

}  // namespace exclone::clone
