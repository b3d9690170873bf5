// exclone landmarks MESH --out L.json [--edit MANUAL.json]: the automatic
// landmark search of Noh & Neumann 2001, §3, with manual entries that add or
// replace automatic ones by name.
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/clone/landmarks.h"
#include "exclone/core/mesh_io.h"

namespace exclone::cli {
namespace {

int RunLandmarks(int argc, char** argv) {
  CLI::App app(
      "Find the paper's landmarks (Noh & Neumann 2001, section 3: nose, head "
      "top, sides, eye sockets, lip contact line, lips, chin, throat) on a "
      "face mesh in the +Y up, +Z forward convention and write them as a "
      "landmarks JSON file; entries of --edit add or replace landmarks by "
      "name and are marked manual");
  std::string mesh_path, out_path, edit_path;
  clone::FindLandmarksOptions options;
  app.add_option("MESH", mesh_path, "OBJ or PLY face mesh")->required();
  app.add_option("--out", out_path, "landmarks JSON to write")->required();
  app.add_option("--edit", edit_path,
                 "manual landmarks JSON (vertex, position or face + "
                 "barycentric entries) that add or replace by name");
  app.add_option("--up", options.up,
                 "the mesh's up axis (x, -x, y, -y, z, -z) if it is not +y");
  app.add_option("--forward", options.forward,
                 "the axis the face looks along if it is not +z");
  app.add_option("--lip-points", options.search.lip_points_per_side,
                 "lip-line points per lip (lip_upper_NN / lip_lower_NN)");
  app.add_flag("--no-orientation-check", [&](int) {
    options.check_orientation = false;
  }, "search the mesh as it is: neither turn back a mesh that looks turned into another "
     "axis-aligned frame (e.g. Z up) nor refuse one that looks rotated");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  std::string why;
  if (!options.search.Check(&why)) {
    std::cerr << "exclone landmarks: " << why << "\n";
    return 2;
  }
  const Mesh mesh = ReadMesh(mesh_path);
  clone::LandmarkSearchResult result = clone::FindLandmarks(mesh, options);
  if (!edit_path.empty()) {
    clone::ApplyManualLandmarks(clone::ReadLandmarks(edit_path, mesh), &result);
  }
  clone::WriteLandmarkSearch(out_path, result);
  std::cout << mesh_path << ": " << result.BriefReport() << "wrote "
            << out_path << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND(
    "landmarks",
    "find the paper's section 3 landmarks on a face (editable by hand)",
    RunLandmarks);

}  // namespace
}  // namespace exclone::cli
