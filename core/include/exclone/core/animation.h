// Dense vertex animations and blendshape sets, and their files:
// PC2 point caches (Blender's Mesh Cache modifier), OBJ sequences, and
// folders of blendshape OBJs in the neutral's vertex order (ICT layout).
//
// Units: the mesh's own (centimetres for ICT and the built-in heads).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/mesh_topology.h"

namespace exclone {

/// #frames of #V×3 positions, stored as float like the PC2 files
/// (row f = x0 y0 z0 x1 ... of frame f).
struct Animation {
  using FrameMatrix =
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  double frame_rate = 30.0;  ///< frames per second
  double start_frame = 0.0;  ///< number of frame 0 (PC2 start frame)
  FrameMatrix frames;        ///< #frames×(3·#V)

  int num_frames() const { return static_cast<int>(frames.rows()); }
  int num_vertices() const { return static_cast<int>(frames.cols() / 3); }
  /// Allocates #frames×#V, zero.
  void Resize(int num_frames, int num_vertices);
  /// Frame f as #V×3 doubles.
  Vertices Frame(int f) const;
  /// Sets frame f from #V×3 positions. \pre positions.rows() == num_vertices()
  void SetFrame(int f, const Vertices& positions);
};

/// Reads a PC2 file ("POINTCACHE2\0", version 1, #points, start frame,
/// sample rate, #samples, then float32 xyz little-endian).
/// \param frame_rate frames per second to record (PC2 does not store it).
/// \throws IoError naming the file if the header is wrong, counts are
///         negative or larger than the file, or the data is truncated.
Animation ReadPc2(const std::filesystem::path& path, double frame_rate = 30.0);
/// Writes a PC2 file atomically (sample rate 1 frame per sample).
void WritePc2(const std::filesystem::path& path, const Animation& animation);

/// Writes frame f of the animation as <folder>/<prefix><f, 4 digits>.obj
/// with the given topology's faces, each atomically.
void WriteObjSequence(const std::filesystem::path& folder,
                      const std::string& prefix, const MeshTopology& topology,
                      const Animation& animation);

/// Named per-vertex displacements from a neutral: blendshape i moves vertex
/// v by deltas[i].row(v) (mesh units).
struct BlendshapeSet {
  std::vector<std::string> names;  ///< e.g. "jawOpen" (file stem)
  std::vector<Vertices> deltas;    ///< each #V×3

  int size() const { return static_cast<int>(names.size()); }
  /// Index of the named shape or -1.
  int Find(const std::string& name) const;
  /// neutral + Σ weights[i]·deltas[i]. \pre weights.size() == size()
  Vertices Combine(const Vertices& neutral,
                   const std::vector<double>& weights) const;
};

/// Reads every *.obj in `folder` (sorted by name) as positions in the
/// neutral's vertex order; names are the file stems.
/// \throws IoError naming the file whose vertex count differs from the
///         neutral's or that is malformed; InvalidInputError if the folder
///         holds no OBJ.
BlendshapeSet ReadBlendshapeFolder(const std::filesystem::path& folder,
                                   const Vertices& neutral);

/// Writes <folder>/<name>.obj = neutral + delta, with the topology's faces.
void WriteBlendshapeFolder(const std::filesystem::path& folder,
                           const MeshTopology& topology, const Vertices& neutral,
                           const BlendshapeSet& shapes);

}  // namespace exclone
