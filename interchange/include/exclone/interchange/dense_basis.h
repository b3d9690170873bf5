// Compression of a dense animation (#frames × #V×3) into a morph basis and
// weight curves, the scheme WriteGlb uses for dense animations:
//   frame(t) ≈ neutral + Σ_k weights(t, k)·basis_k,
// with basis_k the leading principal directions of the motion vectors
// D = frames − neutral (uncentred: the neutral is the rest pose, so all
// weights 0 show the neutral). Components are added greedily in order of
// decreasing singular value until the largest per-vertex error
// max_{t,v} |reconstructed − original| (Euclidean, mesh units, computed on
// the float32 values a glTF file stores) is at most the tolerance, or until
// max_components.
#pragma once

#include "exclone/core/animation.h"

#include <Eigen/Core>

namespace exclone::interchange {

struct MorphBasis {
  /// #K×(3·#V): component k's per-vertex offsets (x0 y0 z0 x1 ...).
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> basis;
  /// #frames×#K.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> weights;
  double max_error = 0;  ///< max per-vertex error over all frames
  double rms_error = 0;  ///< RMS per-vertex error over all frames
  bool met_tolerance = true;
};

/// \param neutral #V×3 rest positions. \param max_error tolerance (mesh
///        units, > 0). \param max_components ≥ 1.
/// \throws InvalidInputError on a vertex count mismatch, an empty
///         animation or a non-positive tolerance / component cap.
MorphBasis CompressMotion(const Animation& animation,
                          const Vertices& neutral,
                          double max_error,
                          int max_components);

}  // namespace exclone::interchange
