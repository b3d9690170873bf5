// Analytic expression fields of the procedural heads. Every field is a
// function of the neutral surface point P(u, v) and its angles (θ, e), so it
// is the same function of the parameters on every tessellation. Only the
// jaw differs between the two copies of a contact-line vertex.
#include "exclone/synth/expressions.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>

#include "head_model.h"

namespace exclone::synth {
namespace {

using internal::AngleDiff;
using internal::Gauss;
using internal::StyleParams;

// The jaw turns 0.15 rad (8.6°) about an X-parallel axis through the
// temporomandibular joints, just in front of and below the ear canal.
constexpr double kJawAngle = 0.15;
const Vec3 kJawPivot(0.0, -0.6, 0.6);

struct Point {
  double theta, e;
  Vec3 p;    // neutral position
  int side;  // +1 above / on the upper copy, −1 below / on the lower copy
};

double Bump(const Point& q, double tc, double ec, double st, double se) {
  const double a = AngleDiff(q.theta, tc) / st;
  const double b = (q.e - ec) / se;
  return std::exp(-0.5 * (a * a + b * b));
}

// C2 step from 0 (x ≤ −1) to 1 (x ≥ 1), exactly ½ at 0.
double Step(double x) {
  const double t = std::clamp(0.5 * (x + 1), 0.0, 1.0);
  return t * t * t * (t * (6 * t - 15) + 10);
}

Vec3 CornerPosition(const StyleParams& sp, double sign) {
  // Cached per style: the corners are needed for every point of three
  // expressions.
  struct Corners {
    const StyleParams* style;
    Vec3 left, right;
  };
  static const std::vector<Corners> kCorners = [] {
    std::vector<Corners> all;
    for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kBigEars,
                        HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
      const StyleParams& p = internal::Params(s);
      const Eigen::Vector3d m = MouthParameters(s);
      all.push_back({&p, internal::SurfacePoint(p, m[1], m[2]),
                     internal::SurfacePoint(p, m[0], m[2])});
    }
    return all;
  }();
  for (const Corners& c : kCorners) {
    if (c.style == &sp) return sign > 0 ? c.left : c.right;
  }
  const double u = internal::UFromTheta(sign * sp.mouth_half_theta);
  return internal::SurfacePoint(sp, u, internal::VFromElevation(sp.mouth_e));
}

// Jaw weight J ∈ [0, 1]. With S(e) the vertical step across the contact line
// (½ on it) and m(θ) = (1 − (θ/θc)²)² the opening profile (1 mid-mouth, 0 at
// and beyond the corners): J_upper = S(1 − m), J_lower = 1 − (1 − S)(1 − m).
// On the line mid-mouth the upper copy stays (0) and the lower copy follows
// the jaw (1); at the corners and beyond both equal S, so the field is
// continuous there. A lateral and a neck mask keep the back of the head and
// the throat still.
double JawWeight(const StyleParams& sp, const Point& q) {
  const double s = Step((sp.mouth_e - q.e) / 0.07);
  const double x = q.theta / sp.mouth_half_theta;
  const double m = std::abs(x) < 1 ? (1 - x * x) * (1 - x * x) : 0.0;
  const double j = q.side > 0 ? s * (1 - m) : 1 - (1 - s) * (1 - m);
  const double lateral = 1 - internal::SmoothStep(0.9, 1.5, std::abs(q.theta));
  // The skin under the chin follows the jaw; the throat and the neck below
  // it do not (elevations from the head centre: chin ≈ −0.85 rad, throat
  // ≈ −1.1 rad).
  const double neck = internal::SmoothStep(-1.2, -0.92, q.e);
  return j * lateral * neck;
}

Vec3 JawOpen(const StyleParams& sp, const Point& q) {
  const double c = std::cos(kJawAngle), s = std::sin(kJawAngle);
  const Vec3 r = q.p - kJawPivot;
  // Rotation about +X by +angle takes +Z toward −Y: the chin goes down and
  // back.
  const Vec3 rotated(r.x(), c * r.y() - s * r.z(), s * r.y() + c * r.z());
  return JawWeight(sp, q) * (rotated - r);
}

Vec3 Smile(const StyleParams& sp, const Point& q, double sign) {
  const Vec3 corner = CornerPosition(sp, sign);
  const double w = Gauss((q.p - corner).norm() / 1.4);
  const Vec3 pull = Vec3(sign * 0.45, 0.7, -0.4).normalized();
  const double cheek = Bump(q, sign * 0.45, -0.12, 0.17, 0.12);
  return 0.8 * w * pull + 0.3 * cheek * Vec3(0, 1, 0.2);
}

Vec3 LipCornerDown(const StyleParams& sp, const Point& q) {
  Vec3 d = Vec3::Zero();
  for (double sign : {1.0, -1.0}) {
    const double w = Gauss((q.p - CornerPosition(sp, sign)).norm() / 1.3);
    d += w * Vec3(sign * 0.15, -0.6, -0.05);
  }
  return d;
}

Vec3 BrowRaise(const Point& q) {
  // Zero above e = 0.85 rad and beyond |θ| = 1 rad, so forehead-top and
  // temple markers stay rigid (synthetic_recording.h).
  const double w = Gauss((q.e - 0.47) / 0.12) *
                   (1 - internal::SmoothStep(0.7, 0.85, q.e)) *
                   (1 - internal::SmoothStep(0.55, 1.0, std::abs(q.theta)));
  return 0.8 * w * Vec3(0, 1, 0);
}

Vec3 BrowFurrow(const Point& q) {
  Vec3 d = Vec3::Zero();
  for (double sign : {1.0, -1.0}) {
    d += Bump(q, sign * 0.2, 0.38, 0.13, 0.08) * Vec3(-sign * 0.35, -0.25, 0.1);
  }
  return d;
}

Vec3 Frown(const StyleParams& sp, const Point& q) {
  Vec3 d = 0.8 * LipCornerDown(sp, q);
  for (double sign : {1.0, -1.0}) {
    d += Bump(q, sign * 0.3, 0.42, 0.2, 0.1) * Vec3(-sign * 0.12, -0.35, 0.05);
  }
  d += Bump(q, 0, sp.mouth_e - 0.27, 0.2, 0.1) * Vec3(0, 0.3, 0.1);
  return d;
}

Vec3 Pucker(const StyleParams& sp, const Point& q) {
  const double w = Bump(q, 0, sp.mouth_e, 1.1 * sp.mouth_half_theta, 0.09);
  const double x = q.theta / sp.mouth_half_theta;
  return w * Vec3(-0.5 * x, 0, 0.9);
}

Vec3 Surprise(const StyleParams& sp, const Point& q) {
  Vec3 d = BrowRaise(q) + 0.5 * JawOpen(sp, q);
  for (double sign : {1.0, -1.0}) {
    d += Bump(q, sign * 0.36, 0.33, 0.15, 0.05) * Vec3(0, 0.25, 0.05);
  }
  return d;
}

Vec3 Squint(const Point& q) {
  Vec3 d = Vec3::Zero();
  for (double sign : {1.0, -1.0}) {
    d += 0.35 * Bump(q, sign * 0.36, 0.19, 0.15, 0.05) * Vec3(0, 1, 0.3);
    d += 0.3 * Bump(q, sign * 0.45, -0.05, 0.18, 0.12) * Vec3(0, 1, 0.3);
    d -= 0.2 * Bump(q, sign * 0.36, 0.40, 0.2, 0.07) * Vec3(0, 1, 0);
  }
  return d;
}

Vec3 CheekPuff(const StyleParams& sp, const Point& q) {
  double w = 0;
  for (double sign : {1.0, -1.0}) {
    w += Bump(q, sign * (sp.mouth_half_theta + 0.3), sp.mouth_e + 0.1, 0.22,
              0.15);
  }
  return 0.85 * w * internal::Direction(q.theta, q.e);
}

Vec3 NoseWrinkle(const StyleParams& sp, const Point& q) {
  Vec3 d = Vec3::Zero();
  for (double sign : {1.0, -1.0}) {
    d += 0.35 * Bump(q, sign * 0.12, sp.nose_tip_e - 0.05, 0.08, 0.07) *
         Vec3(0, 1, 0.1);
  }
  d += 0.25 * Bump(q, 0, sp.mouth_e + 0.06, 0.8 * sp.mouth_half_theta, 0.05) *
       Vec3(0, 1, 0.2);
  return d;
}

Vec3 Delta(int expression, const StyleParams& sp, const Point& q) {
  switch (expression) {
    case 0:
      return JawOpen(sp, q);
    case 1:
      return Smile(sp, q, +1);
    case 2:
      return Smile(sp, q, -1);
    case 3:
      return Frown(sp, q);
    case 4:
      return BrowRaise(q);
    case 5:
      return BrowFurrow(q);
    case 6:
      return Pucker(sp, q);
    case 7:
      return LipCornerDown(sp, q);
    case 8:
      return Surprise(sp, q);
    case 9:
      return Squint(q);
    case 10:
      return CheekPuff(sp, q);
    case 11:
      return NoseWrinkle(sp, q);
    default:
      break;
  }
  return Vec3::Zero();
}

int RequireExpression(const std::string& name) {
  const int index = FindExpression(name);
  if (index < 0) {
    throw InvalidInputError("unknown built-in expression '" + name + "'");
  }
  return index;
}

Point MakePoint(const StyleParams& sp, const Vec2& uv, int side) {
  Point q;
  const double u = uv.x() - std::floor(uv.x());
  const double v = std::clamp(uv.y(), 0.0, 1.0);
  q.theta = internal::ThetaFromU(u);
  q.e = internal::ElevationFromV(v);
  q.p = internal::SurfacePoint(sp, u, v);
  q.side = side != 0 ? (side > 0 ? 1 : -1) : (q.e >= sp.mouth_e ? 1 : -1);
  return q;
}

}  // namespace

JawRotation JawOpenRotation() { return {kJawPivot, kJawAngle}; }

int FindExpression(const std::string& name) {
  const auto& names = ExpressionNames();
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

Vec3 ExpressionDelta(HeadStyle style,
                     const std::string& expression,
                     const Vec2& uv,
                     int side) {
  const int index = RequireExpression(expression);
  const StyleParams& sp = internal::Params(style);
  return Delta(index, sp, MakePoint(sp, uv, side));
}

Vertices ExpressionDisplacements(HeadStyle style,
                                 const std::string& expression,
                                 const std::vector<Vec2>& parameters,
                                 const std::vector<std::int8_t>& lip_side,
                                 double weight) {
  const int index = RequireExpression(expression);
  if (lip_side.size() != parameters.size()) {
    throw InvalidInputError(
        "ExpressionDisplacements: " + std::to_string(parameters.size()) +
        " parameters but " + std::to_string(lip_side.size()) + " lip sides");
  }
  const StyleParams& sp = internal::Params(style);
  Vertices d(static_cast<Eigen::Index>(parameters.size()), 3);
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    d.row(static_cast<Eigen::Index>(i)) =
        weight *
        Delta(index, sp, MakePoint(sp, parameters[i], lip_side[i])).transpose();
  }
  return d;
}

BlendshapeSet AllExpressionDisplacements(
    HeadStyle style,
    const std::vector<Vec2>& parameters,
    const std::vector<std::int8_t>& lip_side) {
  if (lip_side.size() != parameters.size()) {
    throw InvalidInputError(
        "AllExpressionDisplacements: " + std::to_string(parameters.size()) +
        " parameters but " + std::to_string(lip_side.size()) + " lip sides");
  }
  const StyleParams& sp = internal::Params(style);
  const int count = static_cast<int>(ExpressionNames().size());
  BlendshapeSet set;
  set.names = ExpressionNames();
  set.deltas.assign(count,
                    Vertices(static_cast<Eigen::Index>(parameters.size()), 3));
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    const Point q = MakePoint(sp, parameters[i], lip_side[i]);
    for (int e = 0; e < count; ++e) {
      set.deltas[e].row(static_cast<Eigen::Index>(i)) =
          Delta(e, sp, q).transpose();
    }
  }
  return set;
}

Vertices EvaluateExpression(HeadStyle style,
                            const std::string& expression,
                            const std::vector<Vec2>& parameters,
                            const std::vector<std::int8_t>& lip_side,
                            double weight) {
  Vertices d =
      ExpressionDisplacements(style, expression, parameters, lip_side, weight);
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    d.row(static_cast<Eigen::Index>(i)) +=
        HeadSurfacePoint(style, parameters[i]).transpose();
  }
  return d;
}

}  // namespace exclone::synth
