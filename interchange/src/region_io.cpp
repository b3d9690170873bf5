// Landmark and region JSON files for the expression controls.
#include "exclone/interchange/region_io.h"

#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"

#include <nlohmann/json.hpp>

namespace exclone::interchange {
namespace {

nlohmann::json Parse(const std::filesystem::path& path) {
  try {
    return nlohmann::json::parse(ReadFileToString(path));
  } catch (const nlohmann::json::exception& e) {
    throw IoError(path.string() + ": bad JSON: " + e.what());
  }
}

Vec3 ToVec3(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() ||
      !j[1].is_number() || !j[2].is_number()) {
    throw IoError(where + ": expected [x, y, z]");
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

controls::LandmarkMap ReadLandmarksJson(const std::filesystem::path& path) {
  const nlohmann::json j = Parse(path);
  controls::LandmarkMap out;
  if (j.is_object() && j.contains("landmarks") && j["landmarks"].is_array()) {
    for (const auto& l : j["landmarks"]) {
      if (!l.is_object() || !l.contains("name") || !l["name"].is_string() ||
          !l.contains("position")) {
        throw IoError(path.string() +
                      ": every landmark needs a name and a position");
      }
      const std::string name = l["name"];
      out[name] = ToVec3(l["position"], path.string() + ": landmark " + name);
    }
  } else if (j.is_object()) {
    for (const auto& [name, value] : j.items()) {
      out[name] = ToVec3(value, path.string() + ": landmark " + name);
    }
  } else {
    throw IoError(path.string() + ": expected a JSON object of landmarks");
  }
  return out;
}

std::vector<controls::Region> ReadRegionsJson(const std::filesystem::path& path,
                                              int num_vertices) {
  const nlohmann::json j = Parse(path);
  if (!j.is_object() || !j.contains("regions") || !j["regions"].is_object()) {
    throw IoError(path.string() + ": expected {\"regions\": {...}}");
  }
  std::vector<controls::Region> out;
  for (const auto& [name, r] : j["regions"].items()) {
    const std::string where = path.string() + ": region '" + name + "'";
    if (r.is_object() && r.contains("vertices") && r["vertices"].is_array()) {
      std::vector<int> ids;
      for (const auto& v : r["vertices"]) {
        if (!v.is_number_integer()) throw IoError(where + ": bad vertex index");
        ids.push_back(v.get<int>());
      }
      try {
        out.push_back(controls::RegionFromVertexGroup(name, num_vertices, ids));
      } catch (const InvalidInputError& e) {
        throw IoError(path.string() + ": " + e.what());
      }
    } else if (r.is_object() && r.contains("weights") &&
               r["weights"].is_array()) {
      const auto& w = r["weights"];
      if (int(w.size()) != num_vertices) {
        throw IoError(where + ": " + std::to_string(w.size()) +
                      " weights for " + std::to_string(num_vertices) +
                      " vertices");
      }
      controls::Region region{name, Eigen::VectorXd(num_vertices)};
      for (int v = 0; v < num_vertices; ++v) {
        if (!w[v].is_number() || !(w[v].get<double>() >= 0) ||
            !(w[v].get<double>() <= 1)) {
          throw IoError(where + ": weight " + std::to_string(v) +
                        " is not a number in [0, 1]");
        }
        region.weights[v] = w[v].get<double>();
      }
      out.push_back(std::move(region));
    } else {
      throw IoError(where + ": needs \"vertices\" or \"weights\"");
    }
  }
  return out;
}

}  // namespace exclone::interchange
