// Internal: synthetic marker videos with known truth, for tests and the
// benchmark (after COLMAP's scene/synthetic.h): bright or coloured dots on a
// static textured background move along smooth known paths, and an optional
// dark bar sweeps across them to occlude some for a while.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "exclone/core/types.h"

namespace exclone::video {

struct SyntheticMarkerVideoOptions {
  int width = 320, height = 240;
  int num_markers = 12;       ///< laid out on a grid, one path each
  double radius_px = 4.0;     ///< dot radius
  double amplitude_px = 10;   ///< path half-extent around the grid point
  double max_speed_px = 2.5;  ///< per frame, roughly
  bool coloured = false;      ///< green dots instead of white
  bool textured = true;       ///< textured background (else flat grey 90)
  /// Bar of `occluder_width_px` sweeping left→right over frames
  /// [occluder_first_frame, occluder_last_frame]; none when first > last.
  int occluder_first_frame = 1, occluder_last_frame = 0;
  double occluder_width_px = 40;
  std::uint32_t seed = 7;
};

/// A static texture: blurred noise in 40..140 times a mild horizontal
/// gradient (flat grey 72..90 when !textured), as 8-bit BGR.
cv::Mat MakeBackground(int width, int height, std::uint32_t seed,
                       bool textured = true);

/// Draws filled discs with their exact area coverage per pixel (8×8
/// supersampling) onto `image` (8-bit BGR).
void DrawDots(const std::vector<Vec2>& centres, double radius_px,
              const cv::Vec3d& colour, cv::Mat* image);

class SyntheticMarkerVideo {
 public:
  explicit SyntheticMarkerVideo(const SyntheticMarkerVideoOptions& options);
  int num_markers() const { return options_.num_markers; }
  /// True centre of marker m in frame f (px, OpenCV pixel convention).
  Vec2 Truth(int frame, int marker) const;
  /// 0: fully visible, 1: partly covered by the bar, 2: fully hidden.
  int Occlusion(int frame, int marker) const;
  /// The frame as 8-bit BGR.
  cv::Mat Render(int frame) const;

 private:
  bool OccluderAt(int frame, double* left, double* right) const;
  SyntheticMarkerVideoOptions options_;
  std::vector<Vec2> centre_, amplitude_, omega_, phase_;
  cv::Mat background_;
};

}  // namespace exclone::video
