// exclone clone: expression cloning (Noh & Neumann 2001) of blendshapes or
// a PC2 animation from a source face onto a target face, or applying a
// saved cloning operator.
#include <cmath>
#include <limits>
#include <iostream>
#include <optional>
#include <string>
#include <tuple>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/clone/clone_job.h"

namespace exclone::cli {
namespace {

int RunClone(int argc, char** argv) {
  CLI::App app(
      "Clone blendshapes or an animation from a source face onto a target "
      "face (Noh & Neumann 2001), writing one OBJ per blendshape or a PC2, "
      "plus summary.json");
  clone::CloneJobOptions o;
  std::string source, source_lm, target, target_lm, op, shapes, anim, out,
      save;
  bool affine = false, naive = false, no_lips = false, no_projection = false,
       no_direction = false, no_magnitude = false, closest = false;
  double lambda = -1;
  std::string estimator, interpolation;
  bool paper = false, pure = false, cylindrical = false, no_loops = false;
  bool no_lip_points = false, gcv = false, lambda_target_axes = false,
       correspond_in_target_frame = false;
  int icp_iterations = -1, icp_samples = 0, dense_iterations = -1;
  double icp_lambda = std::numeric_limits<double>::quiet_NaN();
  bool icp_point_to_plane = false;
  int jacobian_smoothing = 0;
  std::vector<double> axis_point, axis_direction;
  app.add_option("--source", source, "source neutral mesh (OBJ/PLY)");
  app.add_option("--source-landmarks", source_lm,
                 "source landmarks (JSON); without both landmark files the "
                 "section 3 search runs on both meshes");
  app.add_option("--target", target, "target neutral mesh (OBJ/PLY)");
  app.add_option("--target-landmarks", target_lm, "target landmarks (JSON)");
  for (auto [flag, value, what] :
       {std::tuple{"--source-up", &o.source_up, "the source mesh's up axis"},
        std::tuple{"--source-forward", &o.source_forward,
                   "the axis the source face looks along"},
        std::tuple{"--target-up", &o.target_up, "the target mesh's up axis"},
        std::tuple{"--target-forward", &o.target_forward,
                   "the axis the target face looks along"}}) {
    app.add_option(flag, *value,
                   std::string(what) +
                       " (x, -x, y, -y, z, -z) when it is not +Y up / +Z "
                       "forward (e.g. a Z-up export: --target-up z "
                       "--target-forward -y), for the landmark search and "
                       "the lips; outputs stay in the mesh's own frame")
        ->check(CLI::IsMember({"x", "-x", "+x", "y", "-y", "+y", "z", "-z", "+z"}));
  }
  app.add_option("--operator", op,
                 "apply this saved operator instead of building one (with --target, "
                 "its target mesh: blendshape outputs and the repair need its faces)");
  app.add_option("--blendshapes", shapes,
                 "folder of source blendshape OBJs (source vertex order)");
  app.add_option("--animation", anim, "PC2 animation of the source");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--save-operator", save, "save the built operator here");
  app.add_option("--frame-rate", o.frame_rate, "frame rate recorded for PC2 input");
  int threads = 0;
  app.add_option("--threads", threads,
                 "threads of the build and of the apply (0: one per hardware "
                 "thread, the default; the outputs do not depend on it)");
  app.add_flag("--paper", paper,
               "the paper's section 2 exactly: pure multiquadrics, cylindrical "
               "projection both ways, frames + boxes adjustment, lip lines; no "
               "boundary loops, no ICP (other flags then modify it)");
  app.add_flag("--affine", affine,
               "add the affine term to the RBF morph (the default; with "
               "--paper)");
  app.add_flag("--pure-multiquadric", pure,
               "the paper's morph without the affine term");
  app.add_flag("--cylindrical", cylindrical,
               "project the morphed source and the target vertices with the "
               "paper's cylindrical projection (default: morph + closest point)");
  app.add_flag("--no-boundary-loops", no_loops,
               "do not pair the boundary loops (neck cut, eye openings, open "
               "slit) as extra RBF correspondences");
  double rbf_shape = -1;
  app.add_option("--rbf-shape", rbf_shape,
                 "constant Hardy shape s (mesh units); default: each centre's "
                 "nearest-centre distance (the paper)");
  app.add_option("--lambda", lambda,
                 "fixed ridge lambda instead of the GCV estimate (0: interpolate)");
  app.add_option("--icp-iterations", icp_iterations,
                 "closest-point refinement passes of the RBF morph (default " +
                     std::to_string(clone::CloneOptions{}.icp_iterations) +
                     ", stiffness annealed; 0: off)");
  app.add_option("--icp-lambda", icp_lambda,
                 "ridge lambda of the closest-point refits before the annealing factor, one "
                 "for x, y, z, for a face in cm (rescaled by the detected units; default " +
                     std::to_string(clone::CloneOptions{}.icp_lambda) +
                     "; 0: re-estimate it by GCV at every refit, as before session 12; with "
                     "--lambda the refits use that lambda instead)");
  app.add_flag("--icp-point-to-plane", icp_point_to_plane,
               "closest-point refinement moves each sample along the target's normal at its "
               "closest point only (point-to-plane), not onto the point");
  app.add_option("--icp-samples", icp_samples,
                 "farthest-point source samples added (default " +
                     std::to_string(clone::CloneOptions{}.icp_samples) + ")");
  app.add_option("--dense-refinement", dense_iterations,
                 "iterations of the dense refinement of the morphed source onto "
                 "the target before the binding (default 0: off; 10 measured, "
                 "clone/README.md)");
  app.add_flag("--gcv", gcv, "estimate lambda by GCV (the default; use with --naive)");
  app.add_flag("--lambda-target-axes", lambda_target_axes,
               "estimate the morph's lambda per x, y, z of the target file, as the paper (and "
               "--paper) does; the default estimates them along the source's axes carried onto "
               "the target by the landmarks, so a target turned in its file gets the turned clone");
  app.add_flag("--correspond-in-target-frame", correspond_in_target_frame,
               "compute the correspondence in the target file's own frame, as the paper (and "
               "--paper) does; the default maps the target into the source's frame by the "
               "inverse of the landmarks' affine map first, so a target moved by any affine "
               "map (turned, stretched per axis, in other units) gets the moved clone");
  app.add_flag("--naive", naive,
               "the naive baseline: affine RBF warp, closest point, "
               "unadjusted motion");
  app.add_flag("--no-lips", no_lips, "skip the lip contact line handling");
  app.add_flag("--no-lip-points", no_lip_points,
               "keep the lip handling but do not add the lip lines to the RBF "
               "correspondences");
  app.add_option("--estimator", estimator,
                 "motion adjustment: global-affine (default: polar split of the "
                 "landmarks' affine fit), paper (frames + boxes, eqs 11-16), "
                 "jacobian (polar split of the RBF morph's Jacobian) or none "
                 "(copy the motion)")
      ->check(CLI::IsMember({"paper", "jacobian", "global-affine", "none"}));
  app.add_option("--interpolation", interpolation,
                 "motion inside a source triangle: gradient (default: barycentric "
                 "plus half the 1-ring motion gradients, closer across "
                 "tessellations) or linear (the paper's barycentric eq. 18, "
                 "a smaller operator)")
      ->check(CLI::IsMember({"linear", "gradient"}));
  app.add_option("--jacobian-smoothing", jacobian_smoothing,
                 "1-ring smoothing passes of the Jacobians (--estimator jacobian)");
  app.add_flag("--no-projection", no_projection,
               "do not project the morphed source onto the target");
  app.add_flag("--closest-point", closest,
               "bind target vertices by closest point, not by the cylindrical "
               "projection");
  app.add_flag("--no-direction", no_direction, "skip the direction adjustment");
  app.add_flag("--no-magnitude", no_magnitude, "skip the magnitude adjustment");
  app.add_option("--axis-point", axis_point, "projection axis point x y z")
      ->expected(3);
  app.add_option("--axis-direction", axis_direction,
                 "projection axis direction x y z (default 0 1 0)")
      ->expected(3);
  std::string part_motion;
  std::vector<std::string> part_rules;
  bool parts_in_correspondence = false;
  app.add_option("--part-motion", part_motion,
                 "how the target's secondary parts (every connected part but "
                 "the largest, the skin: eyeballs, teeth, lashes) move: rigid "
                 "(default: each as a whole, the best rigid fit of the skin "
                 "motion it is bound to), still (not at all) or follow (vertex "
                 "by vertex, as the skin)")
      ->check(CLI::IsMember({"follow", "still", "rigid"}));
  app.add_option("--part", part_rules,
                 "K=RULE: rule for secondary part K only (1 = the largest after "
                 "the skin, as summary.json's target_parts lists them); "
                 "repeatable, e.g. --part 1=still --part 2=still --part 3=rigid")
      ->type_name("K=RULE");
  app.add_option("--flip-repair-rings", o.flip_repair_rings,
                 "blendshape outputs: re-solve up to this many rings around triangles "
                 "a cloned shape turns inside out, as-rigid-as-possible (default " +
                     std::to_string(clone::CloneJobOptions{}.flip_repair_rings) +
                     "; 0: off, the linear clone)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--parts-in-correspondence", parts_in_correspondence,
               "compute the correspondence (ICP, lips, boundary loops) on every "
               "part of the target, not on the skin alone");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;

  o.source = source;
  o.source_landmarks = source_lm;
  o.target = target;
  o.target_landmarks = target_lm;
  o.operator_path = op;
  o.blendshapes = shapes;
  o.animation = anim;
  o.out = out;
  o.save_operator = save;
  o.apply_threads = threads;
  if (paper) o.clone = clone::PaperOptions();
  if (naive) o.clone = clone::NaiveBaselineOptions();
  o.clone.morph.shape = rbf_shape;
  if (affine) o.clone.morph.affine = true;
  if (pure) o.clone.morph.affine = false;
  if (cylindrical) {
    o.clone.project_source = true;
    o.clone.reverse = clone::ReverseProjection::kCylindrical;
  }
  if (no_loops) o.clone.boundary_loop_points = false;
  if (gcv) {
    o.clone.morph.estimate_lambda = true;
    o.clone.morph.lambda = 1e-2;
  }
  if (lambda_target_axes) o.clone.lambda_along_source_axes = false;
  if (correspond_in_target_frame) o.clone.correspond_in_source_frame = false;
  if (lambda >= 0) {
    o.clone.morph.estimate_lambda = false;
    o.clone.morph.lambda = lambda;
  }
  if (icp_iterations >= 0) o.clone.icp_iterations = icp_iterations;
  if (icp_samples > 0) o.clone.icp_samples = icp_samples;
  if (!std::isnan(icp_lambda)) o.clone.icp_lambda = icp_lambda;
  if (icp_point_to_plane) o.clone.icp_point_to_plane = true;
  if (dense_iterations >= 0) o.clone.dense.iterations = dense_iterations;
  if (no_lips) o.clone.use_lip_contact_line = false;
  if (no_lip_points) o.clone.lip_points_in_morph = false;
  if (estimator == "jacobian") {
    o.clone.estimator = clone::AdjustmentEstimator::kMorphJacobian;
  } else if (estimator == "global-affine") {
    o.clone.estimator = clone::AdjustmentEstimator::kGlobalAffine;
  } else if (estimator == "paper") {
    o.clone.estimator = clone::AdjustmentEstimator::kFramesAndBoxes;
  } else if (estimator == "none") {
    o.clone.adjustment.adjust_direction = false;
    o.clone.adjustment.adjust_magnitude = false;
  }
  if (interpolation == "gradient") {
    o.clone.interpolation = clone::MotionInterpolation::kGradientCorrected;
  } else if (interpolation == "linear") {
    o.clone.interpolation = clone::MotionInterpolation::kLinear;
  }
  o.clone.jacobian_smoothing_passes = jacobian_smoothing;
  if (no_projection) o.clone.project_source = false;
  if (closest) o.clone.reverse = clone::ReverseProjection::kClosestPoint;
  if (no_direction) o.clone.adjustment.adjust_direction = false;
  if (no_magnitude) o.clone.adjustment.adjust_magnitude = false;
  if (!axis_point.empty()) {
    o.clone.projection.axis_through_centroid = false;
    o.clone.projection.axis_point = Vec3(axis_point[0], axis_point[1], axis_point[2]);
  }
  if (!axis_direction.empty()) {
    o.clone.projection.axis_direction =
        Vec3(axis_direction[0], axis_direction[1], axis_direction[2]);
  }
  if (!part_motion.empty()) o.clone.part_motion = *clone::ParsePartMotion(part_motion);
  for (const std::string& rule : part_rules) {
    const std::size_t eq = rule.find('=');
    std::optional<clone::PartMotion> m;
    int k = 0;
    if (eq != std::string::npos) {
      m = clone::ParsePartMotion(rule.substr(eq + 1));
      try {
        std::size_t used = 0;
        k = std::stoi(rule.substr(0, eq), &used);
        if (used != eq) k = 0;
      } catch (const std::exception&) {
        k = 0;
      }
    }
    if (!m || k < 1) {
      std::cerr << "exclone clone: --part " << rule
                << ": expected K=RULE with K >= 1 and RULE follow, still or rigid\n";
      return 2;
    }
    o.clone.part_motion_overrides.emplace_back(k, *m);
  }
  if (parts_in_correspondence) o.clone.correspond_on_skin_only = false;
  // With --operator: the saved rules unless these flags are given.
  o.set_part_rules = !part_motion.empty() || !part_rules.empty();
  o.clone.num_threads = threads;
  std::string why;
  if (!o.Check(&why)) {
    std::cerr << "exclone clone: " << why << "\n";
    return 2;
  }
  ProgressBar bar("clone");
  const clone::CloneJobResult r = clone::RunCloneJob(o, bar.Callback());
  bar.Finish();
  if (!r.automatic_landmarks.empty()) {
    std::cout << "automatic landmarks: " << r.automatic_landmarks;
  }
  if (o.operator_path.empty()) std::cout << r.summary.BriefReport();
  std::cout << "wrote " << r.num_outputs
            << (o.blendshapes.empty() ? " frames" : " blendshapes") << " to "
            << o.out.string() << " in " << r.seconds_apply << " s; summary "
            << r.summary_path.string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("clone",
                         "clone blendshapes or a PC2 animation onto a new face",
                         RunClone);

}  // namespace
}  // namespace exclone::cli
