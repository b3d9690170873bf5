// Internal: blob detection on OpenCV images (tests and benchmarks include
// this through capture_video/src; it is not part of the public API).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "exclone/capture_video/marker_tracking.h"

namespace exclone::video {

struct Blob {
  Vec2 center = Vec2::Zero();  ///< intensity-weighted centroid (px)
  double area_px = 0;          ///< pixels in the component
};

/// Finds dot-like blobs; keeps its work buffers between frames.
class BlobDetector {
 public:
  explicit BlobDetector(const BlobDetectorOptions& options);
  /// `image` is 8-bit BGR or grey. Fills `gray` with the grey image (for
  /// optical flow) when non-null.
  std::vector<Blob> Detect(const cv::Mat& image, cv::Mat* gray = nullptr);

 private:
  BlobDetectorOptions options_;
  cv::Mat gray_, hsv_, mask_, mask2_, labels_, stats_, centroids_;
  std::vector<std::uint8_t> ring_;
};

}  // namespace exclone::video
