// exclone import: any mesh file Assimp reads to mesh.obj + blendshapes/.
#include "exclone/interchange/jobs.h"

#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {
namespace {

int RunImport(int argc, char** argv) {
  CLI::App app(
      "Import a mesh and its morph targets (OBJ, PLY, FBX, glTF/GLB, "
      "DAE, ...) into DIR/mesh.obj and DIR/blendshapes/<name>.obj, "
      "keeping the file's vertices");
  interchange::ImportJob job;
  bool use_assimp = false;
  app.add_option("input", job.input, "mesh file")->required();
  app.add_option("--out", job.out, "output folder")->required();
  app.add_flag("--weld", job.options.weld_split_corners,
               "weld vertices an importer split per face corner (by exact "
               "position; changes the vertex count)");
  app.add_flag("--assimp", use_assimp,
               "read .obj/.ply through Assimp instead of exclone's readers");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  job.options.prefer_core_readers = !use_assimp;
  const auto s = interchange::RunImportJob(job);
  std::cout << "read " << job.input.string() << " (" << s.reader << ", "
            << s.num_meshes << " mesh(es)): " << s.num_vertices << " vertices, "
            << s.num_blendshapes << " blendshapes\n";
  for (const auto& n : s.notes) std::cout << "note: " << n << "\n";
  if (s.split_per_corner && !s.welded) {
    std::cout << "note: vertices are split per corner; --weld merges them\n";
  }
  std::cout << "wrote " << (job.out / "mesh.obj").string() << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND("import",
                         "read a mesh + morph targets through Assimp into "
                         "OBJ files",
                         RunImport);

}  // namespace
}  // namespace exclone::cli
