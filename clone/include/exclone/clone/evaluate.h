// The paper's error measures (Noh & Neumann 2001, §4, eqs 20–21) for a
// cloned expression against a reference expression on the same target mesh.
#pragma once

#include <string>
#include <vector>

#include "exclone/core/types.h"

namespace exclone::clone {

struct ExpressionError {
  std::string name;
  /// eq. 20: mean over the moving vertices of
  /// 100·‖result − reference‖ / ‖reference − neutral‖, in %.
  double percent_of_motion = 0;
  /// eq. 21: mean over the moving vertices of
  /// 100·|result − reference|_{x,y,z} / size_{x,y,z}(face-region box), in %.
  Vec3 percent_of_face = Vec3::Zero();
  int num_moving = 0;          ///< vertices that count as moving
  double max_reference_motion = 0;  ///< mesh units
  double max_position_error = 0;    ///< over all vertices, mesh units
  double rms_position_error = 0;    ///< over the moving vertices
};

struct EvaluationOptions {
  /// A vertex moves when its reference motion exceeds this fraction of the
  /// expression's largest reference motion (the issue: 1 %).
  double moving_fraction = 0.01;
  /// Vertices whose box is the "face region" of eq. 21; empty: all.
  std::vector<int> face_region;
};

/// Scores one expression. All matrices #V×3 of the same target mesh.
/// \throws InvalidInputError on differing row counts or non-finite values.
ExpressionError EvaluateExpression(const Vertices& target_neutral,
                                   const Vertices& reference,
                                   const Vertices& result,
                                   const EvaluationOptions& options = {},
                                   const std::string& name = "");

struct EvaluationReport {
  std::vector<ExpressionError> expressions;
  double mean_percent_of_motion = 0;  ///< mean of eq. 20 over expressions
  Vec3 mean_percent_of_face = Vec3::Zero();
};
/// Mean over expressions (those without moving vertices are skipped).
EvaluationReport Summarise(std::vector<ExpressionError> expressions);

}  // namespace exclone::clone
