// Gradient-corrected interpolation (motion_gradient.h,
// MotionInterpolation::kGradientCorrected) against analytic fields: linear
// fields exactly, quadratic fields exactly where the 1-ring gradient is
// exact (symmetric rings), and on a sphere with an error of higher order in
// the edge length than linear interpolation's.
#include "exclone/clone/motion_gradient.h"

#include <cmath>
#include <cstring>
#include <map>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/errors.h"
#include "test_heads.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

constexpr double kPi = 3.14159265358979323846;

// n×n squares on [0, 1]² (z = 0), each split along one diagonal; interior
// vertices moved by up to `jitter` of the spacing.
Mesh PlanarGrid(int n, double jitter, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-jitter, jitter);
  Mesh m;
  m.positions.resize((n + 1) * (n + 1), 3);
  const double h = 1.0 / n;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const bool interior = i > 0 && i < n && j > 0 && j < n;
      m.positions.row(i * (n + 1) + j) =
          Eigen::RowVector3d(h * (j + (interior ? u(rng) : 0.0)),
                             h * (i + (interior ? u(rng) : 0.0)), 0.0);
    }
  }
  Triangles t(2 * n * n, 3);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      t.row(k++) << a, b, d;
      t.row(k++) << a, d, c;
    }
  }
  m.topology = MeshTopology::FromTriangles(m.num_vertices(), t);
  return m;
}

// Unit-radius latitude–longitude sphere with poles, nu bands, nv sectors.
Mesh Sphere(int nu, int nv) {
  Mesh m;
  const int n = 2 + (nu - 1) * nv;
  m.positions.resize(n, 3);
  m.positions.row(0) << 0, 1, 0;
  m.positions.row(n - 1) << 0, -1, 0;
  auto id = [&](int i, int j) { return 1 + (i - 1) * nv + (j % nv); };
  for (int i = 1; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double th = kPi * i / nu, ph = 2 * kPi * j / nv;
      m.positions.row(id(i, j)) << std::sin(th) * std::sin(ph), std::cos(th),
          std::sin(th) * std::cos(ph);
    }
  }
  std::vector<std::array<int, 3>> t;
  for (int j = 0; j < nv; ++j) {
    t.push_back({0, id(1, j + 1), id(1, j)});
    t.push_back({n - 1, id(nu - 1, j), id(nu - 1, j + 1)});
    for (int i = 1; i + 1 < nu; ++i) {
      t.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      t.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  }
  Triangles tris(static_cast<int>(t.size()), 3);
  for (std::size_t k = 0; k < t.size(); ++k) {
    tris.row(static_cast<int>(k)) << t[k][0], t[k][1], t[k][2];
  }
  m.topology = MeshTopology::FromTriangles(n, tris);
  return m;
}

Vec3 LinearField(const Vec3& x) {
  Mat3 A;
  A << 0.3, -0.2, 0.5, 0.1, 0.4, -0.3, -0.6, 0.2, 0.1;
  return A * x + Vec3(0.1, -0.2, 0.3);
}

Vec3 QuadraticField(const Vec3& x) {
  return LinearField(x) + Vec3(0.7 * x.x() * x.x() - 0.4 * x.x() * x.y(),
                               0.5 * x.y() * x.y() + 0.3 * x.x() * x.z(),
                               -0.6 * x.x() * x.y() + 0.2 * x.z() * x.z());
}

template <typename F>
Vertices Sample(const Vertices& p, F f) {
  Vertices m(p.rows(), 3);
  for (int i = 0; i < p.rows(); ++i) m.row(i) = f(p.row(i).transpose()).transpose();
  return m;
}

// Interpolated value at barycentric b in triangle t: linear or corrected.
Vec3 Interpolate(const Mesh& mesh, const GradientStencil& s, const Vertices& m,
                 int t, const Vec3& b, bool corrected) {
  const Triangles& tris = mesh.topology.triangles();
  Vec3 out = Vec3::Zero();
  if (!corrected) {
    for (int k = 0; k < 3; ++k) out += b[k] * m.row(tris(t, k)).transpose();
    return out;
  }
  std::vector<std::pair<int, double>> w;
  GradientCorrectedWeights(s, mesh.positions, {tris(t, 0), tris(t, 1), tris(t, 2)},
                           b, &w);
  double sum = 0;
  for (const auto& [v, x] : w) {
    out += x * m.row(v).transpose();
    sum += x;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  return out;
}

Vec3 RandomBarycentric(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  double a = u(rng), b = u(rng);
  if (a + b > 1) {
    a = 1 - a;
    b = 1 - b;
  }
  return Vec3(1 - a - b, a, b);
}

TEST(MotionGradient, LinearFieldHasItsExactGradientAndIsInterpolatedExactly) {
  const Mesh mesh = PlanarGrid(12, 0.3, 1);
  GradientStencilOptions o;
  o.boundary_vertices = true;  // one-sided rings are exact for linear fields
  const GradientStencil s = ComputeGradientStencil(mesh.topology, mesh.positions, o);
  const Vertices m = Sample(mesh.positions, LinearField);
  Mat3 A;
  A << 0.3, -0.2, 0.5, 0.1, 0.4, -0.3, -0.6, 0.2, 0.1;
  Mat3 tangent = A;
  tangent.col(2).setZero();  // G n = 0, n = ±z
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    ASSERT_GT(s.offset[v + 1], s.offset[v]) << "vertex " << v;
    ASSERT_TRUE(test::MatrixNear(s.Gradient(m, v), tangent, 1e-12)) << "vertex " << v;
  }
  std::mt19937 rng(3);
  for (int t = 0; t < mesh.topology.num_triangles(); ++t) {
    const Vec3 b = RandomBarycentric(rng);
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      p += b[k] * mesh.positions.row(mesh.topology.triangles()(t, k)).transpose();
    }
    EXPECT_TRUE(test::MatrixNear(Interpolate(mesh, s, m, t, b, true),
                                 LinearField(p), 1e-12));
  }
}

// On a regular grid every interior 1-ring is point-symmetric, so the
// least-squares gradient of a quadratic is exact (central differences) and
// the corrected interpolation reproduces the quadratic in every triangle
// whose corners are interior; linear interpolation errs by ½ Σ b dᵀHd.
TEST(MotionGradient, QuadraticFieldIsExactWhereTheGradientIsExact) {
  const int n = 10;
  const Mesh mesh = PlanarGrid(n, 0.0, 1);
  const GradientStencil s = ComputeGradientStencil(mesh.topology, mesh.positions);
  const Vertices m = Sample(mesh.positions, QuadraticField);
  std::mt19937 rng(5);
  double worst_corrected = 0, worst_linear = 0;
  int checked = 0;
  for (int t = 0; t < mesh.topology.num_triangles(); ++t) {
    bool interior = true;
    for (int k = 0; k < 3; ++k) {
      const Vec3 x = mesh.positions.row(mesh.topology.triangles()(t, k)).transpose();
      interior &= x.x() > 1e-9 && x.x() < 1 - 1e-9 && x.y() > 1e-9 &&
                  x.y() < 1 - 1e-9;
    }
    if (!interior) continue;
    const Vec3 b = RandomBarycentric(rng);
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      p += b[k] * mesh.positions.row(mesh.topology.triangles()(t, k)).transpose();
    }
    worst_corrected = std::max(
        worst_corrected, (Interpolate(mesh, s, m, t, b, true) - QuadraticField(p)).norm());
    worst_linear = std::max(
        worst_linear, (Interpolate(mesh, s, m, t, b, false) - QuadraticField(p)).norm());
    ++checked;
  }
  EXPECT_EQ(checked, 2 * (n - 2) * (n - 2));
  EXPECT_LT(worst_corrected, 1e-13);
  EXPECT_GT(worst_linear, 1e-3);  // h = 0.1, |H| ≈ 1: ≈ h²/8 · |H|
}

// A quadratic in 3-D restricted to the unit sphere, sampled at the vertices;
// the truth at the bound point p of a flat triangle is the field at the
// sphere point above it (p/|p|, what the clone's target vertex is). Linear
// interpolation is second order in the edge length; the corrected one must
// be far smaller and converge faster.
TEST(MotionGradient, SphereErrorIsOfHigherOrderThanLinear) {
  auto errors = [](int nu, double* linear, double* corrected) {
    const Mesh mesh = Sphere(nu, 2 * nu);
    const GradientStencil s = ComputeGradientStencil(mesh.topology, mesh.positions);
    const Vertices m = Sample(mesh.positions, QuadraticField);
    std::mt19937 rng(11);
    *linear = *corrected = 0;
    const int nt = mesh.topology.num_triangles();
    for (int t = 0; t < nt; ++t) {
      const Vec3 b = RandomBarycentric(rng);
      Vec3 p = Vec3::Zero();
      for (int k = 0; k < 3; ++k) {
        p += b[k] * mesh.positions.row(mesh.topology.triangles()(t, k)).transpose();
      }
      const Vec3 truth = QuadraticField(p.normalized());
      *linear += (Interpolate(mesh, s, m, t, b, false) - truth).norm() / nt;
      *corrected += (Interpolate(mesh, s, m, t, b, true) - truth).norm() / nt;
    }
  };
  double l1, c1, l2, c2;
  errors(16, &l1, &c1);
  errors(32, &l2, &c2);
  // Orders from the halving of h: linear 2 (ratio 4), corrected ≥ 3
  // (ratio ≥ 8 from the O(h³) remainder; measured 4.0 and 9.0, mean errors
  // 5.4e-3 / 5.0e-4 at nu = 16).
  EXPECT_GT(l1 / l2, 3.5);
  EXPECT_LT(l1 / l2, 4.5);
  EXPECT_GT(c1 / c2, 6.5);
  EXPECT_LT(c1, 0.15 * l1);
}

TEST(MotionGradient, DegenerateRingsAndBadInputs) {
  // Vertices whose rings are collinear: a fan of two triangles sharing a
  // vertex whose neighbours all lie on one line through it.
  Mesh mesh;
  mesh.positions.resize(5, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0, 1, -1, 0;
  Triangles t(2, 3);
  t << 0, 1, 3, 1, 2, 3;
  mesh.topology = MeshTopology::FromTriangles(5, t);
  GradientStencilOptions o;
  o.boundary_vertices = true;
  const GradientStencil s = ComputeGradientStencil(mesh.topology, mesh.positions, o);
  EXPECT_EQ(s.offset[5], s.offset[4]);  // isolated vertex 4: no ring
  EXPECT_GT(s.offset[1], s.offset[0]);
  // Default: boundary vertices (all of these) are linear.
  const GradientStencil d = ComputeGradientStencil(mesh.topology, mesh.positions);
  EXPECT_TRUE(d.neighbor.empty());
  EXPECT_THROW(ComputeGradientStencil(mesh.topology, Vertices::Zero(4, 3)),
               InvalidInputError);
  EXPECT_THROW(ComputeGradientStencil(mesh.topology, mesh.positions, {},
                                      std::vector<int>(3, 0)),
               InvalidInputError);
  o.min_eigenvalue_ratio = 1.0;
  EXPECT_FALSE(o.Check());
  EXPECT_THROW(ComputeGradientStencil(mesh.topology, mesh.positions, o),
               InvalidInputError);
}

CloneOptions Corrected() {
  CloneOptions o;
  o.interpolation = MotionInterpolation::kGradientCorrected;
  return o;
}

// The operator's rows are Σ_k b_k T_k [m_k + ½ G_k (p − x_k)] (the formula
// written out from the bindings, the transforms and the stencil's G); Apply
// (the factored form, gradient_apply.h) equals the CSR product to float
// rounding; Save and Load keep it; on a self-clone (every binding at a vertex, p = x_k) the
// correction vanishes and the motion is reproduced.
TEST(GradientCorrectedOperator, RowsAreTheFormulaAndSurviveSaveAndLoad) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false, 0, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  CloneSummary s;
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh, L), Corrected(), &s);
  EXPECT_EQ(op.compact_bytes(), 0u);
  EXPECT_GT(s.nonzeros, 27u * dst.mesh.num_vertices());
  const GradientStencil st = ComputeGradientStencil(src.mesh.topology, src.mesh.positions);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Triangles& tris = src.mesh.topology.triangles();
  Vertices expected(dst.mesh.num_vertices(), 3);
  for (int i = 0; i < dst.mesh.num_vertices(); ++i) {
    const SurfacePoint& b = op.target_bindings()[i];
    ASSERT_TRUE(b.triangle.is_valid());
    Vec3 p = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      p += b.barycentric[k] * src.mesh.positions.row(tris(b.triangle.value(), k)).transpose();
    }
    Vec3 mt = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      const int v = tris(b.triangle.value(), k);
      const Vec3 d = p - src.mesh.positions.row(v).transpose();
      mt += b.barycentric[k] * (op.transforms()[v] *
                                (m.row(v).transpose() + 0.5 * st.Gradient(m, v) * d));
    }
    expected.row(i) = mt.transpose();
  }
  const Vertices got = op.ApplyMotion(m, /*lip_contact=*/false);
  EXPECT_TRUE(test::MatrixNear(got, expected, 1e-5));
  // Apply (factored) is the CSR product to float rounding.
  EXPECT_GT(op.gradient_bytes(), 0u);
  const Eigen::VectorXf x =
      Eigen::Map<const Eigen::VectorXd>(m.data(), m.size()).cast<float>();
  Eigen::VectorXf y(3 * dst.mesh.num_vertices());
  op.Apply(x.data(), y.data());
  const Eigen::VectorXf csr = op.matrix() * x;
  EXPECT_LE((y - csr).cwiseAbs().maxCoeff(), 1e-6f);
  const auto path = test::CreateTestDir() / "gradient_op.bin";
  op.Save(path);
  const CloneOperator back = CloneOperator::Load(path);
  EXPECT_EQ(back.matrix().nonZeros(), op.matrix().nonZeros());
  EXPECT_TRUE(test::MatrixNear(back.ApplyMotion(m), op.ApplyMotion(m), 0));

  const CloneOperator self = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), src.mesh,
      test::TestHeadLandmarks(src.mesh), Corrected());
  EXPECT_TRUE(test::MatrixNear(self.ApplyMotion(m), m, 1e-5));
}

// Build leaves the gradient operator's CSR matrix to the first matrix()
// call. It must be the same matrix as assembled directly, whose rows are
// Σ_k b_k T_k times the scalar weights (GradientCorrectedCornerWeights,
// summed per source vertex: the block count the summary's non-zeros come from);
// copies taken before that call and concurrent first calls share it.
TEST(GradientCorrectedOperator, MatrixOnDemandIsTheDirectAssembly) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false, 0, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  CloneSummary s;
  const CloneOptions o = Corrected();
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh, L), o, &s);
  const CloneOperator copy = op;  // before the matrix exists
  const CloneOperator::Matrix* seen[2] = {nullptr, nullptr};
  std::thread other([&] { seen[1] = &copy.matrix(); });
  seen[0] = &op.matrix();
  other.join();
  EXPECT_EQ(seen[0], seen[1]);
  const CloneOperator::Matrix& M = op.matrix();
  EXPECT_EQ(static_cast<std::size_t>(M.nonZeros()), s.nonzeros);

  const GradientStencil st = ComputeGradientStencil(
      src.mesh.topology, src.mesh.positions, o.gradient, op.source_lip_labels());
  const CloneOperator::Matrix direct = AssembleCloneMatrix(
      src.mesh.topology, src.mesh.positions, op.target_bindings(), op.transforms(), st,
      1, op.source_lip_labels(), op.target_lip_labels());
  ASSERT_EQ(direct.nonZeros(), M.nonZeros());
  ASSERT_EQ(0, std::memcmp(direct.outerIndexPtr(), M.outerIndexPtr(),
                           sizeof(int) * (M.rows() + 1)));
  ASSERT_EQ(0, std::memcmp(direct.innerIndexPtr(), M.innerIndexPtr(),
                           sizeof(int) * M.nonZeros()));
  ASSERT_EQ(0, std::memcmp(direct.valuePtr(), M.valuePtr(), sizeof(float) * M.nonZeros()));

  const Triangles& tris = src.mesh.topology.triangles();
  for (int i = 0; i < dst.mesh.num_vertices(); ++i) {
    const SurfacePoint& b = op.target_bindings()[i];
    ASSERT_TRUE(b.triangle.is_valid());
    std::map<int, Mat3> blocks;
    for (int k = 0; k < 3; ++k) {
      const int v = tris(b.triangle.value(), k);
      if (b.barycentric[k] == 0.0) continue;
      std::vector<std::pair<int, double>> w;
      Vec3 p = Vec3::Zero();
      for (int q = 0; q < 3; ++q) {
        p += b.barycentric[q] * src.mesh.positions.row(tris(b.triangle.value(), q)).transpose();
      }
      GradientCorrectedCornerWeights(st, src.mesh.positions, v, b.barycentric[k], p, &w);
      for (const auto& [u, wu] : w) {
        if (wu == 0.0) continue;
        auto it = blocks.emplace(u, Mat3::Zero()).first;
        it->second += wu * op.transforms()[v];
      }
    }
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(M.outerIndexPtr()[3 * i + a + 1] - M.outerIndexPtr()[3 * i + a],
                3 * static_cast<int>(blocks.size()))
          << "row " << 3 * i + a;
      for (CloneOperator::Matrix::InnerIterator it(M, 3 * i + a); it; ++it) {
        const auto blk = blocks.find(it.col() / 3);
        ASSERT_NE(blk, blocks.end()) << "row " << 3 * i + a << " col " << it.col();
        const double want = blk->second(a, it.col() % 3);
        EXPECT_NEAR(it.value(), want, 1e-6 * std::max(1.0, std::abs(want)));
      }
    }
  }
}

// Cross-tessellation of the same analytic head (T ≈ I): the motion cloned
// onto the finer target against the field evaluated at the target
// vertices (the truth), corrected vs linear.
TEST(GradientCorrectedOperator, CrossTessellationIsCloserToTheTruth) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false);
  const LandmarkSet sl = test::TestHeadLandmarks(src.mesh);
  const LandmarkSet tl = test::TestHeadLandmarks(dst.mesh);
  CloneOptions linear;
  linear.interpolation = MotionInterpolation::kLinear;
  const CloneOperator a = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, linear);
  const CloneOperator b = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, Corrected());
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Vertices truth = test::SmoothMotion(dst.mesh.positions);
  const double el = (a.ApplyMotion(m) - truth).rowwise().norm().mean();
  const double eg = (b.ApplyMotion(m) - truth).rowwise().norm().mean();
  // Measured: 3.9e-3 linear, 8.0e-4 corrected (the rest: the binding and
  // T, the same in both).
  EXPECT_LT(eg, 0.3 * el);
}

// Closed mouth (duplicated contact line): with the 1-ring weights no row
// of an upper-lip target vertex may reach a lower-lip source vertex or vice
// versa (truth from the construction of the heads, as in
// clone_operator_test.cpp), a jaw-opening motion keeps the upper lip still,
// and the lip contact still separates crossing lips.
TEST(GradientCorrectedOperator, LipsStaySeparatedOnAClosedMouth) {
  const test::TestHead src = test::MakeTestHead(24, 32, true, 4);
  const test::TestHead dst = test::MakeTestHead(30, 40, true, 5, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  CloneSummary s;
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh, L), Corrected(), &s);
  ASSERT_EQ(s.source_lips, "duplicated");
  ASSERT_EQ(s.target_lips, "duplicated");
  EXPECT_EQ(op.compact_bytes(), 0u);
  auto side = [](const test::TestHead& h, int v) { return h.LipSide(v); };
  const auto& M = op.matrix();
  int checked = 0;
  for (int i = 0; i < dst.mesh.num_vertices(); ++i) {
    const int ts = side(dst, i);
    if (ts == 0) continue;
    for (CloneOperator::Matrix::InnerIterator it(M, 3 * i); it; ++it) {
      const int v = it.col() / 3;
      ASSERT_NE(side(src, v), -ts)
          << "target " << (ts > 0 ? "upper" : "lower") << "-lip vertex " << i
          << " is driven by source vertex " << v << " of the other lip";
    }
    ++checked;
  }
  EXPECT_GT(checked, 20);
  // The factored Apply computes the same rows without the matrix: a motion
  // on one lip's source vertices only (the rest exactly 0) leaves every
  // target vertex of the other lip at exactly 0, with every kernel.
  ASSERT_GT(op.gradient_bytes(), 0u);
  for (int moving : {-1, 1}) {
    std::vector<float> x(3 * static_cast<std::size_t>(src.mesh.num_vertices()), 0.0f);
    for (int v = 0; v < src.mesh.num_vertices(); ++v) {
      if (side(src, v) != moving) continue;
      for (int c = 0; c < 3; ++c) x[3 * v + c] = 0.3f + 0.1f * static_cast<float>((v + c) % 5);
    }
    for (auto kernel : {CloneOperator::Kernel::kAvx512, CloneOperator::Kernel::kAvx2, CloneOperator::Kernel::kSse2,
                        CloneOperator::Kernel::kPortable}) {
      if (!CloneOperator::KernelAvailable(kernel)) continue;
      std::vector<float> y(3 * static_cast<std::size_t>(dst.mesh.num_vertices()));
      op.Apply(x.data(), y.data(), kernel);
      int others = 0, moved = 0;
      for (int i = 0; i < dst.mesh.num_vertices(); ++i) {
        const double norm = std::abs(y[3 * i]) + std::abs(y[3 * i + 1]) + std::abs(y[3 * i + 2]);
        if (side(dst, i) == -moving) {
          ++others;
          ASSERT_EQ(norm, 0.0) << "target vertex " << i << " of the other lip moves ("
                               << "kernel " << static_cast<int>(kernel) << ")";
        } else if (side(dst, i) == moving) {
          moved += norm > 0;
        }
      }
      EXPECT_GT(others, 10);
      EXPECT_GT(moved, 10);
    }
  }
  Vertices m = Vertices::Zero(src.mesh.num_vertices(), 3);
  for (int v = 0; v < src.mesh.num_vertices(); ++v) {
    const Vec3 p = src.mesh.positions.row(v).transpose();
    const bool lower = v >= src.num_original_vertices || (p.y() < -1e-9 && p.z() > 0);
    if (lower) m(v, 1) = -0.5;
  }
  const Vertices mt = op.ApplyMotion(m);
  for (int j = -(dst.mouth_half_width - 2); j <= dst.mouth_half_width - 2; ++j) {
    const int upper = dst.Id(dst.mouth_ring, j);
    EXPECT_LT(mt.row(upper).norm(), 0.05) << "upper lip vertex " << upper;
  }
  ASSERT_FALSE(op.lip_contact().empty());
  const Vertices& t0 = dst.mesh.positions;
  const double width = (t0.row(op.target_lips().corner_left) -
                        t0.row(op.target_lips().corner_right)).norm();
  const LipSeparation linear = MeasureLipSeparation(
      t0 + op.ApplyMotion(-m, /*lip_contact=*/false), op.target_lips());
  const LipSeparation contact =
      MeasureLipSeparation(t0 + op.ApplyMotion(-m), op.target_lips());
  ASSERT_TRUE(linear.valid && contact.valid);
  EXPECT_LT(linear.min, -0.3);
  EXPECT_GE(contact.min, -0.005 * width);
}

}  // namespace
}  // namespace exclone::clone
