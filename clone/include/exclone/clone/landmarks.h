// Landmark files: named points on a mesh that seed the correspondence
// between a source and a target face (Noh & Neumann 2001, §2.1: "a small set
// of initial correspondences").
//
// File format (JSON, UTF-8). One object with a "landmarks" array; each entry
// has a "name" and at least one of three ways to say where it is:
//
//   {"landmarks": [
//     {"name": "nose_tip", "vertex": 123},
//     {"name": "chin",     "position": [0.1, -9.8, 8.2]},
//     {"name": "lip_mid",  "face": 42, "barycentric": [0.2, 0.3, 0.5]}
//   ]}
//
//  - "vertex": 0-based vertex index (the i-th `v` line of an OBJ);
//  - "position": x, y, z in mesh units; it is snapped to the closest point of
//    the mesh surface;
//  - "face" + "barycentric": a point on triangle "face" of the mesh's
//    triangulation (MeshTopology::triangles(): every polygon fanned from its
//    first vertex, polygons in file order), with barycentric weights of that
//    triangle's three vertices (they are renormalised to sum to 1).
// Other keys (in entries or at the top level) are allowed and ignored. When
// an entry holds several forms, the most exact is used: "vertex", then
// "face"+"barycentric", then "position".
// Names must be unique and non-empty within a file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

namespace exclone::clone {

/// A named point on a mesh surface.
struct Landmark {
  std::string name;
  SurfacePoint point;  ///< where it lies on the triangulation
  Vec3 position = Vec3::Zero();  ///< the surface point's position (mesh units)
  int vertex = -1;  ///< the vertex it was given as, or -1
};

/// All landmarks of one mesh, in file order.
struct LandmarkSet {
  std::vector<Landmark> landmarks;

  int size() const { return static_cast<int>(landmarks.size()); }
  /// Index of the named landmark or -1.
  int Find(const std::string& name) const;
};

/// Parses landmark JSON text and places every landmark on `mesh` ("position"
/// entries snap to the closest point of its largest connected part, the
/// skin of a head with eyeballs or teeth).
/// \param name the file name used in error messages.
/// \throws IoError "<name>: ..." for malformed JSON or entries (naming the
///         entry index and landmark), InvalidInputError for vertex/face
///         indices outside the mesh, non-finite numbers or duplicate names.
LandmarkSet ParseLandmarks(const std::string& json_text,
                           const std::string& name, const Mesh& mesh);
/// Reads a landmark file (see the format above).
LandmarkSet ReadLandmarks(const std::filesystem::path& path, const Mesh& mesh);

/// Writes a landmark file atomically: an entry with "vertex" for landmarks
/// given as vertices, else "face" + "barycentric", and always "position"
/// (x, y, z, mesh units) for readers that only want coordinates
/// (ReadLandmarks uses the more exact vertex / face form when present).
void WriteLandmarks(const std::filesystem::path& path,
                    const LandmarkSet& landmarks);

/// Landmarks of a mesh given as vertex ids, named "v<id>" unless names are
/// given (same length as ids).
LandmarkSet LandmarksFromVertices(const Mesh& mesh, const std::vector<int>& ids,
                                  const std::vector<std::string>& names = {});

/// Corresponding landmark positions of a source and a target, matched by
/// name, in the source file's order.
struct LandmarkPairs {
  std::vector<std::string> names;
  Vertices source;  ///< #n×3, source mesh units
  Vertices target;  ///< #n×3, target mesh units
};

/// Matches source and target landmarks by name.
/// \throws InvalidInputError listing, by name, the landmarks present in only
///         one of the two sets (up to 20 of each).
LandmarkPairs MatchLandmarks(const LandmarkSet& source,
                             const LandmarkSet& target);

}  // namespace exclone::clone
