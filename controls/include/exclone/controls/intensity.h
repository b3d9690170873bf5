// Intensity knobs (Noh & Neumann 2001, §5 "expression controls"): scale the
// motion vectors m(v, t) = frame(t) − neutral of an animation globally and
// per facial region, out(v, t) = neutral + gain(v)·m(v, t).
//
// Regions are per-vertex weights in [0, 1]: from named vertex groups, a
// weight map, or DefaultFaceRegions(), which places brows / eyes / nose /
// mouth / jaw from the paper's §3 landmarks with a smooth falloff.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/types.h"

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace exclone::controls {

/// One named region: a weight in [0, 1] per vertex (#V).
struct Region {
  std::string name;
  Eigen::VectorXd weights;  ///< #V, each in [0, 1]
};

/// A region from a vertex group: weight 1 on the listed vertices, 0 elsewhere.
/// \throws InvalidInputError if an index is outside [0, num_vertices).
Region RegionFromVertexGroup(const std::string& name,
                             int num_vertices,
                             const std::vector<int>& vertices);

/// Landmark positions by name (mesh units, the mesh's frame).
using LandmarkMap = std::map<std::string, Vec3>;

struct DefaultRegionOptions {
  /// Region radii as fractions of the inter-ocular distance
  /// |eye_socket_left − eye_socket_right|.
  double eye_radius = 0.35;
  double brow_radius = 0.40;
  double nose_radius = 0.30;
  double mouth_radius = 0.40;
  double jaw_radius = 0.75;
  /// Weight is 1 up to inner_fraction·radius, then falls smoothly
  /// (C¹ smoothstep) to 0 at the radius.
  double inner_fraction = 0.4;
  bool Check(std::string* why = nullptr) const;
};

/// Names of the landmarks DefaultFaceRegions needs: eye_socket_left,
/// eye_socket_right, nose_top, nose_tip, nose_bottom, lip_top, lip_bottom,
/// mouth_corner_left, mouth_corner_right, chin.
const std::vector<std::string>& DefaultRegionLandmarks();

/// The five default regions "brows", "eyes", "nose", "mouth", "jaw", each a
/// smooth distance falloff around landmark-derived geometry (d = inter-ocular
/// distance, up = +Y):
///  - eyes:  around both eye sockets (radius eye_radius·d);
///  - brows: around points 0.45·d above the eye sockets (brow_radius·d);
///  - nose:  around the segments nose_top–nose_tip–nose_bottom;
///  - mouth: around the polyline corner_right–lip_top/lip_bottom–corner_left;
///  - jaw:   around the chin, only below the mouth corners' height.
/// \param positions #V×3 neutral positions.
/// \throws InvalidInputError naming a missing landmark, or if the eye
///         sockets coincide or options.Check() fails.
std::vector<Region> DefaultFaceRegions(
    const Vertices& positions,
    const LandmarkMap& landmarks,
    const DefaultRegionOptions& options = {});

struct IntensityOptions {
  double global = 1.0;  ///< gain on every motion vector (0: neutral)
  /// Region gains by region name. A vertex's gain is
  /// global·(1 + Σ_r ŵ_r(v)·(g_r − 1)), ŵ = weights divided by
  /// max(1, Σ_r w_r(v)) so overlapping regions blend instead of adding up.
  std::map<std::string, double> region_gains;
  bool Check(std::string* why = nullptr) const;  ///< finite gains
};

/// Per-vertex gains (#V) of `options` over `regions`.
/// \throws InvalidInputError if a gain names a region that is not given, a
///         region's weight count differs from num_vertices, or Check fails.
Eigen::VectorXd VertexGains(int num_vertices,
                            const std::vector<Region>& regions,
                            const IntensityOptions& options);

/// out(v, t) = neutral(v) + gains(v)·(animation(v, t) − neutral(v)).
/// \param neutral #V×3; \param gains #V.
/// \throws InvalidInputError if the vertex counts differ or a gain is not
///         finite.
Animation ScaleMotion(const Animation& animation,
                      const Vertices& neutral,
                      const Eigen::VectorXd& gains);

}  // namespace exclone::controls
