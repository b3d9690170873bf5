#include "exclone/solve/marker_map.h"

#include <cmath>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"

namespace exclone::solve {
namespace {

using nlohmann::json;

constexpr int kFormatVersion = 1;
constexpr const char* kFormatName = "exclone-marker-map";

Vec3 ReadVec3(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) {
    throw InvalidInputError(what + " must be an array of 3 numbers");
  }
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) {
      throw InvalidInputError(what + " must be an array of 3 numbers");
    }
    v[i] = j[i].get<double>();
  }
  return v;
}

json Vec3Json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

MarkerMapEntry ParseEntry(const json& j) {
  MarkerMapEntry e;
  if (!j.is_object()) throw InvalidInputError("entry is not an object");
  if (!j.contains("label") || !j["label"].is_string()) {
    throw InvalidInputError("entry without a string \"label\"");
  }
  e.label = j["label"].get<std::string>();
  try {
    if (j.contains("role")) {
      if (!j["role"].is_string()) throw InvalidInputError("role not a string");
      const auto role = ParseMarkerRole(j["role"].get<std::string>());
      if (!role) {
        throw InvalidInputError("unknown role '" + j["role"].get<std::string>() +
                                "' (rigid, face, upper_lip, lower_lip, ignore)");
      }
      e.role = *role;
    }
    if (j.contains("weight")) {
      if (!j["weight"].is_number()) throw InvalidInputError("weight not a number");
      e.weight = j["weight"].get<double>();
    }
    const bool has_vertex = j.contains("vertex");
    const bool has_triangle = j.contains("triangle");
    if (has_vertex && has_triangle) {
      throw InvalidInputError("both \"vertex\" and \"triangle\" given");
    }
    if (has_vertex) {
      if (!j["vertex"].is_number_integer()) {
        throw InvalidInputError("vertex is not an integer");
      }
      e.binding = MarkerBinding::AtVertex(VertexId(j["vertex"].get<int>()));
    } else if (has_triangle) {
      if (!j["triangle"].is_number_integer()) {
        throw InvalidInputError("triangle is not an integer");
      }
      if (!j.contains("barycentric")) {
        throw InvalidInputError("triangle without \"barycentric\"");
      }
      SurfacePoint p;
      p.triangle = TriangleId(j["triangle"].get<int>());
      p.barycentric = ReadVec3(j["barycentric"], "barycentric");
      e.binding = MarkerBinding::AtSurface(p);
    }
  } catch (const nlohmann::json::exception& ex) {
    throw InvalidInputError(ex.what());
  }
  return e;
}

}  // namespace

const char* ToString(MarkerRole role) {
  switch (role) {
    case MarkerRole::kRigid: return "rigid";
    case MarkerRole::kFace: return "face";
    case MarkerRole::kUpperLip: return "upper_lip";
    case MarkerRole::kLowerLip: return "lower_lip";
    case MarkerRole::kIgnore: return "ignore";
  }
  return "?";
}

std::optional<MarkerRole> ParseMarkerRole(const std::string& text) {
  for (MarkerRole r : {MarkerRole::kRigid, MarkerRole::kFace,
                       MarkerRole::kUpperLip, MarkerRole::kLowerLip,
                       MarkerRole::kIgnore}) {
    if (text == ToString(r)) return r;
  }
  return std::nullopt;
}

MarkerBinding MarkerBinding::AtVertex(VertexId v) {
  MarkerBinding b;
  b.kind = Kind::kVertex;
  b.vertex = v;
  return b;
}

MarkerBinding MarkerBinding::AtSurface(const SurfacePoint& p) {
  MarkerBinding b;
  b.kind = Kind::kSurfacePoint;
  b.surface = p;
  return b;
}

Vec3 MarkerBinding::Position(const MeshTopology& topology,
                             const Vertices& positions) const {
  if (kind == Kind::kVertex) return positions.row(vertex.value()).transpose();
  return Evaluate(topology, positions, surface);
}

SurfacePoint MarkerBinding::AsSurfacePoint(const MeshTopology& topology) const {
  if (kind == Kind::kSurfacePoint) return surface;
  // A vertex is the corner of the first triangle of any polygon using it.
  const IndexRange faces = topology.VertexFaces(vertex);
  if (faces.empty()) {
    throw InvalidInputError("vertex " + std::to_string(vertex.value()) +
                            " is used by no polygon");
  }
  const FaceId f(faces[0]);
  const TriangleId first = topology.FaceFirstTriangle(f);
  const int count = topology.FaceSize(f) - 2;
  for (int t = first.value(); t < first.value() + count; ++t) {
    for (int c = 0; c < 3; ++c) {
      if (topology.triangles()(t, c) == vertex.value()) {
        SurfacePoint p;
        p.triangle = TriangleId(t);
        p.barycentric = Vec3::Zero();
        p.barycentric[c] = 1.0;
        return p;
      }
    }
  }
  throw InvalidInputError("vertex " + std::to_string(vertex.value()) +
                          " is in no triangle of its polygon");
}

MeshSignature MeshSignature::Of(const MeshTopology& topology,
                                const Vertices& positions) {
  MeshSignature s;
  s.num_vertices = static_cast<int>(positions.rows());
  s.num_triangles = topology.num_triangles();
  const Box3 box = BoundingBox(positions);
  if (!box.isEmpty()) {
    s.bbox_min = box.min();
    s.bbox_max = box.max();
    s.has_bbox = true;
  }
  return s;
}

int MarkerMap::Find(const std::string& label) const {
  for (std::size_t i = 0; i < markers.size(); ++i) {
    if (markers[i].label == label) return static_cast<int>(i);
  }
  return -1;
}

bool MarkerMap::Check(std::string* why) const {
  auto fail = [&](const std::string& label, const std::string& msg) {
    if (why) *why = "marker '" + label + "': " + msg;
    return false;
  };
  std::set<std::string> seen;
  for (const MarkerMapEntry& e : markers) {
    if (e.label.empty()) return fail(e.label, "empty label");
    if (!seen.insert(e.label).second) return fail(e.label, "duplicate label");
    if (!std::isfinite(e.weight) || e.weight < 0) {
      return fail(e.label, "weight must be finite and >= 0");
    }
    if (e.role == MarkerRole::kIgnore) continue;
    if (!e.binding.is_bound()) {
      return fail(e.label, std::string("role ") + ToString(e.role) +
                               " needs a binding (vertex or triangle)");
    }
    if (e.binding.kind == MarkerBinding::Kind::kVertex &&
        !e.binding.vertex.is_valid()) {
      return fail(e.label, "negative vertex index");
    }
    if (e.binding.kind == MarkerBinding::Kind::kSurfacePoint) {
      const Vec3& b = e.binding.surface.barycentric;
      if (!e.binding.surface.triangle.is_valid()) {
        return fail(e.label, "negative triangle index");
      }
      if (!b.allFinite() || std::abs(b.sum() - 1.0) > 1e-6 ||
          b.minCoeff() < -1e-6) {
        return fail(e.label,
                    "barycentric must be finite, >= 0 and sum to 1");
      }
    }
  }
  if (!(capture_mm_per_unit > 0) || !std::isfinite(capture_mm_per_unit)) {
    if (why) *why = "capture_mm_per_unit must be finite and > 0";
    return false;
  }
  if (source_from_capture) {
    const Sim3& s = *source_from_capture;
    if (!(s.scale > 0) || !std::isfinite(s.scale) ||
        !s.rotation.coeffs().allFinite() || !s.translation.allFinite()) {
      if (why) *why = "source_from_capture is not a finite similarity";
      return false;
    }
  }
  return true;
}

void MarkerMap::CheckAgainstMesh(const MeshTopology& topology,
                                 const Vertices& positions,
                                 const std::string& map_name) const {
  const std::string head = map_name + ": ";
  std::string why;
  if (!Check(&why)) throw InvalidInputError(head + why);
  const int nv = static_cast<int>(positions.rows());
  if (mesh.num_vertices >= 0 && mesh.num_vertices != nv) {
    throw InvalidInputError(
        head + "map bound to another mesh: it was made for " +
        std::to_string(mesh.num_vertices) + " vertices, this mesh has " +
        std::to_string(nv));
  }
  if (mesh.num_triangles >= 0 && mesh.num_triangles != topology.num_triangles()) {
    throw InvalidInputError(
        head + "map bound to another mesh: it was made for " +
        std::to_string(mesh.num_triangles) + " triangles, this mesh has " +
        std::to_string(topology.num_triangles()));
  }
  if (mesh.has_bbox) {
    const MeshSignature here = MeshSignature::Of(topology, positions);
    const double diag = (here.bbox_max - here.bbox_min).norm();
    const double off = std::max((here.bbox_max - mesh.bbox_max).norm(),
                                (here.bbox_min - mesh.bbox_min).norm());
    if (off > 0.01 * diag) {
      std::ostringstream os;
      os << head << "map bound to another mesh: bounding box differs by "
         << off << " mesh units (" << 100.0 * off / diag
         << " % of the diagonal)";
      throw InvalidInputError(os.str());
    }
  }
  for (const MarkerMapEntry& e : markers) {
    if (e.role == MarkerRole::kIgnore) continue;
    if (e.binding.kind == MarkerBinding::Kind::kVertex &&
        e.binding.vertex.value() >= nv) {
      throw InvalidInputError(head + "marker '" + e.label + "': vertex " +
                              std::to_string(e.binding.vertex.value()) +
                              " out of range (mesh has " + std::to_string(nv) +
                              " vertices)");
    }
    if (e.binding.kind == MarkerBinding::Kind::kSurfacePoint &&
        e.binding.surface.triangle.value() >= topology.num_triangles()) {
      throw InvalidInputError(
          head + "marker '" + e.label + "': triangle " +
          std::to_string(e.binding.surface.triangle.value()) +
          " out of range (mesh has " +
          std::to_string(topology.num_triangles()) + " triangles)");
    }
  }
}

MarkerMap ParseMarkerMap(const std::string& text, const std::string& name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& ex) {
    throw IoError(name + ": invalid JSON at byte " + std::to_string(ex.byte) +
                  ": " + ex.what());
  }
  if (!j.is_object()) throw IoError(name + ": top level is not an object");
  if (j.contains("format") &&
      (!j["format"].is_string() || j["format"].get<std::string>() != kFormatName)) {
    throw IoError(name + ": \"format\" is not \"" + kFormatName + "\"");
  }
  if (j.contains("version") &&
      (!j["version"].is_number_integer() ||
       j["version"].get<int>() > kFormatVersion)) {
    throw IoError(name + ": unsupported version (this reader knows " +
                  std::to_string(kFormatVersion) + ")");
  }
  if (!j.contains("markers") || !j["markers"].is_array()) {
    throw IoError(name + ": no \"markers\" array");
  }
  MarkerMap map;
  try {
    if (j.contains("mesh")) {
      const json& m = j["mesh"];
      if (m.contains("num_vertices")) map.mesh.num_vertices = m["num_vertices"].get<int>();
      if (m.contains("num_triangles")) map.mesh.num_triangles = m["num_triangles"].get<int>();
      if (m.contains("bbox_min") && m.contains("bbox_max")) {
        map.mesh.bbox_min = ReadVec3(m["bbox_min"], "mesh.bbox_min");
        map.mesh.bbox_max = ReadVec3(m["bbox_max"], "mesh.bbox_max");
        map.mesh.has_bbox = true;
      }
    }
    if (j.contains("source_from_capture")) {
      const json& s = j["source_from_capture"];
      Sim3 sim;
      sim.scale = s.at("scale").get<double>();
      const json& q = s.at("rotation");
      if (!q.is_array() || q.size() != 4) {
        throw InvalidInputError("source_from_capture.rotation must be [w,x,y,z]");
      }
      sim.rotation = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(),
                                        q[2].get<double>(), q[3].get<double>())
                         .normalized();
      sim.translation = ReadVec3(s.at("translation"), "source_from_capture.translation");
      map.source_from_capture = sim;
    }
    if (j.contains("neutral_frame")) map.neutral_frame = j["neutral_frame"].get<int>();
    if (j.contains("capture_mm_per_unit")) {
      map.capture_mm_per_unit = j["capture_mm_per_unit"].get<double>();
    }
  } catch (const json::exception& ex) {
    throw IoError(name + ": " + ex.what());
  } catch (const InvalidInputError& ex) {
    throw IoError(name + ": " + ex.what());
  }
  int index = 0;
  for (const json& entry : j["markers"]) {
    try {
      map.markers.push_back(ParseEntry(entry));
    } catch (const InvalidInputError& ex) {
      std::string label = "#" + std::to_string(index);
      if (entry.is_object() && entry.contains("label") &&
          entry["label"].is_string()) {
        label = entry["label"].get<std::string>();
      }
      throw IoError(name + ": marker '" + label + "': " + ex.what());
    }
    ++index;
  }
  std::string why;
  if (!map.Check(&why)) throw IoError(name + ": " + why);
  return map;
}

MarkerMap ReadMarkerMap(const std::filesystem::path& path) {
  return ParseMarkerMap(ReadFileToString(path), path.string());
}

std::string MarkerMapToJson(const MarkerMap& map) {
  json j;
  j["format"] = kFormatName;
  j["version"] = kFormatVersion;
  json m = json::object();
  if (map.mesh.num_vertices >= 0) m["num_vertices"] = map.mesh.num_vertices;
  if (map.mesh.num_triangles >= 0) m["num_triangles"] = map.mesh.num_triangles;
  if (map.mesh.has_bbox) {
    m["bbox_min"] = Vec3Json(map.mesh.bbox_min);
    m["bbox_max"] = Vec3Json(map.mesh.bbox_max);
  }
  if (!m.empty()) j["mesh"] = m;
  if (map.source_from_capture) {
    const Sim3& s = *map.source_from_capture;
    j["source_from_capture"] = {
        {"scale", s.scale},
        {"rotation", json::array({s.rotation.w(), s.rotation.x(),
                                  s.rotation.y(), s.rotation.z()})},
        {"translation", Vec3Json(s.translation)}};
  }
  if (map.neutral_frame) j["neutral_frame"] = *map.neutral_frame;
  if (map.capture_mm_per_unit != 1.0) j["capture_mm_per_unit"] = map.capture_mm_per_unit;
  json markers = json::array();
  for (const MarkerMapEntry& e : map.markers) {
    json me;
    me["label"] = e.label;
    me["role"] = ToString(e.role);
    if (e.weight != 1.0) me["weight"] = e.weight;
    if (e.binding.kind == MarkerBinding::Kind::kVertex) {
      me["vertex"] = e.binding.vertex.value();
    } else if (e.binding.kind == MarkerBinding::Kind::kSurfacePoint) {
      me["triangle"] = e.binding.surface.triangle.value();
      me["barycentric"] = Vec3Json(e.binding.surface.barycentric);
    }
    markers.push_back(me);
  }
  j["markers"] = markers;
  return j.dump(2) + "\n";
}

void WriteMarkerMap(const std::filesystem::path& path, const MarkerMap& map) {
  std::string why;
  if (!map.Check(&why)) {
    throw InvalidInputError(path.string() + ": cannot write marker map: " + why);
  }
  const std::string text = MarkerMapToJson(map);
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; },
                      /*binary=*/false);
}

}  // namespace exclone::solve
