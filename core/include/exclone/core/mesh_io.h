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
/// line continuations are honoured. A file with `v` lines and no faces gives
/// a Mesh with an empty topology (positions only).
/// \throws IoError "<file>:<line>: <problem>" on malformed lines, indices out
///         of range, non-finite coordinates or an unreadable file.
Mesh ReadObj(const std::filesystem::path& path);
/// Same from a stream; `name` is used in error messages.
Mesh ReadObj(std::istream& in, const std::string& name);

/// Reads only the `v` lines of an OBJ (#V×3): blendshape files that hold
/// positions for an existing topology.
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
/// \throws IoError naming the file and the header line or element on error.
Mesh ReadPly(const std::filesystem::path& path);

/// Writes x, y, z as float (or double with `double_precision`) and faces as
/// `list uchar int vertex_indices`, atomically.
void WritePly(const std::filesystem::path& path, const Mesh& mesh,
              PlyFormat format = PlyFormat::kBinaryLittleEndian,
              bool double_precision = false);

/// ReadObj or ReadPly by extension (case-insensitive).
/// \throws IoError for other extensions.
Mesh ReadMesh(const std::filesystem::path& path);
/// WriteObj or WritePly by extension.
void WriteMesh(const std::filesystem::path& path, const Mesh& mesh);

}  // namespace exclone
