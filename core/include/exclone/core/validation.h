// Mesh validation: the defects that break cloning and solving, each listed
// so a report can say exactly what is wrong and where.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "exclone/core/mesh_topology.h"

namespace exclone {

struct ValidationOptions {
  /// A polygon whose area is below this fraction of the mean polygon area is
  /// degenerate (zero area).
  double min_relative_area = 1e-10;
  /// A polygon with an edge shorter than this fraction of its longest edge
  /// is degenerate (the paper's "one very short edge"; its landmark search
  /// skips such triangles).
  double min_edge_ratio = 1e-3;
  /// Vertices closer than this (mesh units) are duplicates.
  double duplicate_tolerance = 1e-6;
};

struct ValidationReport {
  int num_vertices = 0;
  int num_faces = 0;
  int num_triangles = 0;
  int num_components = 0;
  int num_boundary_loops = 0;
  std::vector<std::pair<int, int>> non_manifold_edges;  ///< > 2 polygons
  std::vector<int> non_manifold_vertices;  ///< fan of polygons not one disc
  std::vector<int> degenerate_faces;       ///< zero area
  std::vector<int> short_edge_faces;       ///< one edge ≪ the others
  std::vector<std::vector<VertexId>> duplicate_vertex_groups;
  /// Interior edges whose two polygons traverse them in the same direction.
  std::vector<std::pair<int, int>> inconsistent_orientation_edges;
  std::vector<int> isolated_vertices;
  std::vector<int> non_finite_vertices;  ///< NaN or Inf coordinates
  /// Fraction of area facing away from the centroid (see geometry.h).
  double outward_fraction = 1.0;

  /// No defect that breaks cloning: manifold, finite, consistently oriented,
  /// no degenerate polygon. Duplicate vertices (lip contact lines) and
  /// isolated vertices are reported but allowed.
  bool IsValid() const;
  /// True if the surface seems oriented inward (outward_fraction < 0.5).
  bool SeemsInward() const { return outward_fraction < 0.5; }
  /// Several lines, one per defect kind, with counts and first examples.
  std::string Summary() const;
};

/// Checks a mesh for every defect in ValidationReport. Never throws on bad
/// data: reporting it is its purpose.
ValidationReport ValidateMesh(const MeshTopology& topology,
                              const Vertices& positions,
                              const ValidationOptions& options = {});

}  // namespace exclone
