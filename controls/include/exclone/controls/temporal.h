// Temporal controls (paper §5): a zero-phase low-pass filter that removes
// capture jitter, and time remapping (speed).
#pragma once

#include "exclone/core/animation.h"

#include <string>
#include <vector>

#include <Eigen/Core>

namespace exclone::controls {

/// A digital Butterworth low-pass as second-order sections (bilinear
/// transform with the cutoff prewarped, so the analog response at the cutoff
/// maps exactly onto the digital cutoff frequency).
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0;  ///< numerator
  double a1 = 0, a2 = 0;          ///< denominator (a0 = 1)
};

struct LowPassOptions {
  double cutoff_hz = 6.0;  ///< −3 dB point of one pass (−6 dB after two)
  int order = 2;           ///< Butterworth order of one pass, 1..8
  bool Check(double sample_rate_hz, std::string* why = nullptr) const;
};

/// Sections of an order-N Butterworth low-pass (⌈N/2⌉ sections; an odd order
/// ends with a first-order section, b2 = a2 = 0). DC gain is 1.
/// \throws InvalidInputError if options.Check(sample_rate_hz) fails (cutoff
///         must be in (0, Nyquist)).
std::vector<Biquad> DesignButterworthLowPass(const LowPassOptions& options,
                                             double sample_rate_hz);

/// Magnitude of the zero-phase (forward-backward) filter at frequency f:
/// |H(f)|² = 1 / (1 + (tan(πf/fs) / tan(πfc/fs))^(2N)).
double ZeroPhaseGain(const LowPassOptions& options,
                     double sample_rate_hz,
                     double frequency_hz);

/// Filters a signal forward then backward (filtfilt): zero phase, magnitude
/// ZeroPhaseGain. Edges: the signal is extended by odd reflection about its
/// end values (x(−k) = 2x(0) − x(k)) by `pad` samples, and each section
/// starts in its steady state for the first padded value: a constant signal
/// passes exactly, and the start-up transient of a sloped signal decays in
/// the padding instead of the data.
/// pad = min(#samples − 1, max(3·(2·#sections+1), ⌈3·fs/fc⌉)).
Eigen::VectorXd FiltFilt(const std::vector<Biquad>& sections,
                         const Eigen::VectorXd& signal,
                         double sample_rate_hz,
                         double cutoff_hz);

/// FiltFilt on every coordinate of every vertex of the animation (sample
/// rate = animation.frame_rate). Animations with fewer than 2 frames are
/// returned unchanged.
/// \throws InvalidInputError if options.Check(frame_rate) fails.
Animation LowPassFilter(const Animation& animation,
                        const LowPassOptions& options);

enum class Interpolation { kLinear, kCatmullRom };

/// Time remapping at a constant speed: output frame k shows input time
/// u = k·speed (in input frames), for k = 0 .. ⌊(F−1)/speed⌋, so the span
/// between first and last frame is divided by the speed (speed 0.5 turns F
/// frames into 2F−1, 2 into ⌊(F−1)/2⌋+1). The frame rate is kept.
/// Catmull-Rom uses clamped end tangents (it is exact on linear motion, as
/// is linear interpolation).
/// \throws InvalidInputError if speed is not finite and positive or the
///         animation has no frames.
Animation RemapTime(const Animation& animation,
                    double speed,
                    Interpolation interpolation = Interpolation::kLinear);

}  // namespace exclone::controls
