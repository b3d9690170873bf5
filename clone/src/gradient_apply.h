// Private helper of exclone::clone: the factored form of the
// gradient-corrected operator (MotionInterpolation::kGradientCorrected,
// motion_gradient.h) and its per-frame kernels.
//
// The assembled CSR matrix has ≈90 non-zeros per target vertex (the 1-rings
// of the three corners, times 3×3), so its product streams ≈1 KB per target
// vertex. Factored, the same operator is two passes per frame:
//   1. per source vertex s in use (a corner of some target vertex):
//        G_s = Σ_j (m_j − m_s) g_sjᵀ   (the 1-ring stencil, motion_gradient.h)
//        a_s = T_s m_s,   H_s = T_s G_s   (12 floats into a scratch row)
//   2. per target vertex i, corners k with weights b_k and
//      c_k = ½ b_k (p − x_k) (c_k = 0 where the corner is interpolated
//      linearly: lips, boundary and degenerate rings):
//        y_i = Σ_k b_k a_k + H_k c_k
//          = Σ_k b_k T_k [m_k + ½ G_k (p − x_k)]   (the CSR row, regrouped).
// The operator data are ≈150 bytes per source vertex in use (stencil in
// 8-lane ELL slots, T) and 64 per target vertex; the scratch (64 bytes per
// source vertex in use) stays in cache.
#pragma once

#include "exclone/clone/motion_gradient.h"
#include "exclone/core/mesh_topology.h"
#include "exclone/core/types.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace exclone::clone::internal {

/// Whether corner vertex v of a target vertex labelled `target_label` (lip
/// labels +1 / −1 / 0) must be interpolated linearly because its stencil
/// reaches a source vertex of the other lip. Shared by the CSR assembly and
/// the factored form, so both decide alike. `source_labels` empty: never.
inline bool CornerReachesOtherLip(const GradientStencil& stencil,
                                  int v,
                                  const std::vector<int>& source_labels,
                                  int target_label) {
  if (source_labels.empty() || target_label == 0) return false;
  bool other = false;
  for (int k = stencil.offset[v]; k < stencil.offset[v + 1]; ++k) {
    other |= source_labels[stencil.neighbor[k]] == -target_label;
  }
  return other;
}

/// The factors, in the plain form Save writes (float, as the kernels use).
struct GradientFactors {
  int num_source = 0, num_target = 0;
  std::vector<int> offset{0};  ///< stencil CSR, #source + 1
  std::vector<int> neighbor;   ///< stencil neighbours
  std::vector<float> g;        ///< 3 per stencil entry (g_sj)
  std::vector<float> t;        ///< 9 per source vertex (T_s, row-major)
  /// 3 per target vertex: the corner source vertices; all −1: unbound
  /// (target motion 0).
  std::vector<int> corner;
  /// 12 per target vertex: per corner b, c_x, c_y, c_z.
  std::vector<float> w;

  /// Empty string if the sizes and indices are consistent, else what is
  /// wrong (Load turns it into an IoError naming the file).
  std::string Validate() const;
};

/// The factors of the operator AssembleCloneMatrix(…, stencil, …) builds
/// from the same arguments (same corners, same linear corners).
GradientFactors MakeGradientFactors(const MeshTopology& source_topology,
                                    const Vertices& source_positions,
                                    const std::vector<SurfacePoint>& bindings,
                                    const std::vector<Mat3>& transforms,
                                    const GradientStencil& stencil,
                                    const std::vector<int>& source_labels,
                                    const std::vector<int>& target_labels);

/// The SIMD layout of GradientFactors and the kernels over it. Immutable
/// after construction; Apply is safe to call from several threads at once
/// (the scratch is per thread).
class GradientApply {
 public:
  enum class Simd { kAvx512, kAvx2, kSse2, kPortable };
  static constexpr int kLanes = 8;
  /// Target vertices per batch of pass 2 (consecutive target vertices).
  static constexpr int kBatch = 4;

  explicit GradientApply(GradientFactors factors);

  const GradientFactors& factors() const { return factors_; }
  /// y (3·#target) = the operator times x (3·#source), with `simd` (the
  /// caller checks that it runs here). All three give the same bits.
  void Apply(const float* x, float* y, Simd simd) const;

  /// Target entries per segment: ApplyChunk splits the entries at segment
  /// boundaries (a multiple of kBatch).
  static constexpr std::size_t kSegment = 256;
  /// Segments of the target entries (the most chunks worth making).
  int num_segments() const {
    return static_cast<int>(segment_blocks_.size());
  }
  /// Chunk `chunk` of `num_chunks` (1 ≤ num_chunks ≤ num_segments()) of
  /// Apply: the results of the target vertices whose entries are in
  /// segments [S·chunk/num_chunks, S·(chunk+1)/num_chunks) (S =
  /// num_segments()), after pass 1 over the source blocks those entries
  /// read, into this thread's scratch. Every result is computed by the
  /// same kernel code from the same rows as in Apply: Apply's bits. The
  /// chunks of one split write disjoint parts of y and cover all of it, so
  /// they may run on different threads at once (each with its own
  /// scratch); pass 1 of the blocks two chunks share runs in both.
  void ApplyChunk(const float* x,
                  float* y,
                  Simd simd,
                  int chunk,
                  int num_chunks) const;
  /// What ApplyChunk runs: source blocks [block_begin, block_end) and
  /// target entries [entry_begin, entry_end).
  struct Range {
    std::size_t block_begin = 0, block_end = 0;
    std::size_t entry_begin = 0, entry_end = 0;
  };
  Range ChunkRange(int chunk, int num_chunks) const;
  /// Whether the chunks of ChunkRange would run more than 1/4 of pass 1
  /// twice (a target whose vertex order is not local, e.g. midpoint
  /// subdivision's appended edge midpoints: a chunk's vertices then read
  /// rows of nearly every source block). Then the caller splits the two
  /// passes apart instead (SplitRange).
  bool ChunksOverlap(int num_chunks) const;
  /// The split in two phases: ChunkRange's entries, and source blocks
  /// split evenly (from even blocks) with no overlap. All chunks' pass 1
  /// (SourcePass over the blocks into one shared scratch) must have
  /// returned before any chunk's pass 2 (TargetPass over the entries)
  /// starts.
  Range SplitRange(int chunk, int num_chunks) const;
  /// The passes of Apply over part of the layout: pass 1 over source blocks
  /// [block_begin, block_end) into their rows of `scratch`; pass 2 over
  /// target entries [entry_begin, entry_end) reading `scratch`.
  void SourcePass(const float* x,
                  float* scratch,
                  Simd simd,
                  std::size_t block_begin,
                  std::size_t block_end) const;
  void TargetPass(float* y,
                  const float* scratch,
                  Simd simd,
                  std::size_t entry_begin,
                  std::size_t entry_end) const;
  /// This thread's scratch (grown to scratch_bytes(), its zero row
  /// zeroed); valid until this thread's next Apply of any operator.
  float* ThreadScratch() const;

  /// Bytes of the layout one Apply streams (source blocks, stencil slots,
  /// target entries).
  std::size_t layout_bytes() const;
  /// Bytes of the scratch one Apply writes (pass 1) and reads back (pass 2).
  /// Includes the zero row the unbound target vertices read (written once
  /// per Apply).
  std::size_t scratch_bytes() const {
    return sizeof(ScratchRow) * (kLanes * source_blocks_.size() + 1);
  }

  // 8 source vertices in use (lanes); stencil slots padded to the block's
  // largest ring with zero weights at the lane's own vertex.
  struct alignas(32) SourceBlock {
    float t[9][kLanes];           ///< T(r, c) at t[3r + c][lane]
    std::int32_t self[kLanes];    ///< 3·s: where m_s is in the motion
    std::int32_t slot_begin = 0;  ///< first slot in slots_
    std::int32_t num_slots = 0;
    /// 1: an offset + 4 floats runs past the motion (16-byte loads would
    /// read past it): this block is gathered with 4-byte loads.
    std::int32_t reads_last_vertex = 0;
    std::int32_t pad[5] = {};
  };
  struct alignas(32) Slot {
    std::int32_t offset[kLanes];  ///< 3·j
    float g[3][kLanes];
  };
  // Pass 1's result for one source vertex, one cache line: the 3×4 matrix
  // [a | H] row by row (a_r, H_r0, H_r1, H_r2 for r = x, y, z), then 4
  // floats that stay 0 (the AVX-512 pass 1 writes whole rows, with 0
  // there; the others never write them).
  struct alignas(64) ScratchRow {
    float v[16];
  };
  // One target vertex, one cache line: corner q reads scratch row row[q]
  // (a float offset, 16 per row) and multiplies each of its 3 rows by
  // w[q] = (b, c_x, c_y, c_z); the 4 products of a row summed are the
  // corner's b a_r + (H c)_r, written at y + out. Pass 2 needs no
  // transposes: a row and w are both 4-wide vectors. The entries come in
  // batches of kBatch consecutive target vertices (out, out + 3, …: one
  // contiguous store of the AVX-512 kernel), the batches in the order of
  // their corners' scratch rows (batches over one source triangle follow
  // each other, its 3 rows are read from L1), then the last
  // #target mod kBatch vertices. An unbound target vertex reads the zero
  // row (after pass 1's rows) with w = 0.
  struct alignas(64) TargetEntry {
    std::int32_t row[3];
    std::int32_t out = 0;  ///< 3·(target vertex)
    float w[3][4];
  };

 private:
  GradientFactors factors_;
  std::vector<SourceBlock> source_blocks_;
  std::vector<Slot> slots_;
  std::vector<TargetEntry> targets_;  ///< every target vertex
  /// Per segment of kSegment entries: the first and last source block its
  /// bound vertices read ({INT_MAX, −1}: none bound).
  std::vector<std::array<std::int32_t, 2>> segment_blocks_;

};

/// Whether this CPU runs the AVX2 kernels (x86-64 builds with GCC/Clang).
bool GradientAvx2Available();
/// Whether this CPU runs the AVX-512F kernel (pass 1 AVX2, pass 2 AVX-512F).
bool GradientAvx512Available();
/// Whether this build has the SSE2 kernels.
bool GradientSse2Available();

}  // namespace exclone::clone::internal
