// exclone bind --recording R --source S [--hints H.json] --out MAP.json:
// automatic marker binding (solve/binding.h) of a recording onto the source
// face, with a per-marker report of distances to the surface.
#include <algorithm>
#include <iomanip>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/capture/recording_io.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/pipeline/face_binding.h"
#include "exclone/solve/binding.h"

namespace exclone::cli {

struct BindCommandOptions {
  std::string recording;
  std::string source;
  std::string hints;
  std::string out;
  std::string report;         ///< optional binding report JSON
  int neutral_frame = -1;     ///< < 0: automatic
  std::vector<std::string> rigid;
  int first_vertex = -1, last_vertex = -1;  ///< bind to this range only
  /// Without a range or hints: bind also within the face region the
  /// landmark search finds and keep the closer fit (pipeline/face_binding.h);
  /// false: the whole mesh only.
  bool face_region = true;
  std::string up, forward;  ///< the source mesh's axes, for that search
};

/// Runs `exclone bind`; returns the exit code. Throws exclone errors.
int RunBindImpl(const BindCommandOptions& o) {
  const capture::RecordingReadResult rec = capture::ReadRecording(o.recording);
  for (const std::string& w : rec.warnings) std::cerr << "warning: " << w << "\n";
  const Mesh source = ReadMesh(o.source);
  solve::BindingOptions bo;
  if (o.neutral_frame >= 0) bo.neutral_frame = o.neutral_frame;
  if (o.rigid.size() == 1 && o.rigid[0] == "none") {
    bo.detect_rigid = false;  // a take already in the head frame
  } else {
    bo.rigid_labels = o.rigid;
  }
  if (!o.hints.empty()) bo.hints = solve::ReadBindingHints(o.hints);
  // A range given by one end only runs from the first vertex or to the last.
  if (o.first_vertex >= 0 || o.last_vertex >= 0) {
    const int nv = source.num_vertices();
    const int first = std::max(0, o.first_vertex);
    const int last = o.last_vertex >= 0 ? o.last_vertex : nv - 1;
    if (last >= nv || first > last) {
      throw InvalidInputError("bind: vertex range " + std::to_string(first) + ".." +
                              std::to_string(last) + " is empty or outside " +
                              o.source + " (" + std::to_string(nv) + " vertices)");
    }
    for (int v = first; v <= last; ++v) bo.allowed_vertices.push_back(v);
  }
  // Also within the face region the landmark search finds, the closer fit
  // kept (a bust otherwise binds wherever the marker cloud's principal axes
  // fit best: Demosthenes upside down on its neck).
  pipeline::FaceBindingOptions fo;
  fo.binding = bo;
  fo.face_region = o.face_region;
  fo.region.landmarks.up = o.up;
  fo.region.landmarks.forward = o.forward;
  const pipeline::FaceBindingResult fb = pipeline::BindToFace(rec.sequence, source, fo);
  if (!fb.report.empty()) std::cout << fb.report << "\n";
  const solve::BindingResult& r = fb.binding;
  solve::WriteMarkerMap(o.out, r.map);

  std::cout << "neutral frame " << r.neutral_frame << ", rigid markers "
            << r.rigid.size() << ", markers read in " << r.marker_unit
            << ", scale " << r.scale << " mesh units per mm (mesh unit " << r.mesh_unit
            << ", mesh/actor size " << std::setprecision(3) << r.relative_size
            << ")\n";
  std::cout << "marker-to-surface distance: mean " << r.mean_distance_mm
            << " mm, max " << r.max_distance_mm << " mm, " << r.num_far
            << " farther than " << bo.far_distance_mm << " mm\n";
  for (const auto& m : r.markers) {
    std::cout << "  " << std::left << std::setw(16) << m.label << std::setw(10)
              << solve::ToString(m.role)
              << (m.never_visible ? std::string("never visible")
                                  : std::to_string(m.distance_mm) + " mm")
              << (m.far ? "  FAR" : "") << "\n";
  }
  for (const std::string& w : r.warnings) std::cerr << "warning: " << w << "\n";
  if (!o.report.empty()) {
    nlohmann::json j;
    j["neutral_frame"] = r.neutral_frame;
    j["scale"] = r.scale;
    j["mesh_unit"] = r.mesh_unit;
    j["marker_unit"] = r.marker_unit;
    j["relative_size"] = r.relative_size;
    j["mean_distance_mm"] = r.mean_distance_mm;
    j["max_distance_mm"] = r.max_distance_mm;
    j["icp_rms_mm"] = r.icp_rms_mm;
    j["num_far"] = r.num_far;
    j["warnings"] = r.warnings;
    for (const auto& m : r.markers) {
      j["markers"].push_back({{"label", m.label},
                              {"role", solve::ToString(m.role)},
                              {"distance_mm", m.distance_mm},
                              {"never_visible", m.never_visible}});
    }
    const std::string text = j.dump(1) + "\n";
    WriteFileAtomically(o.report, [&](std::ostream& os) { os << text; }, false);
  }
  std::cout << "wrote " << o.out << "\n";
  return 0;
}

namespace {

int RunBind(int argc, char** argv) {
  CLI::App app("Bind a recording's markers to the source face: neutral frame, "
               "rigid set, robust similarity ICP, closest surface points");
  BindCommandOptions o;
  app.add_option("--recording", o.recording, "C3D, TRC or CSV recording")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--source", o.source, "source face mesh (OBJ/PLY)")
      ->required()->check(CLI::ExistingFile);
  app.add_option("--hints", o.hints,
                 "JSON {\"label\": vertex} hints (>= 3 start the ICP)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", o.out, "marker map JSON to write")->required();
  app.add_option("--report", o.report, "binding report JSON to write");
  app.add_option("--neutral-frame", o.neutral_frame,
                 "neutral frame (0-based; default: least deformation)");
  app.add_option("--rigid", o.rigid,
                 "labels of the rigid markers (default: detected); 'none' for a take already "
                 "in the head frame (a head-mounted camera): no head stabilisation");
  app.add_option("--first-vertex", o.first_vertex,
                 "bind only to vertices from this (default 0 when --last-vertex is given)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--last-vertex", o.last_vertex,
                 "... to this, inclusive (e.g. --last-vertex 9408: ICT's face)")
      ->check(CLI::NonNegativeNumber);
  bool whole_mesh = false;
  app.add_flag("--whole-mesh", whole_mesh,
               "without a vertex range or hints, bind on the whole mesh only (default: also "
               "within the face region around the nose tip that the landmark search finds, "
               "keeping the fit whose markers lie closer to the surface, so that a bust binds "
               "on its face)");
  const std::vector<std::string> axes = {"x", "-x", "+x", "y", "-y", "+y", "z", "-z", "+z"};
  app.add_option("--up", o.up,
                 "the source mesh's up axis for the face-region search, if it is not +y")
      ->check(CLI::IsMember(axes));
  app.add_option("--forward", o.forward,
                 "the axis the source face looks along, if it is not +z")
      ->check(CLI::IsMember(axes));
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  o.face_region = !whole_mesh;
  return RunBindImpl(o);
}

EXCLONE_REGISTER_COMMAND("bind", "bind recorded markers to the source face",
                         RunBind);

}  // namespace
}  // namespace exclone::cli
