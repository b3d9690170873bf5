// MarkerMap: how the markers of a recording sit on the source face, and what
// each is for. Made by BindMarkers (binding.h) or by hand, stored as JSON,
// read by MarkerFitSolver (marker_fit.h) and `exclone solve`.
//
// JSON layout (version 1; lengths of `mesh` in mesh units, capture in mm):
//
//   {
//     "format": "exclone-marker-map", "version": 1,
//     "mesh": {"num_vertices": 11248, "num_triangles": 22288,
//              "bbox_min": [x, y, z], "bbox_max": [x, y, z]},   // optional
//     "source_from_capture": {"scale": 0.1, "rotation": [w, x, y, z],
//                             "translation": [x, y, z]},        // optional
//     "neutral_frame": 0,                                        // optional
//     "capture_mm_per_unit": 1000,                 // optional, default 1
//     "markers": [
//       {"label": "root-1", "role": "rigid", "vertex": 123},
//       {"label": "lip_up", "role": "upper_lip", "weight": 2.0,
//        "triangle": 4711, "barycentric": [0.2, 0.3, 0.5]},
//       {"label": "spare", "role": "ignore"}
//     ]
//   }
//
// A binding is either a vertex (`vertex`) or a surface point (`triangle` of
// the mesh's fan triangulation, MeshTopology::triangles(), + `barycentric`,
// summing to 1). `ignore` markers need no binding. `weight` (default 1,
// ≥ 0) scales a marker's data term. `mesh` records the mesh the map was made
// for, so a map bound to another mesh is refused (CheckAgainstMesh).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "exclone/core/mesh_topology.h"
#include "exclone/core/transform.h"
#include "exclone/core/types.h"

namespace exclone::solve {

/// What a marker is used for.
enum class MarkerRole {
  kRigid,     ///< on the skull or a head rig: head stabilisation only
  kFace,      ///< skin marker driving the face
  kUpperLip,  ///< skin marker on the upper lip (drives the face)
  kLowerLip,  ///< skin marker on the lower lip (drives the face)
  kIgnore,    ///< not used
};

/// "rigid", "face", "upper_lip", "lower_lip", "ignore".
const char* ToString(MarkerRole role);
/// Inverse of ToString; nullopt for any other string.
std::optional<MarkerRole> ParseMarkerRole(const std::string& text);
/// True for kFace, kUpperLip and kLowerLip (markers that drive the face).
inline bool DrivesFace(MarkerRole role) {
  return role == MarkerRole::kFace || role == MarkerRole::kUpperLip ||
         role == MarkerRole::kLowerLip;
}

/// Where a marker sits on the mesh: a vertex, or a point on a triangle.
struct MarkerBinding {
  enum class Kind { kNone, kVertex, kSurfacePoint };
  Kind kind = Kind::kNone;
  VertexId vertex;           ///< kVertex
  SurfacePoint surface;      ///< kSurfacePoint

  static MarkerBinding AtVertex(VertexId v);
  static MarkerBinding AtSurface(const SurfacePoint& p);
  bool is_bound() const { return kind != Kind::kNone; }
  /// The bound point on the given positions (mesh units).
  /// \pre is_bound() and the binding fits the topology.
  Vec3 Position(const MeshTopology& topology, const Vertices& positions) const;
  /// As a surface point (a vertex becomes a corner of one of its
  /// triangles). \pre is_bound(), the vertex is used by a triangle.
  SurfacePoint AsSurfacePoint(const MeshTopology& topology) const;
};

struct MarkerMapEntry {
  std::string label;
  MarkerRole role = MarkerRole::kFace;
  MarkerBinding binding;
  double weight = 1.0;  ///< ≥ 0, scales the marker's data term
};

/// Facts of the mesh a map was made for (to refuse maps of other meshes).
struct MeshSignature {
  int num_vertices = -1;   ///< -1: unknown (not checked)
  int num_triangles = -1;  ///< -1: unknown
  Vec3 bbox_min = Vec3::Zero();
  Vec3 bbox_max = Vec3::Zero();
  bool has_bbox = false;

  static MeshSignature Of(const MeshTopology& topology,
                          const Vertices& positions);
};

struct MarkerMap {
  std::vector<MarkerMapEntry> markers;
  MeshSignature mesh;
  /// Similarity mapping capture mm (neutral frame) to mesh units, if known.
  std::optional<Sim3> source_from_capture;
  /// Frame of the recording used as the neutral, if known (0-based).
  std::optional<int> neutral_frame;
  /// mm per unit of the recording's numbers (finite, > 0): 1 for a
  /// recording in mm as the readers deliver it; 1000 (10) when a file that
  /// says mm, or says nothing (CSV), holds metres (cm), as BindMarkers
  /// detects from the markers' spread. SolveTake multiplies the recording
  /// by it before anything else, so source_from_capture and every mm option
  /// apply to mm.
  double capture_mm_per_unit = 1.0;

  /// Index into markers of the label, or -1.
  int Find(const std::string& label) const;

  /// Validates labels (non-empty, unique), roles, weights (finite ≥ 0),
  /// bindings (present for non-ignored markers, barycentrics finite and
  /// summing to 1 within 1e-6). Returns false and fills `why` (naming the
  /// marker) on the first problem.
  bool Check(std::string* why = nullptr) const;

  /// Checks that the map fits this mesh: signature (vertex and triangle
  /// counts, and the bounding box within 1 % of its diagonal when both are
  /// known) and every binding's index in range.
  /// \throws InvalidInputError naming `map_name` and the marker or the
  ///         mismatching count ("map bound to another mesh").
  void CheckAgainstMesh(const MeshTopology& topology, const Vertices& positions,
                        const std::string& map_name = "marker map") const;
};

/// Reads a marker map JSON file.
/// \throws IoError "<file>: <problem>" for unreadable or malformed JSON;
///         "<file>: marker '<label>': <problem>" for a bad entry (unknown
///         role, missing or invalid binding, duplicate label, bad weight).
MarkerMap ReadMarkerMap(const std::filesystem::path& path);
/// Parses a marker map from JSON text (`name` is used in messages).
MarkerMap ParseMarkerMap(const std::string& text, const std::string& name);
/// Serialises to JSON text (pretty-printed, 2 spaces).
std::string MarkerMapToJson(const MarkerMap& map);
/// Writes a marker map atomically.
/// \throws InvalidInputError if map.Check() fails; IoError on write failure.
void WriteMarkerMap(const std::filesystem::path& path, const MarkerMap& map);

}  // namespace exclone::solve
