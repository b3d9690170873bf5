// Internal: the frame-by-frame marker tracker behind TrackMarkersInVideo
// (tests and the benchmark feed it cv::Mat frames directly).
#pragma once

#include "exclone/capture_video/marker_tracking.h"

#include <string>
#include <vector>

#include "blob_detector.h"
#include <opencv2/core.hpp>

namespace exclone::video {

class MarkerTracker {
 public:
  /// `labels` (may be null) names the markers of the first frame.
  MarkerTracker(const MarkerTrackerOptions& options,
                const InitialLabels* labels);
  /// Tracks one more frame (8-bit BGR or grey, the same size every time).
  void Process(const cv::Mat& frame);
  int frames_done() const { return frame_; }
  /// The tracks so far as a 2D MarkerSequence (see marker_tracking.h).
  MarkerSequence Result(double frame_rate, TrackingSummary* summary) const;

 private:
  struct Track {
    std::string label;
    bool labelled = false;
    Vec2 last = Vec2::Zero();  ///< last matched position (px)
    /// Where the marker should be now while it is lost: `last` moved by its
    /// tracked neighbours' displacements since (px).
    Vec2 reckoned = Vec2::Zero();
    Vec2 velocity = Vec2::Zero();  ///< px/frame, from consecutive matches
    int last_frame = -1;           ///< frame of the last match (−1: never)
    int valid_frames = 0;
    int gaps_ended = 0;
  };
  struct Sample {
    int track;
    Vec2 position;
    float area;
  };
  /// `predicted`: constant velocity from the last match; `flowed`: the
  /// optical-flow position where flow succeeded (else `predicted`).
  void PredictWithFlow(std::vector<Vec2>* predicted,
                       std::vector<Vec2>* flowed,
                       std::vector<double>* gate);
  /// Moves every lost track's `reckoned` position by the median
  /// displacement of its nearest tracks matched in this and the previous
  /// frame (`moved`: track index and displacement, px).
  void ReckonLostTracks(const std::vector<std::pair<int, Vec2>>& moved);
  /// Matches `rows` (track indices) to the detections not yet `used`;
  /// `reacquire` rows refuse an ambiguous nearest detection.
  void Assign(const std::vector<int>& rows,
              const std::vector<Blob>& blobs,
              const std::vector<Vec2>& predicted,
              const std::vector<Vec2>& flowed,
              const std::vector<double>& gate,
              bool reacquire,
              std::vector<char>* used,
              std::vector<int>* match) const;
  void StartTrack(const std::string& label,
                  bool labelled,
                  const Vec2& at,
                  int last_frame);

  MarkerTrackerOptions options_;
  BlobDetector detector_;
  bool labelled_ = false;
  std::vector<Track> tracks_;
  std::vector<std::vector<Sample>> samples_;  ///< per frame
  std::vector<cv::Mat> previous_pyramid_, pyramid_;
  cv::Mat gray_;
  int frame_ = 0;
  int width_ = 0, height_ = 0;
  std::int64_t detections_ = 0;
  int frames_without_detections_ = 0;
  int labels_not_found_ = 0;
};

}  // namespace exclone::video
