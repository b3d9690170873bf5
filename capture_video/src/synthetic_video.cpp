#include "synthetic_video.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace exclone::video {

cv::Mat MakeBackground(int width, int height, std::uint32_t seed,
                       bool textured) {
  // Static texture: blurred noise in 40..140 plus a gradient, darker than
  // any marker threshold but full of corners for the optical flow.
  cv::Mat noise(height, width, CV_8UC1);
  cv::RNG cv_rng(seed);
  cv_rng.fill(noise, cv::RNG::UNIFORM, 40, 140);
  if (!textured) noise.setTo(90);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.2);
  for (int y = 0; y < noise.rows; ++y) {
    for (int x = 0; x < noise.cols; ++x) {
      noise.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(
          noise.at<std::uint8_t>(y, x) * (0.8 + 0.2 * x / width));
    }
  }
  cv::Mat background;
  cv::cvtColor(noise, background, cv::COLOR_GRAY2BGR);
  return background;
}

void DrawDots(const std::vector<Vec2>& centres, double radius_px,
              const cv::Vec3d& colour, cv::Mat* image) {
  // Discs are drawn with their exact area coverage per pixel (8×8
  // supersampling), so the true centre is known to ~0.01 px (cv::circle's
  // anti-aliasing is polygonal and off by up to ~0.1 px).
  constexpr int kSub = 8;
  const double r = radius_px, r2 = r * r;
  for (const Vec2& p : centres) {
    const int x0 = std::max(0, int(std::floor(p.x() - r - 1)));
    const int x1 = std::min(image->cols - 1, int(std::ceil(p.x() + r + 1)));
    const int y0 = std::max(0, int(std::floor(p.y() - r - 1)));
    const int y1 = std::min(image->rows - 1, int(std::ceil(p.y() + r + 1)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        int inside = 0;
        for (int sy = 0; sy < kSub; ++sy) {
          for (int sx = 0; sx < kSub; ++sx) {
            const double dx = x - 0.5 + (sx + 0.5) / kSub - p.x();
            const double dy = y - 0.5 + (sy + 0.5) / kSub - p.y();
            inside += dx * dx + dy * dy <= r2;
          }
        }
        if (!inside) continue;
        const double a = double(inside) / (kSub * kSub);
        cv::Vec3b& px = image->at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) {
          px[c] = cv::saturate_cast<std::uint8_t>((1 - a) * px[c] +
                                                  a * colour[c]);
        }
      }
    }
  }
}

SyntheticMarkerVideo::SyntheticMarkerVideo(
    const SyntheticMarkerVideoOptions& options)
    : options_(options) {
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int cols = int(std::ceil(std::sqrt(options.num_markers *
                                           double(options.width) /
                                           options.height)));
  const int rows = (options.num_markers + cols - 1) / cols;
  const double dx = double(options.width) / cols;
  const double dy = double(options.height) / rows;
  for (int m = 0; m < options.num_markers; ++m) {
    centre_.emplace_back((m % cols + 0.5) * dx, (m / cols + 0.5) * dy);
    amplitude_.emplace_back(options.amplitude_px * (0.5 + 0.5 * unit(rng)),
                            options.amplitude_px * (0.5 + 0.5 * unit(rng)));
    // |d/dt A sin(ωt)| ≤ Aω, so ω = speed / A bounds the speed per axis.
    omega_.emplace_back(
        options.max_speed_px / options.amplitude_px * (0.4 + 0.6 * unit(rng)),
        options.max_speed_px / options.amplitude_px * (0.4 + 0.6 * unit(rng)));
    phase_.emplace_back(2 * M_PI * unit(rng), 2 * M_PI * unit(rng));
  }
  background_ = MakeBackground(options.width, options.height, options.seed,
                               options.textured);
}

Vec2 SyntheticMarkerVideo::Truth(int frame, int m) const {
  return centre_[m] +
         Vec2(amplitude_[m].x() * std::sin(omega_[m].x() * frame + phase_[m].x()),
              amplitude_[m].y() * std::sin(omega_[m].y() * frame + phase_[m].y()));
}

bool SyntheticMarkerVideo::OccluderAt(int frame, double* left,
                                      double* right) const {
  const int a = options_.occluder_first_frame, b = options_.occluder_last_frame;
  if (frame < a || frame > b) return false;
  const double t = b > a ? double(frame - a) / (b - a) : 0.0;
  const double w = options_.occluder_width_px;
  *left = -w + t * (options_.width + w);
  *right = *left + w;
  return true;
}

int SyntheticMarkerVideo::Occlusion(int frame, int m) const {
  double left = 0, right = 0;
  if (!OccluderAt(frame, &left, &right)) return 0;
  const double x = Truth(frame, m).x(), r = options_.radius_px + 1.5;
  if (x - r >= right || x + r <= left) return 0;
  if (x - r >= left && x + r <= right) return 2;
  return 1;
}

cv::Mat SyntheticMarkerVideo::Render(int frame) const {
  cv::Mat image = background_.clone();
  const cv::Vec3d colour = options_.coloured ? cv::Vec3d(40, 220, 40)
                                             : cv::Vec3d(255, 255, 255);
  std::vector<Vec2> centres;
  for (int m = 0; m < options_.num_markers; ++m) centres.push_back(Truth(frame, m));
  DrawDots(centres, options_.radius_px, colour, &image);
  double left = 0, right = 0;
  if (OccluderAt(frame, &left, &right)) {
    cv::rectangle(image, cv::Point(int(std::floor(left)), 0),
                  cv::Point(int(std::ceil(right)), options_.height),
                  cv::Scalar(20, 20, 20), cv::FILLED);
  }
  return image;
}

}  // namespace exclone::video
