#include "blob_detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "exclone/core/errors.h"

namespace exclone {

bool BlobDetectorOptions::Check(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(threshold >= 0 && threshold <= 255)) {
    return fail("detector threshold must be in 0..255");
  }
  for (int i = 0; i < 3; ++i) {
    const double top = i == 0 ? 180 : 255;
    if (!(hsv_min[i] >= 0 && hsv_min[i] <= top && hsv_max[i] >= 0 &&
          hsv_max[i] <= top)) {
      return fail("hsv_min/hsv_max out of range (H 0..180, S,V 0..255)");
    }
    if (i > 0 && hsv_min[i] > hsv_max[i]) {
      return fail("hsv_min S/V must be <= hsv_max S/V");
    }
  }
  if (!(min_area_px >= 1 && max_area_px >= min_area_px)) {
    return fail("need 1 <= min_area_px <= max_area_px");
  }
  if (!(max_aspect_ratio >= 1)) return fail("max_aspect_ratio must be >= 1");
  if (!(min_fill_ratio >= 0 && min_fill_ratio <= 1)) {
    return fail("min_fill_ratio must be in 0..1");
  }
  return true;
}

namespace video {

BlobDetector::BlobDetector(const BlobDetectorOptions& options)
    : options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw InvalidInputError("blob detector: " + why);
}

std::vector<Blob> BlobDetector::Detect(const cv::Mat& image, cv::Mat* gray) {
  if (image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3)) {
    throw InvalidInputError("blob detector: need an 8-bit grey or BGR image");
  }
  if (image.channels() == 3) {
    cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
  } else {
    gray_ = image;
  }
  const auto& o = options_;
  switch (o.polarity) {
    case BlobPolarity::kBright:
      // THRESH_BINARY keeps value > thresh, so thresh − 1 keeps ≥ threshold.
      cv::threshold(gray_, mask_, std::ceil(o.threshold) - 1, 255,
                    cv::THRESH_BINARY);
      break;
    case BlobPolarity::kDark:
      cv::threshold(gray_, mask_, std::floor(o.threshold), 255,
                    cv::THRESH_BINARY_INV);
      break;
    case BlobPolarity::kColour: {
      if (image.channels() != 3) {
        throw InvalidInputError("blob detector: colour blobs need BGR video");
      }
      cv::cvtColor(image, hsv_, cv::COLOR_BGR2HSV);
      if (o.hsv_min[0] <= o.hsv_max[0]) {
        cv::inRange(hsv_, cv::Scalar(o.hsv_min[0], o.hsv_min[1], o.hsv_min[2]),
                    cv::Scalar(o.hsv_max[0], o.hsv_max[1], o.hsv_max[2]),
                    mask_);
      } else {  // hue range wraps through 0
        cv::inRange(hsv_, cv::Scalar(o.hsv_min[0], o.hsv_min[1], o.hsv_min[2]),
                    cv::Scalar(180, o.hsv_max[1], o.hsv_max[2]), mask_);
        cv::inRange(hsv_, cv::Scalar(0, o.hsv_min[1], o.hsv_min[2]),
                    cv::Scalar(o.hsv_max[0], o.hsv_max[1], o.hsv_max[2]),
                    mask2_);
        cv::bitwise_or(mask_, mask2_, mask_);
      }
      break;
    }
  }
  const int n = cv::connectedComponentsWithStats(mask_, labels_, stats_,
                                                 centroids_, 8, CV_32S);
  std::vector<Blob> blobs;
  for (int i = 1; i < n; ++i) {
    const int* s = stats_.ptr<int>(i);
    const int area = s[cv::CC_STAT_AREA];
    const int w = s[cv::CC_STAT_WIDTH], h = s[cv::CC_STAT_HEIGHT];
    if (area < o.min_area_px || area > o.max_area_px) continue;
    if (std::max(w, h) > o.max_aspect_ratio * std::min(w, h)) continue;
    if (area < o.min_fill_ratio * w * h) continue;
    // Intensity-weighted first moments. Weighting by the margin above the
    // threshold alone is non-linear in a rim pixel's coverage and "locks"
    // centroids toward pixel centres by ~0.1 px; instead the weight is the
    // value above the local background (median of a ring around the blob),
    // over the component grown by one pixel so partly covered rim pixels
    // count in proportion to their coverage.
    const int x0 = s[cv::CC_STAT_LEFT], y0 = s[cv::CC_STAT_TOP];
    double m00 = 0, m10 = 0, m01 = 0;
    if (o.polarity == BlobPolarity::kColour) {
      for (int y = y0; y < y0 + h; ++y) {
        const int* lab = labels_.ptr<int>(y);
        for (int x = x0; x < x0 + w; ++x) {
          if (lab[x] != i) continue;
          m00 += 1;
          m10 += x;
          m01 += y;
        }
      }
    } else {
      const int ex0 = std::max(0, x0 - 2), ey0 = std::max(0, y0 - 2);
      const int ex1 = std::min(gray_.cols - 1, x0 + w + 1);
      const int ey1 = std::min(gray_.rows - 1, y0 + h + 1);
      ring_.clear();
      for (int x = ex0; x <= ex1; ++x) {
        ring_.push_back(gray_.at<std::uint8_t>(ey0, x));
        ring_.push_back(gray_.at<std::uint8_t>(ey1, x));
      }
      for (int y = ey0 + 1; y < ey1; ++y) {
        ring_.push_back(gray_.at<std::uint8_t>(y, ex0));
        ring_.push_back(gray_.at<std::uint8_t>(y, ex1));
      }
      std::nth_element(ring_.begin(), ring_.begin() + ring_.size() / 2,
                       ring_.end());
      const double background = ring_[ring_.size() / 2];
      const double sign = o.polarity == BlobPolarity::kBright ? 1.0 : -1.0;
      for (int y = ey0 + 1; y < ey1; ++y) {
        const std::uint8_t* g = gray_.ptr<std::uint8_t>(y);
        for (int x = ex0 + 1; x < ex1; ++x) {
          bool near = false;
          for (int dy = -1; dy <= 1 && !near; ++dy) {
            const int* lab = labels_.ptr<int>(y + dy);
            near = lab[x - 1] == i || lab[x] == i || lab[x + 1] == i;
          }
          if (!near) continue;
          const double weight = sign * (g[x] - background);
          if (weight <= 0) continue;
          m00 += weight;
          m10 += weight * x;
          m01 += weight * y;
        }
      }
    }
    if (m00 <= 0) continue;
    blobs.push_back({Vec2(m10 / m00, m01 / m00), double(area)});
  }
  if (gray) *gray = gray_;
  return blobs;
}

}  // namespace video
}  // namespace exclone
