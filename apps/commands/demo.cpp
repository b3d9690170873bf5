// exclone demo --out DIR: the main job on the embedded default
// (pipeline::DemoRunOptions): the committed recordings/speech.c3d with its
// marker map, solved on the built-in human head and cloned onto three
// built-in targets of other styles and tessellations, with a contact sheet.
#include <filesystem>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/pipeline/run.h"

namespace exclone::cli {

int RunRunImpl(pipeline::RunOptions o, bool progress);
void AddPipelineOptions(CLI::App& app, pipeline::PipelineOptions* p,
                        double* lambda);
void ApplyLambda(double lambda, pipeline::PipelineOptions* p);

namespace {
namespace fs = std::filesystem;

// The checkout holding recordings/: the working folder (scripts/demo runs
// from the root) or the source tree this binary was built from.
fs::path RepositoryRoot() {
  std::error_code ec;
  if (fs::exists("recordings/speech.c3d", ec)) return fs::current_path();
#ifdef EXCLONE_SOURCE_DIR
  return EXCLONE_SOURCE_DIR;
#else
  return fs::current_path();
#endif
}

int RunDemo(int argc, char** argv) {
  CLI::App app(
      "Run the main job on the embedded default: recordings/speech.c3d "
      "solved on the built-in human head and cloned onto three built-in "
      "targets; needs no outside data (contact sheet: needs a display, "
      "xvfb-run -a)");
  std::string out = "demo-out";
  double lambda = -1;
  bool no_progress = false;
  pipeline::PipelineOptions p;
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_flag("--no-progress", no_progress, "no progress bar");
  AddPipelineOptions(app, &p, &lambda);
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  pipeline::RunOptions o = pipeline::DemoRunOptions(RepositoryRoot(), out);
  o.pipeline = p;  // the demo's defaults are PipelineOptions' defaults
  ApplyLambda(lambda, &o.pipeline);
  std::cout << "exclone demo: " << o.recording << " on " << o.source << " -> "
            << o.targets.size() << " targets, writing " << out << "\n";
  return RunRunImpl(o, !no_progress);
}

EXCLONE_REGISTER_COMMAND("demo", "run the main job on the embedded default",
                         RunDemo);

}  // namespace
}  // namespace exclone::cli
