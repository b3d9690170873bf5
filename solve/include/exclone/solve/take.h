// Solving a whole take (`exclone solve`): match the recording's labels to a
// marker map, stabilise the head, fit every frame with MarkerFitSolver and
// collect what happened. The one-off counterpart of MarkerFitSolver
// (STYLE §2: convenience function + stateful solver).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/progress.h"
#include "exclone/solve/blendshape_fit.h"
#include "exclone/solve/marker_fit.h"
#include "exclone/solve/marker_map.h"
#include "exclone/solve/stabilisation.h"
#include "exclone/solve/trajectory_smoothing.h"

namespace exclone::solve {

struct SolveTakeOptions {
  MarkerFitOptions fit;
  StabilisationOptions stabilisation;
  /// Choose λ by GCV on the neutral-to-peak frames (replaces
  /// fit.regularization).
  bool gcv = true;
  int gcv_frames = 24;  ///< frames of largest motion used by GCV
  /// A marker displaced further than this from its neutral (mm, head
  /// frame) in a frame is taken as a tracking error (swap, ghost) and drops
  /// out of that frame (counted in num_implausible_samples).
  double max_displacement_mm = 80.0;
  /// The neutral frame; < 0: the map's, else the frame whose face markers
  /// best match their bound sites under a similarity (the source's neutral
  /// shape), else FindNeutralFrame.
  int neutral_frame = -1;
  /// Smooth every face marker's head-frame trajectory in time before the
  /// fit (trajectory_smoothing.h: λ by GCV per marker, robust), which
  /// removes measurement and head-pose noise the per-frame fit cannot.
  bool smooth_trajectories = true;
  TrajectorySmoothingOptions smoothing;
  /// Optional blendshape layer (blendshape_fit.h): expression blendshapes
  /// of the source mesh (each #V×3, mesh units). Null (default): off, the
  /// thin shell fits the marker displacements alone. Set: every frame first
  /// fits the shapes' weights, the thin shell fits what they leave, and the
  /// dense result is Σ w_k D_k + field(residual); GCV then runs on the
  /// residuals.
  std::shared_ptr<const BlendshapeSet> blendshapes;
  BlendshapeFitOptions blendshape_fit;
  /// Repair of inverted triangles (FrameReport::flipped_triangles) in the
  /// solved frames: the displacement of the inverted triangles' vertices
  /// grown by r = 1 … flip_repair_rings rings is re-solved as an
  /// as-rigid-as-possible deformation of the neutral with that region's
  /// border held, r growing until no triangle is inverted (or two wider
  /// regions in a row do not help). A field interpolated from sparse
  /// markers can be steeper than a crease's tiny triangles allow; the
  /// repair refolds them there and leaves everything else alone.
  /// With the blendshape layer, inversions relative to the rig's pose
  /// (FrameReport::flipped_vs_rig) are repaired instead: the rig's own
  /// shapes may invert triangles, and the repair leaves them as they are.
  /// 0: off (the fitted field as it is).
  int flip_repair_rings = 6;
  ProgressCallback progress;
  bool Check(std::string* why = nullptr) const;
};

struct FrameReport {
  bool solved = false;       ///< false: fewer than fit.min_markers visible
  int num_markers = 0;       ///< driving markers used
  double rms_residual_mm = 0;
  double max_residual_mm = 0;
  std::vector<std::string> rejected;  ///< labels over the rejection threshold
  /// Labels dropped by the leave-one-out test (and, with the blendshape
  /// layer, by its basis outlier test).
  std::vector<std::string> outliers;
  bool head_valid = false;
  double head_rms_mm = 0;    ///< rigid-marker residual of the head pose
  double max_displacement = 0;  ///< largest vertex displacement, mesh units
  /// Triangles turned inside out: the normal turned more than 90° from the
  /// neutral and points against the neutral normal carried along by the
  /// local rotation of the surface around the triangle on its side of any
  /// fold (best-fit rotation, neutral → frame, of its corners' 1-rings
  /// restricted to the triangles at its corners whose neutral normal is
  /// within 90° of its own: a ring wrapping around a fold is not averaged
  /// over both sides).
  /// Counted after the repair (SolveTakeOptions::flip_repair_rings);
  /// the fitted field's own count is flipped_before_repair.
  int flipped_triangles = 0;
  int flipped_before_repair = 0;
  /// The repair: rings of the region relaxed (0: none needed or off) and
  /// the largest vertex move it made (mesh units). Marker residuals are
  /// those of the fit, before the repair.
  int repair_rings = 0;
  double repair_max_change = 0;
  /// Triangles whose normal turned by more than 90° from the neutral's in
  /// the source frame (includes rotations the skin really makes: the inner
  /// lips and the mouth corners' creases turn that far when the jaw opens;
  /// ICT's own jawOpen at 0.5 turns 14). A superset of flipped_triangles.
  int turned_triangles = 0;
  /// Blendshape layer only: RMS ‖B_j w − δ_j‖ (mm) over the visible
  /// markers, what the blendshapes leave to the thin shell.
  double basis_rms_mm = 0;
  /// Blendshape layer only: triangles inverted (as flipped_triangles)
  /// relative to the rig's own pose neutral + Σ w_k D_k instead of the
  /// neutral, i.e. what the thin shell on the residual turns over. The
  /// rig's shapes may invert triangles themselves (27 of ICT's 55 do at
  /// weight 0.5), which flipped_triangles then counts. After the repair
  /// (which, with the layer, works on these).
  int flipped_vs_rig = 0;
};

struct TakeSolution {
  Animation animation;  ///< source mesh per frame (source frame, head-fixed)
  PoseTrack head;       ///< capture_from_head per frame
  std::vector<FrameReport> frames;
  std::vector<std::string> labels;  ///< driving markers, solver order
  int neutral_frame = 0;
  double regularization = 0;  ///< λ used
  double kernel_radius = 0;   ///< mesh units
  int num_unsolved_frames = 0;
  int num_rejections = 0;     ///< (frame, marker) pairs over the threshold
  int num_outliers = 0;       ///< (frame, marker) pairs dropped as outliers
  int num_non_finite_samples = 0;  ///< valid samples with NaN/inf, dropped
  int num_implausible_samples = 0;  ///< over max_displacement_mm, dropped
  /// Per driving marker, the temporal smoothing λ used (empty: off).
  std::vector<double> smoothing_lambda;
  int num_frames_with_flips = 0;   ///< frames with any flipped triangle
  /// Frames whose fitted field inverted triangles (before the repair), and
  /// the largest vertex move of any repair (mesh units).
  int num_frames_with_flips_before_repair = 0;
  double max_repair_change = 0;
  int num_frames_with_turns = 0;   ///< frames with any turned triangle
  double max_vertex_displacement = 0;  ///< over all frames, mesh units
  /// Largest displacement of any driving marker (mm, head frame) and the
  /// same in mesh units: no vertex should move much further.
  double max_marker_motion_mm = 0;
  double max_marker_motion = 0;
  std::vector<std::string> missing_labels;  ///< in the map, not recorded
  std::vector<std::string> unmapped_labels;  ///< recorded, not in the map
  std::vector<std::string> never_visible;    ///< mapped, never seen
  /// What the caller should report (not logged by SolveTake).
  std::vector<std::string> warnings;
  double setup_seconds = 0;
  double solve_seconds = 0;

  /// Blendshape layer only (empty otherwise): the shapes' names, their
  /// weights per frame (#frames×K; unsolved frames hold the neutral
  /// weights), the shapes no marker sees, and the RMS basis residual (mm)
  /// over the solved frames' visible markers.
  std::vector<std::string> shape_names;
  Eigen::MatrixXd shape_weights;
  std::vector<std::string> unobserved_shapes;
  double basis_rms_residual_mm = 0;
  int num_frames_with_flips_vs_rig = 0;  ///< frames with flipped_vs_rig > 0
};

/// Triangles of `positions` (same topology as `neutral`, #V×3) turned by more
/// than 90° from the neutral's normals (`turned`), and among them those
/// turned inside out relative to the surface around them (`flipped`; see
/// FrameReport).
struct TriangleFlips {
  int turned = 0;
  int flipped = 0;
};
/// \pre positions.rows() == neutral.positions.rows().
TriangleFlips CountFlippedTriangles(const Mesh& neutral, const Vertices& positions);

/// Solves every frame of a take.
/// \throws InvalidInputError if the map does not fit the mesh (names the
///         map and the mismatch), no driving marker of the map is in the
///         recording ("labels do not match the map"), options are invalid.
/// Never returns NaN positions: unsolved frames keep the neutral face.
TakeSolution SolveTake(const MarkerSequence& sequence, const Mesh& source,
                       const MarkerMap& map,
                       const SolveTakeOptions& options = {});

/// summary.json text: per-frame marker RMS, rejected markers, frames
/// without enough markers, head residuals, timing.
std::string TakeSummaryJson(const TakeSolution& solution);
/// Blendshape weights as CSV: frame, then one column per shape name (the
/// header row names them; a name holding a comma, quote or line break is
/// quoted as RFC 4180 says), written atomically.
/// \throws InvalidInputError if the solution has no blendshape layer.
void WriteWeightsCsv(const std::filesystem::path& path,
                     const TakeSolution& solution);
/// Head pose track as CSV: frame,valid,markers,rms_mm,qw,qx,qy,qz,tx,ty,tz
/// (capture_from_head, mm), written atomically.
void WritePoseTrackCsv(const std::filesystem::path& path, const PoseTrack& track);
/// The same as JSON {"frames": [{"frame", "valid", "rotation_wxyz",
/// "translation_mm", "rms_mm"}...]}.
void WritePoseTrackJson(const std::filesystem::path& path, const PoseTrack& track);

}  // namespace exclone::solve
