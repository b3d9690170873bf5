// Expression cloning (Noh & Neumann 2001, §2) as a precomputed linear
// operator: built once for a source and a target face, it maps any source
// motion (displacements from the source neutral) to target motion with one
// sparse product per frame.
//
//   CloneOperator op = CloneOperator::Build(source, source_landmarks,
//                                           target, target_landmarks);
//   Vertices target_motion = op.ApplyMotion(source_motion);  // per frame
//
// Build runs: landmark matching (and, by default, the target mapped into
// the source's frame by the landmarks' affine map) → lip contact lines
// (§2.3, eq. 19) → RBF morph (§2.1.1) → cylindrical projection onto the
// target (§2.1.2) → temporary lip alignment → projection of the target
// vertices onto the deformed source (eq. 18) → direction and magnitude
// adjustment (§2.2) → assembly of m_t = Σ_k b_k T_k m_k (eqs 16–18) as a
// sparse matrix.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SparseCore>

#include "exclone/clone/boundary_correspondence.h"
#include "exclone/clone/cylindrical_projection.h"
#include "exclone/clone/dense_refinement.h"
#include "exclone/clone/landmarks.h"
#include "exclone/clone/lip_contact_line.h"
#include "exclone/clone/motion_adjustment.h"
#include "exclone/clone/motion_gradient.h"
#include "exclone/clone/rbf_morph.h"
#include "exclone/clone/target_parts.h"
#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"

namespace exclone::clone {

namespace internal {
class GradientApply;  // clone/src/gradient_apply.h
struct LazyMatrix;    // clone/src/clone_operator.cpp
}

/// How each target vertex finds its source triangle (eq. 18).
enum class ReverseProjection {
  kCylindrical,   ///< the paper: the §2.1.2 ray projection, reversed
  kClosestPoint,  ///< closest point on the deformed source (naive baseline)
};

/// How the per-vertex transforms T of eq. 16 are estimated.
enum class AdjustmentEstimator {
  /// The paper (§2.2): local frames from normals and an incident edge of the
  /// source and the deformed source (R), local bounding-box ratios (S).
  kFramesAndBoxes,
  /// T = the Jacobian of the RBF morph at the source vertex (a volume morph
  /// carries the local frame and scale of the whole neighbourhood, normal
  /// direction included), split as T = S·R by polar decomposition (R the
  /// closest rotation: the direction adjustment; S the symmetric stretch:
  /// the magnitude adjustment). Not in the paper; exact for affine targets.
  kMorphJacobian,
  /// One T for every vertex: the linear part of the least-squares affine
  /// map from the source to the target landmarks (split by polar
  /// decomposition as above). Follows a global rotation and anisotropic
  /// scale of the target and nothing local. Not in the paper.
  kGlobalAffine,
};

/// How the source motion is interpolated inside the source triangle a
/// target vertex is bound to (eq. 18).
enum class MotionInterpolation {
  /// The paper: m_t = Σ_k b_k T_k m_k over the triangle's 3 vertices.
  kLinear,
  /// m_t = Σ_k b_k T_k [m_k + ½ G_k (p − x_k)], p = Σ_k b_k x_k the bound
  /// point on the source neutral triangle, x_k its vertices, G_k the
  /// motion's surface gradient at x_k (3×3, least squares over the 1-ring
  /// edges in the tangent plane, G_k n_k = 0; motion_gradient.h). Exact for
  /// quadratic fields where G is exact (linear interpolation errs by
  /// +½ Σ b_k d_kᵀ H d_k, the Taylor blend by −½ of it). Still linear in
  /// the motion: each row reaches the 1-rings of the triangle's vertices.
  /// Vertices whose 1-ring spans fewer than two tangent directions, and
  /// mouth corners touching both lips, have G = 0; no gradient takes a
  /// neighbour from the other lip (lip labels). Not in the paper.
  kGradientCorrected,
};

struct CloneOptions {
  /// The default morph adds the affine term to the paper's multiquadrics
  /// (λ by GCV, Hardy s_j): it reproduces the identity and any affine map
  /// of the landmarks, which the pure morph does not (PaperOptions()).
  RbfMorphOptions morph{/*estimate_lambda=*/true, /*lambda=*/1e-2,
                        /*gcv_tolerance=*/1e-6, /*gcv_max_iterations=*/500,
                        /*affine=*/true, /*shape=*/-1.0};
  /// Estimate the morph's three λ along the source's axes carried onto the
  /// target (morph.lambda_frame = the rotation of the polar split of the
  /// landmarks' least-squares affine map), not along the target file's
  /// x, y, z (the paper; PaperOptions()): a target turned in its file gets
  /// the same clone, turned (before, 8 % of the largest motion off for a
  /// 30° turn), and an upright target the paper's λ along its upright
  /// axes. Overrides morph.lambda_frame.
  bool lambda_along_source_axes = true;
  CylindricalProjectionOptions projection;
  MotionAdjustmentOptions adjustment;
  /// Default: kGlobalAffine (measured best on issue 3's cases 3–4 and the
  /// one that carries units, pose and anisotropic scale of any target);
  /// the paper's is kFramesAndBoxes (PaperOptions()).
  AdjustmentEstimator estimator = AdjustmentEstimator::kGlobalAffine;
  /// kMorphJacobian: passes of 1-ring averaging of the Jacobians over the
  /// source mesh before the polar split (the RBF's Jacobian varies at the
  /// scale of the landmark spacing; the paper smooths its factors too).
  int jacobian_smoothing_passes = 0;
  LipOptions lips;
  /// Each mesh's up direction in its own frame (non-zero; normalised by
  /// Build), which tells the upper lip from the lower (lip lines, lip
  /// labels) and along which the lip contact pushes the target's lips
  /// apart. Build uses these, not lips.up. Default +Y, the convention; a
  /// Z-up export has (0, 0, 1) (`exclone clone --target-up z`).
  Vec3 source_up = Vec3::UnitY();
  Vec3 target_up = Vec3::UnitY();
  /// Take the target's up from the landmarks instead of target_up: source_up
  /// carried onto the target by the landmarks' rotation (the rotation of
  /// the polar split of their least-squares affine map), snapped to the
  /// nearest signed coordinate axis when within 45° of it (meshes come out
  /// of modelling tools axis-aligned; a head's own pitch against the source
  /// should not tilt its lips' push). A Z-up export given with landmark
  /// files then gets its upper and lower lips told apart and pushed apart
  /// along +Z (before: along +Y, sideways across the lips), and the clone
  /// of a target turned by a multiple of 90° is the turned clone. CloneJob
  /// sets it false when the target's axes are named (`--target-up`).
  bool target_up_from_landmarks = true;
  /// Project the morphed source onto the target (§2.1.2). false: the
  /// deformed source is the morph alone.
  /// Default off: the morph alone is the deformed source and each target
  /// vertex takes its closest point on it (the paper's cylindrical
  /// projection both ways costs 1–3 points of eq. 20 on issue 3's cases:
  /// radial rays slide tangentially where the face is oblique to the axis).
  bool project_source = false;
  ReverseProjection reverse = ReverseProjection::kClosestPoint;
  /// Handle the lip contact line (§2.3) when it is found on both meshes.
  bool use_lip_contact_line = true;
  /// Keep the target's lips from passing through each other when a frame is
  /// applied (LipContact, lip_contact_line.h; not in the paper): ApplyMotion
  /// and ApplyAnimation push overlapping lips apart after the sparse
  /// product. Needs the lip lines on both meshes.
  bool lip_contact = true;
  LipContactOptions contact;
  /// Add the lip lines' points to the RBF correspondences (eq. 19). Every
  /// lip_point_stride-th source lip vertex is used (1: all, the paper).
  bool lip_points_in_morph = true;
  int lip_point_stride = 1;
  /// Pair points along matched boundary loops (neck cut, eye openings, an
  /// open mouth slit not paired as lip lines) as extra RBF correspondences
  /// (boundary_correspondence.h; not in the paper).
  bool boundary_loop_points = true;
  BoundaryCorrespondenceOptions boundary;
  /// Correspondence refinement (non-rigid ICP, not in the paper): after the
  /// landmark morph, icp_samples farthest-point-sampled source vertices are
  /// added as extra RBF centres whose targets are the closest target-surface
  /// points to their morphed positions; the morph is refitted (λ as in
  /// icp_lambda) icp_iterations times. 0 iterations: the paper's landmark
  /// morph. Default: 8 iterations annealed from 1e7 to 10 × icp_lambda (measured
  /// on issue 3's cases 2–5 and the flipped triangles of the targets
  /// without a reference, 2026-12-13: clone/README.md "Correspondence
  /// refinement").
  int icp_iterations = 8;
  int icp_samples = 1000;
  /// ICP targets move the morphed sample along the target normal at its
  /// closest point only (point-to-plane) instead of onto the closest point.
  bool icp_point_to_plane = false;
  /// A sample whose closest target point lies on the target's boundary (a
  /// neck cut, a face mask's rim, the mouth slit's or an eye's edge) has
  /// no partner on the target: the source reaches past the target there
  /// (ICT's neck onto a head cut at the jaw). Such a sample stays where the
  /// current morph puts it in that iteration instead of being pulled onto
  /// the boundary curve, along which its closest point slides by
  /// centimetres between iterations and from one rounding to the next
  /// (Turk & Levoy 1994 discard such pairs).
  bool icp_reject_boundary = true;
  /// Stiffness annealing: ICP iteration k of K (k = 0 … K−1) refits with
  /// icp_lambda scaled by icp_lambda_start^(1−k/(K−1)) ·
  /// icp_lambda_end^(k/(K−1)): a stiff morph first (the large-scale
  /// alignment, the landmarks held only loosely), relaxed towards
  /// icp_lambda_end × icp_lambda. Both 1: every iteration at icp_lambda.
  double icp_lambda_start = 1e7;
  double icp_lambda_end = 10.0;
  /// The ridge λ of the ICP refits before the annealing factor, one for
  /// all three coordinates, in the units of morph.lambda (given for faces
  /// in cm; Build rescales it by the source's detected unit², as it does
  /// morph.lambda). The landmark morph's λ stays the GCV estimate (the
  /// paper's); GCV is not re-run on the closest-point goals: their error
  /// is tangential and correlated, not the white noise GCV assumes, and
  /// their GCV has several basins (on MakeHuman: λ_y ≈ 0.03 and ≈ 3e-5)
  /// from which the re-estimation picked one by the mesh's rounding and
  /// triangulation (the same head with its quads split along the other
  /// diagonal gave a clone 7 % of the RMS motion off; 1.8 % with a fixed
  /// λ). One λ for the three coordinates is also independent of the
  /// target's axes. ≤ 0: re-estimate by GCV at every refit (sessions 4–11).
  /// With a fixed morph λ (morph.estimate_lambda false) the refits use it.
  double icp_lambda = 3e-2;
  /// Compute the correspondence (lips, morph, ICP, projection, binding,
  /// local transforms) with the target mapped into the source's frame by
  /// the inverse of the landmarks' least-squares affine map x ↦ A x + t,
  /// then carry the result back: every T becomes A·T, the outputs are in
  /// the target's own frame. The clone of a target moved by any affine map
  /// (a turn, a translation, an anisotropic scale, other units) is then the
  /// moved clone (closest points, distances and the GCV are measured in
  /// the same frame whatever the target's pose and proportions); before,
  /// only turns were followed (lambda_along_source_axes). Not in the paper
  /// (PaperOptions(), NaiveBaselineOptions(): false). Skipped, with a
  /// warning, when A is not a proper map (det ≤ 0: a mirrored landmark set;
  /// condition number > 1e3) or the landmarks do not determine it (below).
  bool correspond_in_source_frame = true;
  /// The landmarks determine A when no single one decides it: the maps
  /// fitted without landmark i, A₋ᵢ, all satisfy ‖A⁻¹A₋ᵢ − I‖_F ≤ this
  /// (4 landmarks never do). Measured with the §3 automatic landmarks
  /// (clone/README.md, session 13): built-in heads 0.08–0.21, MakeHuman
  /// 0.15, Lee Perry-Smith 0.27, MediaPipe 0.70, Demosthenes 1.4 (without
  /// its side_left the map's x scale doubles), Suzanne 2.5; the 70
  /// hand-given landmarks of issue 3's cases are far below.
  double source_frame_max_change = 0.5;
  /// Dense refinement of the morphed source onto the target before the
  /// binding (dense_refinement.h: one smooth displacement per source
  /// vertex; lip-line vertices paired by eq. 19 keep their place). Not in
  /// the paper.
  DenseRefinementOptions dense;
  /// Landmark names that give the mouth corners (subject's right, left);
  /// used to find an open mouth slit and to order the lip lines.
  std::string lip_corner_right = "mouth_corner_right";
  std::string lip_corner_left = "mouth_corner_left";
  /// Interpolation of the source motion inside the bound triangle.
  /// Default: kGradientCorrected (issue 3 case 2: 3.17 % → 1.40 %; applied
  /// by the factored kernels at several thousand frames/s at 20k target
  /// vertices, clone/README.md); the paper's is kLinear (PaperOptions()).
  MotionInterpolation interpolation = MotionInterpolation::kGradientCorrected;
  /// The 1-ring gradients of kGradientCorrected.
  GradientStencilOptions gradient;
  /// Targets made of several connected parts (target_parts.h: a head with
  /// eyeballs, teeth, lashes): the largest part is the skin, the others are
  /// "secondary" parts, numbered 1, 2, … from the largest (MeshParts order,
  /// as CloneSummary::parts lists them). part_motion is every secondary
  /// part's rule unless part_motion_overrides names it ({part, rule}).
  PartMotion part_motion = PartMotion::kRigid;
  std::vector<std::pair<int, PartMotion>> part_motion_overrides;
  /// Compute the correspondence (ICP, lip lines and labels, boundary loops,
  /// the forward projection) on the skin alone: a secondary part in front
  /// of or inside the skin (an eyeball in the eye opening) would otherwise
  /// pull the morphed source onto itself. Every target vertex, skin or not,
  /// is still bound to the deformed source (eq. 18). false: every part (as
  /// before session 10).
  bool correspond_on_skin_only = true;
  /// Threads for the build (0: one per hardware thread). The operator does
  /// not depend on it (every per-vertex result has its own slot).
  int num_threads = 0;

  bool Check(std::string* why = nullptr) const;
};

/// The naive transfer the issue measures against: a multiquadric warp with
/// an affine term interpolating the landmarks (λ = 0), no projection of the
/// source, closest point from each target vertex to the warped source, and
/// the unadjusted motion copied with barycentric weights; no lip handling;
/// every part of a several-part target follows (PartMotion::kFollow).
CloneOptions NaiveBaselineOptions();

/// The paper's §2 exactly: pure Hardy multiquadrics (s_j = nearest other
/// centre, λ by GCV), cylindrical projection of the morphed source and of
/// the target vertices, frames-and-boxes direction and magnitude
/// adjustment (eqs 11–16), lip contact lines with eq. 19 points; no
/// boundary loops, no ICP; every part of a several-part target follows.
CloneOptions PaperOptions();

/// RMS distance of a human face's landmarks from their centroid, in cm
/// (ICT's 68 Multi-PIE + mouth corners: 5.9; the built-in heads' automatic
/// landmarks 6.3–7.6).
inline constexpr double kFaceLandmarkRadiusCm = 7.0;

/// The unit of a face mesh from its landmarks (#n×3, mesh units): the power
/// of ten u such that the landmarks' RMS radius / u is nearest to a human
/// face's in centimetres (kFaceLandmarkRadiusCm, on a log scale): 1 for a
/// face in cm, 10 in mm, 0.01 in m, 0.1 in dm. 1 when n = 0 or the points
/// coincide or are not finite. Build uses it to express the options'
/// absolute quantities (the GCV's λ and tolerance, the lips' duplicate
/// tolerance, given for a face in cm) in each mesh's units, so the same
/// faces in mm, cm or m give the same operator. Other factors (inches) are
/// not detected.
double DetectFaceUnit(const Vertices& landmarks);

struct CloneSummary {
  int num_source_vertices = 0;
  int num_target_vertices = 0;
  int num_landmarks = 0;             ///< matched by name
  /// DetectFaceUnit of the matched landmarks: mesh units per centimetre
  /// of a face (10: the mesh is in mm).
  double source_unit = 1.0, target_unit = 1.0;
  int num_lip_correspondences = 0;   ///< added by eq. 19
  int num_boundary_loops = 0;        ///< boundary loops matched
  int num_boundary_correspondences = 0;  ///< loop points added
  /// The landmark morph's λ and GCV per coordinate (per column of
  /// morph.lambda_frame), before the ICP refits (icp_lambda below).
  Eigen::Vector3d lambda = Eigen::Vector3d::Zero();
  Eigen::Vector3d gcv = Eigen::Vector3d::Zero();
  Eigen::Vector3i gcv_iterations = Eigen::Vector3i::Zero();
  /// Of the morph, in the units of the frame the correspondence ran in
  /// (the source's with in_source_frame, else the target's).
  double max_landmark_residual = 0;
  /// CloneOptions::correspond_in_source_frame. frame_fitted: the option was
  /// on and ≥ 4 landmarks matched; frame_linear / frame_translation are
  /// then the landmarks' least-squares map target = A·source + t (target
  /// units), frame_change its leave-one-out change (infinite with 4
  /// landmarks; CloneOptions::source_frame_max_change). in_source_frame:
  /// the correspondence used it; lambda, gcv and icp_lambda are then in the
  /// source's frame and units.
  bool frame_fitted = false;
  bool in_source_frame = false;
  Mat3 frame_linear = Mat3::Identity();
  Vec3 frame_translation = Vec3::Zero();
  double frame_change = 0;
  /// ICP samples, and those of its last iteration whose closest target
  /// point lay on the target's boundary (left where the morph put them
  /// with CloneOptions::icp_reject_boundary, else pulled onto it).
  int icp_samples = 0;
  int icp_boundary_samples = 0;
  /// The λ of the last ICP refit per coordinate (after the annealing
  /// factor; 0 without ICP). lambda / gcv above are the landmark morph's.
  Eigen::Vector3d icp_lambda = Eigen::Vector3d::Zero();
  int forward_ray_hits = 0;          ///< morphed source → target
  int forward_misses = 0;            ///< rays missed: closest point used
  int forward_far_hits = 0;          ///< hits rejected: closest point used
  int reverse_ray_hits = 0;          ///< target → deformed source
  int reverse_misses = 0;
  int reverse_far_hits = 0;
  std::string source_lips = "none";  ///< "none", "duplicated", "open_slit"
  std::string target_lips = "none";
  int lip_flipped_before = 0;  ///< triangles flipped by the lip alignment
  int lip_flipped_after = 0;   ///< still flipped after propagation
  int lip_propagation_rings = 0;
  int lip_contact_vertices = 0;  ///< target vertices the lip contact moves
  MotionAdjustmentSummary adjustment;
  DenseRefinementSummary dense;
  /// Non-zeros of matrix() (counted without assembling it for a
  /// gradient-corrected operator, whose matrix is made on demand).
  std::size_t nonzeros = 0;
  /// kGradientCorrected: source vertices without a gradient (G = 0).
  int gradient_fallback_vertices = 0;
  /// The target's secondary parts (all connected parts but the largest,
  /// largest first: part k is parts[k − 1]) and the rule each got.
  struct Part {
    int vertices = 0;
    PartMotion motion = PartMotion::kRigid;
  };
  std::vector<Part> parts;
  std::vector<std::string> warnings;  ///< also sent to LogWarning
  // Wall-clock seconds per stage.
  double seconds_validation = 0, seconds_morph = 0, seconds_projection = 0, seconds_lips = 0,
         seconds_reverse = 0, seconds_adjustment = 0, seconds_assembly = 0,
         seconds_total = 0;

  /// A few lines for a terminal.
  std::string BriefReport() const;
};

class CloneOperator {
 public:
  /// 3·#target × 3·#source; row 3i+a is coordinate a of target vertex i,
  /// column 3j+c coordinate c of source vertex j.
  using Matrix = Eigen::SparseMatrix<float, Eigen::RowMajor, int>;

  CloneOperator() = default;

  /// Builds the operator.
  /// \param source, target neutral meshes (mesh units; each its own).
  /// \param source_landmarks, target_landmarks matched by name (≥ 4).
  /// \throws InvalidInputError for mismatched landmark names (listed), too
  ///         few, duplicated or coplanar landmarks, non-finite or faceless
  ///         meshes, invalid options; SolverError for a singular morph.
  ///         Defects that still allow a result (non-manifold or unoriented
  ///         target, rays that miss) are counted in the summary.
  static CloneOperator Build(const Mesh& source,
                             const LandmarkSet& source_landmarks,
                             const Mesh& target,
                             const LandmarkSet& target_landmarks,
                             const CloneOptions& options = {},
                             CloneSummary* summary = nullptr);

  int num_source_vertices() const { return static_cast<int>(source_neutral_.rows()); }
  int num_target_vertices() const { return static_cast<int>(target_neutral_.rows()); }
  /// The operator as a sparse matrix (3·#target × 3·#source, float): the
  /// reference the kernels are checked against and what Save writes. A
  /// gradient-corrected operator from Build assembles it on the first call
  /// (≈ 0.2 s at 100k target vertices; Apply never needs it); safe to call
  /// from several threads at once, and shared by copies.
  const Matrix& matrix() const;
  const Vertices& source_neutral() const { return source_neutral_; }
  const Vertices& target_neutral() const { return target_neutral_; }

  /// Target motion (#target×3) for a source motion (#source×3, displacements
  /// from the source neutral): the sparse product, then (with lip_contact,
  /// when the operator has contact data) the lip contact push. The push is
  /// not linear: blendshapes meant to be mixed later are cloned with
  /// lip_contact = false and the contact applied to the mixed frame.
  /// \param num_threads threads of the product (ApplyOptions::num_threads:
  ///        1 the calling thread, 0 all hardware threads; the result does
  ///        not depend on it).
  /// \throws InvalidInputError if the row count differs.
  Vertices ApplyMotion(const Vertices& source_motion,
                       bool lip_contact = true, int num_threads = 1) const;
  /// The per-frame steps after the product, in place on a target motion
  /// (3·#target floats, xyz interleaved, as Apply writes it): the lip
  /// contact push (when lip_contact and the operator has contact data),
  /// then the secondary parts' rules (part_rules()). ApplyMotion,
  /// ApplyAnimation and ApplyFrames run it; a caller of the raw Apply
  /// (a live viewer) runs it after each product.
  void FinishMotion(float* target_motion, bool lip_contact = true) const;
  /// The raw product: target_motion[3·#target] = M · source_motion[3·#source]
  /// (xyz interleaved, float). The hot path. Linear operators: a
  /// fixed-stride kernel over the compact layout (see compact_bytes()); the
  /// result equals the CSR product matrix()·x bit for bit (same float
  /// terms, same order). Gradient-corrected operators (built, or loaded
  /// from a version-2 file): the factored form (see gradient_bytes()),
  /// per frame the gradients G_s of the source vertices in use, then per
  /// target vertex Σ_k b_k T_k m_k + T_k G_k c_k; equal to matrix()·x up to
  /// float rounding (≈1e-6 of the largest output; other terms, another
  /// order). Single-threaded (the threaded Apply below gives the same
  /// bits); may be called from several threads at once.
  void Apply(const float* source_motion, float* target_motion) const;
  /// The kernels of the compact and the factored layouts (each layout's
  /// kernels give the same bits).
  enum class Kernel {
    kAuto,      ///< the best of the below this CPU has
    kAvx2,      ///< x86-64 with AVX2 (checked at run time)
    kSse2,      ///< x86-64 baseline
    kPortable,  ///< plain C++ loops (the compiler's vectorisation)
    /// x86-64 with AVX-512F (checked at run time): the factored kernel's
    /// target pass; the compact (linear) layout runs its AVX2 kernel.
    kAvx512,
  };
  /// Whether `kernel` runs on this CPU and build.
  static bool KernelAvailable(Kernel kernel);
  /// Apply with a chosen kernel (tests and benchmarks compare them); the
  /// CSR product whatever the kernel when there is no compact or factored
  /// form.
  /// \throws InvalidInputError if !KernelAvailable(kernel).
  void Apply(const float* source_motion, float* target_motion,
             Kernel kernel) const;

  /// Fewest target vertices per thread of the threaded Apply by default:
  /// below 2 × this a frame is applied on the calling thread alone
  /// (clone/README.md "Session 8": handing a chunk to a worker costs
  /// ≈ 1 µs when it is awake and 50–100 µs or more when it sleeps, against
  /// ≈ 30 µs of work per 10k target vertices; forced splits of 3k and 7.5k
  /// targets were slower, 20k faster).
  static constexpr int kMinTargetVerticesPerThread = 8192;
  /// How the threaded Apply runs.
  struct ApplyOptions {
    Kernel kernel = Kernel::kAuto;
    /// 1: the calling thread only (the same as Apply(x, y, kernel));
    /// 0: one per hardware thread; n > 1: up to n.
    int num_threads = 1;
    /// A frame is split into at most #target / this chunks (threading a
    /// small target does not pay); 1 splits any target with ≥ 2 vertices
    /// per thread (tests).
    int min_target_vertices_per_thread = kMinTargetVerticesPerThread;
  };
  /// Apply on several threads: the frame is split into contiguous chunks
  /// of target vertices (for the gradient-corrected form: of its target
  /// pass, each chunk first running the gradient pass over the source
  /// blocks its vertices read, in its thread's own scratch), run by the
  /// calling thread and the workers of a process-wide pool
  /// (hardware_concurrency − 1 persistent threads, made on the first
  /// threaded call, never joined). Every output is written by one chunk
  /// and computed by the same kernel code from the same inputs as the
  /// single-threaded Apply: **the result is bit for bit Apply(x, y,
  /// kernel)'s**, whatever the thread count and whichever thread runs
  /// which chunk. Quiet; throws only as Apply does (and std::bad_alloc).
  ///
  /// Thread-safety: may be called from several threads at once (on the same
  /// or different operators). The pool serves one call at a time: a call
  /// made while another thread's call holds it runs single-threaded (on a
  /// machine with as many busy callers as cores that is the faster way
  /// anyway). The calling thread always works on its own frame, so a
  /// worker that is late (asleep, or preempted by another process) delays
  /// the frame by at most its own chunk. Idle workers spin for ≈ 200 µs
  /// after a job (a frame loop hands over in ≈ 1 µs), then sleep.
  /// \throws InvalidInputError if !KernelAvailable(options.kernel) or
  ///         num_threads or min_target_vertices_per_thread < 0.
  void Apply(const float* source_motion, float* target_motion,
             const ApplyOptions& options) const;
  /// How many chunks Apply(x, y, options) splits a frame into (1: single-
  /// threaded): min(threads, #target / min_target_vertices_per_thread),
  /// at most one per 256 target vertices of the factored form (its split
  /// points) or per 8-vertex block of the compact one.
  int ApplyChunks(const ApplyOptions& options) const;
  /// Bytes of the layout Apply streams: per target vertex 3 source vertex
  /// indices (int32) and the combined 3×9 row block [b1·T1 | b2·T2 | b3·T3]
  /// (float), 120 bytes, interleaved in blocks of 8 vertices (the last
  /// block padded; 4 bytes per block for a flag word, plus alignment). 0 when the matrix does not have the
  /// one-triangle-per-vertex structure (a foreign file, or the rows of
  /// MotionInterpolation::kGradientCorrected) and Apply falls back
  /// to the CSR product.
  std::size_t compact_bytes() const {
    return compact_.size() * sizeof(CompactBlock);
  }
  /// Bytes of the factored gradient-corrected layout Apply streams per
  /// frame: per source vertex in use T (3×3) and its 1-ring stencil (index
  /// + 3 floats per neighbour, in 8-vertex slots padded to the block's
  /// largest ring), per target vertex 3 corners (scratch row, b_k and
  /// c_k = ½ b_k (p − x_k)). 0 when the operator has no factored form
  /// (linear operators, files of version 1).
  std::size_t gradient_bytes() const;
  /// Bytes of the per-frame scratch of the factored form (12 floats per
  /// source vertex in use: T_s m_s and T_s G_s), written by the gradient
  /// pass and read back by the target pass; 0 without a factored form.
  std::size_t gradient_scratch_bytes() const;
  /// Clones an animation of absolute source positions (#V_source per frame)
  /// into absolute target positions: target_neutral + M·(frame − source_neutral),
  /// with the lip contact push per frame.
  /// \param num_threads 1: the calling thread; 0: one per hardware thread;
  ///        n > 1: up to n. With ≥ 2 frames the frames are split into
  ///        ≈ 8 contiguous ranges per thread, claimed by the calling thread
  ///        and up to n − 1 workers of the threaded Apply's pool, each
  ///        frame applied single-threaded; a single frame uses the
  ///        threaded Apply. The result does not depend on it (bit for
  ///        bit).
  /// \throws InvalidInputError if the vertex count differs or
  ///         num_threads < 0.
  Animation ApplyAnimation(const Animation& source, int num_threads = 1) const;
  /// ApplyAnimation on a block of frames held by the caller, for takes
  /// streamed through memory a block at a time (ClonePc2Animation):
  /// `source_frames` is num_frames × (3·#V_source) floats of absolute
  /// source positions (row f = x0 y0 z0 x1 … of frame f), `target_frames`
  /// receives num_frames × (3·#V_target) floats of absolute target
  /// positions. Each frame's result is bit for bit what ApplyAnimation gives
  /// it, whatever the block boundaries and num_threads (as there).
  /// \pre the arrays do not overlap.
  /// \throws InvalidInputError if num_frames < 0 or num_threads < 0.
  void ApplyFrames(const float* source_frames, int num_frames,
                   float* target_frames, int num_threads = 1) const;

  /// Saves to a binary file (atomically): magic "EXCLONEOP1" (or
  /// "EXCLONEOP2" when the operator has a factored gradient-corrected form),
  /// sizes, the CSR matrix (float), both neutrals (double), then the
  /// factored form (tag "GRAD", version 2 only) and the lip contact section
  /// if there is one (tag "LIPC"; files without it still load). A built
  /// gradient-corrected operator assembles its matrix here if matrix() has
  /// not yet.
  void Save(const std::filesystem::path& path) const;
  /// Reads versions 1 and 2. A version-1 file of a gradient-corrected
  /// operator loads without its factored form (Apply then runs the CSR
  /// product: the same result, ≈10× slower).
  /// \throws IoError naming the file on a wrong magic, truncation,
  ///         inconsistent sizes/indices, or a factored form whose product
  ///         differs from the matrix's.
  static CloneOperator Load(const std::filesystem::path& path);

  // What the build found, for inspection and tests (empty after Load).
  /// Per target vertex: its enclosing source triangle and weights (eq. 18).
  const std::vector<SurfacePoint>& target_bindings() const { return bindings_; }
  /// Per source vertex: T = S·R (eq. 16).
  const std::vector<Mat3>& transforms() const { return transforms_; }
  /// The source after the morph and the projection (#source×3).
  const Vertices& deformed_source() const { return deformed_source_; }
  /// The lip lines and labels (+1 upper, −1 lower, 0 neither) per mesh.
  const LipLines& source_lips() const { return source_lips_; }
  const LipLines& target_lips() const { return target_lips_; }
  const std::vector<int>& source_lip_labels() const { return source_labels_; }
  const std::vector<int>& target_lip_labels() const { return target_labels_; }
  /// The target's lip contact data (empty: no push). Kept by Save/Load.
  const LipContact& lip_contact() const { return lip_contact_; }
  /// The target's secondary parts and their per-frame rules (empty: a
  /// one-part target). Kept by Save/Load.
  const PartMotionRules& part_rules() const { return parts_; }
  /// Sets every secondary part's rule to `all`, then the listed ones
  /// ({part, rule}, 1-based) — a saved operator re-ruled without a rebuild.
  /// \throws InvalidInputError naming a part the target does not have.
  void SetPartMotion(PartMotion all,
                     const std::vector<std::pair<int, PartMotion>>& overrides = {});

 private:
  // Eight target vertices (lanes) side by side, so that one SIMD operation
  // serves four (SSE) or eight (AVX2) vertices: per lane the (up to) three source vertices of its
  // triangle, sorted, and its 3×9 block. Unused slots repeat the lane's
  // first vertex with zero coefficients; unbound vertices (and the padding
  // lanes of the last block) have vertex 0, zero coefficients and their
  // bit in `unbound` set (their output is written as 0).
  static constexpr int kLanes = 8;
  struct alignas(32) CompactBlock {
    float m[27][kLanes];  ///< m[9a + 3q + c][lane] = (b_q T_q)(a, c)
    /// offset[q][lane] = 3·v_q: where source vertex v_q's x is in the motion.
    std::int32_t offset[3][kLanes];
    std::int32_t unbound = 0;  ///< bit `lane`
    /// 1: a lane reads the last source vertex, whose 16-byte load (x, y, z
    /// and one float more) would run past the motion: the kernels gather
    /// this block with 4-byte loads.
    std::int32_t reads_last_vertex = 0;
  };
  void BuildCompact(int num_threads = 0);
  // The compact kernel `kernel` (kAvx2, kSse2 or kPortable) over blocks
  // [block_begin, block_end): target vertices from kLanes · block_begin.
  void ApplyCompactBlocks(std::size_t block_begin, std::size_t block_end,
                          const float* source_motion, float* target_motion,
                          Kernel kernel) const;

  // Eigen 3.4's SparseMatrix has no move constructor or assignment, so the
  // operator's implicit moves (Build's return, `op = Build(...)`) copied the
  // matrix: 75 MB and ≈ 0.2 s for a gradient-corrected operator of 100k
  // target vertices. Moves swap it here; copies still copy.
  struct MovableMatrix : Matrix {
    MovableMatrix() = default;
    MovableMatrix(const MovableMatrix&) = default;
    MovableMatrix& operator=(const MovableMatrix&) = default;
    MovableMatrix(MovableMatrix&& o) noexcept { swap(o); }
    MovableMatrix& operator=(MovableMatrix&& o) noexcept {
      swap(o);
      return *this;
    }
    template <typename Other>
    MovableMatrix& operator=(const Other& other) {
      Matrix::operator=(other);
      return *this;
    }
  };
  MovableMatrix matrix_;
  std::vector<CompactBlock> compact_;
  /// kGradientCorrected: the factored form Apply uses (immutable, shared
  /// by copies).
  std::shared_ptr<const internal::GradientApply> gradient_;
  /// A built gradient-corrected operator's matrix, assembled on first use
  /// (matrix_ stays empty); null otherwise.
  std::shared_ptr<internal::LazyMatrix> lazy_matrix_;
  Vertices source_neutral_, target_neutral_;
  std::vector<SurfacePoint> bindings_;
  std::vector<Mat3> transforms_;
  Vertices deformed_source_;
  LipLines source_lips_, target_lips_;
  std::vector<int> source_labels_, target_labels_;
  LipContact lip_contact_;
  PartMotionRules parts_;
  friend class CloneBuilder;
};

/// Builds the sparse operator from bindings and transforms (eqs 17–18):
/// rows 3i..3i+2 = Σ_k b_k T_{v_k} at columns of source vertex v_k.
/// \param num_threads 0: one per hardware thread; the result does not
///        depend on it.
CloneOperator::Matrix AssembleCloneMatrix(
    const MeshTopology& source_topology,
    const std::vector<SurfacePoint>& target_bindings,
    const std::vector<Mat3>& transforms, int num_threads = 0);

/// The gradient-corrected operator (MotionInterpolation::kGradientCorrected):
/// rows 3i..3i+2 = Σ_k b_k T_{v_k} [E_{v_k} + ½ Σ_j s_kj (E_j − E_{v_k})],
/// s_kj = g_{v_k j}·(p − x_{v_k}), E_v the 3×3 identity at the columns of
/// source vertex v; blocks of the same vertex merged, columns sorted.
/// \param source_positions the source neutral (#source×3) the stencil was
///        built on.
/// \param source_labels, target_labels lip labels (+1 upper, −1 lower, 0)
///        or empty: a corner whose stencil reaches a source vertex labelled
///        opposite to the target vertex is interpolated linearly, so no row
///        of a lip vertex has a column of the other lip.
CloneOperator::Matrix AssembleCloneMatrix(
    const MeshTopology& source_topology, const Vertices& source_positions,
    const std::vector<SurfacePoint>& target_bindings,
    const std::vector<Mat3>& transforms, const GradientStencil& stencil,
    int num_threads = 0, const std::vector<int>& source_labels = {},
    const std::vector<int>& target_labels = {});

}  // namespace exclone::clone
