// Mixing of animations and blendshape weight tracks (paper §5).
#include "exclone/controls/mixing.h"

#include "exclone/core/errors.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace exclone::controls {

Animation MixAnimations(const Vertices& neutral,
                        const std::vector<MixSource>& sources,
                        int num_frames,
                        double frame_rate) {
  if (num_frames < 1 || !(frame_rate > 0) || !std::isfinite(frame_rate)) {
    throw InvalidInputError(
        "mix: need ≥ 1 output frame and a positive frame rate");
  }
  const int nv = static_cast<int>(neutral.rows());
  for (size_t i = 0; i < sources.size(); ++i) {
    const MixSource& s = sources[i];
    std::ostringstream os;
    os << "mix source " << i << ": ";
    if (!s.animation) throw InvalidInputError(os.str() + "no animation");
    if (s.animation->num_vertices() != nv || s.animation->num_frames() < 1) {
      os << s.animation->num_vertices() << " vertices and "
         << s.animation->num_frames() << " frames (neutral has " << nv
         << " vertices)";
      throw InvalidInputError(os.str());
    }
    if (s.weights.size() != 1 && s.weights.size() != size_t(num_frames)) {
      os << s.weights.size() << " weights, need 1 or " << num_frames;
      throw InvalidInputError(os.str());
    }
    for (double w : s.weights) {
      if (!std::isfinite(w))
        throw InvalidInputError(os.str() + "non-finite weight");
    }
  }
  Eigen::RowVectorXd base(3 * nv);
  for (int v = 0; v < nv; ++v) base.segment<3>(3 * v) = neutral.row(v);
  Animation out;
  out.frame_rate = frame_rate;
  out.frames.resize(num_frames, 3 * nv);
  Eigen::RowVectorXd acc(3 * nv);
  for (int k = 0; k < num_frames; ++k) {
    acc = base;
    const double t = k / frame_rate;
    for (const MixSource& s : sources) {
      const double w = s.weights.size() == 1 ? s.weights[0] : s.weights[k];
      if (w == 0.0) continue;
      const Animation& a = *s.animation;
      const double u = std::clamp(t * a.frame_rate, 0.0,
                                  static_cast<double>(a.num_frames() - 1));
      const int i = static_cast<int>(std::floor(u));
      const int j = std::min(i + 1, a.num_frames() - 1);
      const double alpha = u - i;
      acc += w * ((1.0 - alpha) * a.frames.row(i).cast<double>() +
                  alpha * a.frames.row(j).cast<double>() - base);
    }
    out.frames.row(k) = acc.cast<float>();
  }
  return out;
}

Animation AnimateBlendshapes(const Vertices& neutral,
                             const BlendshapeSet& shapes,
                             const Eigen::MatrixXd& weights,
                             double frame_rate) {
  if (weights.cols() != shapes.size()) {
    std::ostringstream os;
    os << "blendshape weights have " << weights.cols() << " columns for "
       << shapes.size() << " shapes";
    throw InvalidInputError(os.str());
  }
  if (!weights.allFinite())
    throw InvalidInputError("non-finite blendshape weight");
  if (!(frame_rate > 0)) throw InvalidInputError("frame rate must be positive");
  Animation out;
  out.frame_rate = frame_rate;
  out.Resize(static_cast<int>(weights.rows()),
             static_cast<int>(neutral.rows()));
  for (int f = 0; f < weights.rows(); ++f) {
    std::vector<double> w(weights.cols());
    for (int i = 0; i < weights.cols(); ++i) w[i] = weights(f, i);
    out.SetFrame(f, shapes.Combine(neutral, w));
  }
  return out;
}

}  // namespace exclone::controls
