#include "exclone/synth/head_export.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <iomanip>
#include <sstream>
#include <system_error>

namespace exclone::synth {
namespace {

void Array3(std::ostream& os, const Vec3& v) {
  os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
}

void MakeDirs(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    throw IoError(dir.string() + ": cannot create folder: " + ec.message());
  }
}

}  // namespace

std::string LandmarksJson(const SynthHead& head) {
  // Names are fixed identifiers ([a-z_]), so no escaping is needed.
  std::ostringstream os;
  os << std::setprecision(10);
  os << "{\n  \"style\": \"" << StyleName(head.style)
     << "\",\n  \"units\": \"cm\",\n  \"landmarks\": [\n";
  for (std::size_t i = 0; i < head.landmarks.size(); ++i) {
    const SynthLandmark& l = head.landmarks[i];
    os << "    {\"name\": \"" << l.name
       << "\", \"vertex\": " << l.vertex.value() << ", \"position\": ";
    Array3(os, l.position);
    os << ", \"surface_position\": ";
    Array3(os, l.surface_position);
    os << ", \"parameter\": [" << l.parameter.x() << ", " << l.parameter.y()
       << "]}" << (i + 1 < head.landmarks.size() ? "," : "") << "\n";
  }
  os << "  ],\n  \"lip_pairs\": [";
  for (std::size_t i = 0; i < head.lip_pairs.size(); ++i) {
    os << (i ? ", " : "") << "[" << head.lip_pairs[i].first.value() << ", "
       << head.lip_pairs[i].second.value() << "]";
  }
  os << "]\n}\n";
  return os.str();
}

HeadExportSummary WriteHeadFolder(const std::filesystem::path& dir,
                                  const SynthHead& head) {
  HeadExportSummary summary;
  summary.num_vertices = head.mesh.num_vertices();
  summary.num_faces = head.mesh.num_faces();
  summary.num_expressions = head.expressions.size();
  summary.num_lip_pairs = static_cast<int>(head.lip_pairs.size());

  MakeDirs(dir / "expressions");
  ObjWriteOptions obj;
  obj.precision = 9;
  obj.header = "exclone procedural head, style " + StyleName(head.style) +
               ", centimetres, +Y up, face toward +Z";
  WriteObj(dir / "head.obj", head.mesh, obj);
  summary.files.push_back(dir / "head.obj");
  for (int i = 0; i < head.expressions.size(); ++i) {
    const auto path =
        dir / "expressions" / (head.expressions.names[i] + ".obj");
    ObjWriteOptions shape = obj;
    shape.header = "expression " + head.expressions.names[i] +
                   " at weight 1 (head.obj vertex order)";
    WriteObj(path, head.mesh.topology,
             head.mesh.positions + head.expressions.deltas[i], shape);
    summary.files.push_back(path);
  }
  const std::string json = LandmarksJson(head);
  WriteFileAtomically(
      dir / "landmarks.json", [&](std::ostream& os) { os << json; },
      /*binary=*/false);
  summary.files.push_back(dir / "landmarks.json");
  return summary;
}

}  // namespace exclone::synth
