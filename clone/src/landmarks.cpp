// Landmark files (JSON): read, snap to the surface, match by name, write.
#include "exclone/clone/landmarks.h"

#include "exclone/clone/target_parts.h"

#include <cmath>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>  // aabb_tree.h uses AlignedBox3d without including it

#include "exclone/core/aabb_tree.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

namespace exclone::clone {
namespace {

using nlohmann::json;

// A surface point exactly at vertex v: barycentric 1 on the first
// triangle of the first polygon around v that uses it.
SurfacePoint VertexSurfacePoint(const MeshTopology& topology, int v) {
  const Triangles& tris = topology.triangles();
  for (int f : topology.VertexFaces(VertexId(v))) {
    const int first = topology.FaceFirstTriangle(FaceId(f)).value();
    const int count = topology.FaceSize(FaceId(f)) - 2;
    for (int t = first; t < first + count; ++t) {
      for (int k = 0; k < 3; ++k) {
        if (tris(t, k) == v) {
          SurfacePoint p;
          p.triangle = TriangleId(t);
          p.barycentric = Vec3::Zero();
          p.barycentric[k] = 1.0;
          return p;
        }
      }
    }
  }
  return SurfacePoint{};  // isolated vertex: no triangle
}

std::string EntryLabel(std::size_t index, const std::string& name) {
  std::ostringstream os;
  os << "landmark #" << index;
  if (!name.empty()) os << " (\"" << name << "\")";
  return os.str();
}

Vec3 ReadVec3(const json& value, const std::string& where,
              const std::string& key) {
  if (!value.is_array() || value.size() != 3) {
    throw IoError(where + ": \"" + key + "\" must be an array of 3 numbers");
  }
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    if (!value[k].is_number()) {
      throw IoError(where + ": \"" + key + "\" must be an array of 3 numbers");
    }
    v[k] = value[k].get<double>();
  }
  if (!v.allFinite()) {
    throw InvalidInputError(where + ": \"" + key + "\" is not finite");
  }
  return v;
}

}  // namespace

int LandmarkSet::Find(const std::string& name) const {
  for (int i = 0; i < size(); ++i) {
    if (landmarks[i].name == name) return i;
  }
  return -1;
}

LandmarkSet ParseLandmarks(const std::string& json_text,
                           const std::string& name, const Mesh& mesh) {
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::parse_error& e) {
    throw IoError(name + ": invalid JSON at byte " + std::to_string(e.byte) +
                  ": " + e.what());
  }
  if (!doc.is_object() || !doc.contains("landmarks") ||
      !doc["landmarks"].is_array()) {
    throw IoError(name + ": expected an object with a \"landmarks\" array");
  }
  if (mesh.topology.empty()) {
    throw InvalidInputError(name + ": the mesh has no faces to put landmarks on");
  }
  const int num_vertices = mesh.num_vertices();
  const int num_triangles = mesh.topology.num_triangles();
  std::unique_ptr<AabbTree> tree;  // built on the first "position" entry
  std::optional<PartMesh> skin;    // its mesh, when `mesh` has several parts

  LandmarkSet set;
  std::set<std::string> seen;
  const json& list = doc["landmarks"];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const json& e = list[i];
    if (!e.is_object()) {
      throw IoError(name + ": " + EntryLabel(i, "") + " is not an object");
    }
    Landmark lm;
    if (!e.contains("name") || !e["name"].is_string() ||
        e["name"].get<std::string>().empty()) {
      throw IoError(name + ": " + EntryLabel(i, "") +
                    " needs a non-empty string \"name\"");
    }
    lm.name = e["name"].get<std::string>();
    const std::string where = name + ": " + EntryLabel(i, lm.name);
    if (!seen.insert(lm.name).second) {
      throw InvalidInputError(where + ": the name is used twice");
    }
    // Several forms may be present (other tools write "vertex" together
    // with "position"): the most exact one is used, vertex > face > position.
    if (!e.contains("vertex") && !e.contains("position") && !e.contains("face")) {
      throw IoError(where +
                    ": give one of \"vertex\", \"position\" or "
                    "\"face\"+\"barycentric\"");
    }
    if (e.contains("vertex")) {
      if (!e["vertex"].is_number_integer()) {
        throw IoError(where + ": \"vertex\" must be an integer");
      }
      const long long v = e["vertex"].get<long long>();
      if (v < 0 || v >= num_vertices) {
        throw InvalidInputError(where + ": vertex " + std::to_string(v) +
                                " is outside [0, " +
                                std::to_string(num_vertices) + ")");
      }
      lm.vertex = static_cast<int>(v);
      lm.point = VertexSurfacePoint(mesh.topology, lm.vertex);
      if (!lm.point.triangle.is_valid()) {
        throw InvalidInputError(where + ": vertex " + std::to_string(v) +
                                " belongs to no polygon");
      }
      lm.position = mesh.positions.row(lm.vertex).transpose();
    } else if (e.contains("face")) {
      if (!e["face"].is_number_integer()) {
        throw IoError(where + ": \"face\" must be an integer");
      }
      if (!e.contains("barycentric")) {
        throw IoError(where + ": \"face\" needs \"barycentric\"");
      }
      const long long t = e["face"].get<long long>();
      if (t < 0 || t >= num_triangles) {
        throw InvalidInputError(
            where + ": face " + std::to_string(t) +
            " is outside the triangulation's [0, " +
            std::to_string(num_triangles) + ")");
      }
      Vec3 b = ReadVec3(e["barycentric"], where, "barycentric");
      const double sum = b.sum();
      if (!(std::abs(sum) > 1e-12)) {
        throw InvalidInputError(where + ": barycentric weights sum to zero");
      }
      lm.point.triangle = TriangleId(static_cast<int>(t));
      lm.point.barycentric = b / sum;
      lm.position = Evaluate(mesh.topology, mesh.positions, lm.point);
    } else {
      const Vec3 p = ReadVec3(e["position"], where, "position");
      if (!tree) {
        // Onto the largest part (the skin): a landmark at an eye socket
        // must not snap onto an eyeball in front of it.
        const std::vector<std::vector<int>> parts = MeshParts(mesh.topology);
        if (parts.size() > 1) skin = ExtractPart(mesh, parts.front());
        tree = skin ? std::make_unique<AabbTree>(skin->mesh.topology, skin->mesh.positions)
                    : std::make_unique<AabbTree>(mesh.topology, mesh.positions);
      }
      const auto hit = tree->ClosestPoint(p);
      if (!hit) throw InvalidInputError(where + ": no surface to snap to");
      lm.point.triangle =
          skin ? WholeMeshTriangle(*skin, mesh.topology, hit->triangle) : hit->triangle;
      lm.point.barycentric = hit->barycentric;
      lm.position = hit->point;
    }
    set.landmarks.push_back(std::move(lm));
  }
  return set;
}

LandmarkSet ReadLandmarks(const std::filesystem::path& path, const Mesh& mesh) {
  return ParseLandmarks(ReadFileToString(path), path.string(), mesh);
}

void WriteLandmarks(const std::filesystem::path& path,
                    const LandmarkSet& landmarks) {
  json list = json::array();
  for (const Landmark& lm : landmarks.landmarks) {
    json e;
    e["name"] = lm.name;
    if (lm.vertex >= 0) {
      e["vertex"] = lm.vertex;
    } else {
      e["face"] = lm.point.triangle.value();
      e["barycentric"] = {lm.point.barycentric.x(), lm.point.barycentric.y(),
                          lm.point.barycentric.z()};
    }
    // Also the position (the issue's "vertex" + "position" entries): readers
    // that only want coordinates use it; ParseLandmarks prefers the vertex
    // or face form when both are present.
    e["position"] = {lm.position.x(), lm.position.y(), lm.position.z()};
    list.push_back(std::move(e));
  }
  json doc;
  doc["landmarks"] = std::move(list);
  const std::string text = doc.dump(1) + "\n";
  WriteFileAtomically(path, [&](std::ostream& os) { os << text; }, false);
}

LandmarkSet LandmarksFromVertices(const Mesh& mesh, const std::vector<int>& ids,
                                  const std::vector<std::string>& names) {
  if (!names.empty() && names.size() != ids.size()) {
    throw InvalidInputError("LandmarksFromVertices: " +
                            std::to_string(names.size()) + " names for " +
                            std::to_string(ids.size()) + " vertices");
  }
  LandmarkSet set;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const int v = ids[i];
    if (v < 0 || v >= mesh.num_vertices()) {
      throw InvalidInputError("LandmarksFromVertices: vertex " +
                              std::to_string(v) + " is outside the mesh");
    }
    Landmark lm;
    lm.name = names.empty() ? "v" + std::to_string(v) : names[i];
    lm.vertex = v;
    lm.point = VertexSurfacePoint(mesh.topology, v);
    lm.position = mesh.positions.row(v).transpose();
    set.landmarks.push_back(std::move(lm));
  }
  return set;
}

LandmarkPairs MatchLandmarks(const LandmarkSet& source,
                             const LandmarkSet& target) {
  std::vector<std::string> only_source, only_target;
  for (const Landmark& lm : source.landmarks) {
    if (target.Find(lm.name) < 0) only_source.push_back(lm.name);
  }
  for (const Landmark& lm : target.landmarks) {
    if (source.Find(lm.name) < 0) only_target.push_back(lm.name);
  }
  if (!only_source.empty() || !only_target.empty()) {
    auto join = [](const std::vector<std::string>& names) {
      std::string s;
      for (std::size_t i = 0; i < names.size() && i < 20; ++i) {
        s += (i ? ", " : "") + names[i];
      }
      if (names.size() > 20) s += ", ... (" + std::to_string(names.size()) + ")";
      return s.empty() ? std::string("none") : s;
    };
    throw InvalidInputError(
        "landmark names differ between source and target: only in source: " +
        join(only_source) + "; only in target: " + join(only_target));
  }
  LandmarkPairs pairs;
  const int n = source.size();
  pairs.source.resize(n, 3);
  pairs.target.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    const Landmark& s = source.landmarks[i];
    pairs.names.push_back(s.name);
    pairs.source.row(i) = s.position.transpose();
    pairs.target.row(i) = target.landmarks[target.Find(s.name)].position.transpose();
  }
  return pairs;
}

}  // namespace exclone::clone
