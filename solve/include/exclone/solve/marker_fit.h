// MarkerFitSolver: sparse-to-dense fit of one actor's marker displacements
// onto the source face (the paper's motion-capture source, "an algorithm
// similar to Guenter et al. 1998"), built once per actor, solved per frame.
//
// Model. The face's displacement field in the head frame is a linear
// function of its values u_j ∈ R³ (mm) at the M marker sites b_j on the
// source mesh: d = A u with a precomputed #V×M operator A, so a frame is
// one small solve for u and one dense product. Two operators:
//  - kBiharmonic (default): A interpolates u with the smoothest thin-shell
//    field on the mesh (bilaplacian energy; see Interpolation), and the
//    smoothness energy of u is uᵀ S u, S = Aᵀ Q A, Q = L M⁻¹ L;
//  - kRbf: d(x) = Σ_j φ(g(x, b_j)) w_j with g the surface (geodesic)
//    distance of surface_distance.h or the straight-line distance;
//    u = K w (K_ij = φ(g(b_i, b_j))), A = G K⁻¹, and S = K⁻¹ (the RKHS
//    norm wᵀ K w).
//
// Per frame f, with δ_j the measured displacement of marker j (frame −
// neutral, head frame, mm) and a_j ∈ {0, 1} its visibility:
//     min_u  Σ_j a_j ρ(w_j ‖u_j − δ_j‖²)              robust data term
//          + λ Σ_c u_cᵀ S u_c                        smoothness of the field
//          + μ Σ_j ‖u_j − u_j^(f−1)‖²                optional temporal term
// ρ is Huber or Cauchy with its scale in mm (so a swapped or noisy marker
// cannot tear the face), λ is set or chosen by GCV on the neutral-to-peak
// frames (EstimateRegularizationGcv). A missing marker keeps its centre,
// only its data term drops out: its site follows the smooth field. The
// quadratic problem (ρ = identity) is solved in closed form as the starting
// point, then Ceres refines it with the robust loss.
//
// Units: marker displacements in mm in the head frame; the source mesh in
// its own units; `source_from_head` (scale·rotation, from the binding's
// source_from_capture) maps head-frame mm displacements to mesh units.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/rbf.h"
#include "exclone/core/types.h"

namespace exclone::solve {

enum class RobustLoss { kNone, kHuber, kCauchy };
/// How the site values u are spread over the mesh (the dense operator A).
enum class Interpolation {
  /// Thin-shell (biharmonic) interpolation on the mesh: the displacement
  /// field minimising the bilaplacian energy dᵀ L M⁻¹ L d (cotangent L,
  /// lumped mass M) that takes the site values, with vertices farther than
  /// pin_distance (surface distance) from every site held still. Follows
  /// the mesh's connectivity, so an open or duplicated lip line separates
  /// the lips; the smoothness energy of u is uᵀ S u with S = Aᵀ(L M⁻¹ L)A.
  kBiharmonic,
  /// Radial basis functions of `kernel` over `distance` (see below).
  kRbf,
};
enum class KernelDistance {
  kSurface,    ///< along the mesh (lip- and eyelid-aware), the default
  kEuclidean,  ///< straight line (for comparison)
};

struct MarkerFitOptions {
  Interpolation interpolation = Interpolation::kBiharmonic;
  /// kBiharmonic: vertices farther than this (surface distance, mesh
  /// units) from every site do not move. ≤ 0: pin_distance_factor × the
  /// median distance from each site to its nearest other site.
  double pin_distance = -1.0;
  double pin_distance_factor = 3.0;
  /// kBiharmonic: weight of a membrane (Dirichlet, −L) term added to the
  /// thin-shell energy, relative to it (0: pure thin shell; 0.01 measured best on ICT). A little
  /// membrane stiffness damps the thin shell's overshoot at free edges (the
  /// lip line, eye openings).
  double membrane = 0.01;
  /// kBiharmonic: slits of the mesh (boundary loops whose two sides nearly
  /// touch: the mouth, the eyes) are joined in the smoothness operator near
  /// their corners, over this fraction of each side's length from each
  /// corner (0: off). An open slit is a crack: where its sides move apart
  /// (the jaw opens) the thin shell's field is singular at the crack's tip
  /// and the small triangles of the mouth corners turn inside out. Skin is
  /// continuous round the corners; only the middle of a slit opens.
  double corner_join_fraction = 0.15;

  /// First-order (rotation-aware) interpolation: every site carries, besides
  /// its displacement u_j, the rotation R_j of its neighbourhood (Kabsch fit
  /// of the fitted site values of itself and its `rotation_neighbours`
  /// nearest sites, surface distance), and the field is
  ///   d(x) = Σ_j A_j(x) [u_j + (R_j − I)(x − b_j)],
  /// still interpolating (A_j(b_k) = δ_jk) and exact for a rigid motion where
  /// ΣA_j = 1. Skin beyond the last markers (under the jaw) then turns with
  /// its markers instead of letting their displacement decay. Off: d = A u.
  /// Measured (solve/README.md): worse on ICT (30.6–33.8 % vs 28.8 %) and
  /// on the tour with < 16 neighbours, as non-rigid neighbourhoods (lids,
  /// lips) give spurious rotations; 770 vs 2890 frames/s. Hence off.
  bool first_order = false;
  /// Sites (besides itself) in each site's Kabsch neighbourhood (≥ 2).
  int rotation_neighbours = 6;

  /// kRbf: radial kernel φ (core/rbf.h). Gaussian decays to zero away from the
  /// markers, so parts of the face without markers stay still.
  RbfKernel kernel = RbfKernel::kGaussian;
  KernelDistance distance = KernelDistance::kSurface;
  /// Kernel shape s (mesh units). ≤ 0: kernel_radius_factor × the median
  /// distance from each driving marker site to its nearest other site.
  double kernel_radius = -1.0;
  double kernel_radius_factor = 1.0;
  /// Vertices farther than kernel_cutoff × s from every site (surface
  /// distance) do not move (only for the Gaussian; others use all).
  double kernel_cutoff = 4.0;

  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_mm = 2.0;  ///< residual (mm) where the loss turns robust
  /// A visible marker whose leave-one-out residual (its measured
  /// displacement minus the one the smooth field of the other markers gives
  /// it) exceeds this (mm) is dropped from the frame as a tracking error
  /// (swap, ghost), worst first, re-testing after each; 0: off.
  double outlier_threshold_mm = 25.0;
  /// A marker whose fitted residual exceeds this (mm) is reported rejected.
  double rejection_threshold_mm = 6.0;

  /// λ of the smoothness term (dimensionless, ≥ 0; S is normalised to
  /// trace M, so λ = 1 weighs smoothness like the data). SolveTake replaces it
  /// by the GCV estimate when its option asks for that.
  double regularization = 1e-3;
  /// μ of the temporal term (dimensionless, ≥ 0); 0 switches it off.
  double temporal_weight = 0.0;

  int max_iterations = 20;  ///< Ceres iterations per frame
  /// Frames with fewer visible driving markers are not solved (flagged).
  int min_markers = 3;

  bool Check(std::string* why = nullptr) const;
};

/// The result of one frame.
struct FrameFit {
  Vertices displacements;  ///< #V×3, mesh units, source frame (head-fixed)
  Vertices site_values;    ///< #M×3 fitted u (mm, head frame)
  bool solved = false;     ///< false: too few markers, zero displacement
  int num_markers = 0;     ///< visible driving markers used
  double rms_residual_mm = 0;  ///< RMS ‖u_j − δ_j‖ over visible markers
  double max_residual_mm = 0;
  std::vector<int> rejected;  ///< markers with residual > rejection threshold
  /// Markers dropped by the leave-one-out test (outlier_threshold_mm).
  std::vector<int> outliers;
  int iterations = 0;         ///< Ceres iterations (0: closed form accepted)
};

/// Vertex pairs joined across slits by MarkerFitOptions::corner_join_fraction
/// (exposed for tests): for every boundary loop of T, its corners are the
/// two loop vertices farthest apart; vertices of the two sides at the same
/// relative arc length from a corner, within `fraction` of it, are paired
/// when their gap is below 2.5× that arc and 15 % of the loop's width.
std::vector<std::pair<int, int>> SlitCornerPairs(const Triangles& T,
                                                 const Vertices& X,
                                                 double fraction);

class MarkerFitSolver {
 public:
  /// Sets up everything once per actor: surface distances, kernel matrices,
  /// the dense operator A (#V×M) and the Ceres problem.
  /// \param source the source mesh (positions in mesh units, neutral).
  /// \param sites M marker sites on the source mesh.
  /// \param weights M data weights ≥ 0 (empty: all 1).
  /// \param source_from_head 3×3 linear map (scale·rotation) from head-frame
  ///        mm to mesh units.
  /// \throws InvalidInputError on bad options, no sites, a site outside the
  ///         mesh, non-finite input; SolverError if K cannot be factored.
  MarkerFitSolver(const Mesh& source, const std::vector<SurfacePoint>& sites,
                  const Eigen::VectorXd& weights, const Mat3& source_from_head,
                  const MarkerFitOptions& options = {});
  ~MarkerFitSolver();
  MarkerFitSolver(const MarkerFitSolver&) = delete;
  MarkerFitSolver& operator=(const MarkerFitSolver&) = delete;

  /// Fits one frame.
  /// \param displacements_in_head #M×3 δ_j (mm, head frame); rows of
  ///        invisible markers are ignored (may be NaN).
  /// \param visible M flags; a visible row with a non-finite value is
  ///        treated as invisible.
  /// \throws InvalidInputError on mismatched sizes.
  FrameFit SolveFrame(const Vertices& displacements_in_head,
                      const std::vector<bool>& visible);

  /// Forgets the previous frame (the temporal term restarts).
  void ResetTemporal();

  /// Chooses λ by generalised cross-validation of the quadratic fit
  /// (hat matrix H(λ) = (I + λS)⁻¹ per coordinate) summed over the given
  /// frames' fully visible markers; log-grid plus golden-section search
  /// over [1e-12, 1e2] (S has trace M). Does not change the solver.
  /// \param frames each #M×3 displacements (mm); rows with NaN are skipped
  ///        (a frame with any NaN row is skipped entirely).
  /// \returns λ, or the current regularization if no frame is usable.
  double EstimateRegularizationGcv(const std::vector<Vertices>& frames) const;
  /// Replaces λ (≥ 0).
  void SetRegularization(double lambda);

  int num_sites() const;
  int num_vertices() const;
  double kernel_radius() const;  ///< s actually used (mesh units)
  double regularization() const;
  /// The precomputed dense operator A = G K⁻¹ (#V×M).
  const Eigen::MatrixXd& dense_operator() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace exclone::solve
