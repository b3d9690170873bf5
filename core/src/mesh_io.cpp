// ReadMesh / WriteMesh: choose the OBJ or PLY reader/writer by extension.
#include "exclone/core/mesh_io.h"

#include "exclone/core/errors.h"

#include "io_util.h"

namespace exclone {
namespace {

std::string Extension(const std::filesystem::path& path) {
  return io_detail::ToLower(path.extension().string());
}

}  // namespace

Mesh ReadMesh(const std::filesystem::path& path) {
  const std::string ext = Extension(path);
  if (ext == ".obj") return ReadObj(path);
  if (ext == ".ply") return ReadPly(path);
  throw IoError(path.string() + ": unknown mesh format '" + ext +
                "' (expected .obj or .ply)");
}

void WriteMesh(const std::filesystem::path& path, const Mesh& mesh) {
  const std::string ext = Extension(path);
  if (ext == ".obj") {
    WriteObj(path, mesh);
  } else if (ext == ".ply") {
    WritePly(path, mesh);
  } else {
    throw IoError(path.string() + ": unknown mesh format '" + ext +
                  "' (expected .obj or .ply)");
  }
}

}  // namespace exclone
