// The speed work on CloneOperator must not change its numbers: the build on
// several threads with the bounded projection queries against the serial
// build with plain unbounded queries (the straightforward loop over the
// vertices), and the compact Apply kernel against a plain loop over the
// CSR entries and the per-vertex formula Σ b_k T_k m_k (eqs 17–18).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>

#include <sys/mman.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "test_heads.h"
#include "ict_facts.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

using test::RandomMotion;

// Equal operators: every binding, transform, deformed-source position and
// matrix entry bit for bit, and the same summary counts.
void ExpectSameOperator(const CloneOperator& a, const CloneSummary& sa,
                        const CloneOperator& b, const CloneSummary& sb) {
  ASSERT_EQ(a.target_bindings().size(), b.target_bindings().size());
  for (std::size_t i = 0; i < a.target_bindings().size(); ++i) {
    const SurfacePoint& p = a.target_bindings()[i];
    const SurfacePoint& q = b.target_bindings()[i];
    ASSERT_EQ(p.triangle, q.triangle) << "target vertex " << i;
    ASSERT_EQ(p.barycentric, q.barycentric) << "target vertex " << i;
  }
  ASSERT_EQ(a.transforms().size(), b.transforms().size());
  for (std::size_t v = 0; v < a.transforms().size(); ++v) {
    ASSERT_EQ(a.transforms()[v], b.transforms()[v]) << "source vertex " << v;
  }
  EXPECT_TRUE(test::MatrixNear(a.deformed_source(), b.deformed_source(), 0));
  const auto& ma = a.matrix();
  const auto& mb = b.matrix();
  ASSERT_EQ(ma.nonZeros(), mb.nonZeros());
  ASSERT_EQ(0, std::memcmp(ma.outerIndexPtr(), mb.outerIndexPtr(),
                           sizeof(int) * (ma.rows() + 1)));
  ASSERT_EQ(0, std::memcmp(ma.innerIndexPtr(), mb.innerIndexPtr(),
                           sizeof(int) * ma.nonZeros()));
  ASSERT_EQ(0, std::memcmp(ma.valuePtr(), mb.valuePtr(),
                           sizeof(float) * ma.nonZeros()));
  EXPECT_EQ(sa.forward_ray_hits, sb.forward_ray_hits);
  EXPECT_EQ(sa.forward_misses, sb.forward_misses);
  EXPECT_EQ(sa.forward_far_hits, sb.forward_far_hits);
  EXPECT_EQ(sa.reverse_ray_hits, sb.reverse_ray_hits);
  EXPECT_EQ(sa.reverse_misses, sb.reverse_misses);
  EXPECT_EQ(sa.reverse_far_hits, sb.reverse_far_hits);
  EXPECT_EQ(sa.lip_flipped_before, sb.lip_flipped_before);
  EXPECT_EQ(sa.lip_flipped_after, sb.lip_flipped_after);
  EXPECT_EQ(sa.warnings, sb.warnings);
}

// The CSR product written out: per row, the entries in stored order,
// accumulated in float from 0 (what Eigen's row-major product does).
std::vector<float> CsrProduct(const CloneOperator::Matrix& m,
                              const std::vector<float>& x) {
  std::vector<float> y(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    float s = 0.0f;
    for (int k = m.outerIndexPtr()[r]; k < m.outerIndexPtr()[r + 1]; ++k) {
      s += m.valuePtr()[k] * x[m.innerIndexPtr()[k]];
    }
    y[r] = s;
  }
  return y;
}

using Kernel = CloneOperator::Kernel;

// Every kernel available here gives the same bits as `expected`.
void ExpectKernelsAgree(const CloneOperator& op, const std::vector<float>& x,
                        const std::vector<float>& expected) {
  for (Kernel k : {Kernel::kAvx512, Kernel::kAvx2, Kernel::kSse2, Kernel::kPortable}) {
    if (!CloneOperator::KernelAvailable(k)) continue;
    std::vector<float> y(expected.size(), std::nanf(""));
    op.Apply(x.data(), y.data(), k);
    for (std::size_t i = 0; i < y.size(); ++i) {
      ASSERT_EQ(y[i], expected[i]) << "kernel " << static_cast<int>(k)
                                   << ", row " << i;
    }
  }
}

// The kernel against the CSR loop (same float terms in the same order:
// equal to 1e-12, i.e. exactly) and against eqs 17–18 in double from the
// bindings and transforms (the float storage: relative 1e-6).
void ExpectApplyMatchesReferences(const CloneOperator& op,
                                  const MeshTopology& source_topology) {
  const std::vector<float> x = RandomMotion(op.num_source_vertices(), 7);
  std::vector<float> y(3 * static_cast<std::size_t>(op.num_target_vertices()),
                       std::nanf(""));
  op.Apply(x.data(), y.data());
  const std::vector<float> csr = CsrProduct(op.matrix(), x);
  for (std::size_t i = 0; i < y.size(); ++i) {
    ASSERT_NEAR(y[i], csr[i], 1e-12) << "row " << i;
  }
  ExpectKernelsAgree(op, x, y);
  const Triangles& tris = source_topology.triangles();
  double max_motion = 0, max_error = 0;
  for (int i = 0; i < op.num_target_vertices(); ++i) {
    const SurfacePoint& b = op.target_bindings()[i];
    Vec3 expected = Vec3::Zero();
    if (b.triangle.is_valid()) {
      for (int k = 0; k < 3; ++k) {
        const int v = tris(b.triangle.value(), k);
        const Vec3 m(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
        expected += b.barycentric[k] * (op.transforms()[v] * m);
      }
    }
    for (int a = 0; a < 3; ++a) {
      max_error = std::max(max_error, std::abs(expected[a] - y[3 * i + a]));
      max_motion = std::max(max_motion, std::abs(expected[a]));
    }
  }
  EXPECT_LE(max_error, 1e-6 * max_motion);
}

// The factored gradient-corrected Apply (MotionInterpolation::
// kGradientCorrected) against the CSR product accumulated in double: other
// float terms in another order (G_s first, then the corners), so equal to
// float rounding only. kFactoredTolerance: ≈100 float epsilons of the
// largest output (measured ≈1e-7–1e-6); an operator that drops or
// misplaces a term is off by O(1e-2) or more. Every kernel gives the same
// bits.
constexpr double kFactoredTolerance = 1e-5;

void ExpectFactoredApplyMatchesCsr(const CloneOperator& op,
                                   const std::vector<float>& x) {
  ASSERT_GT(op.gradient_bytes(), 0u);
  EXPECT_EQ(op.compact_bytes(), 0u);
  const auto& m = op.matrix();
  std::vector<double> ref(static_cast<std::size_t>(m.rows()), 0.0);
  double scale = 0;
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (int k = m.outerIndexPtr()[r]; k < m.outerIndexPtr()[r + 1]; ++k) {
      ref[r] += static_cast<double>(m.valuePtr()[k]) * x[m.innerIndexPtr()[k]];
    }
    scale = std::max(scale, std::abs(ref[r]));
  }
  ASSERT_GT(scale, 0.0);
  std::vector<float> y(ref.size(), std::nanf(""));
  op.Apply(x.data(), y.data());
  double worst = 0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double e = std::abs(y[i] - ref[i]);
    if (!(e <= worst)) {
      worst = e;
      at = i;
    }
  }
  EXPECT_LE(worst, kFactoredTolerance * scale)
      << "row " << at << ": " << y[at] << " vs CSR " << ref[at];
  ExpectKernelsAgree(op, x, y);
}

TEST(CloneKernels, ThreadsAndBoundedQueriesDoNotChangeTheOperator) {
  // A closed mouth: lip lines, lip-restricted projections, shared transforms.
  const test::TestHead src = test::MakeTestHead(26, 36, true, 4);
  const test::TestHead dst = test::MakeTestHead(31, 41, true, 5, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  const LandmarkSet sl = test::TestHeadLandmarks(src.mesh);
  const LandmarkSet tl = test::TestHeadLandmarks(dst.mesh, L);
  for (MotionInterpolation interpolation :
       {MotionInterpolation::kLinear, MotionInterpolation::kGradientCorrected}) {
    SCOPED_TRACE(interpolation == MotionInterpolation::kLinear ? "linear"
                                                               : "gradient");
    CloneOptions serial;
    serial.interpolation = interpolation;
    serial.num_threads = 1;
    serial.projection.bounded_queries = false;
    CloneSummary s1;
    const CloneOperator op1 =
        CloneOperator::Build(src.mesh, sl, dst.mesh, tl, serial, &s1);
    ASSERT_NE(s1.source_lips, "none");
    for (int threads : {2, 3}) {
      CloneOptions o;
      o.interpolation = interpolation;
      o.num_threads = threads;
      CloneSummary s;
      const CloneOperator op = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &s);
      ExpectSameOperator(op1, s1, op, s);
    }
    if (interpolation == MotionInterpolation::kLinear) {
      ExpectApplyMatchesReferences(op1, src.mesh.topology);
    } else {
      ExpectFactoredApplyMatchesCsr(op1,
                                    RandomMotion(op1.num_source_vertices(), 7));
    }
  }
}

TEST(CloneKernels, ApplyMatchesTheCsrProductAfterSaveAndLoad) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false, 0, 9, 9, 10);
  CloneOptions linear;
  linear.interpolation = MotionInterpolation::kLinear;
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh), linear);
  // 23·31-ish target vertices: not a multiple of the 8-vertex block.
  ASSERT_NE(op.num_target_vertices() % 8, 0);
  EXPECT_GT(op.compact_bytes(), 0u);
  ExpectApplyMatchesReferences(op, src.mesh.topology);
  const auto path = test::CreateTestDir() / "op.bin";
  op.Save(path);
  const CloneOperator back = CloneOperator::Load(path);
  EXPECT_EQ(back.compact_bytes(), op.compact_bytes());
  const std::vector<float> x = RandomMotion(op.num_source_vertices(), 3);
  std::vector<float> y1(3 * static_cast<std::size_t>(op.num_target_vertices()));
  std::vector<float> y2 = y1;
  op.Apply(x.data(), y1.data());
  back.Apply(x.data(), y2.data());
  EXPECT_EQ(y1, y2);
}

// The default (gradient-corrected) operator: the factored Apply is the CSR
// product to float rounding, with every kernel; Save and Load keep the
// factored form (version-2 file) and its bits.
TEST(CloneKernels, FactoredGradientApplyMatchesTheCsrProductAfterSaveAndLoad) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false, 0, 9, 9, 10);
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh));
  ASSERT_NE(op.num_target_vertices() % 8, 0);
  const std::vector<float> x = RandomMotion(op.num_source_vertices(), 3);
  ExpectFactoredApplyMatchesCsr(op, x);
  const auto path = test::CreateTestDir() / "gradient_op.bin";
  op.Save(path);
  {
    std::ifstream is(path, std::ios::binary);
    char magic[10];
    is.read(magic, 10);
    EXPECT_EQ(std::string(magic, 10), "EXCLONEOP2");
  }
  const CloneOperator back = CloneOperator::Load(path);
  EXPECT_EQ(back.gradient_bytes(), op.gradient_bytes());
  std::vector<float> y1(3 * static_cast<std::size_t>(op.num_target_vertices()));
  std::vector<float> y2 = y1;
  op.Apply(x.data(), y1.data());
  back.Apply(x.data(), y2.data());
  EXPECT_EQ(y1, y2);
}

// Pass 2 runs the target vertices in the order of their corners' scratch
// rows (computed at construction and again at Load, not saved) and scatters
// the results: a copy, a moved-from copy's target and a saved-and-loaded
// operator give the frames of the original bit for bit with every kernel,
// every output is written (NaN- and inf-filled results end equal), and the
// frames are the CSR product to float rounding.
TEST(CloneKernels, ScatteredTargetOrderGivesTheSameFramesAfterCopyAndLoad) {
  const test::TestHead src = test::MakeTestHead(26, 36, true, 4);
  const test::TestHead dst = test::MakeTestHead(31, 41, true, 5, 9, 9, 10);
  const Eigen::Matrix3d L =
      Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh, L));
  ASSERT_GT(op.gradient_bytes(), 0u);
  const CloneOperator copy = op;
  CloneOperator to_move = op;
  const CloneOperator moved = std::move(to_move);
  const auto path = test::CreateTestDir() / "scattered_op.bin";
  op.Save(path);
  const CloneOperator loaded = CloneOperator::Load(path);
  const std::size_t ny = 3 * static_cast<std::size_t>(op.num_target_vertices());
  for (unsigned seed : {5u, 6u}) {
    const std::vector<float> x = RandomMotion(op.num_source_vertices(), seed);
    ExpectFactoredApplyMatchesCsr(op, x);
    std::vector<float> y(ny, std::nanf(""));
    op.Apply(x.data(), y.data());
    for (const CloneOperator* other : {&copy, &moved, &loaded}) {
      ExpectKernelsAgree(*other, x, y);
      std::vector<float> z(ny, std::numeric_limits<float>::infinity());
      other->Apply(x.data(), z.data());
      EXPECT_EQ(z, y);
    }
  }
}

// A file whose matrix is not one triangle per target vertex (here a single
// entry coupling x of a target vertex to y of a source vertex) has no
// compact form; Apply must still compute the CSR product.
TEST(CloneKernels, ForeignMatrixStructureFallsBackToTheCsrProduct) {
  const auto path = test::CreateTestDir() / "foreign.bin";
  {
    std::ofstream os(path, std::ios::binary);
    const char magic[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P', '1'};
    os.write(magic, 10);
    const std::int32_t ns = 2, nt = 2;
    const std::int64_t nnz = 2;
    os.write(reinterpret_cast<const char*>(&ns), 4);
    os.write(reinterpret_cast<const char*>(&nt), 4);
    os.write(reinterpret_cast<const char*>(&nnz), 8);
    const int outer[7] = {0, 1, 1, 1, 1, 1, 2};
    const int inner[2] = {4, 0};
    const float values[2] = {2.0f, -3.0f};
    os.write(reinterpret_cast<const char*>(outer), sizeof(outer));
    os.write(reinterpret_cast<const char*>(inner), sizeof(inner));
    os.write(reinterpret_cast<const char*>(values), sizeof(values));
    const double neutral[6] = {0};  // 2 vertices × 3, each mesh
    os.write(reinterpret_cast<const char*>(neutral), sizeof(neutral));
    os.write(reinterpret_cast<const char*>(neutral), sizeof(neutral));
  }
  const CloneOperator op = CloneOperator::Load(path);
  EXPECT_EQ(op.compact_bytes(), 0u);
  const std::vector<float> x = {1, 2, 3, 4, 5, 6};
  std::vector<float> y(6, 99.0f);
  op.Apply(x.data(), y.data());
  EXPECT_EQ(y, (std::vector<float>{10, 0, 0, 0, 0, -3}));
}

// Writes an operator file whose target vertex i is driven by the source
// vertices drivers[i] (sorted; empty: unbound), values from `seed`.
void WriteOneTriangleOperator(const std::filesystem::path& path, int ns,
                              const std::vector<std::vector<int>>& drivers,
                              unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  std::vector<int> outer = {0}, inner;
  std::vector<float> values;
  for (const std::vector<int>& vs : drivers) {
    for (int a = 0; a < 3; ++a) {
      for (int v : vs) {
        for (int c = 0; c < 3; ++c) {
          inner.push_back(3 * v + c);
          values.push_back(u(rng));
        }
      }
      outer.push_back(static_cast<int>(inner.size()));
    }
  }
  std::ofstream os(path, std::ios::binary);
  const char magic[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P', '1'};
  os.write(magic, 10);
  const std::int32_t nt = static_cast<std::int32_t>(drivers.size());
  const std::int64_t nnz = static_cast<std::int64_t>(inner.size());
  os.write(reinterpret_cast<const char*>(&ns), 4);
  os.write(reinterpret_cast<const char*>(&nt), 4);
  os.write(reinterpret_cast<const char*>(&nnz), 8);
  os.write(reinterpret_cast<const char*>(outer.data()), 4 * outer.size());
  os.write(reinterpret_cast<const char*>(inner.data()), 4 * inner.size());
  os.write(reinterpret_cast<const char*>(values.data()), 4 * values.size());
  const std::vector<double> neutral(3 * static_cast<std::size_t>(ns + nt), 0.0);
  os.write(reinterpret_cast<const char*>(neutral.data()), 8 * neutral.size());
}

// Floats that end exactly where an inaccessible page begins: a kernel that
// reads (or writes) one float past them crashes.
class GuardedFloats {
 public:
  explicit GuardedFloats(std::size_t n) : n_(n) {
    page_ = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    bytes_ = ((n * sizeof(float) + page_ - 1) / page_ + 1) * page_;
    base_ = static_cast<char*>(mmap(nullptr, bytes_, PROT_READ | PROT_WRITE,
                                    MAP_PRIVATE | MAP_ANONYMOUS, -1, 0));
    if (base_ == MAP_FAILED) base_ = nullptr;
    if (base_) mprotect(base_ + bytes_ - page_, page_, PROT_NONE);
  }
  ~GuardedFloats() {
    if (base_) munmap(base_, bytes_);
  }
  bool ok() const { return base_ != nullptr; }
  float* data() {
    return reinterpret_cast<float*>(base_ + bytes_ - page_) - n_;
  }

 private:
  std::size_t n_, page_ = 0, bytes_ = 0;
  char* base_ = nullptr;
};

// 17 target vertices = two full blocks of 8 and one of 1: the first reads
// only source vertices 0–2 (the 16-byte loads), the second also the last
// source vertex 3 in one lane (a flagged block) and has an unbound lane.
// With the motion and the result each right before an inaccessible page,
// every kernel must give the CSR product exactly.
TEST(CloneKernels, KernelsStayInsideTheMotionAndTheResult) {
  const int ns = 4;
  std::vector<std::vector<int>> drivers = {
      {0, 1, 2}, {1}, {0, 2}, {2}, {0, 1}, {0, 1, 2}, {1, 2}, {0},
      {0, 1, 2}, {2}, {}, {1, 3}, {0}, {0, 1, 2}, {1, 2}, {2},
      {2, 3}};
  const auto path = test::CreateTestDir() / "compact.bin";
  WriteOneTriangleOperator(path, ns, drivers, 11);
  const CloneOperator op = CloneOperator::Load(path);
  ASSERT_GT(op.compact_bytes(), 0u);
  GuardedFloats x(3 * ns), y(3 * drivers.size());
  ASSERT_TRUE(x.ok() && y.ok());
  const std::vector<float> motion = RandomMotion(ns, 5);
  std::copy(motion.begin(), motion.end(), x.data());
  const std::vector<float> csr = CsrProduct(op.matrix(), motion);
  for (Kernel k :
       {Kernel::kAuto, Kernel::kAvx512, Kernel::kAvx2, Kernel::kSse2, Kernel::kPortable}) {
    if (!CloneOperator::KernelAvailable(k)) continue;
    std::fill(y.data(), y.data() + csr.size(), std::nanf(""));
    op.Apply(x.data(), y.data(), k);
    for (std::size_t i = 0; i < csr.size(); ++i) {
      ASSERT_EQ(y.data()[i], csr[i]) << "kernel " << static_cast<int>(k)
                                     << ", row " << i;
    }
  }
  EXPECT_EQ(csr[30], 0.0f);  // the unbound vertex 10
}

// A gradient-corrected operator written by hand as a version-2 file: the
// factors (stencil g_sj, T_s, per target vertex 3 corners with b_k and
// c_k) and the CSR matrix computed from them in double by the formula
// rows(i) = Σ_k b_k T_k E_k + Σ_j (g_kj·c_k) T_k (E_j − E_k).
struct HandFactors {
  int ns = 0;
  std::vector<int> offset{0}, neighbor, corner;
  std::vector<float> g, t, w;
};

void WriteFactoredOperator(const std::filesystem::path& path,
                           const HandFactors& f, bool version2,
                           float tamper = 0.0f) {
  const int nt = static_cast<int>(f.corner.size() / 3);
  std::vector<int> outer = {0}, inner;
  std::vector<float> values;
  for (int i = 0; i < nt; ++i) {
    std::map<int, Eigen::Matrix3d> blocks;
    if (f.corner[3 * i] >= 0) {
      for (int k = 0; k < 3; ++k) {
        const int v = f.corner[3 * i + k];
        Eigen::Matrix3d T;
        for (int e = 0; e < 9; ++e) T(e / 3, e % 3) = f.t[9 * v + e];
        const float* wk = &f.w[12 * i + 4 * k];
        const Eigen::Vector3d c(wk[1], wk[2], wk[3]);
        auto add = [&](int u, const Eigen::Matrix3d& B) {
          auto it = blocks.find(u);
          if (it == blocks.end()) {
            blocks.emplace(u, B);
          } else {
            it->second += B;
          }
        };
        add(v, static_cast<double>(wk[0]) * T);
        for (int q = f.offset[v]; q < f.offset[v + 1]; ++q) {
          const double sj = Eigen::Vector3d(f.g[3 * q], f.g[3 * q + 1],
                                            f.g[3 * q + 2]).dot(c);
          add(f.neighbor[q], sj * T);
          add(v, -sj * T);
        }
      }
    }
    for (int a = 0; a < 3; ++a) {
      for (const auto& [v, B] : blocks) {
        for (int c = 0; c < 3; ++c) {
          inner.push_back(3 * v + c);
          values.push_back(static_cast<float>(B(a, c)));
        }
      }
      outer.push_back(static_cast<int>(inner.size()));
    }
  }
  std::ofstream os(path, std::ios::binary);
  const char magic[10] = {'E', 'X', 'C', 'L', 'O', 'N', 'E', 'O', 'P',
                          version2 ? '2' : '1'};
  os.write(magic, 10);
  auto put = [&](const auto* p, std::size_t n) {
    os.write(reinterpret_cast<const char*>(p), sizeof(*p) * n);
  };
  const std::int32_t ns = f.ns, nt32 = nt;
  const std::int64_t nnz = static_cast<std::int64_t>(inner.size());
  put(&ns, 1);
  put(&nt32, 1);
  put(&nnz, 1);
  put(outer.data(), outer.size());
  put(inner.data(), inner.size());
  put(values.data(), values.size());
  const std::vector<double> neutral(3 * static_cast<std::size_t>(ns + nt), 0.0);
  put(neutral.data(), neutral.size());
  if (!version2) return;
  os.write("GRAD", 4);
  const std::int32_t entries = static_cast<std::int32_t>(f.neighbor.size());
  put(&entries, 1);
  put(f.offset.data(), f.offset.size());
  put(f.neighbor.data(), f.neighbor.size());
  put(f.g.data(), f.g.size());
  put(f.t.data(), f.t.size());
  put(f.corner.data(), f.corner.size());
  std::vector<float> w = f.w;
  w[5] += tamper;  // target 0, corner 1, c_x
  put(w.data(), w.size());
}

// 20 source vertices, all in use: blocks of 8, 8 and 4 (+4 padding lanes);
// rings of 0 (a boundary vertex: G = 0) to 5 neighbours, none reaching
// vertex 19 from the first two blocks (their 16-byte loads end at most at
// vertex 18's 4th float, inside the motion); the third block holds the last
// vertex (a flagged block). 17 target vertices: a partial last block, one
// unbound vertex, one corner interpolated linearly (c = 0). With the motion
// and the result each right before an inaccessible page, every kernel must
// match the CSR product (and each other); a version-1 file of the same
// operator loads and runs the CSR product; a factored section that does
// not match its matrix, and an unknown version, are refused.
TEST(CloneKernels, FactoredKernelsStayInsideTheMotionAndTheResult) {
  HandFactors f;
  f.ns = 20;
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int s = 0; s < f.ns; ++s) {
    const int ring = s % 5 == 0 ? 0 : 2 + s % 4;
    for (int q = 0; q < ring; ++q) {
      f.neighbor.push_back(s < 16 ? (s + 1 + 3 * q) % 19 : (s + 1 + 3 * q) % 20);
      for (int c = 0; c < 3; ++c) f.g.push_back(2.0f * u(rng));
    }
    f.offset.push_back(static_cast<int>(f.neighbor.size()));
    for (int e = 0; e < 9; ++e) f.t.push_back(u(rng) + (e % 4 == 0 ? 1.0f : 0.0f));
  }
  const int nt = 17;
  for (int i = 0; i < nt; ++i) {
    for (int k = 0; k < 3; ++k) {
      f.corner.push_back(i == 10 ? -1 : (i + (k == 0 ? 0 : k == 1 ? 1 : 3)) % 20);
      const bool linear = i == 4 && k == 2;
      f.w.push_back(i == 10 ? 0.0f : 0.5f + 0.5f * u(rng));
      for (int c = 0; c < 3; ++c) {
        f.w.push_back(i == 10 || linear ? 0.0f : 0.5f * u(rng));
      }
    }
  }
  const auto dir = test::CreateTestDir();
  WriteFactoredOperator(dir / "factored.bin", f, true);
  const CloneOperator op = CloneOperator::Load(dir / "factored.bin");
  ASSERT_GT(op.gradient_bytes(), 0u);
  GuardedFloats x(3 * f.ns), y(3 * nt);
  ASSERT_TRUE(x.ok() && y.ok());
  const std::vector<float> motion = RandomMotion(f.ns, 5);
  std::copy(motion.begin(), motion.end(), x.data());
  const Eigen::VectorXd ref =
      op.matrix().cast<double>() *
      Eigen::Map<const Eigen::VectorXf>(motion.data(), 3 * f.ns).cast<double>();
  const double scale = ref.cwiseAbs().maxCoeff();
  std::vector<float> first;
  for (Kernel k :
       {Kernel::kAuto, Kernel::kAvx512, Kernel::kAvx2, Kernel::kSse2, Kernel::kPortable}) {
    if (!CloneOperator::KernelAvailable(k)) continue;
    std::fill(y.data(), y.data() + 3 * nt, std::nanf(""));
    op.Apply(x.data(), y.data(), k);
    std::vector<float> got(y.data(), y.data() + 3 * nt);
    for (int i = 0; i < 3 * nt; ++i) {
      ASSERT_NEAR(got[i], ref[i], kFactoredTolerance * scale)
          << "kernel " << static_cast<int>(k) << ", row " << i;
    }
    if (first.empty()) first = got;
    EXPECT_EQ(got, first) << "kernel " << static_cast<int>(k);
  }
  EXPECT_EQ(first[30], 0.0f);  // the unbound vertex 10
  EXPECT_EQ(first[31], 0.0f);

  WriteFactoredOperator(dir / "v1.bin", f, false);
  const CloneOperator v1 = CloneOperator::Load(dir / "v1.bin");
  EXPECT_EQ(v1.gradient_bytes(), 0u);
  std::vector<float> yv1(3 * nt);
  v1.Apply(motion.data(), yv1.data());
  const Eigen::VectorXf csr =
      op.matrix() * Eigen::Map<const Eigen::VectorXf>(motion.data(), 3 * f.ns);
  EXPECT_EQ(yv1, std::vector<float>(csr.data(), csr.data() + csr.size()));

  WriteFactoredOperator(dir / "tampered.bin", f, true, 0.25f);
  EXPECT_THROW(CloneOperator::Load(dir / "tampered.bin"), IoError);
  {
    std::fstream fs(dir / "factored.bin",
                    std::ios::binary | std::ios::in | std::ios::out);
    fs.seekp(9);
    fs.put('3');
  }
  try {
    CloneOperator::Load(dir / "factored.bin");
    ADD_FAILURE() << "a version-3 file loaded";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("version"), std::string::npos) << e.what();
  }
}

// The 68 Multi-PIE vertices + mouth corners of ICT's regions file.
void IctLandmarkIds(std::vector<int>* ids, std::vector<std::string>* names) {
  test::ReadIctFacts(test::SharedData("faces/ict_facekit/regions_and_landmarks.txt"))
      .HandLandmarks(ids, names);
}

void ExpectSameAsSerialUnbounded(const Mesh& source, const LandmarkSet& sl,
                                 const Mesh& target, const LandmarkSet& tl,
                                 MotionInterpolation interpolation) {
  CloneOptions o;
  o.interpolation = interpolation;
  o.morph.affine = true;
  o.num_threads = 1;
  o.projection.bounded_queries = false;
  CloneSummary s1, s2;
  const CloneOperator op1 = CloneOperator::Build(source, sl, target, tl, o, &s1);
  ASSERT_EQ(s1.source_lips, "open_slit");
  o.num_threads = 2;
  o.projection.bounded_queries = true;
  const CloneOperator op2 = CloneOperator::Build(source, sl, target, tl, o, &s2);
  ExpectSameOperator(op1, s1, op2, s2);
  if (interpolation == MotionInterpolation::kLinear) {
    ExpectApplyMatchesReferences(op2, source.topology);
  } else {
    ExpectFactoredApplyMatchesCsr(op2, RandomMotion(op2.num_source_vertices(), 9));
  }
}

// ICT → identity_sample (same topology, another person; open mouth slit):
// the real case, 11k vertices on both sides.
TEST(CloneKernels, IctBuildIsTheSameAsTheSerialUnboundedBuild) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh source = ReadObj(test::SharedData("faces/ict_facekit/neutral.obj"));
  const Mesh target =
      ReadObj(test::SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  std::vector<int> ids;
  std::vector<std::string> names;
  IctLandmarkIds(&ids, &names);
  ASSERT_EQ(ids.size(), 70u);
  for (MotionInterpolation interpolation :
       {MotionInterpolation::kLinear, MotionInterpolation::kGradientCorrected}) {
    ExpectSameAsSerialUnbounded(source, LandmarksFromVertices(source, ids, names),
                                target, LandmarksFromVertices(target, ids, names),
                                interpolation);
  }
}

// The remeshed target split 1→4 (as the benchmark does): the four children
// of a triangle are coplanar, so rays through their shared edges hit two
// triangles at the same |t| and the tie rule of the tree decides.
TEST(CloneKernels, SubdividedRemeshedTargetIsTheSameAsTheSerialUnboundedBuild) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh source = ReadObj(test::SharedData("faces/ict_facekit/neutral.obj"));
  const Mesh remeshed =
      ReadObj(test::SharedData("bench/ict_remeshed/identity_sample/target.obj"));
  // Midpoint subdivision keeps the remeshed surface (and its landmarks).
  const Mesh target = SubdivideMidpoint(remeshed);
  std::vector<int> ids;
  std::vector<std::string> names;
  IctLandmarkIds(&ids, &names);
  const Vertices identity =
      ReadObjPositions(test::SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const int v = ids[k];
    list.push_back({{"name", names[k]},
                    {"position", {identity(v, 0), identity(v, 1), identity(v, 2)}}});
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  const LandmarkSet sl = LandmarksFromVertices(source, ids, names);
  const LandmarkSet tl = ParseLandmarks(doc.dump(), "target", target);
  for (MotionInterpolation interpolation :
       {MotionInterpolation::kLinear, MotionInterpolation::kGradientCorrected}) {
    ExpectSameAsSerialUnbounded(source, sl, target, tl, interpolation);
  }
}

}  // namespace
}  // namespace exclone::clone
