// Stand-in for builds without Assimp: only .obj and .ply (core readers).
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/import.h"

namespace exclone::interchange {

bool HaveAssimp() { return false; }

ImportedMesh ImportMesh(const std::filesystem::path& path,
                        const ImportOptions&) {
  const std::string ext = path.extension().string();
  if (ext != ".obj" && ext != ".ply" && ext != ".OBJ" && ext != ".PLY") {
    throw IoError(path.string() +
                  ": this exclone was built without Assimp (apt-get install "
                  "libassimp-dev and reconfigure); only .obj and .ply import");
  }
  ImportedMesh out;
  out.mesh = ReadMesh(path);
  out.summary.reader = "core";
  out.summary.num_meshes = 1;
  out.summary.file_vertices = out.summary.num_vertices =
      out.mesh.num_vertices();
  return out;
}

}  // namespace exclone::interchange
