// One `exclone track` run as a library call (the CLI only parses arguments):
// track the markers of every video, label them, triangulate them through
// the calibrated rig, or follow a face's 68 landmarks without markers.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "exclone/capture_video/camera.h"
#include "exclone/capture_video/face_landmarks.h"
#include "exclone/capture_video/marker_tracking.h"
#include "exclone/capture_video/triangulation.h"
#include "exclone/core/markers.h"
#include "exclone/core/progress.h"

namespace exclone {

struct TrackSessionOptions {
  /// One video per camera, in the calibration's camera order.
  std::vector<std::filesystem::path> videos;
  /// OpenCV YAML rig (camera.h). Required for marker tracking; with
  /// markerless tracking optional (then only the frame size is checked).
  std::filesystem::path calibration;
  /// At most one of: frame-0 pixel labels (ReadLabelsFile), or a 3D marker
  /// map projected through each camera (ReadMarkerMap). With neither,
  /// tracks are named t000... per video and cannot be triangulated unless
  /// the videos happen to name them alike (one video only, in practice).
  std::filesystem::path labels;
  std::filesystem::path marker_map;
  /// Follow one face's 68 landmarks instead of markers (one video).
  bool markerless = false;
  MarkerTrackerOptions tracker;
  TriangulationOptions triangulation;
  FaceTrackerOptions face;
  bool Check(std::string* why = nullptr) const;
};

struct TrackSessionResult {
  /// Per video: 2D tracks or landmarks in pixels (z = 0).
  std::vector<MarkerSequence> tracks_2d;
  /// Two or more cameras: triangulated markers in mm (rig world frame).
  /// One camera: a copy of tracks_2d[0] (pixels, z = 0), for the monocular
  /// solve; `is_3d` tells which.
  MarkerSequence recording;
  bool is_3d = false;
  std::vector<TrackingSummary> tracking;  ///< per video (marker mode)
  TriangulationSummary triangulation;     ///< when is_3d
  FaceTrackingSummary face;               ///< markerless mode
  /// A few lines for the terminal.
  std::string BriefReport() const;
};

/// Runs the session. \throws IoError / InvalidInputError from the readers
/// and trackers (a missing calibration, a video count that differs from
/// the rig's camera count, frame sizes that differ from the calibration,
/// unreadable videos, markerless without dlib ...).
TrackSessionResult RunTrackSession(const TrackSessionOptions& options,
                                   const ProgressCallback& progress = {});

}  // namespace exclone
