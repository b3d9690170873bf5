// §4 error measures, eqs 20–21 (Noh & Neumann 2001).
//
// eq. 20 is the position error relative to the motion vector's length,
// averaged over "the vertices with motions"; we count a vertex as moving when
// its reference motion exceeds 1 % of the expression's largest, since the
// ratio explodes for nearly still vertices (the paper notes the effect at the
// face boundary). eq. 21 divides the per-axis error by the size of the face
// region's bounding box; it is averaged over the same moving vertices.
#include "exclone/clone/evaluate.h"

#include <cmath>

#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::clone {

ExpressionError EvaluateExpression(const Vertices& target_neutral,
                                   const Vertices& reference,
                                   const Vertices& result,
                                   const EvaluationOptions& options,
                                   const std::string& name) {
  const Eigen::Index n = target_neutral.rows();
  if (reference.rows() != n || result.rows() != n) {
    throw InvalidInputError("evaluate " + name + ": " + std::to_string(n) +
                            " neutral, " + std::to_string(reference.rows()) +
                            " reference and " + std::to_string(result.rows()) +
                            " result vertices");
  }
  if (!target_neutral.allFinite() || !reference.allFinite() ||
      !result.allFinite()) {
    throw InvalidInputError("evaluate " + name + ": non-finite positions");
  }
  ExpressionError e;
  e.name = name;
  const Vertices motion = reference - target_neutral;
  const Vertices error = result - reference;
  const Eigen::VectorXd motion_len = motion.rowwise().norm();
  const Eigen::VectorXd error_len = error.rowwise().norm();
  e.max_reference_motion = n ? motion_len.maxCoeff() : 0.0;
  e.max_position_error = n ? error_len.maxCoeff() : 0.0;
  const Box3 box = options.face_region.empty()
                       ? BoundingBox(target_neutral)
                       : BoundingBox(target_neutral, options.face_region);
  const Vec3 size = box.sizes();
  const double threshold = options.moving_fraction * e.max_reference_motion;
  double sum20 = 0, sum_sq = 0;
  Vec3 sum21 = Vec3::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(motion_len[i] > threshold) || !(motion_len[i] > 0)) continue;
    ++e.num_moving;
    sum20 += 100.0 * error_len[i] / motion_len[i];  // (20)
    sum21 += 100.0 * error.row(i).transpose().cwiseAbs().cwiseQuotient(size);  // (21)
    sum_sq += error_len[i] * error_len[i];
  }
  if (e.num_moving > 0) {
    e.percent_of_motion = sum20 / e.num_moving;
    e.percent_of_face = sum21 / e.num_moving;
    e.rms_position_error = std::sqrt(sum_sq / e.num_moving);
  }
  return e;
}

EvaluationReport Summarise(std::vector<ExpressionError> expressions) {
  EvaluationReport r;
  int count = 0;
  for (const ExpressionError& e : expressions) {
    if (e.num_moving == 0) continue;
    r.mean_percent_of_motion += e.percent_of_motion;
    r.mean_percent_of_face += e.percent_of_face;
    ++count;
  }
  if (count) {
    r.mean_percent_of_motion /= count;
    r.mean_percent_of_face /= count;
  }
  r.expressions = std::move(expressions);
  return r;
}

}  // namespace exclone::clone
