// MeshTopology: the connectivity of a polygon mesh, kept apart from the
// vertex positions of any one frame (geometry-central's SurfaceMesh vs
// VertexPositionGeometry): one topology serves a neutral mesh, its
// blendshapes and every frame of an animation.
//
// Polygons are kept as read (triangles, quads, n-gons) in the order of the
// file; vertex i is the i-th `v` line of an OBJ. A fan triangulation of every
// polygon (vertex 0 of the polygon to each further edge) is built once for
// geometry queries and remembers which polygon each triangle came from.
//
// Orientation: polygons list their vertices counter-clockwise seen from
// outside (the OBJ convention); nothing here depends on positions.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "exclone/core/types.h"

namespace exclone {

/// A read-only view of consecutive ints (a row of a CSR table).
class IndexRange {
 public:
  IndexRange(const int* begin, const int* end) : begin_(begin), end_(end) {}
  const int* begin() const { return begin_; }
  const int* end() const { return end_; }
  std::size_t size() const { return static_cast<std::size_t>(end_ - begin_); }
  bool empty() const { return begin_ == end_; }
  int operator[](std::size_t i) const { return begin_[i]; }

 private:
  const int* begin_;
  const int* end_;
};

/// An undirected edge (v0 < v1) with the polygons on either side.
struct Edge {
  int v0 = -1;
  int v1 = -1;
  int num_faces = 0;  ///< 1: boundary, 2: interior, >2: non-manifold
};

class MeshTopology {
 public:
  MeshTopology() = default;

  /// Builds a topology from polygons in CSR form: polygon f has the vertex
  /// indices indices[offsets[f] .. offsets[f+1]).
  /// \pre offsets.front() == 0, offsets.back() == indices.size().
  /// \throws InvalidInputError if a polygon has fewer than 3 vertices, an
  ///         index is outside [0, num_vertices) or a polygon repeats a vertex.
  MeshTopology(int num_vertices, std::vector<int> offsets,
               std::vector<int> indices);

  /// Convenience: each inner vector is one polygon.
  static MeshTopology FromPolygons(int num_vertices,
                                   const std::vector<std::vector<int>>& polys);
  /// Convenience: #F×3 triangles.
  static MeshTopology FromTriangles(int num_vertices, const Triangles& tris);

  int num_vertices() const { return num_vertices_; }
  int num_faces() const { return static_cast<int>(offsets_.size()) - 1; }
  int num_triangles() const { return static_cast<int>(triangles_.rows()); }
  bool empty() const { return num_faces() <= 0; }

  /// Vertex indices of polygon f, counter-clockwise from outside.
  IndexRange FaceVertices(FaceId f) const {
    return {indices_.data() + offsets_[f.value()],
            indices_.data() + offsets_[f.value() + 1]};
  }
  int FaceSize(FaceId f) const {
    return offsets_[f.value() + 1] - offsets_[f.value()];
  }
  /// True if every polygon is a triangle.
  bool IsTriangleMesh() const { return num_triangles() == num_faces(); }

  /// #T×3 fan triangulation of all polygons (T = Σ (size − 2)).
  const Triangles& triangles() const { return triangles_; }
  /// The polygon triangle t came from.
  FaceId TriangleFace(TriangleId t) const {
    return FaceId(triangle_face_[t.value()]);
  }
  /// The first triangle of polygon f (its triangles are consecutive).
  TriangleId FaceFirstTriangle(FaceId f) const {
    return TriangleId(offsets_[f.value()] - 2 * f.value());
  }

  /// Vertices sharing an edge with v (its one ring), in no particular order.
  IndexRange VertexNeighbors(VertexId v) const {
    return Row(vv_offsets_, vv_indices_, v.value());
  }
  /// Polygons that contain v.
  IndexRange VertexFaces(VertexId v) const {
    return Row(vf_offsets_, vf_indices_, v.value());
  }
  /// Every undirected edge once, sorted by (v0, v1).
  const std::vector<Edge>& edges() const { return edges_; }
  /// Index into edges() of the edge {a, b}, or -1.
  int FindEdge(int a, int b) const;
  /// True if {a, b} is an edge of exactly one polygon (a fan diagonal is
  /// not an edge).
  bool IsBoundaryEdge(int a, int b) const {
    const int e = FindEdge(a, b);
    return e >= 0 && edges_[static_cast<std::size_t>(e)].num_faces == 1;
  }
  /// 1 for every vertex on a boundary edge, else 0 (#V).
  std::vector<char> BoundaryVertexMask() const;

  /// Boundary loops (edges with one polygon), each ordered along the
  /// boundary in the direction of its polygons' edges. Loops that cannot be
  /// followed (non-manifold boundaries) are returned as far as they go.
  std::vector<std::vector<VertexId>> BoundaryLoops() const;

  /// Connected components through polygons: one label per vertex (isolated
  /// vertices get their own label); returns the number of components.
  int ConnectedComponents(std::vector<int>* vertex_component) const;

  /// Vertices used by no polygon.
  std::vector<VertexId> IsolatedVertices() const;

 private:
  static IndexRange Row(const std::vector<int>& off, const std::vector<int>& idx,
                        int i) {
    return {idx.data() + off[i], idx.data() + off[i + 1]};
  }
  void BuildDerived();

  int num_vertices_ = 0;
  std::vector<int> offsets_{0};
  std::vector<int> indices_;
  Triangles triangles_;
  std::vector<int> triangle_face_;
  std::vector<int> vv_offsets_{0}, vv_indices_;
  std::vector<int> vf_offsets_{0}, vf_indices_;
  std::vector<Edge> edges_;
};

/// A mesh: topology plus one set of vertex positions (#V×3, mesh units).
struct Mesh {
  MeshTopology topology;
  Vertices positions;

  int num_vertices() const { return static_cast<int>(positions.rows()); }
  int num_faces() const { return topology.num_faces(); }
};

/// A point on a triangle of a mesh's triangulation: position =
/// b0·p[tri(0)] + b1·p[tri(1)] + b2·p[tri(2)], b summing to 1.
struct SurfacePoint {
  TriangleId triangle;
  Vec3 barycentric = Vec3::Zero();
};

/// Evaluates a surface point on the given positions.
Vec3 Evaluate(const MeshTopology& topology, const Vertices& positions,
              const SurfacePoint& point);

/// The same polygons wound the other way (normals flipped), each keeping
/// its first corner: (v0, v1, …, v_{n−1}) → (v0, v_{n−1}, …, v1). Its fan
/// triangulation has the same triangles, polygon by polygon, with two
/// corners swapped and in reverse order within the polygon, so surface
/// points carry over exactly (ReversedWindingPoint). Same vertices.
MeshTopology ReversedWinding(const MeshTopology& topology);

/// `point` of `topology` as the same surface point of
/// ReversedWinding(topology); the map is its own inverse.
/// \pre point.triangle is a triangle of topology.
SurfacePoint ReversedWindingPoint(const MeshTopology& topology,
                                  const SurfacePoint& point);

}  // namespace exclone
