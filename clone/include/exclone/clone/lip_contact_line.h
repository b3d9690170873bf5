// The lip contact line (Noh & Neumann 2001, §2.3, eq. 19): found on each
// mesh, matched by normalised arc length, added to the RBF correspondences,
// and used to keep upper-lip target vertices off lower-lip source triangles
// (and vice versa).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

/// The two lip lines of a mesh, each ordered from the subject's right mouth
/// corner to the left one, with normalised arc-length parameters in [0, 1].
struct LipLines {
  enum class Kind {
    kNone,        ///< not found: lip handling is off
    kDuplicated,  ///< closed mouth, contact line of duplicated vertices
    kOpenSlit,    ///< open mouth slit: the boundary loop between the corners
  };
  Kind kind = Kind::kNone;
  std::vector<int> upper;  ///< vertex ids, right corner → left corner
  std::vector<int> lower;
  std::vector<double> upper_param;  ///< normalised arc length, 0 → 1
  std::vector<double> lower_param;
  int corner_right = -1;  ///< vertex ids (open slit: shared by both lines)
  int corner_left = -1;
  /// kDuplicated: groups of duplicated vertices (upper member first).
  std::vector<std::vector<int>> duplicate_groups;

  bool found() const { return kind != Kind::kNone; }
};

struct LipOptions {
  /// Vertices closer than this (mesh units; CloneOperator::Build reads it
  /// for a face in cm and rescales it by DetectFaceUnit) are duplicates
  /// (closed mouths).
  double duplicate_tolerance = 1e-6;
  /// Vertices within this fraction of the corner-to-corner distance (along
  /// the surface) of a lip line are labelled as that lip (upper or lower);
  /// the label restricts which source triangles may drive them.
  double lip_region_radius = 0.5;
  /// Rings of neighbours the temporary lip alignment may spread to while
  /// removing flipped triangles (§2.3).
  int max_propagation_rings = 12;
  /// The "up" direction used to tell the upper lip from the lower.
  Vec3 up = Vec3::UnitY();

  bool Check(std::string* why = nullptr) const;
};

/// Finds the lip lines. Duplicated vertices near the mouth are used first
/// (the paper's closed mouths); otherwise the boundary loop that passes
/// closest to both corner hints (an open slit like ICT's). The corners are
/// the line's vertices closest to the hints.
/// \param corner_right, corner_left mouth-corner positions (mesh units),
///        e.g. from landmarks; without them only duplicated vertices are
///        searched (corners = their extreme points along the right→left
///        axis, +X).
LipLines FindLipLines(const Mesh& mesh, const std::optional<Vec3>& corner_right,
                      const std::optional<Vec3>& corner_left,
                      const LipOptions& options = {});

/// eq. 19: the point of a polyline (positions of `line`, parameters `param`)
/// at normalised parameter s, interpolated between the bracketing vertices.
Vec3 PointAtParameter(const Vertices& positions, const std::vector<int>& line,
                      const std::vector<double>& param, double s);

/// Lip labels per vertex: +1 upper lip, −1 lower lip, 0 neither (far from
/// the mouth, or a corner). By surface (edge-path) distance to the lines.
std::vector<int> LabelLipRegions(const Mesh& mesh, const LipLines& lines,
                                 const LipOptions& options = {});

/// Moves the target's lip lines onto the given lines (the deformed source's
/// lip lines, matched by normalised arc length, eq. 19) and spreads the same
/// displacement ring by ring until no triangle is flipped relative to the
/// original target (§2.3). Returns the temporary positions.
struct LipAlignmentSummary {
  int flipped_before = 0;  ///< flipped triangles after moving the lines only
  int flipped_after = 0;   ///< still flipped when propagation stopped
  int rings = 0;           ///< rings of neighbours the displacement reached
};
Vertices AlignLipLines(const Mesh& target, const LipLines& target_lines,
                       const Vertices& onto_positions,
                       const LipLines& onto_lines, const LipOptions& options,
                       LipAlignmentSummary* summary = nullptr);

/// Separation of the lips of a deformed mesh (same topology as the mesh the
/// lines were found on): for parameters s in [margin, 1 − margin] (21 evenly
/// spaced), (upper(s) − lower(s))·up with both lines interpolated by eq. 19
/// at s on `positions`. Positive: the upper lip is above the lower one;
/// negative: they cross.
struct LipSeparation {
  double min = 0;   ///< smallest gap (mesh units)
  double mean = 0;  ///< mean gap (mesh units)
  bool valid = false;  ///< false when the lines are not found
};
LipSeparation MeasureLipSeparation(const Vertices& positions,
                                   const LipLines& lines,
                                   const Vec3& up = Vec3::UnitY(),
                                   double margin = 0.2);

/// Lip contact (not in the paper; its meshes all have closed mouths). A
/// linear transfer copies the source's lip motion: where the source's
/// neutral lips are further apart than the target's (ICT's open slit,
/// ≈ 0.9 cm, onto a closed mouth), a source motion that closes the lips
/// (mouthClose + jawOpen) pushes the target's lips through each other by
/// the difference, and no linear operator can both open a closed mouth on
/// jawOpen and keep it closed on mouthClose + jawOpen. Lips are solids in
/// contact: after the linear product, wherever the upper lip line comes
/// below the lower one (along `up`), both lips are pushed apart by half the
/// overlap each, fading with surface distance from their line.
struct LipContactOptions {
  /// Samples along the lips (normalised arc length, corners included).
  int samples = 33;
  /// The push fades to zero at this fraction of the mouth width (surface
  /// distance from the lip line): w = (1 − d/R)².
  double falloff = 0.35;
  /// Passes of the push (each removes most of what is left; the pushed
  /// line vertices sit between samples).
  int passes = 6;

  bool Check(std::string* why = nullptr) const;
};

/// The precomputed contact data of one mesh's lip lines.
struct LipContact {
  Vec3 up = Vec3::UnitY();
  /// Per sample: the two bracketing vertices of each line and the weight of
  /// the second (eq. 19 at the sample's parameter).
  std::vector<int> upper0, upper1, lower0, lower1;
  std::vector<float> upper_t, lower_t;
  /// Per sample: the neutral mesh's height (· up, mesh units) of the upper
  /// and of the lower line there. Set by SetNeutral() (BuildLipContact and
  /// CloneOperator::Load call it), so that Resolve needs the motion only.
  std::vector<float> upper_h0, lower_h0;
  /// Pushed vertices: id, where along the lips its push is read (in
  /// samples, 0 .. #samples − 1: the overlap is interpolated between the
  /// two nearest), signed weight (+ upper lip: pushed along up; − lower
  /// lip: against it).
  std::vector<int> vertex;
  std::vector<float> at, weight;
  int passes = 6;

  bool empty() const { return vertex.empty(); }

  /// Reads the samples' neutral heights from `neutral` (#V×3, the mesh the
  /// lines were found on). \pre the sample vertex ids are < #V.
  void SetNeutral(const Vertices& neutral);

  /// Adds the push to `motion` (3·#V floats, xyz interleaved: the
  /// displacement from the neutral given to SetNeutral). Returns the number
  /// of samples where the lips overlapped before the push. No allocation
  /// for up to 256 samples.
  int Resolve(float* motion) const;
};

/// Builds the contact data for `lines` found on `mesh` (empty if the lines
/// are not found). Pushed are the vertices within the falloff of their
/// lip's line by surface (edge-path) distance, the corners excluded.
LipContact BuildLipContact(const Mesh& mesh, const LipLines& lines,
                           const Vec3& up = Vec3::UnitY(),
                           const LipContactOptions& options = {});

/// Number of triangles whose normal turned by more than 90° from `before`
/// to `after` (same topology).
int CountFlippedTriangles(const MeshTopology& topology, const Vertices& before,
                          const Vertices& after);

}  // namespace exclone::clone
