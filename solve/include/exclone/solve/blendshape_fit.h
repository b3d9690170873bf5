// BlendshapeFitSolver: the optional blendshape layer of the marker solve
// (what production facial solvers do): per frame, the weights of the source
// face's expression blendshapes that best explain the measured marker
// displacements, as curves an animator can edit; what the blendshapes
// cannot explain goes on to the thin-shell field (MarkerFitSolver), so the
// dense result is
//     d = Σ_k w_k D_k + A (δ − B w)          (mesh units, source frame)
// and follows the rig where markers are sparse (under the jaw, the lids).
//
// Per frame f, with δ_j the measured displacement of marker j (frame −
// neutral, head frame, mm), a_j ∈ {0, 1} its visibility and c_j ≥ 0 its
// data weight:
//     min_w  Σ_j a_j ρ(c_j ‖B_j w − δ_j‖²)           robust data term
//          + α ‖w‖²                                  weight prior (ridge)
//          + μ ‖w − w^(f−1)‖²                        optional temporal term
//     s.t.   lower ≤ w_k ≤ upper
// B_j (3×K) holds the K basis displacements at marker site j (barycentric
// at its SurfacePoint) converted to head-frame mm with source_from_head⁻¹.
// The quadratic problem (ρ = identity) is solved exactly by a primal
// active-set method on the precomputed K×K normal matrix (Σ_j c_j B_jᵀB_j,
// minus the rows of missing markers); the robust loss is applied only when
// a marker's residual exceeds its scale (Huber) or always (Cauchy), by
// iteratively reweighted bounded QPs (default) or by Ceres with the bounds
// (BlendshapeRobustSolver; IRLS reaches Ceres's objective or lower). A
// marker the fit misses by more than outlier_threshold_mm is dropped from
// the frame (a swap or ghost) and the frame refitted.
//
// Degenerate bases: a shape that does not move any marker site (a zero
// shape, a tongue or eyeball shape) cannot be observed; its weight is fixed
// at the feasible value nearest 0 and it is listed in unobserved_shapes().
// Shapes that are linearly dependent at the sites (duplicates) are resolved
// by α (> 0 required then; a duplicate pair splits its weight equally) and
// listed in warnings().
//
// Units: marker displacements in mm in the head frame; blendshape deltas
// and the source mesh in mesh units; weights dimensionless; α and μ in mm²
// (the cost of a unit weight, comparable to a squared marker residual).
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"
#include "exclone/solve/marker_fit.h"

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace exclone::solve {

/// How the robust problem is solved once the bounded quadratic fit leaves
/// a marker outside the loss scale (both reach the same minimum, tested).
enum class BlendshapeRobustSolver {
  /// Iteratively reweighted least squares on the precomputed K×K normal
  /// matrices, each step the exact bounded QP (default: ~10× faster).
  kIrls,
  /// Ceres (trust region with the bounds on the weight block).
  kCeres,
};

struct BlendshapeFitOptions {
  /// Bounds of every weight (lower ≤ upper; ±infinity: unbounded).
  double lower_bound = 0.0;
  double upper_bound = 1.0;
  /// α of the weight prior (mm², ≥ 0). Resolves shapes that are dependent
  /// at the markers and limits the weights of shapes the markers barely
  /// see; 0 requires a basis of full rank at the sites.
  double regularization = 0.01;
  /// μ of the temporal term (mm², ≥ 0); 0 switches it off.
  double temporal_weight = 0.0;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_mm = 2.0;  ///< residual (mm) where the loss turns robust
  /// A visible marker the fitted basis misses by more than this (mm) is
  /// dropped from the frame as a tracking error (swap, ghost), worst first,
  /// refitting after each (at most M/4 per frame); 0: off. Its residual row
  /// is NaN, so the thin shell drops it too. The basis residual cannot tell
  /// a tracking error from motion the basis lacks, so the default is above
  /// what face markers move (Facial-Sing's largest inlier motion: 3.9 cm;
  /// its swaps jump 5–7.7 cm); at 25 mm a poor basis loses real motion
  /// (solve/README.md §5).
  double outlier_threshold_mm = 40.0;
  BlendshapeRobustSolver robust_solver = BlendshapeRobustSolver::kIrls;
  /// Iterations of the robust refinement (IRLS steps or Ceres iterations).
  int max_iterations = 50;
  /// A shape whose largest displacement over the sites is below this
  /// fraction of the basis' largest is taken as unobserved (see header).
  double unobserved_fraction = 1e-6;

  bool Check(std::string* why = nullptr) const;
};

/// The blendshape part of one frame.
struct BlendshapeFrameFit {
  Eigen::VectorXd weights;  ///< K weights (all shapes of the set)
  /// #M×3 δ − B w (mm, head frame): what goes on to the thin shell; rows of
  /// invisible markers are NaN.
  Vertices residual_in_head;
  bool solved = false;         ///< false: no visible marker (weights kept / 0)
  int num_markers = 0;         ///< visible markers used
  double rms_residual_mm = 0;  ///< RMS ‖B_j w − δ_j‖ over visible markers
  int num_at_bound = 0;        ///< observed weights at a bound
  std::vector<int> outliers;   ///< markers dropped (outlier_threshold_mm)
  /// Robust refinement iterations (IRLS steps or Ceres iterations; 0: the
  /// exact bounded quadratic fit was accepted).
  int iterations = 0;
};

class BlendshapeFitSolver {
 public:
  /// Precomputes B (3M×K), the per-marker normal matrices and the Ceres
  /// problem, once per actor.
  /// \param source the source mesh (neutral, mesh units).
  /// \param shapes K ≥ 1 blendshapes on the source mesh (each #V×3, mesh
  ///        units).
  /// \param sites M ≥ 1 marker sites on the source mesh.
  /// \param weights M data weights ≥ 0 (empty: all 1).
  /// \param source_from_head 3×3 invertible linear map (scale·rotation) from
  ///        head-frame mm to mesh units.
  /// \throws InvalidInputError on bad options, no shape, a shape of another
  ///         vertex count, non-finite deltas, a site outside the mesh, a
  ///         singular source_from_head, or (α = 0) shapes that are linearly
  ///         dependent at the sites (names two of them).
  BlendshapeFitSolver(const Mesh& source,
                      const BlendshapeSet& shapes,
                      const std::vector<SurfacePoint>& sites,
                      const Eigen::VectorXd& weights,
                      const Mat3& source_from_head,
                      const BlendshapeFitOptions& options = {});
  ~BlendshapeFitSolver();
  BlendshapeFitSolver(const BlendshapeFitSolver&) = delete;
  BlendshapeFitSolver& operator=(const BlendshapeFitSolver&) = delete;

  /// Fits the weights of one frame.
  /// \param displacements_in_head #M×3 δ_j (mm, head frame); rows of
  ///        invisible markers are ignored (may be NaN).
  /// \param visible M flags; a visible row with a non-finite value is
  ///        treated as invisible.
  /// \throws InvalidInputError on mismatched sizes.
  BlendshapeFrameFit SolveFrame(const Vertices& displacements_in_head,
                                const std::vector<bool>& visible);

  /// Σ_k w_k D_k: #V×3, mesh units, source frame.
  /// \pre weights.size() == num_shapes(). \throws InvalidInputError if not.
  Vertices DenseDisplacements(const Eigen::VectorXd& weights) const;

  /// Forgets the previous frame (the temporal term restarts).
  void ResetTemporal();

  int num_shapes() const;
  int num_sites() const;
  const std::vector<std::string>& shape_names() const;
  /// B: (3M)×K, row 3j + c = coordinate c of site j (head-frame mm).
  const Eigen::MatrixXd& site_basis() const;
  /// Shapes that move no marker site (weight fixed, see the file comment).
  const std::vector<std::string>& unobserved_shapes() const;
  /// Degeneracies found at setup (duplicate / dependent shapes), for the
  /// caller to report (the library does not log them).
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One frame of the layered solve: the blendshape weights, then the thin
/// shell on their residual; dense = Σ w_k D_k + field(δ − B w).
struct LayeredFrameFit {
  BlendshapeFrameFit blendshapes;
  FrameFit field;  ///< fit of the residual; displacements = the total
};
/// Runs both layers on one frame and sums the dense displacements into
/// `field.displacements` (#V×3, mesh units). Both solvers must be built on
/// the same mesh, sites and source_from_head.
/// \throws InvalidInputError on mismatched solvers or sizes.
LayeredFrameFit SolveLayeredFrame(BlendshapeFitSolver& blendshapes,
                                  MarkerFitSolver& field,
                                  const Vertices& displacements_in_head,
                                  const std::vector<bool>& visible);

}  // namespace exclone::solve
