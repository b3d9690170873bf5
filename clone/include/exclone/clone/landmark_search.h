// Automatic landmark search (Noh & Neumann 2001, §3 "Automated
// Correspondence Selection"): the paper's fifteen heuristic rules, which find
// 20+ named correspondences on a human-like face, plus editing of the result
// by hand (manual entries add or replace automatic ones by name).
//
// Frame: the mesh must be in the exclone convention, +Y up, the face looking
// toward +Z, the subject's left toward +X (orientation.h detects and fixes
// it). The paper's §3 frame has +X toward the *right* ear; we keep the
// project convention, so "left" always means the subject's left (+X).
//
// Names (the same on every mesh, so two searches match by name):
//   rule 1  nose_tip            highest z
//   rule 2  head_top            highest y
//   rule 3  side_left           highest x (subject's left ear)
//   rule 4  side_right          lowest x
//   rule 5  nose_top            from nose_tip up the ridge: local min z
//   rule 6  eye_socket_left     from nose_top down to the left: local min z
//   rule 7  eye_socket_right    ... to the right
//   rule 8  nose_bottom         from nose_tip down the centreline (the front
//                               sheet of the surface's vertical section,
//                               ray-cast) to the local min z; before it the
//                               sharpest concave bend (a surface point)
//   rule 9  nose_bottom_left    ... the section 45° down to the left side of
//                               the nose (to the local min z, or to
//                               nose_walk_length where the cheek recedes)
//   rule 10 nose_bottom_right   ... down to the right side
//   rule 11 mouth_corner_left, mouth_corner_right, lip_upper_NN,
//           lip_lower_NN        the lip contact line: duplicated vertices
//                               (the paper) or the mouth boundary loop of an
//                               open-slit mesh; NN = 00.. from the subject's
//                               right to left, evenly spaced along each lip
//   rule 12 lip_top             from the upper lip line centre up: local max z
//   rule 13 lip_bottom          from the lower lip line centre down to the
//                               local min z after the local max z; the
//                               landmark is the lower lip's border, half-way
//                               down in z from that max to that min (a
//                               surface point)
//   rule 14 chin                from that min down: local max z (the most
//                               forward point), then on to the menton, where
//                               the chin faces half down: the first local
//                               max of z − y
//   rule 15 throat              from the chin's local max z down to the local
//                               min z: of the two sharpest bends, the one
//                               with smaller z
// A rule that cannot fire (no mouth, a face mask without a throat, a walk
// that runs into a hole) is reported by name in `missing`, never guessed;
// rules that start from a missing landmark are missing too.
//
// Walks follow mesh edges (MeshTopology::VertexNeighbors), one vertex per
// step, never revisit a vertex and stop after max_walk_steps, so they always
// end; the sections of rules 8–10 take at most max_walk_steps ray casts. Edges
// that are the very short edge of a degenerate triangle are not walked (the
// paper: "we skip degenerate triangles that have one very short edge compared
// to the other two edges").
#pragma once

#include "exclone/clone/landmarks.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

#include <filesystem>
#include <string>
#include <vector>

namespace exclone::clone {

struct LandmarkSearchOptions {
  /// A triangle is degenerate when its shortest edge is below this fraction
  /// of the shorter of its two other edges; that edge is not walked.
  double degenerate_edge_ratio = 0.1;
  /// A walk's local extremum counts once the profile has turned back by this
  /// fraction of the bounding-box diagonal (hysteresis against small bumps).
  double extremum_hysteresis = 0.002;
  /// Bends ("the biggest angle formed by two neighbours") are measured
  /// between the walk points this fraction of the diagonal before and after
  /// a vertex, so a bend is a shape feature, not a tessellation wiggle.
  double bend_span = 0.012;
  /// Upper bound on the steps of any one walk (also bounded by the vertex
  /// count: a walk never revisits a vertex).
  int max_walk_steps = 5000;
  /// Lip-line points per lip (lip_upper_00.., lip_lower_00..), evenly spaced
  /// strictly between the mouth corners. 0: corners only.
  int lip_points_per_side = 5;
  /// Vertices closer than this fraction of the diagonal are duplicates
  /// (the paper's lip contact line).
  double duplicate_tolerance = 1e-7;
  /// Angle below the horizontal (degrees) of the eye-socket walks (rules 6
  /// and 7) from nose_top, and of the nose-side walks (rules 9 and 10) from
  /// nose_tip.
  double eye_walk_angle_deg = 20;
  double nose_side_walk_angle_deg = 45;
  /// Longest walk (fraction of the diagonal) of rules 8–10 from the nose
  /// tip: the bottom of the nose is on the nose.
  double nose_walk_length = 0.12;
  /// Rules 2–4 (head top, sides): the landmark is the centroid of the
  /// vertices within this fraction of the diagonal of the extreme, put on
  /// the surface (a flat extreme has no stable single vertex).
  double extreme_cap = 0.005;

  /// Keep every walk's vertices in the result (for viewers and debugging).
  bool record_walks = false;

  /// False (with the reason) for values out of range.
  bool Check(std::string* why = nullptr) const;
};

/// A walk a rule took (LandmarkSearchOptions::record_walks).
struct LandmarkWalk {
  std::string rule;           ///< the landmark name it was for
  std::vector<int> vertices;  ///< from the start vertex on
};

/// One landmark found by a rule or given by hand.
struct FoundLandmark {
  std::string name;
  /// Vertex id; -1 for a surface point (manual non-vertex entries, and
  /// the cap centroids of rules 2–4, see extreme_cap, the nose bottoms of
  /// rules 8–10 and lip_bottom).
  int vertex = -1;
  int nearest_vertex = -1;       ///< for surface points: a vertex near it
  Vec3 position = Vec3::Zero();  ///< mesh units, the mesh's frame
  std::string method;            ///< how it was found (rule, walk)
  double confidence = 0;         ///< 0..1; manual entries: 1
  bool manual = false;
  SurfacePoint point;  ///< where it lies on the triangulation
};

/// A landmark a rule could not find, with the reason.
struct MissingLandmark {
  std::string name;
  std::string reason;
};

struct LandmarkSearchResult {
  std::vector<FoundLandmark> found;  ///< in rule order
  std::vector<MissingLandmark> missing;
  /// "duplicated", "open_slit" or "none": how rule 11 found the lips.
  std::string lips = "none";
  int degenerate_triangles = 0;  ///< skipped by the walks
  double diagonal = 0;           ///< bounding-box diagonal, mesh units
  std::vector<std::string> warnings;
  std::vector<LandmarkWalk> walks;  ///< only with record_walks
  /// The mesh's up and forward axes ("z", "-y", …) when FindLandmarks
  /// turned it from them into the convention on its own (auto_orient);
  /// empty otherwise (in the convention, small tilts, or axes given).
  std::string auto_up, auto_forward;

  /// Index into `found` of a name, or -1.
  int Find(const std::string& name) const;
  /// The found landmarks as a LandmarkSet (what CloneOperator::Build takes).
  LandmarkSet ToLandmarkSet() const;
  /// A few lines: found count, the missing names with reasons.
  std::string BriefReport() const;
};

/// Runs the fifteen rules on a mesh in the +Y up / +Z facing frame.
/// \throws InvalidInputError for a mesh without faces, non-finite positions
///         or invalid options. Everything else (no mouth, holes, several
///         components, odd proportions) is reported in the result.
LandmarkSearchResult SearchLandmarks(const Mesh& mesh,
                                     const LandmarkSearchOptions& options = {});

/// How FindLandmarks treats the mesh's orientation.
struct FindLandmarksOptions {
  LandmarkSearchOptions search;
  /// The mesh's up and forward axes ("x", "-y", ...; see
  /// RotationFromAxisNames in orientation.h). Both empty: the mesh should be
  /// in the convention, which is checked.
  std::string up, forward;
  /// Refuse a mesh that is clearly not in the convention (both axes empty),
  /// and search a mesh near it on a copy rotated about its centre so that
  /// the detected mirror plane is x = 0, when it is more than
  /// max_roll_yaw_deg off (roll and yaw; pitch: see max_pitch_deg). A
  /// warning in the result says so; positions are in the mesh's own frame.
  bool check_orientation = true;
  /// A mesh the check finds clearly in another orientation whose detected
  /// up and forward both lie within auto_orient_max_deg of signed
  /// coordinate axes (a Z-up export: up +z, forward -y; a head upside down)
  /// is searched turned by those axes, with a warning naming them, instead
  /// of refused. Meshes come out of modelling tools axis-aligned; one
  /// turned by an odd angle is still refused (`exclone orient`, --up and
  /// --forward). Positions stay in the mesh's own frame.
  bool auto_orient = true;
  /// As `exclone orient --snap`: a head's principal axes lean 20–25° in
  /// its sagittal plane (the built-in heads 21.5°), which the estimate
  /// keeps; the turned copy then gets the usual small-tilt and pitch
  /// corrections.
  double auto_orient_max_deg = 35.0;
  double max_roll_yaw_deg = 2.0;
  /// Pitch (a nod about +X, after roll and yaw): a mesh whose E-line (nose
  /// tip to chin, in the y-z plane) is more than max_pitch_deg off
  /// upright_e_line_deg (degrees from -Y toward +Z; the mean on upright
  /// ICT, its remeshing, MediaPipe and the built-in heads, which spread
  /// +-2.8 deg about it) is searched on a copy pitched until the E-line is
  /// there. 180: no pitch correction. A mesh without a chin (closed mouth)
  /// is left as it is.
  double max_pitch_deg = 4.0;
  double upright_e_line_deg = -21.5;
  /// Names FindCorrespondences leaves out of the cloning correspondences
  /// (still searched and reported). The throat is left out by default: its
  /// walk down the neck lands centimetres apart on two tessellations of the
  /// same head (measured on ICT → its remeshing), and neck motion is not
  /// what cloning transfers.
  std::vector<std::string> exclude_from_correspondences = {"throat"};
};

/// The search as the CLI runs it: rotates the mesh by --up/--forward if
/// given (else turns a mesh clearly in another axis-aligned orientation
/// into the convention, see auto_orient, and refuses one that is clearly
/// not in it otherwise), runs
/// SearchLandmarks, and reports positions in the mesh's own frame. A mesh
/// of several connected parts (eyeballs, teeth) is searched on a copy of
/// its largest part alone (orientation, size and rules see nothing else);
/// vertex ids and surface points refer to the whole mesh, and a warning
/// says so.
/// \throws InvalidInputError with a message naming `exclone orient`, `--up`
///         and `--forward` for a refused mesh, and as SearchLandmarks.
LandmarkSearchResult FindLandmarks(const Mesh& mesh,
                                   const FindLandmarksOptions& options = {});

/// Landmarks for cloning without landmark files (`exclone clone` with no
/// --source-landmarks / --target-landmarks): the search on both meshes,
/// keeping the names found on both, and dropping a name whose point
/// coincides with an earlier landmark on either mesh (duplicated lip
/// copies), which would make the RBF system singular.
struct AutomaticCorrespondences {
  LandmarkSet source, target;  ///< same names, same order
  LandmarkSearchResult source_search, target_search;
  std::vector<std::string> dropped;  ///< names found on one side only,
                                     ///< or coincident
  std::string BriefReport() const;
};
/// \throws InvalidInputError as FindLandmarks, the message starting
///         with "source mesh: " or "target mesh: ".
AutomaticCorrespondences FindCorrespondences(
    const Mesh& source,
    const Mesh& target,
    const FindLandmarksOptions& source_options = {},
    const FindLandmarksOptions& target_options = {});

/// Replaces automatic landmarks by name with the manual ones and appends
/// manual ones with new names (marked manual, confidence 1, method
/// "manual"); a manual entry also removes its name from `missing`.
void ApplyManualLandmarks(const LandmarkSet& manual,
                          LandmarkSearchResult* result);

/// Writes the result as a landmarks file (landmarks.h format, read back by
/// ReadLandmarks) atomically. Each entry has "name", "vertex" (or "face" +
/// "barycentric" and "nearest_vertex" for surface points),
/// "position" [x, y, z] (mesh units; ReadLandmarks uses the vertex or
/// face form when both are present),
/// "method", "confidence" and "manual"; the top level also has "missing"
/// ([{"name", "reason"}]), "lips" and "manual" (the manual names).
/// \throws IoError if the file cannot be written.
void WriteLandmarkSearch(const std::filesystem::path& path,
                         const LandmarkSearchResult& result);
/// The JSON text WriteLandmarkSearch writes.
std::string LandmarkSearchJson(const LandmarkSearchResult& result);

}  // namespace exclone::clone
