// Built-in procedural heads: the embedded default of exclone and the exact
// ground truth for cross-tessellation cloning tests.
//
// A head is a smooth parametric surface P(u, v) -> R^3 (HeadSurfacePoint):
// u in [0, 1) runs once around the head (u = 0.5 is the front, u increases
// toward the subject's left, +X), v in [0, 1] runs from the top pole (v = 0)
// down to the open neck boundary (v = 1). The surface is star-shaped around
// the origin (a radius per direction), so every tessellation of it is an
// embedded, outward-oriented manifold. Features (nose with ridge, tip and
// alae, eye sockets with eyeballs, brow ridge, cheeks, lips, chin, throat,
// ears) are smooth bumps and dents of that radius.
//
// The lips meet at a contact line: the curve v = v_mouth between the two
// mouth corners. Its vertices are duplicated (same position, separate ids),
// the upper copy used only by faces above the line and the lower copy by
// faces below, so the mouth can open (Noh & Neumann 2001, §2.3). The mouth
// corners themselves are single vertices.
//
// Frame and units: +Y up, the face looks toward +Z, the subject's left is
// +X, centimetres, human scale (about 15 cm wide, 23 cm tall from the top of
// the head to the neck cut; the head centre between the ears is the origin).
//
// Expressions (expressions.h) are analytic displacement fields of
// (u, v, lip side), so evaluating one on any tessellation of the same style
// gives exact ground truth at every vertex.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

#include <cstdint>
#include <string>
#include <vector>

namespace exclone::synth {

/// Proportions of the head (after the paper's targets: Yoda's ears, the
/// monkey's mouth, the dog's snout).
enum class HeadStyle {
  kHuman,      ///< the source man
  kBigEars,    ///< ears about 2.5× as large, set higher
  kWideMouth,  ///< mouth about 1.6× as wide, fuller lips
  kLongSnout,  ///< nose and mouth pushed forward into a muzzle
};

/// Mesh structure of the same surface.
enum class Tessellation {
  /// Regular grid in (u, v): quads, a triangle fan at the top pole; grid
  /// lines moved onto the mouth row and the mouth-corner columns.
  kRegular,
  /// A different resolution (≈ 1.27× as many points around), every vertex
  /// jittered in (u, v) by up to ±0.3 cells (seeded), each quad split into
  /// two triangles along a random diagonal: other vertex count, other
  /// connectivity, same surface.
  kJittered,
};

struct HeadOptions {
  HeadStyle style = HeadStyle::kHuman;
  Tessellation tessellation = Tessellation::kRegular;
  /// Grid points around the head (columns of the regular grid); rows are
  /// about 2/3 of it. 96 gives ≈ 6,000 vertices. Range [24, 1024].
  int resolution = 96;
  /// Seed of the jittered tessellation (unused by kRegular).
  std::uint64_t seed = 1;

  /// False (with the reason) if resolution is out of range.
  bool Check(std::string* why = nullptr) const;
};

/// A point the generator knows on its own surface (the paper's §3 landmark
/// rules, applied to the analytic surface instead of a mesh).
struct SynthLandmark {
  std::string name;       ///< e.g. "nose_tip" (see LandmarkNames())
  VertexId vertex;        ///< mesh vertex nearest to `surface_position`
  Vec3 position;          ///< that vertex's position (cm)
  Vec3 surface_position;  ///< the exact point on the surface (cm)
  Vec2 parameter;         ///< (u, v) of the exact point
};

/// A generated head and everything known about it exactly.
struct SynthHead {
  HeadStyle style = HeadStyle::kHuman;
  Mesh mesh;  ///< positions in cm
  /// (u, v) of every vertex (#V); positions == HeadSurfacePoint(parameter).
  std::vector<Vec2> parameters;
  /// +1 upper-lip copy of a contact-line vertex, −1 lower-lip copy, 0 other.
  std::vector<std::int8_t> lip_side;
  /// Every built-in expression (ExpressionNames() order), #V×3 deltas in cm.
  BlendshapeSet expressions;
  /// LandmarkNames() order.
  std::vector<SynthLandmark> landmarks;
  /// Contact-line vertex pairs {upper copy, lower copy}, from the left
  /// corner side (+X) to the right; the corners are not included.
  std::vector<std::pair<VertexId, VertexId>> lip_pairs;
  VertexId mouth_corner_left;   ///< +X corner (single vertex)
  VertexId mouth_corner_right;  ///< −X corner (single vertex)

  /// The landmark with this name. \throws InvalidInputError if absent.
  const SynthLandmark& Landmark(const std::string& name) const;
};

/// Generates a head mesh with its expressions and landmarks.
/// \throws InvalidInputError if options.Check() fails.
SynthHead MakeHead(const HeadOptions& options = {});

/// The surface point P(u, v) of a style (cm). u is taken modulo 1, v is
/// clamped to [0, 1].
Vec3 HeadSurfacePoint(HeadStyle style, const Vec2& parameter);

/// (u, v) of the contact line: v of the mouth row and u of the right (−X)
/// and left (+X) corners: {u_right, u_left, v_mouth}, u_right < u_left.
Eigen::Vector3d MouthParameters(HeadStyle style);

/// Names of the landmarks MakeHead reports, in order: nose_tip, head_top,
/// side_left, side_right, nose_top, eye_socket_left, eye_socket_right,
/// nose_bottom, nose_bottom_left, nose_bottom_right, lip_top, lip_bottom,
/// chin, throat, mouth_corner_left, mouth_corner_right.
const std::vector<std::string>& LandmarkNames();

/// "human", "big-ears", "wide-mouth", "long-snout".
std::string StyleName(HeadStyle style);
/// Inverse of StyleName. \throws InvalidInputError naming the bad value.
HeadStyle ParseStyle(const std::string& name);
/// "regular", "jittered".
std::string TessellationName(Tessellation tessellation);
/// Inverse of TessellationName. \throws InvalidInputError.
Tessellation ParseTessellation(const std::string& name);

}  // namespace exclone::synth
