// Basic numeric types and strongly typed ids shared by every module.
//
// Conventions used throughout exclone (see README "Conventions"):
//  - lengths are in the unit of the input mesh (centimetres for the built-in
//    heads and ICT); marker data is in millimetres (MarkerSequence);
//  - faces are in a right-handed frame with +Y up, looking toward +Z, the
//    subject's left toward +X;
//  - matrices of points are #points×3, one point per row, row-major.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>

#include <Eigen/Core>

namespace exclone {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// #V×3 vertex positions, one vertex per row, row-major so a row is one
/// contiguous xyz triple (PC2 frames and OBJ rows map onto it directly).
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// #F×3 triangle vertex indices.
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

/// A strongly typed index: a VertexId cannot be passed where a FaceId or a
/// marker index is expected. Invalid ids hold -1.
template <typename Tag>
class StrongId {
 public:
  using value_type = std::int32_t;
  constexpr StrongId() = default;
  constexpr explicit StrongId(value_type v) : value_(v) {}
  constexpr value_type value() const { return value_; }
  constexpr bool is_valid() const { return value_ >= 0; }
  constexpr explicit operator bool() const { return is_valid(); }
  friend constexpr bool operator==(StrongId a, StrongId b) {
    return a.value_ == b.value_;
  }
  friend constexpr bool operator!=(StrongId a, StrongId b) {
    return a.value_ != b.value_;
  }
  friend constexpr bool operator<(StrongId a, StrongId b) {
    return a.value_ < b.value_;
  }

 private:
  value_type value_ = -1;
};

struct VertexTag {};
struct FaceTag {};
struct TriangleTag {};
struct MarkerTag {};

/// Index of a vertex in a mesh (the i-th `v` line of an OBJ is VertexId(i)).
using VertexId = StrongId<VertexTag>;
/// Index of a polygon of a mesh as read (quads and n-gons are kept).
using FaceId = StrongId<FaceTag>;
/// Index of a triangle of a mesh's triangulation (see MeshTopology).
using TriangleId = StrongId<TriangleTag>;
/// Index of a marker (column) in a MarkerSequence.
using MarkerId = StrongId<MarkerTag>;

}  // namespace exclone

template <typename Tag>
struct std::hash<exclone::StrongId<Tag>> {
  std::size_t operator()(exclone::StrongId<Tag> id) const noexcept {
    return std::hash<std::int32_t>()(id.value());
  }
};
