// Dense vertex animations and blendshape sets, and their files:
// PC2 point caches (Blender's Mesh Cache modifier), OBJ sequences, and
// folders of blendshape OBJs in the neutral's vertex order (ICT layout).
//
// Units: the mesh's own (centimetres for ICT and the built-in heads).
#pragma once

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "exclone/core/atomic_file.h"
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
/// \param frame_rate frames per second of the scene (PC2 does not store
///        it). PC2's "sample rate" is the number of scene frames between
///        samples, so the result's frame_rate is frame_rate / sample rate
///        (equal to frame_rate for files written by WritePc2 or Blender at
///        the default step of 1).
/// \throws IoError naming the file if the header is wrong, counts are
///         negative or do not match the file size exactly (checked before
///         allocating), or a coordinate is not finite (with its byte
///         offset). InvalidInputError if frame_rate is not positive.
Animation ReadPc2(const std::filesystem::path& path, double frame_rate = 30.0);
/// Writes a PC2 file atomically (sample rate 1 frame per sample).
/// \throws InvalidInputError if frames has a column count that is not a
///         multiple of 3 or a non-finite value.
void WritePc2(const std::filesystem::path& path, const Animation& animation);

/// A PC2 file read a few frames at a time, for takes too long to hold in
/// memory. The header is checked as ReadPc2 checks it (the counts must
/// describe the file's size exactly) when the reader is made.
class Pc2Reader {
 public:
  /// \param frame_rate as for ReadPc2.
  /// \throws IoError naming the file (as ReadPc2); InvalidInputError if
  ///         frame_rate is not positive.
  explicit Pc2Reader(const std::filesystem::path& path,
                     double frame_rate = 30.0);

  int num_frames() const { return num_frames_; }
  int num_vertices() const { return num_vertices_; }
  double frame_rate() const { return frame_rate_; }
  double start_frame() const { return start_frame_; }
  /// The number of frames read so far (the next one to read).
  int next_frame() const { return next_frame_; }

  /// Reads the next `count` frames into `out`, count × (3·#V) floats, row
  /// f = x0 y0 z0 x1 … of frame next_frame() + f.
  /// \pre 0 ≤ count ≤ num_frames() − next_frame() (else InvalidInputError)
  /// \throws IoError naming the file on a short read or a non-finite
  ///         coordinate (with its byte offset, sample and point).
  void Read(int count, float* out);

 private:
  std::string name_;
  std::ifstream in_;
  int num_frames_ = 0, num_vertices_ = 0, next_frame_ = 0;
  double frame_rate_ = 30.0, start_frame_ = 0.0;
};

/// A PC2 file written a few frames at a time and published atomically: the
/// file appears under its name only when Commit() succeeds after all
/// `num_frames` frames were written (sample rate 1); a writer destroyed
/// before that leaves no file.
class Pc2Writer {
 public:
  /// \throws InvalidInputError if a count is negative or too large for
  ///         PC2, or start_frame is not finite; IoError if the file cannot
  ///         be created.
  Pc2Writer(const std::filesystem::path& path, int num_vertices,
            int num_frames, double start_frame = 0.0);

  int num_frames() const { return num_frames_; }
  int num_vertices() const { return num_vertices_; }
  int frames_written() const { return written_; }

  /// Appends `count` frames, count × (3·#V) floats.
  /// \throws InvalidInputError (naming the file) if that would exceed
  ///         num_frames or a value is not finite (nothing of the call is
  ///         written then); IoError if the write fails.
  void Write(int count, const float* frames);
  /// \throws InvalidInputError if fewer than num_frames frames were
  ///         written; IoError as AtomicFileWriter::Commit.
  void Commit();

 private:
  std::filesystem::path path_;
  std::unique_ptr<AtomicFileWriter> file_;
  int num_vertices_ = 0, num_frames_ = 0, written_ = 0;
};

/// Writes frame f of the animation as <folder>/<prefix><f, 4 digits>.obj
/// with the given topology's faces (none if it is empty), each atomically,
/// with 9 significant digits (the float values read back exactly).
/// \throws InvalidInputError if a non-empty topology's vertex count differs
///         from the animation's.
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
  /// \throws InvalidInputError on a size mismatch or a non-finite weight.
  Vertices Combine(const Vertices& neutral,
                   const std::vector<double>& weights) const;
};

/// Reads every *.obj in `folder` (sorted by name; other files are ignored)
/// as positions in the neutral's vertex order (ReadObjPositions); names are
/// the file stems, deltas = positions − neutral.
/// \throws IoError naming the file whose vertex count differs from the
///         neutral's or that is malformed; InvalidInputError if the folder
///         holds no OBJ.
BlendshapeSet ReadBlendshapeFolder(const std::filesystem::path& folder,
                                   const Vertices& neutral);

/// Writes <folder>/<name>.obj = neutral + delta, with the topology's faces
/// (none if it is empty), each atomically, with the shortest exact text.
/// \throws InvalidInputError if a name is empty, repeated or not a plain
///         file name, or a shape's vertex count differs from the neutral's.
void WriteBlendshapeFolder(const std::filesystem::path& folder,
                           const MeshTopology& topology, const Vertices& neutral,
                           const BlendshapeSet& shapes);

}  // namespace exclone
