// Scene helpers that need no VTK: frame resolution, the figure-10 error
// colours, face framing, landmark files and the display check.
#include "exclone/viewer/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

namespace exclone::viewer {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

Vertices AnimationFrame(const Animation& animation, int frame) {
  const int f = std::clamp(frame, 0, animation.num_frames() - 1);
  const int n = animation.num_vertices();
  Vertices out(n, 3);
  const float* src = animation.frames.row(f).data();
  double* dst = out.data();
  for (int i = 0; i < 3 * n; ++i) dst[i] = src[i];
  return out;
}

}  // namespace

int Scene::num_views() const {
  return std::max<int>(1, static_cast<int>(view_titles.size()));
}

int Scene::num_frames() const {
  int n = 1;
  for (const auto& m : meshes) {
    if (m.animation) n = std::max(n, m.animation->num_frames());
  }
  for (const auto& s : markers) n = std::max(n, static_cast<int>(s.frames.size()));
  return n;
}

bool Scene::Check(std::string* why) const {
  if (meshes.empty()) return Fail(why, "the scene has no mesh");
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const SceneMesh& m = meshes[i];
    const std::string label = "mesh " + std::to_string(i) + " '" + m.name + "'";
    const int nv = m.num_vertices();
    if (nv == 0) return Fail(why, label + " has no vertices");
    if (m.topology.num_vertices() != nv) {
      return Fail(why, label + ": topology has " +
                           std::to_string(m.topology.num_vertices()) +
                           " vertices, positions " + std::to_string(nv));
    }
    if (!m.rest_positions.allFinite()) {
      return Fail(why, label + " has non-finite rest positions");
    }
    if (m.view < 0 || m.view >= num_views()) {
      return Fail(why, label + ": view " + std::to_string(m.view) +
                           " outside [0, " + std::to_string(num_views()) + ")");
    }
    if (m.animation && (m.animation->num_vertices() != nv ||
                        m.animation->num_frames() == 0)) {
      return Fail(why, label + ": animation has " +
                           std::to_string(m.animation->num_vertices()) +
                           " vertices and " +
                           std::to_string(m.animation->num_frames()) +
                           " frames, the mesh " + std::to_string(nv));
    }
    if (m.reference && (m.reference->num_vertices() != nv ||
                        m.reference->num_frames() == 0)) {
      return Fail(why, label + ": reference animation has " +
                           std::to_string(m.reference->num_vertices()) +
                           " vertices, the mesh " + std::to_string(nv));
    }
    if (m.derive && (m.derived_from < 0 ||
                     m.derived_from >= static_cast<int>(i))) {
      return Fail(why, label + ": derived_from " +
                           std::to_string(m.derived_from) +
                           " must name an earlier mesh");
    }
    if (m.scalars.values.size() != 0 && m.scalars.values.size() != nv) {
      return Fail(why, label + ": " + std::to_string(m.scalars.values.size()) +
                           " scalars for " + std::to_string(nv) + " vertices");
    }
    if (m.motion_vector_stride < 1) {
      return Fail(why, label + ": motion_vector_stride must be >= 1");
    }
    for (const Landmark& l : m.landmarks) {
      if (l.vertex.value() < 0 || l.vertex.value() >= nv) {
        return Fail(why, label + ": landmark '" + l.name + "' has vertex " +
                             std::to_string(l.vertex.value()) + " outside [0, " +
                             std::to_string(nv) + ")");
      }
    }
  }
  for (const MarkerSet& s : markers) {
    if (s.view < 0 || s.view >= num_views()) {
      return Fail(why, "marker set '" + s.name + "': view out of range");
    }
  }
  if (!(frame_rate > 0)) return Fail(why, "frame_rate must be > 0");
  return true;
}

std::vector<Vertices> ScenePositions(const Scene& scene, int frame) {
  std::vector<Vertices> out(scene.meshes.size());
  for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
    const SceneMesh& m = scene.meshes[i];
    if (m.derive && m.derived_from >= 0) {
      out[i] = m.derive(out[m.derived_from]);
      if (out[i].rows() != m.num_vertices()) {
        throw InvalidInputError("mesh '" + m.name + "': live mapping returned " +
                                std::to_string(out[i].rows()) + " vertices, " +
                                "expected " + std::to_string(m.num_vertices()));
      }
    } else if (m.animation) {
      out[i] = AnimationFrame(*m.animation, frame);
    } else {
      out[i] = m.rest_positions;
    }
  }
  return out;
}

Eigen::VectorXd RelativeErrorPercent(const Vertices& positions,
                                     const Vertices& reference,
                                     const Vertices& rest, double min_motion) {
  if (positions.rows() != reference.rows() || rest.rows() != reference.rows()) {
    throw InvalidInputError(
        "RelativeErrorPercent: " + std::to_string(positions.rows()) +
        " positions, " + std::to_string(reference.rows()) + " reference, " +
        std::to_string(rest.rows()) + " rest vertices");
  }
  Eigen::VectorXd e(positions.rows());
  for (Eigen::Index i = 0; i < positions.rows(); ++i) {
    const double motion = (reference.row(i) - rest.row(i)).norm();
    e[i] = motion < min_motion
               ? std::numeric_limits<double>::quiet_NaN()
               : 100.0 * (positions.row(i) - reference.row(i)).norm() / motion;
  }
  return e;
}

Rgb ErrorColor(double percent, double red_at) {
  if (std::isnan(percent)) return {0.0, 0.0, 1.0};
  const double t = std::clamp(percent / red_at, 0.0, 1.0);
  return {1.0, 1.0 - t, 0.0};
}

Camera FrameFace(const Box3& box, double aspect, double view_angle_deg,
                 double margin) {
  if (box.isEmpty() || !(aspect > 0)) {
    throw InvalidInputError("FrameFace: empty box or non-positive aspect");
  }
  const Vec3 centre = box.center();
  const Vec3 size = box.sizes() * margin;
  const double half_tan = std::tan(view_angle_deg * M_PI / 360.0);
  // Distance from the box's front face (z max) so both the height and the
  // width fit: the vertical angle is fixed, the horizontal one follows aspect.
  const double fit_h = 0.5 * size.y() / half_tan;
  const double fit_w = 0.5 * size.x() / (half_tan * aspect);
  const double distance = std::max({fit_h, fit_w, 1e-9}) + 0.5 * box.sizes().z();
  Camera c;
  c.focal_point = centre;
  c.position = centre + Vec3(0, 0, distance);
  c.view_up = Vec3::UnitY();
  c.view_angle_deg = view_angle_deg;
  return c;
}

namespace {
// The coordinate key of a landmark entry without "vertex", or nullptr.
const char* PositionKey(const nlohmann::json& entry) {
  for (const char* key : {"position", "position_hint"}) {
    if (entry.contains(key) && entry[key].is_array() && entry[key].size() == 3) {
      return key;
    }
  }
  return nullptr;
}
}  // namespace

std::vector<Landmark> ReadLandmarks(const std::filesystem::path& path,
                                    const Vertices& rest_positions) {
  const std::string text = ReadFileToString(path);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw IoError(path.string() + ": invalid JSON at byte " +
                  std::to_string(e.byte) + ": " + e.what());
  }
  if (!json.is_object() || !json.contains("landmarks") ||
      !json["landmarks"].is_array()) {
    throw IoError(path.string() + ": expected {\"landmarks\": [...]}");
  }
  std::vector<Landmark> out;
  const int nv = static_cast<int>(rest_positions.rows());
  int index = 0;
  for (const auto& entry : json["landmarks"]) {
    const std::string where =
        path.string() + ": landmark " + std::to_string(index++);
    if (!entry.is_object() || !entry.contains("name") ||
        !entry["name"].is_string() || entry["name"].get<std::string>().empty()) {
      throw IoError(where + ": needs a non-empty \"name\"");
    }
    Landmark l;
    l.name = entry["name"].get<std::string>();
    if (entry.contains("vertex")) {
      if (!entry["vertex"].is_number_integer()) {
        throw IoError(where + " '" + l.name + "': \"vertex\" is not an integer");
      }
      const int v = entry["vertex"].get<int>();
      if (v < 0 || v >= nv) {
        throw IoError(where + " '" + l.name + "': vertex " + std::to_string(v) +
                      " outside [0, " + std::to_string(nv) + ")");
      }
      l.vertex = VertexId(v);
    } else if (const char* key = PositionKey(entry)) {
      // "position_hint" is what clone's WriteLandmarks adds beside a
      // face + barycentric entry: the nearest vertex is close enough here.
      const auto& xyz = entry[key];
      if (!xyz[0].is_number() || !xyz[1].is_number() || !xyz[2].is_number()) {
        throw IoError(where + " '" + l.name + "': \"" + key +
                      "\" must hold three numbers");
      }
      const Vec3 p(xyz[0].get<double>(), xyz[1].get<double>(),
                   xyz[2].get<double>());
      Eigen::Index best = 0;
      (rest_positions.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(
          &best);
      l.vertex = VertexId(static_cast<int>(best));
    } else {
      throw IoError(where + " '" + l.name +
                    "': needs \"vertex\", \"position\" or "
                    "\"position_hint\" [x, y, z]");
    }
    l.position = rest_positions.row(l.vertex.value()).transpose();
    out.push_back(std::move(l));
  }
  return out;
}

void WriteLandmarks(const std::filesystem::path& path,
                    const std::vector<Landmark>& landmarks) {
  nlohmann::json list = nlohmann::json::array();
  for (const Landmark& l : landmarks) {
    list.push_back({{"name", l.name},
                    {"vertex", l.vertex.value()},
                    {"position", {l.position.x(), l.position.y(),
                                  l.position.z()}}});
  }
  const nlohmann::json json = {{"landmarks", list}};
  WriteFileAtomically(
      path, [&](std::ostream& os) { os << json.dump(2) << "\n"; },
      /*binary=*/false);
}

}  // namespace exclone::viewer
