// exclone evaluate: the paper's error measures (eqs 20 and 21) of cloned
// expressions against reference expressions on the same mesh.
#include <cstdio>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/clone/clone_job.h"

namespace exclone::cli {
namespace {

int RunEvaluate(int argc, char** argv) {
  CLI::App app(
      "Score result OBJs against reference OBJs (same file names, same "
      "vertex order as MESH): eq. 20 (error / motion, %) over vertices moving "
      "more than 1% of the expression's largest motion, and eq. 21 (error per "
      "axis / face-region box, %)");
  clone::EvaluateJobOptions o;
  std::string result, reference, mesh;
  bool json = false;
  int first = -1, last = -1;
  app.add_option("--result", result, "folder of result OBJs")->required();
  app.add_option("--reference", reference, "folder of reference OBJs")->required();
  app.add_option("--mesh", mesh, "the target neutral mesh")->required();
  app.add_option("--moving-fraction", o.evaluation.moving_fraction,
                 "a vertex moves above this fraction of the largest motion");
  app.add_option("--face-first", first,
                 "first vertex of the face region for eq. 21 (default: all)");
  app.add_option("--face-last", last, "last vertex of the face region");
  app.add_flag("--json", json, "print JSON");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  o.result = result;
  o.reference = reference;
  o.mesh = mesh;
  if (first >= 0 && last >= first) {
    for (int v = first; v <= last; ++v) o.evaluation.face_region.push_back(v);
  }
  const clone::EvaluationReport r = clone::RunEvaluateJob(o);
  if (json) {
    std::cout << clone::EvaluationReportJson(r);
    return 0;
  }
  std::printf("%-20s %9s %8s %8s %8s %8s\n", "expression", "eq20 %", "x %",
              "y %", "z %", "moving");
  for (const auto& e : r.expressions) {
    std::printf("%-20s %9.3f %8.4f %8.4f %8.4f %8d\n", e.name.c_str(),
                e.percent_of_motion, e.percent_of_face.x(),
                e.percent_of_face.y(), e.percent_of_face.z(), e.num_moving);
  }
  std::printf("%-20s %9.3f %8.4f %8.4f %8.4f\n", "mean",
              r.mean_percent_of_motion, r.mean_percent_of_face.x(),
              r.mean_percent_of_face.y(), r.mean_percent_of_face.z());
  return 0;
}

EXCLONE_REGISTER_COMMAND("evaluate",
                         "score cloned expressions with the paper's eqs 20-21",
                         RunEvaluate);

}  // namespace
}  // namespace exclone::cli
