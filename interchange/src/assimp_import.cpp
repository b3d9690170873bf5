// Mesh + morph target import through Assimp with vertex identity kept (see
// import.h): no post-processing steps, per-corner splits detected and only
// undone on request.
#include "exclone/core/errors.h"
#include "exclone/core/log.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/import.h"

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <assimp/mesh.h>
#include <assimp/scene.h>
#include <cctype>
#include <map>
#include <sstream>

namespace exclone::interchange {
namespace {

std::string LowerExtension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return e;
}

// Welds vertices whose position and every morph position are exactly
// equal; returns old → new indices.
std::vector<int> WeldExact(const Vertices& positions,
                           const std::vector<Vertices>& morphs,
                           int* count) {
  std::map<std::vector<double>, int> seen;
  std::vector<int> remap(positions.rows());
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    std::vector<double> key = {positions(v, 0), positions(v, 1),
                               positions(v, 2)};
    for (const auto& m : morphs) {
      key.insert(key.end(), {m(v, 0), m(v, 1), m(v, 2)});
    }
    const auto it = seen.emplace(std::move(key), int(seen.size())).first;
    remap[v] = it->second;
  }
  *count = static_cast<int>(seen.size());
  return remap;
}

}  // namespace

bool HaveAssimp() { return true; }

ImportedMesh ImportMesh(const std::filesystem::path& path,
                        const ImportOptions& options) {
  const std::string ext = LowerExtension(path);
  ImportedMesh out;
  if (options.prefer_core_readers && (ext == ".obj" || ext == ".ply")) {
    out.mesh = ReadMesh(path);
    out.summary.reader = ext == ".obj" ? "core-obj" : "core-ply";
    out.summary.num_meshes = 1;
    out.summary.file_vertices = out.summary.num_vertices =
        out.mesh.num_vertices();
    return out;
  }
  if (!std::filesystem::exists(path)) {
    throw IoError(path.string() + ": no such file");
  }
  Assimp::Importer importer;
  // No post-processing flags: every one that touches vertices
  // (JoinIdenticalVertices, Triangulate's degenerate removal, GenNormals,
  // SplitLargeMeshes, ...) could change the vertex count or order.
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  if (!scene || !scene->mRootNode) {
    throw IoError(path.string() +
                  ": Assimp cannot read it: " + importer.GetErrorString());
  }
  if (scene->mNumMeshes == 0) throw IoError(path.string() + ": holds no mesh");
  out.summary.reader = "assimp";
  out.summary.num_meshes = static_cast<int>(scene->mNumMeshes);

  int total = 0;
  std::vector<std::string> names;  // morph names in first-seen order
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    total += static_cast<int>(mesh->mNumVertices);
    for (unsigned a = 0; a < mesh->mNumAnimMeshes; ++a) {
      std::string n = mesh->mAnimMeshes[a]->mName.C_Str();
      if (n.empty()) n = "target_" + std::to_string(a);
      if (std::find(names.begin(), names.end(), n) == names.end())
        names.push_back(n);
    }
  }
  Vertices positions(total, 3);
  std::vector<Vertices> morphs(names.size(), Vertices());
  for (auto& mp : morphs) mp.resize(total, 3);
  std::vector<std::vector<int>> polys;
  std::vector<int> corner_uses(total, 0);
  int base = 0, corners = 0, skipped = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const int n = static_cast<int>(mesh->mNumVertices);
    for (int v = 0; v < n; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      positions.row(base + v) << p.x, p.y, p.z;
    }
    for (size_t i = 0; i < names.size(); ++i) {
      morphs[i].middleRows(base, n) = positions.middleRows(base, n);
    }
    for (unsigned a = 0; a < mesh->mNumAnimMeshes; ++a) {
      const aiAnimMesh* am = mesh->mAnimMeshes[a];
      std::string nm = am->mName.C_Str();
      if (nm.empty()) nm = "target_" + std::to_string(a);
      const size_t i =
          std::find(names.begin(), names.end(), nm) - names.begin();
      if (!am->mVertices || int(am->mNumVertices) != n) continue;
      // aiAnimMesh holds absolute positions of the target.
      for (int v = 0; v < n; ++v) {
        const aiVector3D& p = am->mVertices[v];
        morphs[i].row(base + v) << p.x, p.y, p.z;
      }
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices < 3) {  // points and lines
        ++skipped;
        continue;
      }
      std::vector<int> poly(face.mIndices, face.mIndices + face.mNumIndices);
      for (int& i : poly) {
        i += base;
        ++corner_uses[i];
      }
      corners += static_cast<int>(poly.size());
      polys.push_back(std::move(poly));
    }
    base += n;
  }
  if (!positions.allFinite()) {
    throw IoError(path.string() + ": non-finite vertex position");
  }
  out.summary.file_vertices = total;
  if (skipped) {
    out.summary.notes.push_back(std::to_string(skipped) +
                                " point/line primitives skipped");
  }
  if (polys.size() > 1 && corners == total &&
      std::all_of(corner_uses.begin(), corner_uses.end(),
                  [](int u) { return u == 1; })) {
    out.summary.split_per_corner = true;
    out.summary.notes.push_back(
        "the importer stored one vertex per face corner (" +
        std::to_string(total) + " vertices for " +
        std::to_string(polys.size()) + " faces)");
  }
  if (out.summary.split_per_corner && options.weld_split_corners) {
    int count = 0;
    const std::vector<int> remap = WeldExact(positions, morphs, &count);
    Vertices welded(count, 3);
    std::vector<Vertices> wm(morphs.size(), Vertices(count, 3));
    for (int v = 0; v < total; ++v) {
      welded.row(remap[v]) = positions.row(v);
      for (size_t i = 0; i < morphs.size(); ++i)
        wm[i].row(remap[v]) = morphs[i].row(v);
    }
    for (auto& poly : polys)
      for (int& i : poly) i = remap[i];
    // A face whose corners weld together (degenerate) cannot be kept.
    polys.erase(std::remove_if(polys.begin(), polys.end(),
                               [](std::vector<int> p) {
                                 std::sort(p.begin(), p.end());
                                 return std::adjacent_find(p.begin(),
                                                           p.end()) != p.end();
                               }),
                polys.end());
    positions = std::move(welded);
    morphs = std::move(wm);
    out.summary.welded = true;
    out.summary.notes.push_back(
        "welded by exact position: " + std::to_string(total) + " -> " +
        std::to_string(count) + " vertices");
  }
  out.mesh.topology =
      MeshTopology::FromPolygons(static_cast<int>(positions.rows()), polys);
  out.mesh.positions = positions;
  out.summary.num_vertices = static_cast<int>(positions.rows());
  for (size_t i = 0; i < names.size(); ++i) {
    out.blendshapes.names.push_back(names[i]);
    out.blendshapes.deltas.push_back(morphs[i] - positions);
  }
  out.summary.num_blendshapes = out.blendshapes.size();
  for (const auto& note : out.summary.notes) {
    LogInfo(path.string(), ": ", note);
  }
  return out;
}

}  // namespace exclone::interchange
