// Temporal controls (paper §5): zero-phase Butterworth low-pass and time
// remapping. The filter design follows the textbook bilinear transform with
// prewarping; filtfilt's edge handling follows scipy.signal.filtfilt (odd
// extension + steady-state initial conditions).
#include "exclone/controls/temporal.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace exclone::controls {
namespace {

constexpr double kPi = 3.14159265358979323846;

// One pass of a cascade of transposed direct-form-II sections over x, each
// section starting in its steady state for a constant input x[0] (the DC
// gain of every section is 1, so every section sees x[0]).
void Cascade(const std::vector<Biquad>& sections, std::vector<double>& x) {
  if (x.empty()) return;
  for (const Biquad& s : sections) {
    const double x0 = x.front();
    const double y0 = x0;  // DC gain 1
    double z2 = s.b2 * x0 - s.a2 * y0;
    double z1 = s.b1 * x0 - s.a1 * y0 + z2;
    for (double& v : x) {
      const double in = v;
      const double out = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * out + z2;
      z2 = s.b2 * in - s.a2 * out;
      v = out;
    }
  }
}

}  // namespace

bool LowPassOptions::Check(double sample_rate_hz, std::string* why) const {
  std::ostringstream os;
  if (!(sample_rate_hz > 0) || !std::isfinite(sample_rate_hz)) {
    os << "sample rate must be positive (got " << sample_rate_hz << " Hz)";
  } else if (!(cutoff_hz > 0) || !(cutoff_hz < 0.5 * sample_rate_hz)) {
    os << "low-pass cutoff must be in (0, " << 0.5 * sample_rate_hz
       << ") Hz, the Nyquist frequency of " << sample_rate_hz
       << " frames per second (got " << cutoff_hz << " Hz)";
  } else if (order < 1 || order > 8) {
    os << "low-pass order must be in 1..8 (got " << order << ")";
  }
  if (os.str().empty()) return true;
  if (why) *why = os.str();
  return false;
}

std::vector<Biquad> DesignButterworthLowPass(const LowPassOptions& options,
                                             double sample_rate_hz) {
  std::string why;
  if (!options.Check(sample_rate_hz, &why)) throw InvalidInputError(why);
  const int n = options.order;
  // Prewarped analog cutoff in units where the bilinear map is
  // s = (1 − z⁻¹)/(1 + z⁻¹): K = tan(π fc / fs).
  const double k = std::tan(kPi * options.cutoff_hz / sample_rate_hz);
  const double k2 = k * k;
  std::vector<Biquad> sections;
  for (int i = 1; i <= n / 2; ++i) {
    // Conjugate pole pair at angle φ from the imaginary axis:
    // s² + 2 sin(φ) s + 1, i.e. 1/Q = 2 sin(φ).
    const double phi = (2.0 * i - 1.0) * kPi / (2.0 * n);
    const double inv_q = 2.0 * std::sin(phi);
    const double norm = 1.0 / (1.0 + k * inv_q + k2);
    Biquad s;
    s.b0 = k2 * norm;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2.0 * (k2 - 1.0) * norm;
    s.a2 = (1.0 - k * inv_q + k2) * norm;
    sections.push_back(s);
  }
  if (n % 2 == 1) {  // real pole at s = −1
    const double norm = 1.0 / (1.0 + k);
    Biquad s;
    s.b0 = k * norm;
    s.b1 = s.b0;
    s.a1 = (k - 1.0) * norm;
    sections.push_back(s);
  }
  return sections;
}

double ZeroPhaseGain(const LowPassOptions& options,
                     double sample_rate_hz,
                     double frequency_hz) {
  const double r = std::tan(kPi * frequency_hz / sample_rate_hz) /
                   std::tan(kPi * options.cutoff_hz / sample_rate_hz);
  return 1.0 / (1.0 + std::pow(r, 2.0 * options.order));
}

Eigen::VectorXd FiltFilt(const std::vector<Biquad>& sections,
                         const Eigen::VectorXd& signal,
                         double sample_rate_hz,
                         double cutoff_hz) {
  const int n = static_cast<int>(signal.size());
  if (n < 2) return signal;
  const int min_pad = 3 * (2 * static_cast<int>(sections.size()) + 1);
  const int settle =
      static_cast<int>(std::ceil(3.0 * sample_rate_hz / cutoff_hz));
  const int pad = std::min(n - 1, std::max(min_pad, settle));
  // Odd extension keeps the signal's value and slope continuous at both
  // ends, so the filter's start-up transient happens in the padding.
  std::vector<double> x(n + 2 * pad);
  for (int i = 0; i < pad; ++i) {
    x[i] = 2.0 * signal[0] - signal[pad - i];
    x[n + pad + i] = 2.0 * signal[n - 1] - signal[n - 2 - i];
  }
  for (int i = 0; i < n; ++i) x[pad + i] = signal[i];
  Cascade(sections, x);
  std::reverse(x.begin(), x.end());
  Cascade(sections, x);
  std::reverse(x.begin(), x.end());
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) out[i] = x[pad + i];
  return out;
}

Animation LowPassFilter(const Animation& animation,
                        const LowPassOptions& options) {
  const auto sections = DesignButterworthLowPass(options, animation.frame_rate);
  Animation out = animation;
  if (animation.num_frames() < 2) return out;
  Eigen::VectorXd column(animation.num_frames());
  for (Eigen::Index c = 0; c < animation.frames.cols(); ++c) {
    column = animation.frames.col(c).cast<double>();
    out.frames.col(c) =
        FiltFilt(sections, column, animation.frame_rate, options.cutoff_hz)
            .cast<float>();
  }
  return out;
}

Animation RemapTime(const Animation& animation,
                    double speed,
                    Interpolation interpolation) {
  if (!(speed > 0) || !std::isfinite(speed)) {
    std::ostringstream os;
    os << "speed must be a finite positive factor (got " << speed << ")";
    throw InvalidInputError(os.str());
  }
  const int f_in = animation.num_frames();
  if (f_in < 1)
    throw InvalidInputError("time remapping: animation has no frames");
  // A small tolerance so that e.g. speed 1/3 keeps the last frame despite
  // rounding in (F−1)/speed.
  const int f_out = static_cast<int>(std::floor((f_in - 1) / speed + 1e-9)) + 1;
  Animation out;
  out.frame_rate = animation.frame_rate;
  out.start_frame = animation.start_frame;
  out.frames.resize(f_out, animation.frames.cols());
  const auto row = [&](int i) {
    return animation.frames.row(std::clamp(i, 0, f_in - 1)).cast<double>();
  };
  for (int k = 0; k < f_out; ++k) {
    const double u = std::min(k * speed, static_cast<double>(f_in - 1));
    const int i = std::min(static_cast<int>(std::floor(u)), f_in - 1);
    const double t = u - i;
    if (t == 0.0 || i + 1 >= f_in) {
      out.frames.row(k) = animation.frames.row(i);
      continue;
    }
    if (interpolation == Interpolation::kLinear) {
      out.frames.row(k) = ((1.0 - t) * row(i) + t * row(i + 1)).cast<float>();
    } else {
      // Catmull-Rom with end tangents from one-sided differences (the
      // clamped neighbours mirror the end slope, which keeps linear motion
      // exact: p(−1) = 2p(0) − p(1)).
      const auto p1 = row(i), p2 = row(i + 1);
      const Eigen::RowVectorXd p0 = i - 1 >= 0
                                        ? Eigen::RowVectorXd(row(i - 1))
                                        : Eigen::RowVectorXd(2.0 * p1 - p2);
      const Eigen::RowVectorXd p3 = i + 2 < f_in
                                        ? Eigen::RowVectorXd(row(i + 2))
                                        : Eigen::RowVectorXd(2.0 * p2 - p1);
      const double t2 = t * t, t3 = t2 * t;
      out.frames.row(k) = (0.5 * ((2.0 * p1) + (-p0 + p2) * t +
                                  (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                                  (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3))
                              .cast<float>();
    }
  }
  return out;
}

}  // namespace exclone::controls
