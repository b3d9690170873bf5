// Motion-vector direction and magnitude adjustment (Noh & Neumann 2001,
// §2.2, eqs 11–16): one 3×3 transform T = S·R per source vertex that carries
// a source motion vector into the deformed source's local frame and scale.
#pragma once

#include <string>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

struct MotionAdjustmentOptions {
  /// Direction adjustment R (eqs 11–13); false: R = I.
  bool adjust_direction = true;
  /// Magnitude adjustment S (eqs 14–15); false: S = I.
  bool adjust_magnitude = true;
  /// Passes of neighbour averaging of the vertex normals before they become
  /// the local X axes (the paper's noise filter).
  int normal_smoothing_passes = 1;
  /// Rings of polygons around a vertex that make its local bounding box
  /// (the paper: 1, the polygons sharing the vertex).
  int bounding_box_rings = 1;
  /// A scale factor is an outlier when it is further than
  /// outlier_sigmas × (standard deviation of all factors of that axis) from
  /// their mean (the paper's global threshold: one standard deviation); it
  /// is replaced by the mean of its non-outlier neighbours.
  double outlier_sigmas = 1.0;
  /// Passes of neighbour averaging of the factors over the whole face after
  /// the outliers are replaced (the paper: the filter "applied over the
  /// whole face").
  int scale_smoothing_passes = 1;

  bool Check(std::string* why = nullptr) const;
};

struct MotionAdjustmentSummary {
  int num_outlier_factors = 0;   ///< (vertex, axis) factors replaced
  int num_degenerate_boxes = 0;  ///< (vertex, axis) with a zero source size
  int num_degenerate_frames = 0;  ///< vertices without a usable normal/edge
  Vec3 mean_scale = Vec3::Ones();  ///< mean S per axis after filtering
};

/// Per source vertex, T = S·R (eq. 16), mapping a source motion vector (world
/// axes, source units) to the deformed source's (world axes, target units).
/// \param source, deformed #V×3 positions of the same topology: the source
///        and the deformed source (morphed + projected, §2.1).
/// \param shared groups of vertices that get one transform (the duplicated
///        lip contact vertices of §2.3): frames and boxes use the union of
///        their neighbourhoods.
/// \throws InvalidInputError for mismatched sizes or non-finite positions.
std::vector<Mat3> ComputeMotionTransforms(
    const MeshTopology& topology, const Vertices& source,
    const Vertices& deformed, const std::vector<std::vector<int>>& shared,
    const MotionAdjustmentOptions& options,
    MotionAdjustmentSummary* summary = nullptr);

/// The direction/magnitude split of a linear map (the alternative
/// estimator kMorphJacobian): J = P·R with R the closest rotation (polar
/// decomposition, det R = +1) and P = sqrt(J·Jᵀ) symmetric. Returns R; P in
/// *stretch if given.
Mat3 PolarRotation(const Mat3& J, Mat3* stretch = nullptr);

/// The local frame of one vertex as columns [X Y Z] (world axes): X the
/// smoothed normal, Y the projection of the given neighbour edge onto the
/// tangent plane, Z = X × Y (§2.2.1). Exposed for tests.
Mat3 LocalFrame(const Vec3& normal, const Vec3& edge);

}  // namespace exclone::clone
