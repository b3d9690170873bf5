// Monocular solve: 2D marker (or face-landmark) tracks from one calibrated
// camera drive the source face. Per frame, the head pose and the 3D
// displacements u_j of the marker sites are fitted to the observed pixels
// with reprojection residuals in Ceres; the depth that one camera cannot see
// is regularised by the neutral face. The dense face then follows from u
// through MarkerFitSolver (the same thin-shell / RBF operator and
// smoothness as the 3D solve), so monocular and multi-camera takes give
// comparable animations.
//
// Model (frame f, markers j with neutral position n_j in the head frame, mm):
//   x_j = n_j + u_j                                   (u_j = 0 for rigid)
//   p̂_j = π(K, dist, camera_from_world · world_from_head · x_j)   (pixels)
//   min_{pose, u}  Σ_j ρ(w_j ‖p̂_j − p_j‖²)            reprojection (px)
//     + α² Σ_j (r_jᵀ u_j)²       depth prior: no motion along the ray r_j
//     + β² Σ_j ‖u_j‖²            pulls every site toward the neutral face
//     + γ² Σ_j ‖u_j − u_j^(f−1)‖²                     temporal (optional)
// r_j is the unit viewing ray through the neutral site in the head frame at
// the current pose. α, β, γ are in px per mm: α = 1 makes 1 mm of motion in
// depth cost as much as 1 px of reprojection error.
//
// Frames: the head frame is the capture frame of the neutral face (mm),
// i.e. source_from_capture⁻¹ of the marker map (or the mesh scaled by
// 1 / mesh_units_per_mm when the map has none). world_from_head is the pose
// found; for a rig calibrated in the capture frame it is the identity at the
// neutral. Pixels follow OpenCV (x right, y down, the top-left pixel centre
// at (0, 0), distorted as in the video).
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/markers.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/progress.h"
#include "exclone/core/transform.h"
#include "exclone/core/types.h"
#include "exclone/solve/marker_fit.h"
#include "exclone/solve/marker_map.h"

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace exclone::solve {

/// One calibrated camera, OpenCV's pinhole + distortion model (the same as
/// capture_video's Camera, as plain numbers so solve needs no OpenCV):
///   p_cam = rotation · p_world + translation        (camera_from_world, mm)
///   (x', y') = (X/Z, Y/Z), r² = x'² + y'²
///   radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)
///   x'' = x' radial + 2 p1 x'y' + p2 (r² + 2x'²)
///   y'' = y' radial + p1 (r² + 2y'²) + 2 p2 x'y'
///   u = fx x'' + cx,  v = fy y'' + cy                (pixels)
struct PinholeCamera {
  int image_width = 0;  ///< pixels (0: not checked)
  int image_height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< pixels
  /// k1 k2 p1 p2 k3 k4 k5 k6 (unused entries 0).
  std::array<double, 8> distortion{};
  Mat3 rotation = Mat3::Identity();  ///< camera_from_world
  Vec3 translation = Vec3::Zero();   ///< mm

  /// Distorted pixel of a world point (mm); `in_front` tells Z > 0.
  Vec2 Project(const Vec3& point_in_world, bool* in_front = nullptr) const;
  /// Positive focal lengths, a proper rotation, finite values.
  bool Check(std::string* why = nullptr) const;
};

/// How the per-actor neutral offset u0 is found (see SolveMonocular).
enum class MonocularNeutral {
  /// No per-actor neutral: u0 = 0, the actor's face shape relative to the
  /// source's neutral is reported as expression (the behaviour before).
  kOff,
  /// u0 = the first-pass u of MonocularFitOptions::neutral_frame (a frame
  /// the user knows to be at rest).
  kFrame,
  /// u0 = the per-site median of the first-pass u over the solved frames:
  /// right when the actor is at rest in more than half of the frames.
  kMedian,
  /// The default: the densest configuration of the take. Each solved frame's
  /// sites form one configuration; the frame whose k-th nearest
  /// configuration is closest (k = 10 % of the solved frames, the RMS site
  /// distance) lies where the take dwells longest, and u0 is the per-site
  /// median of u over that frame and its k nearest frames. Right when rest
  /// is the take's most frequent state, even if under half of it; on a take
  /// that holds an expression longer than rest (no rest hold, singing) it
  /// centres on that expression: give kFrame (solve/README.md §3c).
  kAuto,
};

/// "off", "frame", "median", "auto".
const char* MonocularNeutralName(MonocularNeutral mode);

struct MonocularFitOptions {
  /// The dense stage (operator A, smoothness λ, robust loss in mm): the
  /// displacements found here are handed to MarkerFitSolver::SolveFrame.
  MarkerFitOptions fit;
  /// Robust loss on the reprojection residual (Huber/Cauchy scale in px).
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 3.0;
  /// α: px per mm of site motion along the viewing ray.
  double depth_weight = 1.0;
  /// β: px per mm of any site motion (toward the neutral face).
  double displacement_weight = 0.05;
  /// γ: px per mm of site motion since the previous frame (0: off).
  double temporal_weight = 0.0;
  /// Mesh units per mm when the marker map has no source_from_capture
  /// (0.1 for a cm mesh such as ICT or the built-in head).
  double mesh_units_per_mm = 0.1;
  /// A site whose fitted displacement exceeds this (mm) is taken for a
  /// tracking error (a swapped or ghost track the site bent to follow): its
  /// observation drops out of the frame and the frame is refitted (counted
  /// in num_rejected_samples).
  double max_site_motion_mm = 30.0;
  int max_iterations = 50;  ///< Ceres iterations per frame
  /// Frames with fewer visible markers are not solved (neutral face).
  int min_markers = 6;
  /// Frames whose RMS reprojection error after the fit exceeds this (px)
  /// are counted as poor fits (still solved).
  double poor_fit_px = 5.0;
  /// Per-actor neutral (see MonocularNeutral and SolveMonocular).
  MonocularNeutral neutral = MonocularNeutral::kAuto;
  /// kFrame: the frame at rest, 0-based index into the tracks (the
  /// "frame" of summary.json's per_frame). It must be a solved frame.
  int neutral_frame = -1;
  /// With a neutral offset: refit every frame with the priors (depth, β)
  /// centred on u0 instead of 0 (pass 2). Off: pass 1 only, u0 subtracted.
  bool recentre_priors = true;
  bool Check(std::string* why = nullptr) const;
};

struct MonocularFrameReport {
  bool solved = false;
  int num_markers = 0;  ///< visible markers used
  double rms_reprojection_px = 0;
  double max_reprojection_px = 0;
  bool poor_fit = false;  ///< rms over options.poor_fit_px
  int num_rejected = 0;   ///< observations dropped (max_site_motion_mm)
  int iterations = 0;
  /// RMS ‖u − u0‖ of the fitted sites (mm, head frame): how far from the
  /// actor's neutral (from the source's neutral when the neutral is off).
  double rms_site_motion_mm = 0;
};

struct MonocularSolution {
  Animation animation;  ///< source mesh per frame (head-fixed, mesh units)
  /// world_from_head per frame (mm; rotation, translation); unsolved frames
  /// repeat the previous pose.
  std::vector<Rigid3> world_from_head;
  /// Per frame #M×3 marker positions in the head frame (mm), the source's
  /// neutral + the neutral-relative displacement u − u0 (NaN rows never:
  /// unsolved frames keep neutral).
  std::vector<Vertices> markers_in_head;
  /// The per-actor neutral used: mode, frame (kFrame, kAuto: the frame the
  /// estimate centres on; −1 otherwise), u0 per marker in solver order
  /// (#M×3, mm, head frame; zero rows for rigid markers and kOff) and its
  /// RMS norm over the face sites (mm).
  MonocularNeutral neutral_mode = MonocularNeutral::kOff;
  int neutral_frame = -1;
  Vertices neutral_offset_in_head;
  double rms_neutral_offset_mm = 0;
  std::vector<MonocularFrameReport> frames;
  std::vector<std::string> labels;           ///< markers used, in solver order
  std::vector<std::string> unmapped_labels;  ///< tracked, not in the map
  int num_unsolved_frames = 0;
  int num_poor_frames = 0;
  int num_rejected_samples = 0;  ///< over max_site_motion_mm, dropped
  /// Over all solved frames and visible markers.
  double rms_reprojection_px = 0;
  double solve_seconds = 0;
  std::vector<std::string> warnings;
};

/// Solves every frame of 2D tracks (pixels, z ignored; a MarkerSequence as
/// `exclone track` writes for one video) onto the source face.
///
/// Per-actor neutral: the actor's face is not the source's, so at rest the
/// fitted u_j is the actor's identity offset u0_j, not 0. Pass 1 fits every
/// frame as above (priors centred on 0); u0 is then estimated from the
/// pass-1 u (options.neutral); pass 2 (options.recentre_priors) refits each
/// frame from its pass-1 pose with the depth and β priors centred on u0
/// (α rᵀ(u − u0), β (u − u0)), so they pull toward the actor's neutral and
/// the part of u0 along a turned head's viewing ray is not re-fitted as
/// expression. The outputs (dense animation, markers_in_head,
/// rms_site_motion_mm, max_site_motion_mm) use u − u0: the source face is at
/// its neutral when the actor is at rest. The pose is fitted with u, so it
/// is the actor's head pose, not moved to absorb u0.
/// \throws InvalidInputError also for options.neutral == kFrame with a
///         neutral_frame outside the tracks or not solved (too few markers).
/// \param tracks_2d labels matching the map's (others are reported unmapped).
/// \param map bindings of the markers on `source`; rigid markers anchor the
///        pose, face/lip markers also deform, ignored markers are skipped.
/// \throws InvalidInputError on bad options or camera, a map that does not
///         fit the mesh, fewer than options.min_markers mapped labels, or a
///         track outside the camera's image by more than its size.
MonocularSolution SolveMonocular(const MarkerSequence& tracks_2d,
                                 const Mesh& source,
                                 const MarkerMap& map,
                                 const PinholeCamera& camera,
                                 const MonocularFitOptions& options = {},
                                 const ProgressCallback& progress = {});

/// A map from labels lm00..lm67 (the dlib / Multi-PIE order) to 68 vertices
/// of `source` (ICT-FaceKit's `landmarks_multipie68`): role face, with the
/// jaw contour (lm00..lm16, silhouette points that slide over the skin as
/// the head turns) weighted `contour_weight`.
/// \throws InvalidInputError unless there are 68 vertices, each < #V.
MarkerMap LandmarkMarkerMap(const std::vector<int>& vertices,
                            const MeshTopology& topology,
                            const Vertices& positions,
                            double contour_weight = 0.3);

/// Reads the `landmarks_multipie68` line of ICT-FaceKit's
/// regions_and_landmarks.txt (68 vertex indices).
/// \throws IoError naming the file if the line is missing or malformed.
std::vector<int> ReadMultiPieLandmarkVertices(const std::string& path);

/// summary.json text of a monocular solve.
std::string MonocularSummaryJson(const MonocularSolution& solution);

}  // namespace exclone::solve
