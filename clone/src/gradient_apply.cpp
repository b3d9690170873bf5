// The factored gradient-corrected apply (gradient_apply.h): the layout and
// the kernels of its two passes. Not in the paper (it computes the rows of
// MotionInterpolation::kGradientCorrected, motion_gradient.h, without
// assembling them).
#include "gradient_apply.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace exclone::clone::internal {

namespace {
constexpr int kL = GradientApply::kLanes;
using SourceBlock = GradientApply::SourceBlock;
using Slot = GradientApply::Slot;
using TargetBlock = GradientApply::TargetBlock;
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
        return "corner of target vertex " + std::to_string(i) +
               " out of range";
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
          labelled && CornerReachesOtherLip(stencil, v, source_labels,
                                            target_labels[i]);
      const Vec3 c = linear ? Vec3::Zero().eval()
                            : (0.5 * b *
                               (p - source_positions.row(v).transpose()))
                                  .eval();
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
  // The source vertices in use, in index order (neighbouring vertices
  // share cache lines of the motion); row_of: their scratch row.
  std::vector<int> row_of(static_cast<std::size_t>(ns), -1);
  for (int i = 0; i < nt; ++i) {
    if (f.corner[3 * i] < 0) continue;
    for (int k = 0; k < 3; ++k) row_of[f.corner[3 * i + k]] = 0;
  }
  std::vector<int> used;
  for (int s = 0; s < ns; ++s) {
    if (row_of[s] == 0) {
      row_of[s] = static_cast<int>(used.size());
      used.push_back(s);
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
  target_blocks_.resize((static_cast<std::size_t>(nt) + kL - 1) / kL);
  for (std::size_t b = 0; b < target_blocks_.size(); ++b) {
    TargetBlock& blk = target_blocks_[b];
    std::memset(blk.w, 0, sizeof(blk.w));
    std::memset(blk.row, 0, sizeof(blk.row));
    blk.unbound = 0;
    for (int l = 0; l < kL; ++l) {
      const std::size_t i = kL * b + l;
      if (i >= static_cast<std::size_t>(nt) || f.corner[3 * i] < 0) {
        blk.unbound |= 1 << l;
        continue;
      }
      for (int q = 0; q < 3; ++q) {
        blk.row[q][l] = 12 * row_of[f.corner[3 * i + q]];
        for (int e = 0; e < 4; ++e) blk.w[q][e][l] = f.w[12 * i + 4 * q + e];
      }
    }
  }
}

std::size_t GradientApply::layout_bytes() const {
  return source_blocks_.size() * sizeof(SourceBlock) +
         slots_.size() * sizeof(Slot) +
         target_blocks_.size() * sizeof(TargetBlock);
}

namespace {

// Every kernel evaluates the same float expressions in the same order
// (separate multiplies and adds, no FMA: the AVX2 functions do not enable
// it), so all give the same bits:
//   G[3r+c] = ((0 + dm_r g_c) + dm_r g_c) + …  over the slots,
//   a_r     = (T_r0 m_0 + T_r1 m_1) + T_r2 m_2,
//   H_rc    = (T_r0 G_0c + T_r1 G_1c) + T_r2 G_2c,
//   y_r     = Σ_q (((y_r + b a_r) + H_r0 c_0) + H_r1 c_1) + H_r2 c_2.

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
    float* out = rows + 12 * l;
    for (int r = 0; r < 3; ++r) {
      const float* t = &blk.t[3 * r][0];
      out[r] = t[l] * m[0][l] + t[kL + l] * m[1][l] + t[2 * kL + l] * m[2][l];
      for (int c = 0; c < 3; ++c) {
        out[3 + 3 * r + c] = t[l] * G[c][l] + t[kL + l] * G[3 + c][l] +
                             t[2 * kL + l] * G[6 + c][l];
      }
    }
  }
}

// Pass 2 for one block of `lanes` (≤ 8) target vertices.
inline __attribute__((always_inline)) void TargetBlockPortable(
    const TargetBlock& blk, int lanes, const float* scratch, float* out) {
  float s[3][kL];
  for (int a = 0; a < 3; ++a) {
    for (int l = 0; l < kL; ++l) s[a][l] = 0.0f;
  }
  for (int q = 0; q < 3; ++q) {
    for (int l = 0; l < kL; ++l) {
      const float* row = scratch + blk.row[q][l];
      const float b = blk.w[q][0][l], c0 = blk.w[q][1][l],
                  c1 = blk.w[q][2][l], c2 = blk.w[q][3][l];
      for (int a = 0; a < 3; ++a) {
        s[a][l] = s[a][l] + b * row[a];
        s[a][l] = s[a][l] + row[3 + 3 * a] * c0;
        s[a][l] = s[a][l] + row[4 + 3 * a] * c1;
        s[a][l] = s[a][l] + row[5 + 3 * a] * c2;
      }
    }
  }
  for (int l = 0; l < lanes; ++l) {
    const bool zero = (blk.unbound >> l) & 1;
    for (int a = 0; a < 3; ++a) out[3 * l + a] = zero ? 0.0f : s[a][l];
  }
}

inline int Lanes(std::size_t b, std::size_t nt) {
  return static_cast<int>(std::min<std::size_t>(kL, nt - kL * b));
}

void ApplyPortable(const SourceBlock* sb, std::size_t nsb, const Slot* slots,
                   const TargetBlock* tb, std::size_t ntb, std::size_t nt,
                   const float* x, float* scratch, float* y) {
  for (std::size_t b = 0; b < nsb; ++b) {
    SourceBlockPortable(sb[b], slots, x, scratch + 12 * kL * b);
  }
  for (std::size_t b = 0; b < ntb; ++b) {
    TargetBlockPortable(tb[b], Lanes(b, nt), scratch, y + 3 * kL * b);
  }
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define EXCLONE_GRADIENT_HAVE_X86_KERNELS 1

// x0..3, y0..3, z0..3 → x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3 (as the
// linear kernels' Interleave4 in clone_operator.cpp).
inline __attribute__((always_inline)) void Interleave4(__m128 x, __m128 y,
                                                       __m128 z, float* out) {
  const __m128 rxy = _mm_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0));
  const __m128 ryz = _mm_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1));
  const __m128 rzx = _mm_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0));
  _mm_storeu_ps(out, _mm_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0)));
  _mm_storeu_ps(out + 4, _mm_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0)));
  _mm_storeu_ps(out + 8, _mm_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1)));
}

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

// SSE2: each block as two halves of 4 lanes.
void ApplySse2(const SourceBlock* sb, std::size_t nsb, const Slot* slots,
               const TargetBlock* tb, std::size_t ntb, std::size_t nt,
               const float* x, float* scratch, float* y) {
  for (std::size_t b = 0; b < nsb; ++b) {
    const SourceBlock& blk = sb[b];
    float* rows = scratch + 12 * kL * b;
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
        v[r] = _mm_add_ps(_mm_add_ps(_mm_mul_ps(t0, m[0]), _mm_mul_ps(t1, m[1])),
                          _mm_mul_ps(t2, m[2]));
        for (int c = 0; c < 3; ++c) {
          v[3 + 3 * r + c] = _mm_add_ps(
              _mm_add_ps(_mm_mul_ps(t0, G[c]), _mm_mul_ps(t1, G[3 + c])),
              _mm_mul_ps(t2, G[6 + c]));
        }
      }
      for (int k = 0; k < 3; ++k) {
        _MM_TRANSPOSE4_PS(v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]);
        for (int l = 0; l < 4; ++l) {
          _mm_storeu_ps(rows + 12 * (l0 + l) + 4 * k, v[4 * k + l]);
        }
      }
    }
  }
  for (std::size_t b = 0; b < ntb; ++b) {
    const TargetBlock& blk = tb[b];
    float* out = y + 3 * kL * b;
    const int lanes = Lanes(b, nt);
    float tail[3 * kL];
    float* dst = lanes < kL ? tail : out;
    for (int h = 0; h < 2; ++h) {
      const int l0 = 4 * h;
      __m128 s[3] = {_mm_setzero_ps(), _mm_setzero_ps(), _mm_setzero_ps()};
      for (int q = 0; q < 3; ++q) {
        __m128 v[12];
        for (int k = 0; k < 3; ++k) Load4x4(scratch + 4 * k, &blk.row[q][l0], &v[4 * k]);
        const __m128 bq = _mm_load_ps(&blk.w[q][0][l0]);
        const __m128 c0 = _mm_load_ps(&blk.w[q][1][l0]);
        const __m128 c1 = _mm_load_ps(&blk.w[q][2][l0]);
        const __m128 c2 = _mm_load_ps(&blk.w[q][3][l0]);
        for (int a = 0; a < 3; ++a) {
          s[a] = _mm_add_ps(s[a], _mm_mul_ps(bq, v[a]));
          s[a] = _mm_add_ps(s[a], _mm_mul_ps(v[3 + 3 * a], c0));
          s[a] = _mm_add_ps(s[a], _mm_mul_ps(v[4 + 3 * a], c1));
          s[a] = _mm_add_ps(s[a], _mm_mul_ps(v[5 + 3 * a], c2));
        }
      }
      if (blk.unbound) {
        const __m128i bits = _mm_setr_epi32(1 << l0, 2 << l0, 4 << l0, 8 << l0);
        const __m128 keep = _mm_castsi128_ps(_mm_cmpeq_epi32(
            _mm_and_si128(_mm_set1_epi32(blk.unbound), bits),
            _mm_setzero_si128()));
        for (int a = 0; a < 3; ++a) s[a] = _mm_and_ps(s[a], keep);
      }
      Interleave4(s[0], s[1], s[2], dst + 12 * h);
    }
    if (lanes < kL) std::memcpy(out, tail, sizeof(float) * 3 * lanes);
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

__attribute__((target("avx2"))) void ApplyAvx2(
    const SourceBlock* sb, std::size_t nsb, const Slot* slots,
    const TargetBlock* tb, std::size_t ntb, std::size_t nt, const float* x,
    float* scratch, float* y) {
  for (std::size_t b = 0; b < nsb; ++b) {
    const SourceBlock& blk = sb[b];
    float* rows = scratch + 12 * kL * b;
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
    // The transpose of Load8x4: lane l's 4 values in the low half of r[l],
    // lane l + 4's in the high half.
    for (int k = 0; k < 3; ++k) {
      const __m256 t0 = _mm256_unpacklo_ps(v[4 * k], v[4 * k + 1]);
      const __m256 t1 = _mm256_unpacklo_ps(v[4 * k + 2], v[4 * k + 3]);
      const __m256 t2 = _mm256_unpackhi_ps(v[4 * k], v[4 * k + 1]);
      const __m256 t3 = _mm256_unpackhi_ps(v[4 * k + 2], v[4 * k + 3]);
      const __m256 r[4] = {_mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0)),
                           _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2)),
                           _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0)),
                           _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2))};
      for (int l = 0; l < 4; ++l) {
        _mm_storeu_ps(rows + 12 * l + 4 * k, _mm256_castps256_ps128(r[l]));
        _mm_storeu_ps(rows + 12 * (l + 4) + 4 * k, _mm256_extractf128_ps(r[l], 1));
      }
    }
  }
  for (std::size_t b = 0; b < ntb; ++b) {
    const TargetBlock& blk = tb[b];
    float* out = y + 3 * kL * b;
    const int lanes = Lanes(b, nt);
    __m256 s[3] = {_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()};
    for (int q = 0; q < 3; ++q) {
      __m256 v[12];
      for (int k = 0; k < 3; ++k) Load8x4(scratch + 4 * k, blk.row[q], &v[4 * k]);
      const __m256 bq = _mm256_load_ps(blk.w[q][0]);
      const __m256 c0 = _mm256_load_ps(blk.w[q][1]);
      const __m256 c1 = _mm256_load_ps(blk.w[q][2]);
      const __m256 c2 = _mm256_load_ps(blk.w[q][3]);
      for (int a = 0; a < 3; ++a) {
        s[a] = _mm256_add_ps(s[a], _mm256_mul_ps(bq, v[a]));
        s[a] = _mm256_add_ps(s[a], _mm256_mul_ps(v[3 + 3 * a], c0));
        s[a] = _mm256_add_ps(s[a], _mm256_mul_ps(v[4 + 3 * a], c1));
        s[a] = _mm256_add_ps(s[a], _mm256_mul_ps(v[5 + 3 * a], c2));
      }
    }
    if (blk.unbound) {
      const __m256i bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
      const __m256 keep = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
          _mm256_and_si256(_mm256_set1_epi32(blk.unbound), bits),
          _mm256_setzero_si256()));
      for (int a = 0; a < 3; ++a) s[a] = _mm256_and_ps(s[a], keep);
    }
    float tail[3 * kL];
    float* dst = lanes < kL ? tail : out;
    Interleave4(_mm256_castps256_ps128(s[0]), _mm256_castps256_ps128(s[1]),
                _mm256_castps256_ps128(s[2]), dst);
    Interleave4(_mm256_extractf128_ps(s[0], 1), _mm256_extractf128_ps(s[1], 1),
                _mm256_extractf128_ps(s[2], 1), dst + 12);
    if (lanes < kL) std::memcpy(out, tail, sizeof(float) * 3 * lanes);
  }
}
#endif

}  // namespace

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

void GradientApply::Apply(const float* x, float* y, Simd simd) const {
  // Per thread, grown once: a fresh buffer per frame would cost its page
  // faults every frame.
  thread_local std::vector<float> scratch;
  const std::size_t need = scratch_bytes() / sizeof(float);
  if (scratch.size() < need) scratch.resize(need);
  const std::size_t nt = static_cast<std::size_t>(factors_.num_target);
#ifdef EXCLONE_GRADIENT_HAVE_X86_KERNELS
  if (simd == Simd::kAvx2) {
    ApplyAvx2(source_blocks_.data(), source_blocks_.size(), slots_.data(),
              target_blocks_.data(), target_blocks_.size(), nt, x,
              scratch.data(), y);
    return;
  }
  if (simd == Simd::kSse2) {
    ApplySse2(source_blocks_.data(), source_blocks_.size(), slots_.data(),
              target_blocks_.data(), target_blocks_.size(), nt, x,
              scratch.data(), y);
    return;
  }
#endif
  ApplyPortable(source_blocks_.data(), source_blocks_.size(), slots_.data(),
                target_blocks_.data(), target_blocks_.size(), nt, x,
                scratch.data(), y);
}

}  // namespace exclone::clone::internal
