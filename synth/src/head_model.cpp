// The analytic head surface. Every feature is a smooth bump or dent of the
// radius along rays from the origin, so the surface stays star-shaped: any
// tessellation of it is embedded and outward-oriented, whatever the
// proportions of the style.
#include "head_model.h"

#include <algorithm>
#include <cmath>

namespace exclone::synth::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// u warp: θ = s − a·sin s, s = 2π(u − ½). dθ/du is (1 − a) at the front and
// (1 + a) at the back: the face gets 3.4× the columns of the back of the head.
constexpr double kUWarp = 0.55;
// v warp: φ = π/2 − e = φc + α t + δ t² + γ t³, t = 2v − 1, with φ(0) = 0
// (top pole) and φ(1) = kPhiMax (neck cut). dφ/dt is smallest (α) at the
// face (φ = φc) and largest at the pole; the cubic has no real root of
// dφ/dt, so the warp is monotone.
constexpr double kPhiMax = 157.0 * kDeg;
constexpr double kPhiC = 95.0 * kDeg;
constexpr double kDelta = kPhiMax / 2.0 - kPhiC;
constexpr double kAlpha = 38.0 * kDeg;
constexpr double kGamma = kPhiMax / 2.0 - kAlpha;

// A Gaussian bump of the radius around (θc, ec).
double Bump(
    double theta, double e, double tc, double ec, double st, double se) {
  const double a = AngleDiff(theta, tc) / st;
  const double b = (e - ec) / se;
  return std::exp(-0.5 * (a * a + b * b));
}

// Smooth maximum with blend width k (cm).
double SmoothMax(double a, double b, double k) {
  return 0.5 * (a + b + std::sqrt((a - b) * (a - b) + k * k));
}

// Ellipsoidal cranium with different semi-axes up/down and front/back (C1
// at the switches because each term and its slope vanish there).
double CraniumRadius(const StyleParams& p, const Vec3& d) {
  const double ax = p.head_half_width;
  const double ay = d.y() > 0 ? 10.6 : 9.0;
  const double az = d.z() > 0 ? 8.9 : 10.0;
  const double q = (d.x() / ax) * (d.x() / ax) + (d.y() / ay) * (d.y() / ay) +
                   (d.z() / az) * (d.z() / az);
  return 1.0 / std::sqrt(q);
}

// Distance along d to a vertical elliptic neck cylinder (axis x = 0,
// z = 0, so the neck cut at constant φ is nearly level; semi-axes
// 5.3 × 5.4 cm).
double NeckRadius(const Vec3& d) {
  constexpr double kNx = 5.3, kNz = 5.4, kZc = 0.0;
  const double a =
      (d.x() / kNx) * (d.x() / kNx) + (d.z() / kNz) * (d.z() / kNz);
  const double b = -2.0 * kZc * d.z() / (kNz * kNz);
  const double c = (kZc / kNz) * (kZc / kNz) - 1.0;
  if (a < 1e-12) return 1e6;
  return (-b + std::sqrt(b * b - 4 * a * c)) / (2 * a);
}

}  // namespace

double Gauss(double x) { return std::exp(-0.5 * x * x); }

double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

double AngleDiff(double a, double b) {
  return std::atan2(std::sin(a - b), std::cos(a - b));
}

const StyleParams& Params(HeadStyle style) {
  static const StyleParams kHuman = [] { return StyleParams{}; }();
  static const StyleParams kBigEars = [] {
    StyleParams p;
    p.ear_amp = 4.2;
    p.ear_sigma_theta = 0.11;
    p.ear_sigma_e = 0.30;
    p.ear_e = 0.18;
    return p;
  }();
  static const StyleParams kWideMouth = [] {
    StyleParams p;
    p.mouth_half_theta = 0.42;
    p.lip_amp = 0.7;
    return p;
  }();
  static const StyleParams kLongSnout = [] {
    StyleParams p;
    p.snout = 4.5;
    p.chin_amp = 1.8;
    p.sulcus_amp = 0.8;
    p.nose_amp = 2.2;
    p.head_half_width = 7.0;
    return p;
  }();
  switch (style) {
    case HeadStyle::kBigEars:
      return kBigEars;
    case HeadStyle::kWideMouth:
      return kWideMouth;
    case HeadStyle::kLongSnout:
      return kLongSnout;
    case HeadStyle::kHuman:
      break;
  }
  return kHuman;
}

double ThetaFromU(double u) {
  const double s = 2 * kPi * (u - 0.5);
  return s - kUWarp * std::sin(s);
}

double UFromTheta(double theta) {
  // Newton on s − a sin s = θ; the map is monotone (a < 1).
  double s = theta;
  for (int i = 0; i < 50; ++i) {
    const double f = s - kUWarp * std::sin(s) - theta;
    s -= f / (1 - kUWarp * std::cos(s));
    if (std::abs(f) < 1e-15) break;
  }
  return s / (2 * kPi) + 0.5;
}

double ElevationFromV(double v) {
  const double t = 2 * v - 1;
  const double phi = kPhiC + kAlpha * t + kDelta * t * t + kGamma * t * t * t;
  return kPi / 2 - phi;
}

double VFromElevation(double e) {
  // Bisection then Newton-free refinement: the warp is monotone decreasing
  // in e.
  double lo = 0, hi = 1;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (ElevationFromV(mid) > e)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

Vec3 Direction(double theta, double e) {
  return {std::cos(e) * std::sin(theta), std::sin(e),
          std::cos(e) * std::cos(theta)};
}

double Radius(const StyleParams& p, double theta, double e) {
  const Vec3 d = Direction(theta, e);

  // Lower face and jaw: the cranium ellipsoid recedes too fast below the
  // eyes, so a broad bump builds the maxilla and mouth and a lower one the
  // mandible; the chin is a small bump on top.
  double r = CraniumRadius(p, d);
  r += 1.7 * Bump(theta, e, 0, -0.55, 0.55, 0.28);
  r += 2.2 * Bump(theta, e, 0, -0.88, 0.48, 0.16);
  r += p.chin_amp * Bump(theta, e, 0, -0.84, 0.16, 0.085);
  // Snout of the long-snout style: nose and mouth pushed forward.
  // Its lower half reaches further down (one-sided width), so the lower jaw
  // comes forward with the upper one and keeps a chin.
  {
    const double de = e + 0.32;
    r += p.snout * Gauss(AngleDiff(theta, 0) / 0.30) *
         Gauss(de / (de > 0 ? 0.22 : 0.40));
  }
  // The neck cylinder only exists below the head: fade it out for rays
  // pointing up, where it would otherwise reach far above the cranium.
  r = SmoothMax(r, NeckRadius(d) * SmoothStep(0.1, -0.3, d.y()), 1.2);

  // Brow ridge and forehead.
  r += 0.35 * Bump(theta, e, 0.32, 0.43, 0.22, 0.07);
  r += 0.35 * Bump(theta, e, -0.32, 0.43, 0.22, 0.07);
  r += 0.25 * Bump(theta, e, 0, 0.42, 0.12, 0.07);
  // Nasion: the dip between the eyes at the top of the nose.
  r -= 0.3 * Bump(theta, e, 0, 0.29, 0.10, 0.05);
  // Eye sockets, eyeballs and the upper-lid crease.
  for (double s : {1.0, -1.0}) {
    r -= 1.7 * Bump(theta, e, s * 0.37, 0.27, 0.14, 0.09);
    r += 1.3 * Bump(theta, e, s * 0.37, 0.265, 0.072, 0.066);
    // Lids: a fold along the top of the eyeball and a lower-lid rim.
    r += 0.25 * Bump(theta, e, s * 0.37, 0.315, 0.075, 0.018);
    r += 0.15 * Bump(theta, e, s * 0.37, 0.215, 0.07, 0.015);
    r -= 0.15 * Bump(theta, e, s * 0.37, 0.35, 0.09, 0.015);
  }
  // Cheeks.
  r += 0.8 * Bump(theta, e, 0.48, -0.08, 0.20, 0.15);
  r += 0.8 * Bump(theta, e, -0.48, -0.08, 0.20, 0.15);

  // Nose: a ridge rising from the nasion to the tip (one-sided Gaussian
  // profile in e, C1 at the tip, cut off above the nasion), widening toward
  // the base; a round tip; the alae beside its base with the nostrils under
  // them.
  {
    const double de = e - p.nose_tip_e;
    const double profile =
        Gauss(de / (de > 0 ? 0.24 : 0.07)) * SmoothStep(0.36, 0.22, e);
    const double width = 0.07 + 0.06 * Gauss(de / 0.12);
    r += p.nose_amp * profile * Gauss(theta / width);
    r += 0.3 * Bump(theta, e, 0, p.nose_tip_e - 0.005, 0.055, 0.045);
    for (double s : {1.0, -1.0}) {
      r += 0.8 * Bump(theta, e, s * 0.12, p.nose_tip_e - 0.065, 0.05, 0.045);
      r -= 0.3 * Bump(theta, e, s * 0.06, p.nose_tip_e - 0.11, 0.025, 0.022);
    }
  }

  // Lips: profile m(θ) = 1 − (θ/θc)² between the corners, fuller in the
  // middle; the upper lip just above the contact line, the lower below; a
  // shallow groove along the line, a philtrum above it, the
  // mentolabial sulcus below.
  {
    const double x = theta / p.mouth_half_theta;
    const double m = Gauss(x / 0.75);
    const double de = e - p.mouth_e;
    r += p.lip_amp * m * Gauss((de - 0.03) / 0.028);
    r += 1.15 * p.lip_amp * m * Gauss((de + 0.04) / 0.032);
    r -= 0.3 * m * Gauss(de / 0.012);
    r -= 0.12 * Gauss(theta / 0.03) * Bump(0, e, 0, p.mouth_e + 0.1, 1, 0.04);
    r -= p.sulcus_amp * Bump(theta, e, 0, p.mouth_e - 0.16, 0.2, 0.035);
  }

  // Ears.
  for (double s : {1.0, -1.0}) {
    // A rim-like bump with the concha hollowed into it, a little forward.
    r += p.ear_amp * Bump(theta, e, s * p.ear_theta, p.ear_e, p.ear_sigma_theta,
                          p.ear_sigma_e);
    r -= 0.45 * p.ear_amp *
         Bump(theta, e, s * (p.ear_theta - 0.25 * p.ear_sigma_theta),
              p.ear_e - 0.15 * p.ear_sigma_e, 0.5 * p.ear_sigma_theta,
              0.4 * p.ear_sigma_e);
  }
  return r;
}

Vec3 SurfacePoint(const StyleParams& p, double u, double v) {
  const double theta = ThetaFromU(u);
  const double e = ElevationFromV(std::clamp(v, 0.0, 1.0));
  return Radius(p, theta, e) * Direction(theta, e);
}

}  // namespace exclone::synth::internal
