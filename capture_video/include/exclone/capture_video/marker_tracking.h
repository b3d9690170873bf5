// 2D marker tracking in video: painted or retro-reflective dots are found in
// every frame as bright, dark or coloured blobs with sub-pixel
// (intensity-weighted) centroids, followed with pyramidal Lucas–Kanade
// optical flow as the motion prediction (forward–backward checked), and
// matched one-to-one to the new detections by the Hungarian method inside a
// gate: first the tracks seen in the previous frame, then the lost ones
// among the detections left. A marker that is not detected (occluded) gets
// a gap; its predicted position moves with its tracked neighbours, and it
// is re-acquired there with a gate that widens while it stays lost, but only
// when the nearest free detection is unambiguous (else the gap goes on).
//
// 2D tracks are returned as a MarkerSequence whose "positions" are pixels:
// x right, y down, the centre of the top-left pixel at (0, 0) (OpenCV's
// convention), distorted (as seen in the video), z = 0. Residuals hold the
// detected blob's area in px², camera_masks are 0.
#pragma once

#include "exclone/capture_video/camera.h"
#include "exclone/core/markers.h"
#include "exclone/core/progress.h"
#include "exclone/core/types.h"

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace exclone {

enum class BlobPolarity {
  kBright,  ///< grey value ≥ threshold (retro-reflective, white paint)
  kDark,    ///< grey value ≤ threshold (black paint on skin)
  kColour,  ///< HSV inside [hsv_min, hsv_max] (coloured paint)
};

struct BlobDetectorOptions {
  BlobPolarity polarity = BlobPolarity::kBright;
  /// Grey-level threshold 0..255 for kBright / kDark.
  double threshold = 200;
  /// HSV box for kColour, OpenCV units: H 0..180, S and V 0..255. A hue
  /// range with min > max wraps through 0 (reds).
  std::array<double, 3> hsv_min{{0, 100, 100}};
  std::array<double, 3> hsv_max{{10, 255, 255}};
  double min_area_px = 4;     ///< smallest blob kept (px²)
  double max_area_px = 2500;  ///< largest blob kept (px²)
  /// Largest bounding-box side ratio (elongated blobs are not dots).
  double max_aspect_ratio = 3.0;
  /// Smallest area / bounding-box area (a disc gives π/4 ≈ 0.785).
  double min_fill_ratio = 0.4;
  bool Check(std::string* why = nullptr) const;
};

struct MarkerTrackerOptions {
  BlobDetectorOptions detector;
  /// Lucas–Kanade window side (px) and pyramid levels above the base.
  int flow_window_px = 21;
  int flow_pyramid_levels = 3;
  /// Largest distance (px) between a track's predicted position and the
  /// detection it is matched to.
  double gate_px = 10;
  /// While a track is lost its predicted position follows its neighbours'
  /// motion (the median displacement of the `neighbours` nearest tracked
  /// markers, frame by frame), and its gate grows by this per frame (px) ...
  double gate_growth_px_per_frame = 3;
  /// ... up to this (px).
  double max_gate_px = 20;
  /// Frame 0: largest distance (px) between a label's position and the
  /// detection it names.
  double label_gate_px = 15;
  /// Tracked neighbours whose motion carries a lost track's prediction.
  int neighbours = 5;
  /// Forward–backward check of the optical flow: a flow whose backward flow
  /// misses its start by more than this (px) is not used as a prediction.
  double max_flow_forward_backward_px = 1.0;
  /// A lost track (or a label in frame 0) is re-acquired only when no
  /// second free detection lies within its gate and within this factor of
  /// the nearest one's distance; otherwise it stays a gap (ambiguous).
  double reacquire_ambiguity_ratio = 2.0;
  /// Without labels: unmatched detections start new tracks named t000, ...
  /// Tracks shorter than min_track_frames are dropped at the end.
  bool start_new_tracks = true;
  int min_track_frames = 5;
  /// Stop after this many frames (0: the whole video).
  int max_frames = 0;
  bool Check(std::string* why = nullptr) const;
};

/// Names for the first frame's markers: label i sits at pixels[i].
struct InitialLabels {
  std::vector<std::string> labels;
  std::vector<Vec2> pixels;  ///< distorted px in frame 0
};

/// Reads a labels file for video number `camera_index` (JSON):
///   {"frame": 0, "labels": {"nose_tip": [412.5, 300.0], ...}}   (one video)
///   {"cameras": [{"labels": {...}}, {"labels": {...}}]}           (a rig)
/// A bare object {"nose_tip": [x, y], ...} is accepted for one video.
/// Only frame 0 is supported ("frame" must be 0 when given).
/// \throws IoError naming the file and the problem.
InitialLabels ReadLabelsFile(const std::filesystem::path& path,
                             int camera_index = 0);

/// 3D marker positions (mm, rig world frame) to label videos with, as JSON:
///   {"markers": {"nose_tip": [x, y, z], ...}}  or a bare object.
struct MarkerMap {
  std::vector<std::string> labels;
  std::vector<Vec3> positions_in_world;  ///< mm
};
/// \throws IoError naming the file and the problem.
MarkerMap ReadMarkerMap(const std::filesystem::path& path);

/// Projects a marker map through a camera: the labels of frame 0. Markers
/// behind the camera or outside the image are left out.
InitialLabels ProjectMarkerMap(const MarkerMap& map, const Camera& camera);

struct TrackingSummary {
  int num_frames = 0;
  int num_tracks = 0;
  int image_width = 0, image_height = 0;
  double frame_rate = 0;              ///< from the video (Hz), 0 if unknown
  std::int64_t detections = 0;        ///< blobs found over all frames
  std::int64_t matched = 0;           ///< (frame, track) samples filled
  std::int64_t gaps = 0;              ///< (frame, track) samples missing
  int frames_without_detections = 0;  ///< frames with no blob at all
  int labels_not_found = 0;           ///< labels with no blob in frame 0
  int reacquired = 0;                 ///< gaps that ended with a match
  int tracks_dropped = 0;             ///< too-short unlabelled tracks
  double seconds = 0;                 ///< wall time
};

/// Tracks the markers of one video file.
/// \param labels names the markers of frame 0; without it tracks are named
///        t000, t001, ... in order of appearance.
/// \param expected_camera if given, the video's frame size must equal its
///        image size.
/// \param progress receives frames done/total; returning false stops early
///        (the frames so far are returned).
/// \throws IoError if the video cannot be opened or has no frames,
///         InvalidInputError on bad options or a frame size that differs
///         from the calibration.
MarkerSequence TrackMarkersInVideo(const std::filesystem::path& video,
                                   const MarkerTrackerOptions& options = {},
                                   const InitialLabels* labels = nullptr,
                                   const Camera* expected_camera = nullptr,
                                   const ProgressCallback& progress = {},
                                   TrackingSummary* summary = nullptr);

/// Writes 2D tracks as CSV: `frame,time,<label>_u,<label>_v,...` in pixels,
/// empty cells for gaps (atomically). \throws IoError.
void WriteTracksCsv(const std::filesystem::path& path,
                    const MarkerSequence& tracks_2d);

/// Reads 2D tracks written by WriteTracksCsv (`frame,time,<l>_u,<l>_v...`;
/// empty cells are gaps). The frame rate is taken from the time column
/// (0 when fewer than two frames).
/// \throws IoError naming the file and line: missing or unpaired columns,
///         a non-numeric cell, a row with the wrong number of cells, no rows.
MarkerSequence ReadTracksCsv(const std::filesystem::path& path);

}  // namespace exclone
