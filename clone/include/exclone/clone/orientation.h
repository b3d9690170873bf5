// Orientation of a face mesh: detecting its up and facing directions and
// rotating it into the exclone convention (+Y up, the face looking toward
// +Z, the subject's left toward +X) that the §3 landmark rules
// (landmark_search.h) assume (Noh & Neumann 2001, §3: "Orient the face model
// to look in the positive z-direction").
//
// Detection (EstimateOrientation):
//  1. centre and principal axes of the surface (area weighted);
//  2. the symmetry plane: the principal axis whose mirror plane through the
//     centre maps the vertices closest onto the surface (AABB closest
//     point); it is the left-right axis;
//  3. facing: of the four directions ± the two other axes, the one whose
//     furthest point (the nose tip) is sharpest: least surface within 3 % of
//     the diagonal of it, not on a boundary, near the symmetry plane;
//  4. up, the remaining axis, signed by the nose's overhang: within a
//     sphere around the tip the underside of the nose faces down much more
//     steeply than the ridge faces up.
// It is a heuristic for human-like heads and face masks; `--up` and
// `--forward` in the CLI override it.
#pragma once

#include <string>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

struct OrientationEstimate {
  /// Unit directions in the mesh's own frame.
  Vec3 up_in_mesh = Vec3::UnitY();
  Vec3 forward_in_mesh = Vec3::UnitZ();
  Vec3 left_in_mesh = Vec3::UnitX();  ///< up × forward
  /// Rotation taking mesh directions to convention directions: its rows
  /// are left, up, forward (in the mesh frame). det = +1.
  Mat3 convention_from_mesh = Mat3::Identity();
  /// Rotation centre: the area-weighted centroid (mesh units).
  Vec3 center = Vec3::Zero();
  int nose_vertex = -1;          ///< the furthest vertex along forward
  /// Mean mirror distance of the chosen symmetry plane, in % of the
  /// bounding-box diagonal (about 0 for a symmetric face).
  double symmetry_error_percent = 0;
  /// Sharpness ratio of the chosen facing direction to the runner-up
  /// (< 1; smaller is more certain) and the overhang cue used for up.
  double facing_ratio = 1;
  double up_overhang = 0;
  /// Largest angle (degrees) between the detected up/forward and +Y/+Z:
  /// how far the mesh is from the convention.
  double angle_from_convention_deg = 0;
  /// One line describing the decision.
  std::string report;
};

/// Detects up, facing and left directions of a face mesh (of its largest
/// connected part, when it has several: eyeballs and teeth do not tilt it).
/// \throws InvalidInputError for a mesh without faces or with non-finite
///         positions.
OrientationEstimate EstimateOrientation(const Mesh& mesh);

/// The mesh rotated by `rotation` (convention_from_mesh) about `center`;
/// same topology, vertex order and units.
Mesh RotateMesh(const Mesh& mesh, const Mat3& rotation, const Vec3& center);

/// True if the estimate says the mesh is clearly not in the convention:
/// the detection is confident (clear symmetry plane and facing direction)
/// and the detected up or forward is more than `max_angle_deg` away from
/// +Y / +Z. `why` gets a message naming `exclone orient`, `--up` and
/// `--forward`.
bool ClearlyNotInConvention(const OrientationEstimate& estimate,
                            std::string* why, double max_angle_deg = 45);

/// The signed coordinate axis (±x, ±y, ±z, unit) nearest the direction d.
/// \pre d is non-zero.
Vec3 NearestSignedAxis(const Vec3& d);

/// The detected up and forward snapped to signed coordinate axes, when
/// both lie within `max_angle_deg` of one (distinct axes): meshes come out
/// of modelling tools axis-aligned (+Y or +Z up), while a head's principal
/// axes lean 20–25° in its sagittal plane (the built-in heads 21.5–23.1°),
/// so the continuous estimate would tilt an upright mesh by that much.
/// Returns the names ("z", "-y", …) in `up_name` / `forward_name` and
/// true; false (names untouched) when either is farther from every axis.
bool SnapToAxes(const OrientationEstimate& estimate, double max_angle_deg,
                std::string* up_name, std::string* forward_name);

/// The rotation convention_from_mesh for a mesh whose up and forward axes
/// are named ("x", "-x", "y", "-y", "z", "-z", also "+x" ...).
/// \throws InvalidInputError for an unknown name or parallel axes.
Mat3 RotationFromAxisNames(const std::string& up, const std::string& forward);

}  // namespace exclone::clone
