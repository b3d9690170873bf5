// exclone orient MESH --out M2: detect a face mesh's up and facing
// directions (symmetry plane, principal axes, the nose) and rotate it into
// the +Y up, +Z forward convention the landmark search needs.
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/clone/orientation.h"
#include "exclone/core/mesh_io.h"

namespace exclone::cli {
namespace {

int RunOrient(int argc, char** argv) {
  CLI::App app(
      "Rotate a face mesh into the exclone convention (+Y up, face toward "
      "+Z, subject's left +X): the up and facing directions are detected "
      "from the symmetry plane, the principal axes and the nose, or given "
      "with --up and --forward. A detection within --snap degrees of "
      "coordinate axes is snapped to them (meshes are exported "
      "axis-aligned; a head's principal axes lean ~20 degrees). Topology, "
      "vertex order and units are kept; the rotation is about the surface "
      "centroid");
  double snap_deg = 35;
  std::string mesh_path, out_path, up, forward;
  app.add_option("MESH", mesh_path, "OBJ or PLY face mesh")->required();
  app.add_option("--out", out_path, "oriented mesh to write")->required();
  app.add_option("--up", up, "the mesh's up axis (x, -x, y, -y, z, -z)");
  app.add_option("--forward", forward,
                 "the axis the face looks along (x, -x, y, -y, z, -z)");
  app.add_option("--snap", snap_deg,
                 "snap the detected up/forward to coordinate axes within this "
                 "many degrees (0: keep the detected directions)")
      ->check(CLI::Range(0.0, 54.0));
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  if (up.empty() != forward.empty()) {
    std::cerr << "exclone orient: give both --up and --forward, or neither\n";
    return 2;
  }
  const Mesh mesh = ReadMesh(mesh_path);
  const clone::OrientationEstimate e = clone::EstimateOrientation(mesh);
  Mat3 rotation = e.convention_from_mesh;
  if (!up.empty()) {
    rotation = clone::RotationFromAxisNames(up, forward);
    std::cout << "rotation from --up " << up << " --forward " << forward
              << "\n";
  } else {
    std::cout << "detected " << e.report << "\n";
    if (snap_deg > 0 && clone::SnapToAxes(e, snap_deg, &up, &forward)) {
      rotation = clone::RotationFromAxisNames(up, forward);
      std::cout << "snapped to --up " << up << " --forward " << forward
                << (rotation.isIdentity(0) ? " (the convention: unchanged)" : "")
                << "\n";
    }
  }
  WriteMesh(out_path, clone::RotateMesh(mesh, rotation, e.center));
  std::cout << "wrote " << out_path << "\n";
  return 0;
}

EXCLONE_REGISTER_COMMAND(
    "orient", "rotate a face mesh into the +Y up, +Z forward convention",
    RunOrient);

}  // namespace
}  // namespace exclone::cli
