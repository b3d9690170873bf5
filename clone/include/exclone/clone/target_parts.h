// Targets made of several parts: a character head often comes with its
// eyeballs, teeth, tongue or lashes in the same file, each a separate
// connected part. The largest part is the skin; it is what the clone's
// correspondence (ICP, lips, boundary loops) is computed on, and it follows
// the source motion vertex by vertex. Each other ("secondary") part follows
// its own rule (PartMotion), applied per frame after the sparse product.
//
// Frame and units: the target mesh's own; motions are displacements from
// the target neutral in those units.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "exclone/core/mesh_parts.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

/// How a secondary part of the target moves.
enum class PartMotion {
  /// Every vertex follows its own bound point of the source, as the skin
  /// does (surface-attached parts: lashes, brow or beard cards).
  kFollow,
  /// No motion: the part stays where it is in the head frame (eyeballs,
  /// upper teeth, parts the expressions should not move).
  kStill,
  /// The least-squares rigid motion (rotation + translation, Kabsch) of the
  /// motion kFollow would give it, per frame: the part keeps its shape and
  /// moves as a whole with the skin it is bound to (lower teeth with the
  /// jaw; an eyeball is not squashed by a blink). The default.
  kRigid,
};

/// "follow", "still", "rigid".
const char* PartMotionName(PartMotion motion);
/// The inverse of PartMotionName; nullopt for any other text.
std::optional<PartMotion> ParsePartMotion(std::string_view name);

/// The per-frame rules for the secondary parts of one target.
class PartMotionRules {
 public:
  struct Part {
    std::vector<int> vertices;  ///< target vertex ids
    PartMotion motion = PartMotion::kRigid;
  };

  PartMotionRules() = default;
  /// \param parts the secondary parts and their rules (kFollow parts are
  ///        kept, so that a saved operator lists every part, and cost
  ///        nothing per frame).
  /// \param target_neutral #target×3, the rest positions of the rigid fits.
  /// \throws InvalidInputError if a vertex id is outside the target, a
  ///         vertex is in two parts, or a part is empty.
  PartMotionRules(std::vector<Part> parts, const Vertices& target_neutral);

  bool empty() const { return parts_.empty(); }
  const std::vector<Part>& parts() const { return parts_; }
  /// Changes the rule of part k (1-based, as listed).
  /// \throws InvalidInputError if k is not a part.
  void SetMotion(int k, PartMotion motion);

  /// Rewrites the parts' entries of a target motion (3·#target floats,
  /// xyz interleaved, displacements from the neutral): kStill → 0; kRigid
  /// → R (x_i − c) + c + t − x_i with R, t the least-squares rigid map of
  /// the neutral part onto neutral + motion (R a proper rotation; for a part
  /// whose neutral is a line or a point, the translation alone). Other
  /// entries are left alone. Quiet, no allocation; safe to call from
  /// several threads on different motions.
  void Apply(float* target_motion) const;

 private:
  std::vector<Part> parts_;
  /// Per part: the neutral positions relative to their centroid (3×n).
  std::vector<Eigen::Matrix3Xd> rest_;
  std::vector<bool> degenerate_;  ///< rank of the neutral part < 2
};

}  // namespace exclone::clone
