// The analytic head surface shared by the tessellations, the expressions
// and the landmark rules (internal to exclone::synth).
//
// Surface: a star-shaped radius function r(θ, e) around the origin, with θ
// the azimuth (0 toward +Z, +π/2 toward +X) and e the elevation (+π/2 at the
// top). The parameters (u, v) map to (θ, e) through smooth monotone warps
// that spend more grid lines on the face than on the scalp and neck.
#pragma once

#include "exclone/core/types.h"
#include "exclone/synth/procedural_head.h"

namespace exclone::synth::internal {

/// The proportions of one style (angles in radians, lengths in cm).
struct StyleParams {
  double head_half_width = 7.4;
  double ear_amp = 1.6, ear_sigma_theta = 0.07, ear_sigma_e = 0.17;
  double ear_theta = 1.62, ear_e = 0.02;
  double mouth_e = -0.47;           ///< elevation of the contact line
  double mouth_half_theta = 0.255;  ///< azimuth of the corners
  double lip_amp = 0.45;            ///< lip fullness
  double snout = 0.0;               ///< extra forward muzzle (cm)
  double chin_amp = 0.9;            ///< chin prominence (cm)
  double sulcus_amp = 0.35;         ///< depth of the fold under the lower lip
  double nose_amp = 2.3;            ///< nose protrusion at the tip (cm)
  double nose_tip_e = -0.12;
};

const StyleParams& Params(HeadStyle style);

/// (u, v) -> (θ, e) and back.
double ThetaFromU(double u);
double UFromTheta(double theta);
double ElevationFromV(double v);
double VFromElevation(double e);

/// Unit ray direction for (θ, e).
Vec3 Direction(double theta, double e);
/// Radius of the surface along Direction(θ, e).
double Radius(const StyleParams& p, double theta, double e);
/// The surface point for parameters (u, v).
Vec3 SurfacePoint(const StyleParams& p, double u, double v);

/// Smooth helpers.
double Gauss(double x);
double SmoothStep(double edge0, double edge1, double x);
/// Wrapped angle difference in (−π, π].
double AngleDiff(double a, double b);

}  // namespace exclone::synth::internal
