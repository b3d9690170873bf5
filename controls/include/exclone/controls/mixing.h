// Mixing (paper §5): several source animations (or blendshapes) combined
// with weights that vary over time, as motion vectors added to a neutral:
// out(t) = neutral + Σ_i w_i(t)·(A_i(t) − neutral).
#pragma once

#include "exclone/core/animation.h"

#include <vector>

#include <Eigen/Core>

namespace exclone::controls {

/// One source of a mix: an animation on the neutral's vertices and its
/// weight per output frame (size 1: constant weight; otherwise the output's
/// frame count). Sources are sampled at the output frame's time with linear
/// interpolation and held at their first/last frame outside their span.
struct MixSource {
  const Animation* animation = nullptr;
  std::vector<double> weights;
};

/// Mixes sources into an animation of `num_frames` frames at `frame_rate`
/// (frames per second) starting at time 0 (every source's frame 0 at t = 0).
/// \throws InvalidInputError if a source is null, has another vertex count
///         than the neutral, no frames, a weight count other than 1 or
///         num_frames, a non-finite weight, or num_frames < 1 or
///         frame_rate ≤ 0.
Animation MixAnimations(const Vertices& neutral,
                        const std::vector<MixSource>& sources,
                        int num_frames,
                        double frame_rate);

/// Blendshape weights over time into an animation: frame f =
/// neutral + Σ_i weights(f, i)·shapes.deltas[i].
/// \param weights #frames×#shapes.
/// \throws InvalidInputError on a size mismatch or a non-finite weight.
Animation AnimateBlendshapes(const Vertices& neutral,
                             const BlendshapeSet& shapes,
                             const Eigen::MatrixXd& weights,
                             double frame_rate);

}  // namespace exclone::controls
