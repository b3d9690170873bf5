// exclone info MESH: counts, bounding box, boundary loops, duplicated-vertex
// groups and the validation report, as text or JSON.
#include <iostream>
#include <map>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "command_registry.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "exclone/core/validation.h"

namespace exclone::cli {
namespace {

nlohmann::json Vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json InfoJson(const std::string& path, const Mesh& mesh,
                        const ValidationReport& r) {
  nlohmann::json j;
  j["file"] = path;
  j["vertices"] = mesh.num_vertices();
  j["polygons"] = mesh.num_faces();
  j["triangles"] = mesh.topology.num_triangles();
  std::map<int, int> sizes;
  for (int f = 0; f < mesh.num_faces(); ++f)
    ++sizes[mesh.topology.FaceSize(FaceId(f))];
  for (auto [n, count] : sizes) j["polygon_sizes"][std::to_string(n)] = count;
  j["edges"] = mesh.topology.edges().size();
  const Box3 box = BoundingBox(mesh.positions);
  if (!box.isEmpty()) {
    j["bounding_box"] = {{"min", Vec(box.min())}, {"max", Vec(box.max())},
                         {"size", Vec(box.sizes())}};
  }
  j["components"] = r.num_components;
  auto& loops = j["boundary_loops"] = nlohmann::json::array();
  for (const auto& loop : mesh.topology.BoundaryLoops()) {
    nlohmann::json ids = nlohmann::json::array();
    for (VertexId v : loop) ids.push_back(v.value());
    loops.push_back({{"length", loop.size()}, {"vertices", ids}});
  }
  auto& dups = j["duplicate_vertex_groups"] = nlohmann::json::array();
  for (const auto& g : r.duplicate_vertex_groups) {
    nlohmann::json ids = nlohmann::json::array();
    for (VertexId v : g) ids.push_back(v.value());
    dups.push_back(ids);
  }
  auto pairs = [](const std::vector<std::pair<int, int>>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (auto [x, y] : v) a.push_back({x, y});
    return a;
  };
  j["validation"] = {
      {"valid", r.IsValid()},
      {"non_manifold_edges", pairs(r.non_manifold_edges)},
      {"non_manifold_vertices", r.non_manifold_vertices},
      {"degenerate_faces", r.degenerate_faces},
      {"short_edge_faces", r.short_edge_faces},
      {"inconsistent_orientation_edges",
       pairs(r.inconsistent_orientation_edges)},
      {"isolated_vertices", r.isolated_vertices},
      {"non_finite_vertices", r.non_finite_vertices},
      {"outward_fraction", r.outward_fraction},
      {"seems_inward", r.SeemsInward()}};
  return j;
}

void PrintText(const std::string& path, const Mesh& mesh,
               const ValidationReport& r) {
  std::cout << path << "\n";
  const Box3 box = BoundingBox(mesh.positions);
  if (!box.isEmpty()) {
    std::cout << "bounding box: min (" << box.min().transpose() << ")  max ("
              << box.max().transpose() << ")  size ("
              << box.sizes().transpose() << ")\n";
  }
  std::map<int, int> sizes;
  for (int f = 0; f < mesh.num_faces(); ++f)
    ++sizes[mesh.topology.FaceSize(FaceId(f))];
  std::cout << "polygon sizes:";
  for (auto [n, count] : sizes) std::cout << " " << count << "×" << n;
  std::cout << "\n";
  const auto loops = mesh.topology.BoundaryLoops();
  std::cout << "boundary loops: " << loops.size();
  if (!loops.empty()) {
    std::cout << " (lengths";
    for (const auto& l : loops) std::cout << " " << l.size();
    std::cout << ")";
  }
  std::cout << "\n";
  std::cout << r.Summary();
}

int RunInfo(int argc, char** argv) {
  CLI::App app(
      "Print a mesh's counts, bounding box, boundary loops, duplicated-vertex "
      "groups and validation report (non-manifold edges/vertices, degenerate "
      "polygons, orientation, isolated and non-finite vertices)");
  std::string path;
  bool json = false;
  app.add_option("MESH", path, "OBJ or PLY mesh")->required();
  app.add_flag("--json", json, "print JSON instead of text");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  const Mesh mesh = ReadMesh(path);
  const ValidationReport report = ValidateMesh(mesh.topology, mesh.positions);
  if (json) {
    std::cout << InfoJson(path, mesh, report).dump(2) << "\n";
  } else {
    PrintText(path, mesh, report);
  }
  return 0;
}

EXCLONE_REGISTER_COMMAND(
    "info", "print a mesh's counts, boundary loops and validation report",
    RunInfo);

}  // namespace
}  // namespace exclone::cli
