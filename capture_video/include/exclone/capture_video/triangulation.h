// Multi-view triangulation of tracked markers: linear DLT on undistorted
// rays, then Gauss–Newton/Levenberg–Marquardt refinement of the pixel
// reprojection error, with outlier views rejected by reprojection error
// (Hartley & Zisserman, "Multiple View Geometry", 2nd ed., §12.2 and §4.1).
#pragma once

#include <vector>

#include "exclone/capture_video/camera.h"
#include "exclone/core/markers.h"
#include "exclone/core/types.h"

namespace exclone {

struct TriangulationOptions {
  /// A view whose reprojection error exceeds this (px) is an outlier.
  double max_reprojection_error_px = 3.0;
  /// Views needed for a point (≥ 2).
  int min_views = 2;
  /// Levenberg–Marquardt iterations of the refinement.
  int max_iterations = 20;
  /// Rays closer to parallel than this angle (degrees) give no depth.
  double min_triangulation_angle_deg = 1.0;
  bool Check(std::string* why = nullptr) const;
};

/// One 2D observation of a point: which camera and where (distorted px).
struct Observation {
  int camera = 0;
  Vec2 pixel = Vec2::Zero();
};

struct TriangulatedPoint {
  bool valid = false;
  Vec3 point_in_world = Vec3::Zero();  ///< mm (rig world frame)
  /// RMS reprojection error of the inlier views (px).
  double rms_error_px = 0.0;
  /// Indices into the observation list that were kept.
  std::vector<int> inliers;
};

/// Triangulates one point seen by two or more cameras of `rig`.
/// Outliers: while the worst view's error exceeds the threshold and more
/// than `min_views` views remain, drop that view and re-solve. The point is
/// invalid if fewer than `min_views` consistent views remain, the rays are
/// too parallel, or the point lies behind a camera.
/// \throws InvalidInputError on a bad camera index or invalid options.
TriangulatedPoint TriangulatePoint(const CameraRig& rig,
                                   const std::vector<Observation>& observations,
                                   const TriangulationOptions& options = {});

struct TriangulationSummary {
  int num_frames = 0;
  int num_markers = 0;
  std::int64_t triangulated = 0;    ///< valid (frame, marker) samples
  std::int64_t too_few_views = 0;   ///< seen by fewer than min_views cameras
  std::int64_t rejected = 0;        ///< had views but failed the checks
  std::int64_t outlier_views = 0;   ///< single views dropped as outliers
  double rms_error_px = 0.0;        ///< over all triangulated samples
};

/// Triangulates labelled 2D tracks of several cameras into 3D markers.
/// \param tracks_per_camera one 2D MarkerSequence per camera of `rig`, in
///        the same order; positions in distorted pixels, z ignored. Markers
///        are matched by label; frames by index (the videos must be
///        synchronised). The result has the union of the labels (in first
///        appearance order) and min(#frames) frames.
/// \return positions in mm in the rig world frame; residuals hold the RMS
///         reprojection error converted to mm at the point's depth;
///         camera_masks bit i is set when camera i was an inlier.
/// \throws InvalidInputError if the counts differ from the rig's.
MarkerSequence TriangulateTracks(
    const CameraRig& rig, const std::vector<MarkerSequence>& tracks_per_camera,
    const TriangulationOptions& options = {},
    TriangulationSummary* summary = nullptr);

}  // namespace exclone
