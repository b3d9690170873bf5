// Mesh files: OBJ and PLY, read and written with vertex identity kept: the
// i-th vertex of the file is VertexId(i), always (no welding, no splitting at
// UV seams). Every error names the file and, for text formats, the line.
// Writers are atomic (see atomic_file.h).
#pragma once

#include <filesystem>
#include <istream>
#include <string>

#include "exclone/core/mesh_topology.h"

namespace exclone {

/// Reads an OBJ: `v` (x y z [w], optional trailing colours ignored), `vt`,
/// `vn` (read and discarded), `f` with `v`, `v/vt`, `v//vn`, `v/vt/vn`
/// corners, negative (relative) indices, polygons of any size; comments,
/// `o`/`g`/`s`/`usemtl`/`mtllib` and unknown statements are ignored; `\`
/// line continuations are honoured (errors name the line the statement
/// starts on). Positive indices may refer to vertices defined later in the
/// file. A file with `v` lines and no faces gives a Mesh whose topology has
/// the vertices and no faces (topology.empty()).
/// \throws IoError "<file>:<line>: <problem>" on malformed lines, indices out
///         of range (also `vt`/`vn` indices), index 0, faces with fewer than
///         3 corners or a repeated vertex, non-finite coordinates, or an
///         unreadable file.
Mesh ReadObj(const std::filesystem::path& path);
/// Same from a stream; `name` is used in error messages.
Mesh ReadObj(std::istream& in, const std::string& name);

/// Reads only the `v` lines of an OBJ (#V×3), row i = the i-th `v` line:
/// blendshape files that hold positions for an existing topology. Every
/// other statement (including `f`) is skipped unchecked.
/// \param expected_vertices if ≥ 0, the count the file must have.
/// \throws IoError naming the file if the count differs or a line is bad.
Vertices ReadObjPositions(const std::filesystem::path& path,
                          int expected_vertices = -1);

struct ObjWriteOptions {
  /// Significant digits of coordinates; ≤ 0 writes the shortest text that
  /// reads back to exactly the same double.
  int precision = 7;
  bool write_faces = true;    ///< false: `v` lines only (blendshape style)
  std::string header;         ///< written as `# ` comment lines first
};
/// Writes positions and polygons (1-based indices) atomically.
/// \pre positions has topology.num_vertices() rows (or topology is empty).
/// \throws InvalidInputError if the sizes differ or a coordinate is not
///         finite (no file is left behind); IoError if writing fails.
void WriteObj(const std::filesystem::path& path, const MeshTopology& topology,
              const Vertices& positions, const ObjWriteOptions& options = {});
inline void WriteObj(const std::filesystem::path& path, const Mesh& mesh,
                     const ObjWriteOptions& options = {}) {
  WriteObj(path, mesh.topology, mesh.positions, options);
}

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

/// Reads a PLY (ascii, binary_little_endian, binary_big_endian): the vertex
/// element's x, y, z (any numeric type; other properties skipped) and the
/// face element's vertex_indices / vertex_index list (any list and index
/// types; other properties and elements skipped).
/// Header counts are checked against the bytes that follow before anything
/// is allocated.
/// \throws IoError naming the file and the header line, or the body line
///         (ascii) / byte offset (binary) and element row, on malformed or
///         truncated files, indices out of range, faces with fewer than 3
///         vertices or a repeated vertex, non-finite coordinates.
Mesh ReadPly(const std::filesystem::path& path);
/// Same from a (binary-mode) stream; `name` is used in error messages.
Mesh ReadPly(std::istream& in, const std::string& name);

/// Writes x, y, z as float (or double with `double_precision`) and faces as
/// `list uchar int vertex_indices`, atomically. ASCII numbers are written
/// with the shortest text that reads back to the same float/double.
/// \throws InvalidInputError if positions and topology sizes differ, a face
///         has more than 255 vertices, or a coordinate is not finite (as
///         float, without `double_precision`).
void WritePly(const std::filesystem::path& path, const Mesh& mesh,
              PlyFormat format = PlyFormat::kBinaryLittleEndian,
              bool double_precision = false);

/// ReadObj or ReadPly by extension (case-insensitive).
/// \throws IoError for other extensions.
Mesh ReadMesh(const std::filesystem::path& path);
/// WriteObj (default options) or WritePly (binary little endian, float) by
/// extension. \throws IoError for other extensions.
void WriteMesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace exclone
