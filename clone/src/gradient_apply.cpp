// The factored gradient-corrected apply (gradient_apply.h): the layout and
// the kernels of its two passes. Not in the paper (it computes the rows of
// MotionInterpolation::kGradientCorrected, motion_gradient.h, without
// assembling them).
#include "gradient_apply.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace exclone::clone::internal {

namespace {
constexpr int kL = GradientApply::kLanes;
using SourceBlock = GradientApply::SourceBlock;
using Slot = GradientApply::Slot;
using TargetEntry = GradientApply::TargetEntry;
using ScratchRow = GradientApply::ScratchRow;
constexpr int kRow = 16;  // floats per scratch row
constexpr int kBatch = GradientApply::kBatch;
}  // namespace

std::string GradientFactors::Validate() const {
  const std::size_t ns = static_cast<std::size_t>(num_source);
  const std::size_t nt = static_cast<std::size_t>(num_target);
  if (num_source <= 0 || num_target <= 0) return "no vertices";
  if (offset.size() != ns + 1 || offset.front() != 0 ||
      static_cast<std::size_t>(offset.back()) != neighbor.size()) {
    return "stencil offsets do not match the stencil";
  }
  for (std::size_t i = 0; i < ns; ++i) {
    if (offset[i + 1] < offset[i]) return "stencil offsets decrease";
  }
  for (int j : neighbor) {
    if (j < 0 || j >= num_source) return "stencil neighbour out of range";
  }
  if (g.size() != 3 * neighbor.size() || t.size() != 9 * ns ||
      corner.size() != 3 * nt || w.size() != 12 * nt) {
    return "array sizes do not match the vertex counts";
  }
  for (std::size_t i = 0; i < nt; ++i) {
    const bool unbound = corner[3 * i] == -1;
    for (int k = 0; k < 3; ++k) {
      const int v = corner[3 * i + k];
      if (unbound ? v != -1 : (v < 0 || v >= num_source)) {
        return "corner of target vertex " + std::to_string(i) + " out of range";
      }
    }
  }
  for (const std::vector<float>* a : {&g, &t, &w}) {
    for (float x : *a) {
      if (!std::isfinite(x)) return "non-finite coefficient";
    }
  }
  return "";
}

GradientFactors MakeGradientFactors(const MeshTopology& source_topology,
                                    const Vertices& source_positions,
                                    const std::vector<SurfacePoint>& bindings,
                                    const std::vector<Mat3>& transforms,
                                    const GradientStencil& stencil,
                                    const std::vector<int>& source_labels,
                                    const std::vector<int>& target_labels) {
  GradientFactors f;
  f.num_source = source_topology.num_vertices();
  f.num_target = static_cast<int>(bindings.size());
  f.offset = stencil.offset;
  f.neighbor = stencil.neighbor;
  f.g.reserve(3 * stencil.weight.size());
  for (const Vec3& x : stencil.weight) {
    for (int c = 0; c < 3; ++c) f.g.push_back(static_cast<float>(x[c]));
  }
  f.t.reserve(9 * transforms.size());
  for (const Mat3& m : transforms) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) f.t.push_back(static_cast<float>(m(r, c)));
    }
  }
  // As in the CSR assembly: labels only when both sides have them.
  const bool labelled =
      !source_labels.empty() && target_labels.size() == bindings.size();
  const Triangles& tris = source_topology.triangles();
  f.corner.assign(3 * bindings.size(), -1);
  f.w.assign(12 * bindings.size(), 0.0f);
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    const SurfacePoint& sp = bindings[i];
    if (!sp.triangle.is_valid()) continue;
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      p += sp.barycentric[k] *
           source_positions.row(tris(sp.triangle.value(), k)).transpose();
    }
    for (int k = 0; k < 3; ++k) {
      const int v = tris(sp.triangle.value(), k);
      const double b = sp.barycentric[k];
      const bool linear =
          labelled &&
          CornerReachesOtherLip(stencil, v, source_labels, target_labels[i]);
      const Vec3 c =
          linear ? Vec3::Zero().eval()
                 : (0.5 * b * (p - source_positions.row(v).transpose())).eval();
      f.corner[3 * i + k] = v;
      float* w = &f.w[12 * i + 4 * k];
      w[0] = static_cast<float>(b);
      for (int d = 0; d < 3; ++d) w[1 + d] = static_cast<float>(c[d]);
    }
  }
  return f;
}

GradientApply::GradientApply(GradientFactors factors)
    : factors_(std::move(factors)) {
  const GradientFactors& f = factors_;
  const int ns = f.num_source, nt = f.num_target;
  // The order of pass 2: batches of 4 consecutive target vertices (4g ..
  // 4g + 3), whose 12 results are one contiguous store (scattered 8 + 4-byte
  // stores per vertex cost ≈ 15 % of a 100k frame), sorted by their
  // corners' scratch rows so that batches over the same source triangles
  // follow each other and the rows stay in L1 (in the target order the
  // rows of a 100k target came from L2; the sorted order also pays when
  // the caches are cold between frames). Batch key: the smallest over its
  // bound vertices of the corners' first-reach ranks in the target order,
  // sorted (a triangle's vertices are near each other in that order). The
  // last nt mod 4 vertices follow the batches in target order. Unbound
  // vertices stay in their batch and read the zero scratch row with zero
  // weights (the AVX-512 store covers them).
  std::vector<int> rank(static_cast<std::size_t>(ns), -1);
  int num_ranked = 0;
  for (int i = 0; i < nt; ++i) {
    if (f.corner[3 * i] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int v = f.corner[3 * i + k];
      if (rank[v] < 0) rank[v] = num_ranked++;
    }
  }
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(nt));
  {
    using Key = std::array<int, 3>;
    const int kNone = std::numeric_limits<int>::max();
    auto key_of = [&](int i) {
      Key k{kNone, kNone, kNone};
      if (f.corner[3 * i] < 0) return k;
      for (int q = 0; q < 3; ++q) k[q] = rank[f.corner[3 * i + q]];
      std::sort(k.begin(), k.end());
      return k;
    };
    const int num_batches = nt / kBatch;
    std::vector<int> batches(static_cast<std::size_t>(num_batches));
    std::vector<Key> batch_key(static_cast<std::size_t>(num_batches));
    for (int g = 0; g < num_batches; ++g) {
      batches[g] = g;
      Key k = key_of(kBatch * g);
      for (int j = 1; j < kBatch; ++j) k = std::min(k, key_of(kBatch * g + j));
      batch_key[g] = k;
    }
    std::stable_sort(batches.begin(), batches.end(),
                     [&](int a, int b) { return batch_key[a] < batch_key[b]; });
    for (int g : batches) {
      for (int j = 0; j < kBatch; ++j) order.push_back(kBatch * g + j);
    }
    for (int i = kBatch * num_batches; i < nt; ++i) order.push_back(i);
  }
  // The source vertices in use, in the order pass 2 first reaches them:
  // pass 2 then reads nearby scratch rows, and pass 1 writes them in that
  // order (its motion reads are a gather over the source, which stays in
  // cache). row_of: their scratch row.
  std::vector<int> row_of(static_cast<std::size_t>(ns), -1);
  std::vector<int> used;
  for (int i : order) {
    if (f.corner[3 * i] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int v = f.corner[3 * i + k];
      if (row_of[v] < 0) {
        row_of[v] = static_cast<int>(used.size());
        used.push_back(v);
      }
    }
  }
  // At least one block, so that every target row reads inside the scratch.
  const std::size_t nsb = std::max<std::size_t>(1, (used.size() + kL - 1) / kL);
  source_blocks_.resize(nsb);
  const int last_x = 3 * ns;
  for (std::size_t b = 0; b < nsb; ++b) {
    SourceBlock& blk = source_blocks_[b];
    std::memset(blk.t, 0, sizeof(blk.t));
    int lane_vertex[kL];
    int ring = 0;
    for (int l = 0; l < kL; ++l) {
      const std::size_t u = kL * b + l;
      // Padding lanes: vertex 0, T = 0 (their scratch rows are never read).
      const int s = u < used.size() ? used[u] : 0;
      lane_vertex[l] = s;
      blk.self[l] = 3 * s;
      if (u < used.size()) {
        for (int e = 0; e < 9; ++e) blk.t[e][l] = f.t[9 * s + e];
        ring = std::max(ring, f.offset[s + 1] - f.offset[s]);
      }
    }
    blk.slot_begin = static_cast<std::int32_t>(slots_.size());
    blk.num_slots = ring;
    for (int q = 0; q < ring; ++q) {
      Slot slot;
      for (int l = 0; l < kL; ++l) {
        const std::size_t u = kL * b + l;
        const int s = lane_vertex[l];
        const bool real = u < used.size() && q < f.offset[s + 1] - f.offset[s];
        // A padded slot reads the lane's own vertex with g = 0.
        slot.offset[l] = real ? 3 * f.neighbor[f.offset[s] + q] : 3 * s;
        for (int c = 0; c < 3; ++c) {
          slot.g[c][l] = real ? f.g[3 * (f.offset[s] + q) + c] : 0.0f;
        }
        if (slot.offset[l] + 4 > last_x) blk.reads_last_vertex = 1;
      }
      slots_.push_back(slot);
    }
    for (int l = 0; l < kL; ++l) {
      if (blk.self[l] + 4 > last_x) blk.reads_last_vertex = 1;
    }
  }
  targets_.resize(order.size());
  for (std::size_t n = 0; n < order.size(); ++n) {
    const int i = order[n];
    TargetEntry& e = targets_[n];
    e.out = 3 * i;
    if (f.corner[3 * i] < 0) {
      // Unbound: the zero row (after the 8·#blocks rows pass 1 writes)
      // times zero weights, 0 in every kernel.
      for (int q = 0; q < 3; ++q) {
        e.row[q] = static_cast<std::int32_t>(kRow * kL * nsb);
        for (int k = 0; k < 4; ++k) e.w[q][k] = 0.0f;
      }
      continue;
    }
    for (int q = 0; q < 3; ++q) {
      e.row[q] = kRow * row_of[f.corner[3 * i + q]];
      for (int k = 0; k < 4; ++k) e.w[q][k] = f.w[12 * i + 4 * q + k];
    }
  }
  // Per kSegment entries, the first and last source block their bound
  // vertices read (ApplyChunk's pass 1 range). Rows are numbered by first
  // reach in this order, so a segment's blocks are mostly those first
  // reached in it, plus a few reached earlier by neighbouring batches.
  const std::size_t nseg = (targets_.size() + kSegment - 1) / kSegment;
  segment_blocks_.assign(nseg, {std::numeric_limits<std::int32_t>::max(), -1});
  for (std::size_t n = 0; n < order.size(); ++n) {
    if (f.corner[3 * order[n]] < 0) continue;
    auto& sb = segment_blocks_[n / kSegment];
    for (int q = 0; q < 3; ++q) {
      const std::int32_t b = targets_[n].row[q] / (kRow * kL);
      sb[0] = std::min(sb[0], b);
      sb[1] = std::max(sb[1], b);
    }
  }
}

std::size_t GradientApply::layout_bytes() const {
  return source_blocks_.size() * sizeof(SourceBlock) +
         slots_.size() * sizeof(Slot) + targets_.size() * sizeof(TargetEntry);
}

namespace {

// Every kernel evaluates the same float expressions in the same order
// (separate multiplies and adds, no FMA: the AVX2 functions do not enable
// it), so all give the same bits:
//   G[3r+c] = ((0 + dm_r g_c) + dm_r g_c) + …  over the slots,
//   a_r     = (T_r0 m_0 + T_r1 m_1) + T_r2 m_2,
//   H_rc    = (T_r0 G_0c + T_r1 G_1c) + T_r2 G_2c,
//   P_r,j   = (R0_r,j w0_j + R1_r,j w1_j) + R2_r,j w2_j over the corners,
//             R = [a | H] (row r: a_r, H_r0, H_r1, H_r2), w = (b, c_x,
//             c_y, c_z),
//   y_r     = (P_r,0 + P_r,1) + (P_r,2 + P_r,3).

// Pass 1 for one block with 4-byte loads: `rows` = its 8 scratch rows.
inline __attribute__((always_inline)) void SourceBlockPortable(
    const SourceBlock& blk, const Slot* slots, const float* x, float* rows) {
  float m[3][kL], G[9][kL];
  for (int l = 0; l < kL; ++l) {
    for (int r = 0; r < 3; ++r) m[r][l] = x[blk.self[l] + r];
  }
  for (int e = 0; e < 9; ++e) {
    for (int l = 0; l < kL; ++l) G[e][l] = 0.0f;
  }
  for (int q = 0; q < blk.num_slots; ++q) {
    const Slot& s = slots[blk.slot_begin + q];
    for (int r = 0; r < 3; ++r) {
      for (int l = 0; l < kL; ++l) {
        const float dm = x[s.offset[l] + r] - m[r][l];
        for (int c = 0; c < 3; ++c) G[3 * r + c][l] += dm * s.g[c][l];
      }
    }
  }
  for (int l = 0; l < kL; ++l) {
    float* out = rows + kRow * l;
    for (int r = 0; r < 3; ++r) {
      const float* t = &blk.t[3 * r][0];
      out[4 * r] =
          t[l] * m[0][l] + t[kL + l] * m[1][l] + t[2 * kL + l] * m[2][l];
      for (int c = 0; c < 3; ++c) {
        out[4 * r + 1 + c] = t[l] * G[c][l] + t[kL + l] * G[3 + c][l] +
                             t[2 * kL + l] * G[6 + c][l];
      }
    }
  }
}

// Pass 2 for one bound target vertex.
inline __attribute__((always_inline)) void TargetPortable(const TargetEntry& e,
                                                          const float* scratch,
                                                          float* y) {
  float* out = y + e.out;
  float P[3][4];
  for (int q = 0; q < 3; ++q) {
    const float* row = scratch + e.row[q];
    for (int r = 0; r < 3; ++r) {
      for (int j = 0; j < 4; ++j) {
        const float t = row[4 * r + j] * e.w[q][j];
        P[r][j] = q == 0 ? t : P[r][j] + t;
      }
    }
  }
  for (int r = 0; r < 3; ++r)
    out[r] = (P[r][0] + P[r][1]) + (P[r][2] + P[r][3]);
}

// Each kernel is two functions: pass 1 over the source blocks sb[0, nsb),
// writing their rows at `rows` (the scratch rows of block sb[0]), and
// pass 2 over the target entries te[0, nt), reading the scratch.
void SourcePassPortable(const SourceBlock* sb,
                        std::size_t nsb,
                        const Slot* slots,
                        const float* x,
                        float* rows) {
  for (std::size_t b = 0; b < nsb; ++b) {
    SourceBlockPortable(sb[b], slots, x, rows + kRow * kL * b);
  }
}

void TargetPassPortable(const TargetEntry* te,
                        std::size_t nt,
                        const float* scratch,
                        float* y) {
  for (std::size_t i = 0; i < nt; ++i) TargetPortable(te[i], scratch, y);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define EXCLONE_GRADIENT_HAVE_X86_KERNELS 1

// Four 4-float rows at p + o[0..3] → v[k] = element k of the four rows.
inline __attribute__((always_inline)) void Load4x4(const float* p,
                                                   const std::int32_t* o,
                                                   __m128 v[4]) {
  v[0] = _mm_loadu_ps(p + o[0]);
  v[1] = _mm_loadu_ps(p + o[1]);
  v[2] = _mm_loadu_ps(p + o[2]);
  v[3] = _mm_loadu_ps(p + o[3]);
  _MM_TRANSPOSE4_PS(v[0], v[1], v[2], v[3]);
}

// The 3×4 results [a | H] of 4 lanes (v: a_0..2, then H_rc at 3 + 3r + c)
// into their scratch rows (rows + 16·lane), row by row: a_r, H_r0..2.
inline __attribute__((always_inline)) void StoreRows4(const __m128 v[12],
                                                      float* rows) {
  for (int r = 0; r < 3; ++r) {
    __m128 c0 = v[r], c1 = v[3 + 3 * r], c2 = v[4 + 3 * r], c3 = v[5 + 3 * r];
    _MM_TRANSPOSE4_PS(c0, c1, c2, c3);
    _mm_store_ps(rows + 4 * r, c0);
    _mm_store_ps(rows + kRow + 4 * r, c1);
    _mm_store_ps(rows + 2 * kRow + 4 * r, c2);
    _mm_store_ps(rows + 3 * kRow + 4 * r, c3);
  }
}

// Pass 2 of one target vertex: per row r of [a | H] the 4 products with
// (b, c_x, c_y, c_z) summed over the corners, then each row's 4 sums added
// (a transpose instead of SSE3's horizontal adds); x, y, z and a 4th float.
inline __attribute__((always_inline)) __m128 TargetSse2(const TargetEntry& e,
                                                        const float* scratch) {
  __m128 P[4];
  for (int q = 0; q < 3; ++q) {
    const float* row = scratch + e.row[q];
    const __m128 w = _mm_load_ps(e.w[q]);
    for (int r = 0; r < 3; ++r) {
      const __m128 t = _mm_mul_ps(_mm_load_ps(row + 4 * r), w);
      P[r] = q == 0 ? t : _mm_add_ps(P[r], t);
    }
  }
  P[3] = _mm_setzero_ps();
  _MM_TRANSPOSE4_PS(P[0], P[1], P[2], P[3]);
  return _mm_add_ps(_mm_add_ps(P[0], P[1]), _mm_add_ps(P[2], P[3]));
}

// Writes x, y, z (elements 0..2 of r) at out: 8 + 4 bytes (the entries
// are not in the target order, so a 16-byte store could overwrite a
// result already written).
inline __attribute__((always_inline)) void StoreXyz(__m128 r, float* out) {
  _mm_storel_pi(reinterpret_cast<__m64*>(out), r);
  _mm_store_ss(out + 2, _mm_movehl_ps(r, r));
}

// SSE2: pass 1 as two halves of 4 lanes.
void SourcePassSse2(const SourceBlock* sb,
                    std::size_t nsb,
                    const Slot* slots,
                    const float* x,
                    float* scratch) {
  for (std::size_t b = 0; b < nsb; ++b) {
    const SourceBlock& blk = sb[b];
    float* rows = scratch + kRow * kL * b;
    if (blk.reads_last_vertex) {
      SourceBlockPortable(blk, slots, x, rows);
      continue;
    }
    for (int h = 0; h < 2; ++h) {
      const int l0 = 4 * h;
      __m128 m[4];
      Load4x4(x, &blk.self[l0], m);
      __m128 G[9];
      for (int e = 0; e < 9; ++e) G[e] = _mm_setzero_ps();
      for (int q = 0; q < blk.num_slots; ++q) {
        const Slot& s = slots[blk.slot_begin + q];
        __m128 mj[4];
        Load4x4(x, &s.offset[l0], mj);
        const __m128 g[3] = {_mm_load_ps(&s.g[0][l0]), _mm_load_ps(&s.g[1][l0]),
                             _mm_load_ps(&s.g[2][l0])};
        for (int r = 0; r < 3; ++r) {
          const __m128 dm = _mm_sub_ps(mj[r], m[r]);
          for (int c = 0; c < 3; ++c) {
            G[3 * r + c] = _mm_add_ps(G[3 * r + c], _mm_mul_ps(dm, g[c]));
          }
        }
      }
      __m128 v[12];
      for (int r = 0; r < 3; ++r) {
        const __m128 t0 = _mm_load_ps(&blk.t[3 * r][l0]);
        const __m128 t1 = _mm_load_ps(&blk.t[3 * r + 1][l0]);
        const __m128 t2 = _mm_load_ps(&blk.t[3 * r + 2][l0]);
        v[r] =
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(t0, m[0]), _mm_mul_ps(t1, m[1])),
                       _mm_mul_ps(t2, m[2]));
        for (int c = 0; c < 3; ++c) {
          v[3 + 3 * r + c] = _mm_add_ps(
              _mm_add_ps(_mm_mul_ps(t0, G[c]), _mm_mul_ps(t1, G[3 + c])),
              _mm_mul_ps(t2, G[6 + c]));
        }
      }
      StoreRows4(v, rows + kRow * l0);
    }
  }
}

void TargetPassSse2(const TargetEntry* te,
                    std::size_t nt,
                    const float* scratch,
                    float* y) {
  for (std::size_t i = 0; i < nt; ++i) {
    StoreXyz(TargetSse2(te[i], scratch), y + te[i].out);
  }
}

// Rows p + o[l] (l = 0..3, low half) and p + o[l + 4] (high half), 4 floats
// each → v[k] = element k of rows 0..7 in lane order.
__attribute__((target("avx2"))) inline __attribute__((always_inline)) void
Load8x4(const float* p, const std::int32_t* o, __m256 v[4]) {
  __m256 a[4];
  for (int l = 0; l < 4; ++l) {
    a[l] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(p + o[l])),
                                _mm_loadu_ps(p + o[l + 4]), 1);
  }
  const __m256 t0 = _mm256_unpacklo_ps(a[0], a[1]);
  const __m256 t1 = _mm256_unpacklo_ps(a[2], a[3]);
  const __m256 t2 = _mm256_unpackhi_ps(a[0], a[1]);
  const __m256 t3 = _mm256_unpackhi_ps(a[2], a[3]);
  v[0] = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  v[1] = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  v[2] = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
  v[3] = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
}

// Pass 2 sums of one target vertex: rows (x | y) and (z | 0) of each
// corner's [a | H] as two 8-wide loads times the weights broadcast to both
// halves (no shuffles per corner).
__attribute__((target("avx2"))) inline __attribute__((always_inline)) void
TargetSumsAvx2(const TargetEntry& e,
               const float* scratch,
               __m256* xy,
               __m256* z0) {
  for (int q = 0; q < 3; ++q) {
    const float* row = scratch + e.row[q];
    const __m256 w =
        _mm256_broadcast_ps(reinterpret_cast<const __m128*>(e.w[q]));
    const __m256 txy = _mm256_mul_ps(_mm256_load_ps(row), w);
    const __m256 tz0 = _mm256_mul_ps(_mm256_load_ps(row + 8), w);
    *xy = q == 0 ? txy : _mm256_add_ps(*xy, txy);
    *z0 = q == 0 ? tz0 : _mm256_add_ps(*z0, tz0);
  }
}

// Pass 1 with AVX2 (also the AVX-512 kernel's).
__attribute__((target("avx2"))) void SourcePassAvx2(const SourceBlock* sb,
                                                    std::size_t nsb,
                                                    const Slot* slots,
                                                    const float* x,
                                                    float* scratch) {
  for (std::size_t b = 0; b < nsb; ++b) {
    const SourceBlock& blk = sb[b];
    float* rows = scratch + kRow * kL * b;
    if (blk.reads_last_vertex) {
      SourceBlockPortable(blk, slots, x, rows);
      continue;
    }
    __m256 m[4];
    Load8x4(x, blk.self, m);
    __m256 G[9];
    for (int e = 0; e < 9; ++e) G[e] = _mm256_setzero_ps();
    for (int q = 0; q < blk.num_slots; ++q) {
      const Slot& s = slots[blk.slot_begin + q];
      __m256 mj[4];
      Load8x4(x, s.offset, mj);
      const __m256 g[3] = {_mm256_load_ps(s.g[0]), _mm256_load_ps(s.g[1]),
                           _mm256_load_ps(s.g[2])};
      for (int r = 0; r < 3; ++r) {
        const __m256 dm = _mm256_sub_ps(mj[r], m[r]);
        for (int c = 0; c < 3; ++c) {
          G[3 * r + c] = _mm256_add_ps(G[3 * r + c], _mm256_mul_ps(dm, g[c]));
        }
      }
    }
    __m256 v[12];
    for (int r = 0; r < 3; ++r) {
      const __m256 t0 = _mm256_load_ps(blk.t[3 * r]);
      const __m256 t1 = _mm256_load_ps(blk.t[3 * r + 1]);
      const __m256 t2 = _mm256_load_ps(blk.t[3 * r + 2]);
      v[r] = _mm256_add_ps(
          _mm256_add_ps(_mm256_mul_ps(t0, m[0]), _mm256_mul_ps(t1, m[1])),
          _mm256_mul_ps(t2, m[2]));
      for (int c = 0; c < 3; ++c) {
        v[3 + 3 * r + c] = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(t0, G[c]), _mm256_mul_ps(t1, G[3 + c])),
            _mm256_mul_ps(t2, G[6 + c]));
      }
    }
    // Row r of [a | H] for the 8 lanes, transposed as Load8x4 (in
    // reverse): lane l's a_r, H_r0..2 in the low half of r[l], lane l + 4's
    // in the high half.
    for (int j = 0; j < 3; ++j) {
      const __m256 t0 = _mm256_unpacklo_ps(v[j], v[3 + 3 * j]);
      const __m256 t1 = _mm256_unpacklo_ps(v[4 + 3 * j], v[5 + 3 * j]);
      const __m256 t2 = _mm256_unpackhi_ps(v[j], v[3 + 3 * j]);
      const __m256 t3 = _mm256_unpackhi_ps(v[4 + 3 * j], v[5 + 3 * j]);
      const __m256 r[4] = {_mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)),
                           _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)),
                           _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)),
                           _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2))};
      for (int l = 0; l < 4; ++l) {
        _mm_store_ps(rows + kRow * l + 4 * j, _mm256_castps256_ps128(r[l]));
        _mm_store_ps(rows + kRow * (l + 4) + 4 * j,
                     _mm256_extractf128_ps(r[l], 1));
      }
    }
  }
}

__attribute__((target("avx2"))) void TargetPassAvx2(const TargetEntry* te,
                                                    std::size_t nt,
                                                    const float* scratch,
                                                    float* y) {
  // Pass 2 (TargetSumsAvx2 per vertex). Four vertices at a time share the
  // horizontal adds that sum each row's 4 products (6 for 4 vertices instead of
  // 8).
  // The batches (gradient_apply.h): 4 consecutive target vertices, their
  // 12 results as 3 contiguous 16-byte stores.
  const std::size_t num_batched = nt - nt % kBatch;
  std::size_t i = 0;
  for (; i < num_batched; i += kBatch) {
    __m256 xy[4], z0[4];
    for (int k = 0; k < 4; ++k)
      TargetSumsAvx2(te[i + k], scratch, &xy[k], &z0[k]);
    // hadd(hadd(A, B), hadd(C, D)): (xA, xB, xC, xD | yA, yB, yC, yD),
    // each the pairwise sum (p0 + p1) + (p2 + p3); the same for z.
    const __m256 vxy = _mm256_hadd_ps(_mm256_hadd_ps(xy[0], xy[1]),
                                      _mm256_hadd_ps(xy[2], xy[3]));
    const __m256 vz0 = _mm256_hadd_ps(_mm256_hadd_ps(z0[0], z0[1]),
                                      _mm256_hadd_ps(z0[2], z0[3]));
    const __m128 X = _mm256_castps256_ps128(vxy);
    const __m128 Y = _mm256_extractf128_ps(vxy, 1);
    const __m128 Z = _mm256_castps256_ps128(vz0);
    // (xA yA zA xB), (yB zB xC yC), (zC xD yD zD).
    const __m128 a = _mm_unpacklo_ps(X, Y);  // xA yA xB yB
    const __m128 b = _mm_unpackhi_ps(X, Y);  // xC yC xD yD
    const __m128 za = _mm_shuffle_ps(Z, a, _MM_SHUFFLE(2, 2, 0, 0));
    const __m128 yz = _mm_shuffle_ps(a, Z, _MM_SHUFFLE(1, 1, 3, 3));
    const __m128 zb = _mm_shuffle_ps(Z, b, _MM_SHUFFLE(3, 2, 3, 2));
    float* out = y + te[i].out;
    _mm_storeu_ps(out, _mm_shuffle_ps(a, za, _MM_SHUFFLE(2, 0, 1, 0)));
    _mm_storeu_ps(out + 4, _mm_shuffle_ps(yz, b, _MM_SHUFFLE(1, 0, 2, 0)));
    _mm_storeu_ps(out + 8, _mm_shuffle_ps(zb, zb, _MM_SHUFFLE(1, 3, 2, 0)));
  }
  for (; i < nt; ++i) {
    __m256 xy, z0;
    TargetSumsAvx2(te[i], scratch, &xy, &z0);
    // h: (x0+x1, x2+x3, z0+z1, z2+z3 | y0+y1, y2+y3, ·, ·); h2 adds the
    // pairs: (x, z, x, z | y, ·, y, ·).
    const __m256 h = _mm256_hadd_ps(xy, z0);
    const __m256 h2 = _mm256_hadd_ps(h, h);
    StoreXyz(_mm_unpacklo_ps(_mm256_castps256_ps128(h2),
                             _mm256_extractf128_ps(h2, 1)),
             y + te[i].out);
  }
}

// Pass 2 with AVX-512F: a target vertex's whole scratch row (x, y, z rows
// and the unused 4 floats) is one 16-wide load, times its corner's
// (b, c_x, c_y, c_z) broadcast to the four 128-bit lanes; four vertices'
// 16 products share one reduction of 4 shuffles and 3 adds (AVX2: 6
// horizontal adds, 2 extracts and 6 shuffles), whose result one permute
// turns into x y z · of the four vertices, one per 128-bit lane, each
// written by an 8 + 4-byte store (the entries are not in target order).
// Same products, same sums in the same order as the other kernels: the
// same bits. (AVX-512F implies FMA, and GCC would contract the
// multiply-adds: fp-contract=off.)
#if defined(__clang__)
// Clang contracts only within one source expression (fp-contract=on), never
// across the separate intrinsics here; it has no optimize attribute.
#define EXCLONE_AVX512_KERNEL __attribute__((target("avx512f")))
#else
#define EXCLONE_AVX512_KERNEL \
  __attribute__((target("avx512f"), optimize("fp-contract=off")))
#endif
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512
TargetProductsAvx512(const TargetEntry& e, const float* scratch) {
  // The rows as two 8-byte loads (row 0 | row 1, row 2 | out): pass 2 is
  // bound by its loads, and 3 of its ≈ 10 per vertex were these indices.
  std::uint64_t r01, r2;
  std::memcpy(&r01, &e.row[0], sizeof(r01));
  std::memcpy(&r2, &e.row[2], sizeof(r2));
  const std::uint32_t row[3] = {static_cast<std::uint32_t>(r01),
                                static_cast<std::uint32_t>(r01 >> 32),
                                static_cast<std::uint32_t>(r2)};
  __m512 p = _mm512_setzero_ps();
  for (int q = 0; q < 3; ++q) {
    const __m512 w = _mm512_maskz_broadcast_f32x4(0xFFFF, _mm_load_ps(e.w[q]));
    const __m512 t = _mm512_mul_ps(_mm512_load_ps(scratch + row[q]), w);
    p = q == 0 ? t : _mm512_add_ps(p, t);
  }
  return p;
}

// Per 128-bit lane r (x, y, z, unused) of P_A..P_D: the products
// p0..p3 of row r. u = (A01, A23, B01, B23), v the same for C, D
// (p01 = p0 + p1); then (A01, B01, C01, D01) + (A23, B23, C23, D23),
// permuted by `to`: the sums of A, B, C, D in the order it names.
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512
SumsAvx512(const __m512 P[4], __m512i to) {
  const __m512 u =
      _mm512_add_ps(_mm512_shuffle_ps(P[0], P[1], _MM_SHUFFLE(2, 0, 2, 0)),
                    _mm512_shuffle_ps(P[0], P[1], _MM_SHUFFLE(3, 1, 3, 1)));
  const __m512 v =
      _mm512_add_ps(_mm512_shuffle_ps(P[2], P[3], _MM_SHUFFLE(2, 0, 2, 0)),
                    _mm512_shuffle_ps(P[2], P[3], _MM_SHUFFLE(3, 1, 3, 1)));
  const __m512 r =
      _mm512_add_ps(_mm512_shuffle_ps(u, v, _MM_SHUFFLE(2, 0, 2, 0)),
                    _mm512_shuffle_ps(u, v, _MM_SHUFFLE(3, 1, 3, 1)));
  return _mm512_maskz_permutexvar_ps(0xFFFF, to, r);
}

// (x y z ·) of A, B, C, D, one per 128-bit lane.
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512
SumsXyzAvx512(const __m512 P[4]) {
  return SumsAvx512(P, _mm512_setr_epi32(0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10,
                                         14, 3, 7, 11, 15));
}

// x y z of A, B, C, D in the first 12 floats (then 4 floats of no use): a
// batch's contiguous results.
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512
SumsPackedAvx512(const __m512 P[4]) {
  return SumsAvx512(P, _mm512_setr_epi32(0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11,
                                         12, 13, 14, 15));
}

// Two 8-float halves (lo | hi) as one 16-wide vector.
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512 Join8(
    const float* lo, const float* hi) {
  return _mm512_castpd_ps(_mm512_maskz_insertf64x4(
      0xFF,
      _mm512_maskz_broadcast_f64x4(0xFF, _mm256_castps_pd(_mm256_load_ps(lo))),
      _mm256_castps_pd(_mm256_load_ps(hi)), 1));
}

// 128-bit lanes (a.i, a.j, b.k, b.l) for kImm = _MM_SHUFFLE(l, k, j, i).
template <int kImm>
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) __m512 Lanes128(
    __m512 a, __m512 b) {
  return _mm512_maskz_shuffle_f32x4(0xFFFF, a, b, kImm);
}

// Load8x4 for two blocks: rows pa + oa[0..7] in lanes 0–7, rows
// p + ob[0..7] in lanes 8–15 (the same transposes per 128-bit lane).
EXCLONE_AVX512_KERNEL inline __attribute__((always_inline)) void Load16x4(
    const float* p,
    const std::int32_t* oa,
    const std::int32_t* ob,
    __m512 v[4]) {
  __m512 a[4];
  for (int l = 0; l < 4; ++l) {
    __m512 t = _mm512_maskz_broadcast_f32x4(0xFFFF, _mm_loadu_ps(p + oa[l]));
    t = _mm512_insertf32x4(t, _mm_loadu_ps(p + oa[l + 4]), 1);
    t = _mm512_insertf32x4(t, _mm_loadu_ps(p + ob[l]), 2);
    a[l] = _mm512_insertf32x4(t, _mm_loadu_ps(p + ob[l + 4]), 3);
  }
  const __m512 t0 = _mm512_maskz_unpacklo_ps(0xFFFF, a[0], a[1]);
  const __m512 t1 = _mm512_maskz_unpacklo_ps(0xFFFF, a[2], a[3]);
  const __m512 t2 = _mm512_maskz_unpackhi_ps(0xFFFF, a[0], a[1]);
  const __m512 t3 = _mm512_maskz_unpackhi_ps(0xFFFF, a[2], a[3]);
  v[0] = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
  v[1] = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
  v[2] = _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
  v[3] = _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
}

// Pass 1 of two consecutive blocks (neither reading the last vertex) on 16
// lanes: the AVX2 block's products and sums lane by lane (no FMA); where
// one block has fewer slots, its lanes' G are left as they are (masked
// adds), so both blocks get the AVX2 kernel's bits.
EXCLONE_AVX512_KERNEL void SourceBlockPairAvx512(const SourceBlock& A,
                                                 const SourceBlock& B,
                                                 const Slot* slots,
                                                 const float* x,
                                                 float* rows) {
  __m512 m[4];
  Load16x4(x, A.self, B.self, m);
  __m512 G[9];
  for (int e = 0; e < 9; ++e) G[e] = _mm512_setzero_ps();
  const int nq = std::max(A.num_slots, B.num_slots);
  for (int q = 0; q < nq; ++q) {
    const bool ha = q < A.num_slots, hb = q < B.num_slots;
    const Slot& sa = slots[A.slot_begin + (ha ? q : 0)];
    const Slot& sbb = slots[B.slot_begin + (hb ? q : 0)];
    const __mmask16 mask =
        static_cast<__mmask16>((ha ? 0x00FFu : 0u) | (hb ? 0xFF00u : 0u));
    __m512 mj[4];
    Load16x4(x, ha ? sa.offset : A.self, hb ? sbb.offset : B.self, mj);
    const __m512 g[3] = {Join8(sa.g[0], sbb.g[0]), Join8(sa.g[1], sbb.g[1]),
                         Join8(sa.g[2], sbb.g[2])};
    for (int r = 0; r < 3; ++r) {
      const __m512 dm = _mm512_sub_ps(mj[r], m[r]);
      for (int c = 0; c < 3; ++c) {
        G[3 * r + c] = _mm512_mask_add_ps(G[3 * r + c], mask, G[3 * r + c],
                                          _mm512_mul_ps(dm, g[c]));
      }
    }
  }
  __m512 v[12];
  for (int r = 0; r < 3; ++r) {
    const __m512 t0 = Join8(A.t[3 * r], B.t[3 * r]);
    const __m512 t1 = Join8(A.t[3 * r + 1], B.t[3 * r + 1]);
    const __m512 t2 = Join8(A.t[3 * r + 2], B.t[3 * r + 2]);
    v[r] = _mm512_add_ps(
        _mm512_add_ps(_mm512_mul_ps(t0, m[0]), _mm512_mul_ps(t1, m[1])),
        _mm512_mul_ps(t2, m[2]));
    for (int c = 0; c < 3; ++c) {
      v[3 + 3 * r + c] = _mm512_add_ps(
          _mm512_add_ps(_mm512_mul_ps(t0, G[c]), _mm512_mul_ps(t1, G[3 + c])),
          _mm512_mul_ps(t2, G[6 + c]));
    }
  }
  // As the AVX2 store: 128-bit lane k of r[j][l] is row j of vertex l
  // (k = 0), l + 4 (k = 1) of A, l (k = 2), l + 4 (k = 3) of B; B's rows
  // follow A's. Then per l a 4 × 4 transpose of 128-bit lanes over
  // (r[0][l], r[1][l], r[2][l], 0) gives 4 whole scratch rows (the 4th
  // quarter 0), each one 64-byte store (48 16-byte stores per pair of
  // blocks before: ≈ a quarter of pass 1's instructions).
  __m512 r[3][4];
  for (int j = 0; j < 3; ++j) {
    const __m512 t0 = _mm512_maskz_unpacklo_ps(0xFFFF, v[j], v[3 + 3 * j]);
    const __m512 t1 =
        _mm512_maskz_unpacklo_ps(0xFFFF, v[4 + 3 * j], v[5 + 3 * j]);
    const __m512 t2 = _mm512_maskz_unpackhi_ps(0xFFFF, v[j], v[3 + 3 * j]);
    const __m512 t3 =
        _mm512_maskz_unpackhi_ps(0xFFFF, v[4 + 3 * j], v[5 + 3 * j]);
    r[j][0] = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
    r[j][1] = _mm512_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
    r[j][2] = _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
    r[j][3] = _mm512_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
  }
  const __m512 zero = _mm512_setzero_ps();
  for (int l = 0; l < 4; ++l) {
    const __m512 s0 = Lanes128<0x44>(r[0][l], r[1][l]);  // r0.0 r0.1 r1.0 r1.1
    const __m512 s1 = Lanes128<0xEE>(r[0][l], r[1][l]);  // r0.2 r0.3 r1.2 r1.3
    const __m512 s2 = Lanes128<0x44>(r[2][l], zero);     // r2.0 r2.1 0 0
    const __m512 s3 = Lanes128<0xEE>(r[2][l], zero);     // r2.2 r2.3 0 0
    _mm512_store_ps(rows + kRow * l, Lanes128<0x88>(s0, s2));
    _mm512_store_ps(rows + kRow * (l + 4), Lanes128<0xDD>(s0, s2));
    _mm512_store_ps(rows + kRow * (l + kL), Lanes128<0x88>(s1, s3));
    _mm512_store_ps(rows + kRow * (l + 4 + kL), Lanes128<0xDD>(s1, s3));
  }
}

EXCLONE_AVX512_KERNEL void SourcePassAvx512(const SourceBlock* sb,
                                            std::size_t nsb,
                                            const Slot* slots,
                                            const float* x,
                                            float* scratch) {
  // Pass 1: pairs of blocks on 16 lanes; a block reading the last vertex
  // (and an odd last block) as AVX2.
  for (std::size_t b = 0; b < nsb;) {
    float* rows = scratch + kRow * kL * b;
    if (b + 1 < nsb && !sb[b].reads_last_vertex &&
        !sb[b + 1].reads_last_vertex) {
      SourceBlockPairAvx512(sb[b], sb[b + 1], slots, x, rows);
      b += 2;
    } else {
      SourcePassAvx2(sb + b, 1, slots, x, rows);
      b += 1;
    }
  }
}

EXCLONE_AVX512_KERNEL void TargetPassAvx512(const TargetEntry* te,
                                            std::size_t nt,
                                            const float* scratch,
                                            float* y) {
  // Pass 2: the batches of 4 consecutive target vertices, each one
  // 12-float store; then the last nt mod 4 vertices.
  const std::size_t num_batched = nt - nt % kBatch;
  std::size_t i = 0;
  for (; i < num_batched; i += kBatch) {
    __m512 P[kBatch];
    for (int k = 0; k < kBatch; ++k)
      P[k] = TargetProductsAvx512(te[i + k], scratch);
    _mm512_mask_storeu_ps(y + te[i].out, 0x0FFF, SumsPackedAvx512(P));
  }
  if (i < nt) {
    const std::size_t n = nt - i;
    __m512 P[4];
    for (std::size_t k = 0; k < 4; ++k) {
      P[k] = k < n ? TargetProductsAvx512(te[i + k], scratch)
                   : _mm512_setzero_ps();
    }
    alignas(64) float t[16];
    _mm512_store_ps(t, SumsXyzAvx512(P));
    for (std::size_t k = 0; k < n; ++k) {
      StoreXyz(_mm_load_ps(t + 4 * k), y + te[i + k].out);
    }
  }
}
#endif

}  // namespace

bool GradientAvx512Available() {
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  static const bool has = __builtin_cpu_supports("avx512f");
  return has;
#else
  return false;
#endif
}

bool GradientAvx2Available() {
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

bool GradientSse2Available() {
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  return true;
#else
  return false;
#endif
}

namespace {

// Pass 1 over sb[0, nsb) (rows: their scratch rows).
void RunSourcePass(GradientApply::Simd simd,
                   const SourceBlock* sb,
                   std::size_t nsb,
                   const Slot* slots,
                   const float* x,
                   float* rows) {
  using Simd = GradientApply::Simd;
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  if (simd == Simd::kAvx512) return SourcePassAvx512(sb, nsb, slots, x, rows);
  if (simd == Simd::kAvx2) return SourcePassAvx2(sb, nsb, slots, x, rows);
  if (simd == Simd::kSse2) return SourcePassSse2(sb, nsb, slots, x, rows);
#else
  (void)simd;
#endif
  SourcePassPortable(sb, nsb, slots, x, rows);
}

// Pass 2 over te[0, nt) reading `scratch`.
void RunTargetPass(GradientApply::Simd simd,
                   const TargetEntry* te,
                   std::size_t nt,
                   const float* scratch,
                   float* y) {
  using Simd = GradientApply::Simd;
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  if (simd == Simd::kAvx512) return TargetPassAvx512(te, nt, scratch, y);
  if (simd == Simd::kAvx2) return TargetPassAvx2(te, nt, scratch, y);
  if (simd == Simd::kSse2) return TargetPassSse2(te, nt, scratch, y);
#else
  (void)simd;
#endif
  TargetPassPortable(te, nt, scratch, y);
}

}  // namespace

float* GradientApply::ThreadScratch() const {
  // Per thread, grown once: a fresh buffer per frame would cost its page
  // faults every frame.
  thread_local std::vector<ScratchRow> rows;
  const std::size_t need = scratch_bytes() / sizeof(ScratchRow);
  if (rows.size() < need) rows.resize(need);
  // The zero row the unbound target vertices read (another operator's pass
  // 1 on this thread may have written there).
  std::memset(&rows[need - 1], 0, sizeof(ScratchRow));
  return rows.data()->v;
}

void GradientApply::Apply(const float* x, float* y, Simd simd) const {
  float* scratch = ThreadScratch();
  SourcePass(x, scratch, simd, 0, source_blocks_.size());
  TargetPass(y, scratch, simd, 0, targets_.size());
}

void GradientApply::SourcePass(const float* x,
                               float* scratch,
                               Simd simd,
                               std::size_t block_begin,
                               std::size_t block_end) const {
  RunSourcePass(simd, source_blocks_.data() + block_begin,
                block_end - block_begin, slots_.data(), x,
                scratch + kRow * kL * block_begin);
}

void GradientApply::TargetPass(float* y,
                               const float* scratch,
                               Simd simd,
                               std::size_t entry_begin,
                               std::size_t entry_end) const {
  RunTargetPass(simd, targets_.data() + entry_begin, entry_end - entry_begin,
                scratch, y);
}

GradientApply::Range GradientApply::ChunkRange(int chunk,
                                               int num_chunks) const {
  const long long ns = static_cast<long long>(segment_blocks_.size());
  const std::size_t s0 = static_cast<std::size_t>(ns * chunk / num_chunks);
  const std::size_t s1 =
      static_cast<std::size_t>(ns * (chunk + 1) / num_chunks);
  Range r;
  r.entry_begin = std::min(targets_.size(), kSegment * s0);
  r.entry_end = std::min(targets_.size(), kSegment * s1);
  std::int32_t lo = std::numeric_limits<std::int32_t>::max(), hi = -1;
  for (std::size_t s = s0; s < s1; ++s) {
    if (segment_blocks_[s][1] < 0) continue;  // no bound vertex
    lo = std::min(lo, segment_blocks_[s][0]);
    hi = std::max(hi, segment_blocks_[s][1]);
  }
  if (hi >= 0) {
    // From an even block: the AVX-512 pass 1 then pairs the blocks as the
    // whole Apply does.
    r.block_begin = static_cast<std::size_t>(lo - lo % 2);
    r.block_end = static_cast<std::size_t>(hi) + 1;
  }
  return r;
}

GradientApply::Range GradientApply::SplitRange(int chunk,
                                               int num_chunks) const {
  Range r = ChunkRange(chunk, num_chunks);
  const long long nb = static_cast<long long>(source_blocks_.size());
  auto even = [&](int c) {
    if (c == num_chunks) return static_cast<std::size_t>(nb);
    const long long b = nb * c / num_chunks;
    return static_cast<std::size_t>(b - b % 2);
  };
  r.block_begin = even(chunk);
  r.block_end = even(chunk + 1);
  return r;
}

bool GradientApply::ChunksOverlap(int num_chunks) const {
  std::size_t blocks = 0;
  for (int c = 0; c < num_chunks; ++c) {
    const Range r = ChunkRange(c, num_chunks);
    blocks += r.block_end - r.block_begin;
  }
  // More than a quarter of pass 1 run twice.
  return 4 * blocks > 5 * source_blocks_.size();
}

void GradientApply::ApplyChunk(const float* x,
                               float* y,
                               Simd simd,
                               int chunk,
                               int num_chunks) const {
  const Range r = ChunkRange(chunk, num_chunks);
  float* scratch = ThreadScratch();
  SourcePass(x, scratch, simd, r.block_begin, r.block_end);
  TargetPass(y, scratch, simd, r.entry_begin, r.entry_end);
}

}  // namespace exclone::clone::internal
