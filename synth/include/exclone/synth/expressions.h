// The built-in expressions of the procedural heads: analytic displacement
// fields of the surface parameters (u, v) and the lip side, so the same
// expression evaluated on any tessellation of a style is exact ground truth.
//
// Each expression is linear in its weight: positions = neutral + weight·d,
// with d(u, v, side) in cm at weight 1 (realistic magnitudes: jaw_open moves
// the chin ≈ 1.8 cm, a smile moves its mouth corner ≈ 0.8 cm). d is smooth
// everywhere except across the lip contact line between the mouth corners,
// where jaw_open (and surprise, which contains it) moves the lower copy and
// not the upper one: the lips part. At the corners and off the mouth the
// upper and lower fields agree, so the surface never tears anywhere else.
//
// Frame: +Y up, face toward +Z, subject's left = +X (procedural_head.h).
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/types.h"
#include "exclone/synth/procedural_head.h"

#include <cstdint>
#include <string>
#include <vector>

namespace exclone::synth {

/// jaw_open: the lower lip, chin and jaw rotate ≈ 8.6° down and back about
///   the jaw axis (an X-parallel line in front of the ears); the upper lip
///   stays.
/// smile_left / smile_right: that mouth corner up, outward and back
///   (≈ 0.8 cm), the cheek above it raised.
/// frown: brows lowered and drawn together, mouth corners down, chin up.
/// brow_raise: brows and forehead up (≈ 0.8 cm).
/// brow_furrow: inner brows toward the midline and down.
/// pucker: lips forward (≈ 0.9 cm) and the corners toward the centre.
/// lip_corner_down: both mouth corners down (≈ 0.6 cm).
/// surprise: brow_raise + 0.5·jaw_open + widened eyes.
/// squint: lower eye sockets and cheeks up, brows slightly down.
/// cheek_puff: cheeks outward (≈ 0.8 cm).
/// nose_wrinkle: the sides of the nose and the upper lip up.
inline const std::vector<std::string>& ExpressionNames() {
  static const std::vector<std::string> kNames = {
      "jaw_open",   "smile_left",  "smile_right", "frown",
      "brow_raise", "brow_furrow", "pucker",      "lip_corner_down",
      "surprise",   "squint",      "cheek_puff",  "nose_wrinkle"};
  return kNames;
}

/// The rigid motion jaw_open applies, scaled per point by a weight in
/// [0, 1] (1 on the lower lip, chin and jaw; 0 on the upper lip, the throat
/// and the back of the head): a rotation by `angle` (radians, right-handed
/// about +X, so the chin goes down and back) about the X-parallel axis
/// through `pivot` (cm), the same for every style.
struct JawRotation {
  Vec3 pivot;
  double angle = 0;
};
JawRotation JawOpenRotation();

/// Index of an expression in ExpressionNames(), or -1.
int FindExpression(const std::string& name);

/// Displacement (cm, weight 1) of the surface point with parameter `uv` and
/// lip side `side` (+1 upper copy, −1 lower copy, 0: decided by v).
/// \throws InvalidInputError if `expression` is not a built-in name.
Vec3 ExpressionDelta(HeadStyle style,
                     const std::string& expression,
                     const Vec2& uv,
                     int side);

/// Displacements of many points: #P×3 (cm) at weight `weight`.
/// \pre lip_side.size() == parameters.size()
/// \throws InvalidInputError for an unknown name or mismatched sizes.
Vertices ExpressionDisplacements(HeadStyle style,
                                 const std::string& expression,
                                 const std::vector<Vec2>& parameters,
                                 const std::vector<std::int8_t>& lip_side,
                                 double weight = 1.0);

/// Every built-in expression at weight 1, in ExpressionNames() order, as a
/// blendshape set (#P×3 deltas, cm): the same values as one
/// ExpressionDisplacements call per name, evaluating each surface point once.
/// \throws InvalidInputError for mismatched sizes.
BlendshapeSet AllExpressionDisplacements(
    HeadStyle style,
    const std::vector<Vec2>& parameters,
    const std::vector<std::int8_t>& lip_side);

/// Positions of the expression: HeadSurfacePoint + weight·delta, #P×3 (cm).
Vertices EvaluateExpression(HeadStyle style,
                            const std::string& expression,
                            const std::vector<Vec2>& parameters,
                            const std::vector<std::int8_t>& lip_side,
                            double weight = 1.0);

}  // namespace exclone::synth
