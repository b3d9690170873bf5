// Mesh and blendshape import through Assimp (OBJ, PLY, FBX, glTF/GLB, DAE
// and whatever else Assimp reads), keeping vertex identity.
//
// Assimp runs with no post-processing at all: no aiProcess_JoinIdentical-
// Vertices (which would weld), no triangulation, no normal generation (which
// could split), so vertex i of the result is vertex i of the file's mesh as
// Assimp stores it. Some Assimp importers (OBJ, FBX) store one vertex per
// face corner; that split is detected and reported, and undone (welding
// vertices with exactly equal positions and morph positions) only when
// ImportOptions::weld_split_corners is set. For .obj and .ply our own core
// readers (mesh_io.h), which keep the file's vertex order, are used unless
// prefer_core_readers is false.
#pragma once

#include "exclone/core/animation.h"
#include "exclone/core/mesh_topology.h"

#include <filesystem>
#include <string>
#include <vector>

namespace exclone::interchange {

struct ImportOptions {
  bool prefer_core_readers = true;  ///< .obj/.ply through core, not Assimp
  /// Weld per-corner vertices back by exact position (changes the vertex
  /// count; the summary reports it). Off: the split is only reported.
  bool weld_split_corners = false;
};

struct ImportSummary {
  std::string reader;             ///< "core-obj", "core-ply" or "assimp"
  int num_meshes = 0;             ///< Assimp meshes concatenated (in order)
  int file_vertices = 0;          ///< vertices as the reader stored them
  int num_vertices = 0;           ///< vertices of the result
  bool split_per_corner = false;  ///< every vertex used by exactly 1 corner
  bool welded = false;            ///< the split was undone (count changed)
  int num_blendshapes = 0;
  std::vector<std::string> notes;  ///< what was detected or changed
};

struct ImportedMesh {
  Mesh mesh;                  ///< neutral (file units; node transforms ignored)
  BlendshapeSet blendshapes;  ///< morph targets (aiAnimMesh), names kept
  ImportSummary summary;
};

/// True when this build has Assimp.
bool HaveAssimp();

/// Imports the meshes of a file (concatenated in Assimp's mesh order; node
/// transforms are not applied) and its morph targets as blendshapes (deltas
/// from the neutral; a target missing in one of several meshes is zero
/// there; unnamed targets are called "target_<i>").
/// \throws IoError naming the file if it cannot be read, holds no mesh, or
///         this build has no Assimp (for formats other than .obj/.ply).
ImportedMesh ImportMesh(const std::filesystem::path& path,
                        const ImportOptions& options = {});

}  // namespace exclone::interchange
