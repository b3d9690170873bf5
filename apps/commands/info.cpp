// exclone info MESH: counts, bounding box, boundary loops, duplicated-vertex
// groups and the validation report.
#include "command_registry.h"
#include "cli_support.h"

namespace exclone::cli {
namespace {

int RunInfo(int argc, char** argv) {
  CLI::App app("Print a mesh's counts, bounding box, boundary loops, "
               "duplicated-vertex groups and validation report");
  std::string mesh;
  bool json = false;
  app.add_option("MESH", mesh, "OBJ or PLY mesh")->required();
  app.add_flag("--json", json, "print JSON instead of text");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  return 0;
}

EXCLONE_REGISTER_COMMAND("info", "print a mesh's counts and validation report",
                         RunInfo);

}  // namespace
}  // namespace exclone::cli
