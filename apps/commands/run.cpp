// exclone run --recording R [--source S] [--map MAP.json] --target T1
//             [--target T2 ...] --out DIR: replay a recorded session end to
// end (pipeline/run.h): bind (if no map), solve, clone onto each target,
// write every output and a contact sheet, print a summary with timings.
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/pipeline/run.h"

namespace exclone::cli {

/// Runs the pipeline with a progress bar and prints its summary.
int RunRunImpl(pipeline::RunOptions o, bool progress) {
  ProgressBar bar("run");
  if (progress) o.progress = bar.Callback();
  const pipeline::RunSummary s = pipeline::RunPipeline(o);
  bar.Finish();
  for (const std::string& w : s.warnings) std::cerr << "warning: " << w << "\n";
  std::cout << s.BriefReport() << "wrote " << o.out.string() << "\n";
  return 0;
}

/// Options shared by `run` and `demo`.
void AddPipelineOptions(CLI::App& app, pipeline::PipelineOptions* p,
                        double* lambda) {
  app.add_option("--lambda", *lambda, "fixed solve smoothness weight (default: GCV)");
  app.add_flag("--no-glb", [p](std::int64_t) { p->write_glb = false; },
               "do not write target.glb files");
  app.add_flag("--no-sheet", [p](std::int64_t) { p->contact_sheet = false; },
               "do not render the contact sheet");
  app.add_option_function<std::string>(
         "--estimator",
         [p](const std::string& e) {
           p->clone.estimator =
               e == "jacobian"        ? clone::AdjustmentEstimator::kMorphJacobian
               : e == "global-affine" ? clone::AdjustmentEstimator::kGlobalAffine
                                      : clone::AdjustmentEstimator::kFramesAndBoxes;
         },
         "motion adjustment: paper, jacobian or global-affine (exclone clone)")
      ->check(CLI::IsMember({"paper", "jacobian", "global-affine"}));
  app.add_option("--icp-iterations", p->clone.icp_iterations,
                 "closest-point refinement passes of the RBF morph (exclone clone)");
  app.add_option("--flip-repair-rings", p->target_flip_repair_rings,
                 "cloned frames: re-solve up to this many rings around triangles turned "
                 "inside out, as-rigid-as-possible (0: off, the linear clone)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option_function<std::string>(
         "--part-motion",
         [p](const std::string& m) { p->clone.part_motion = *clone::ParsePartMotion(m); },
         "how the secondary parts of a target of several parts (eyeballs, teeth) move: "
         "rigid (default), still or follow (exclone clone --part-motion)")
      ->check(CLI::IsMember({"follow", "still", "rigid"}));
  app.add_option("--sheet-frames", p->sheet_frames, "contact sheet tiles")
      ->capture_default_str();
  app.add_option("--sheet-columns", p->sheet_columns, "contact sheet columns")
      ->capture_default_str();
}

void ApplyLambda(double lambda, pipeline::PipelineOptions* p) {
  if (lambda >= 0) {
    p->solve.gcv = false;
    p->solve.fit.regularization = lambda;
  }
}

namespace {

int RunRun(int argc, char** argv) {
  CLI::App app(
      "Replay a recorded session: bind (without --map), solve onto the "
      "source, clone onto every target (automatic landmarks unless given), "
      "write PC2/glb/summaries and a contact sheet (needs a display: "
      "xvfb-run -a). Faces and recordings may be built-in specs: "
      "builtin:human, builtin:big-ears,tessellation=jittered,resolution=72, "
      "builtin:tour,frames=61");
  pipeline::RunOptions o;
  std::vector<std::string> targets, target_landmarks, names;
  std::string map, source_lm, out, cache;
  double lambda = -1;
  bool no_progress = false;
  app.add_option("--recording", o.recording, "C3D/TRC/CSV or builtin:tour,...")
      ->required();
  app.add_option("--source", o.source, "source face (OBJ/PLY or builtin:STYLE,...)")
      ->capture_default_str();
  app.add_option("--map", map, "marker map JSON (default: bind automatically)")
      ->check(CLI::ExistingFile);
  app.add_option("--source-landmarks", source_lm, "source landmarks JSON")
      ->check(CLI::ExistingFile);
  app.add_option("--target", targets, "target face (repeatable)")->required();
  app.add_option("--target-landmarks", target_landmarks,
                 "landmarks JSON per --target, in order")
      ->check(CLI::ExistingFile);
  app.add_option("--target-name", names, "output folder name per --target");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--cache", cache, "operator cache folder (default: none)");
  app.add_option("--title", o.title, "contact sheet title");
  app.add_flag("--no-progress", no_progress, "no progress bar");
  AddPipelineOptions(app, &o.pipeline, &lambda);
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  if (!target_landmarks.empty() && target_landmarks.size() != targets.size()) {
    std::cerr << "exclone run: give one --target-landmarks per --target\n";
    return 2;
  }
  if (!names.empty() && names.size() != targets.size()) {
    std::cerr << "exclone run: give one --target-name per --target\n";
    return 2;
  }
  for (std::size_t i = 0; i < targets.size(); ++i) {
    o.targets.push_back({targets[i],
                         target_landmarks.empty() ? "" : target_landmarks[i],
                         names.empty() ? "" : names[i]});
  }
  o.map = map;
  o.source_landmarks = source_lm;
  o.out = out;
  o.cache = cache;
  ApplyLambda(lambda, &o.pipeline);
  std::string why;
  if (!o.Check(&why)) {
    std::cerr << "exclone run: " << why << "\n";
    return 2;
  }
  return RunRunImpl(o, !no_progress);
}

EXCLONE_REGISTER_COMMAND("run",
                         "replay a session: bind, solve, clone onto targets, "
                         "outputs + contact sheet",
                         RunRun);

}  // namespace
}  // namespace exclone::cli
