// exclone export: a mesh with its blendshapes and an animation to .glb,
// .mdd, .pc2 or an OBJ sequence folder.
#include "exclone/interchange/jobs.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

int RunExport(int argc, char** argv) {
  CLI::App app(
      "Export a mesh, its blendshapes and an animation: F.glb (glTF 2.0 with "
      "named morph targets and animation), F.mdd / F.pc2 (point caches) or "
      "DIR (OBJ sequence frame_0000.obj ...)");
  interchange::ExportJob job;
  std::string scheme = "pca";
  app.add_option("--mesh", job.mesh,
                 "neutral mesh (.obj, .ply, or any format "
                 "Assimp reads)")
      ->required();
  app.add_option("--blendshapes", job.blendshapes,
                 "folder of <name>.obj in the mesh's vertex order");
  app.add_option("--animation", job.animation, "dense animation (.pc2/.mdd)");
  app.add_option("--fps", job.frame_rate, "frame rate of a .pc2")
      ->capture_default_str();
  app.add_option("--dense", scheme,
                 "glb dense animation scheme: pca (morph basis within "
                 "--max-error) | frames (one morph per frame)")
      ->capture_default_str();
  app.add_option("--max-error", job.dense.max_error,
                 "pca: largest per-vertex error, mesh units")
      ->capture_default_str();
  app.add_option("--max-components", job.dense.max_components,
                 "pca: most morph targets")
      ->capture_default_str();
  app.add_option("--out", job.out, "F.glb | F.mdd | F.pc2 | DIR")->required();
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  if (scheme == "frames") {
    job.dense.scheme = interchange::DenseScheme::kPerFrameMorphs;
  } else if (scheme != "pca") {
    std::cerr << "exclone export: --dense must be pca or frames\n";
    return 2;
  }
  std::string why;
  if (!job.dense.Check(&why)) {
    std::cerr << "exclone export: " << why << "\n";
    return 2;
  }
  const auto s = interchange::RunExportJob(job);
  std::cout << "wrote " << job.out.string() << " (" << s.format
            << "): " << s.num_vertices << " vertices, " << s.num_blendshapes
            << " blendshapes, " << s.num_frames << " frames";
  if (s.format == "glb") {
    std::cout << ", " << s.glb.num_dense_targets << " dense morph targets";
    if (s.glb.num_dense_targets > 0 &&
        job.dense.scheme == interchange::DenseScheme::kPcaBasis) {
      std::cout << " (max error " << s.glb.dense_max_error << ", rms "
                << s.glb.dense_rms_error << " mesh units)";
    }
  }
  if (s.bytes) std::cout << ", " << s.bytes << " bytes";
  std::cout << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("export",
                         "write a mesh + blendshapes + animation as glb, "
                         "MDD, PC2 or OBJ sequence",
                         RunExport);

}  // namespace
}  // namespace exclone::cli
