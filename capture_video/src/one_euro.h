// Internal: the One-Euro filter (Casiez, Roussel & Vogel, "1€ Filter: A
// Simple Speed-based Low-pass Filter for Noisy Input in Interactive
// Systems", CHI 2012): a first-order low-pass whose cutoff rises with the
// signal's speed, so still stretches are smoothed hard and fast motion lags
// little.
#pragma once

#include <cmath>

namespace exclone::video {

class OneEuroFilter {
 public:
  OneEuroFilter(double min_cutoff_hz, double beta, double derivative_cutoff_hz)
      : min_cutoff_(min_cutoff_hz), beta_(beta), d_cutoff_(derivative_cutoff_hz) {}

  void Reset() { initialised_ = false; }

  /// Filters sample `x` taken `dt` seconds after the previous one.
  double Filter(double x, double dt) {
    if (!initialised_ || !(dt > 0)) {
      initialised_ = true;
      x_ = x;
      dx_ = 0;
      return x;
    }
    const double dx = (x - x_) / dt;
    dx_ += Alpha(d_cutoff_, dt) * (dx - dx_);
    const double cutoff = min_cutoff_ + beta_ * std::abs(dx_);
    x_ += Alpha(cutoff, dt) * (x - x_);
    return x_;
  }

 private:
  // Smoothing factor of an exponential filter with this cutoff: τ = 1/(2πf),
  // α = 1 / (1 + τ/dt).
  static double Alpha(double cutoff_hz, double dt) {
    const double tau = 1.0 / (2.0 * M_PI * cutoff_hz);
    return 1.0 / (1.0 + tau / dt);
  }
  double min_cutoff_, beta_, d_cutoff_;
  bool initialised_ = false;
  double x_ = 0, dx_ = 0;
};

}  // namespace exclone::video
