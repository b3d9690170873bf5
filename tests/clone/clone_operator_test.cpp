#include "exclone/clone/clone_operator.h"

#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "test_heads.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

CloneOptions WithAffine() {
  CloneOptions o;
  o.morph.affine = true;
  return o;
}

Mesh Transformed(const Mesh& m, const Eigen::Matrix3d& A, const Vec3& t) {
  Mesh out = m;
  out.positions = (m.positions * A.transpose()).rowwise() + t.transpose();
  return out;
}

// Landmark positions moved by x ↦ A x + t with their mesh (Transformed).
LandmarkSet Transformed(const LandmarkSet& set, const Eigen::Matrix3d& A, const Vec3& t) {
  LandmarkSet out = set;
  for (Landmark& l : out.landmarks) l.position = A * l.position + t;
  return out;
}

// Two closed-mouth test heads and their landmarks, the target's shape
// changed non-affinely: + (ax sin(kx y), ay cos 0.3x, 0.5 sin(0.2x + 0.1y)).
struct HeadPair {
  test::TestHead src, dst;
  LandmarkSet sl, tl;
};
HeadPair WarpedPair(double ax, double kx, double ay) {
  HeadPair h{test::MakeTestHead(20, 28, true, 3), test::MakeTestHead(24, 34, true, 4), {}, {}};
  for (int i = 0; i < h.dst.mesh.num_vertices(); ++i) {
    const Vec3 p = h.dst.mesh.positions.row(i).transpose();
    h.dst.mesh.positions.row(i) +=
        Eigen::RowVector3d(ax * std::sin(kx * p.y()), ay * std::cos(0.3 * p.x()),
                           0.5 * std::sin(0.2 * p.x() + 0.1 * p.y()));
  }
  h.sl = test::TestHeadLandmarks(h.src.mesh);
  h.tl = test::TestHeadLandmarks(h.dst.mesh);
  for (Landmark& l : h.tl.landmarks) {
    l.position = Evaluate(h.dst.mesh.topology, h.dst.mesh.positions, l.point);
  }
  return h;
}

TEST(CloneOperator, SelfCloneReproducesTheMotion) {
  const test::TestHead head = test::MakeTestHead(20, 28, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  CloneSummary s;
  const CloneOperator op =
      CloneOperator::Build(head.mesh, lm, head.mesh, lm, WithAffine(), &s);
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  // float operator: relative rounding ~1e-7 of motions ~0.3.
  EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(m), m, 1e-5));
  EXPECT_EQ(s.forward_misses, 0);
  EXPECT_EQ(s.num_target_vertices, head.mesh.num_vertices());
}

// The closest-point refinement adds sampled centres; on a self-clone each
// morphed sample already lies on the target, so the refit must keep the
// identity and the motion is reproduced.
TEST(CloneOperator, ClosestPointRefinementKeepsASelfCloneExact) {
  const test::TestHead head = test::MakeTestHead(20, 28, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  CloneOptions o = NaiveBaselineOptions();
  o.icp_iterations = 2;
  o.icp_samples = 40;
  ASSERT_TRUE(o.Check());
  const CloneOperator op = CloneOperator::Build(head.mesh, lm, head.mesh, lm, o);
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(m), m, 1e-5));
  o.icp_iterations = -1;
  EXPECT_FALSE(o.Check());
  o.icp_iterations = 1;
  o.icp_samples = 0;
  EXPECT_FALSE(o.Check());
  o.icp_samples = 40;
  o.icp_lambda_start = 0;
  EXPECT_FALSE(o.Check());
  o.icp_lambda_start = 1;
  o.icp_lambda_end = std::nan("");
  EXPECT_FALSE(o.Check());
}

// The same with the default (GCV, annealed) ICP: the affine term makes the
// landmark morph of a self-clone the identity at any λ, every sample then
// lies on the target, and no refit may move it.
TEST(CloneOperator, AnnealedRefinementKeepsASelfCloneExact) {
  const test::TestHead head = test::MakeTestHead(20, 28, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  CloneOptions o;
  o.icp_samples = 40;
  ASSERT_GT(o.icp_iterations, 1);
  ASSERT_GT(o.icp_lambda_start, o.icp_lambda_end);
  const CloneOperator op = CloneOperator::Build(head.mesh, lm, head.mesh, lm, o);
  EXPECT_TRUE(test::MatrixNear(op.deformed_source(), head.mesh.positions, 1e-6));
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(m, /*lip_contact=*/false), m, 1e-5));
}

// Target = a rotated and uniformly scaled copy of the source. The
// direction adjustment must rotate the motion and the magnitude adjustment
// scale it: target motion = s·Rot·m exactly (up to float rounding).
TEST(CloneOperator, RotatedScaledTargetGetsRotatedScaledMotion) {
  const test::TestHead head = test::MakeTestHead(20, 28, false);
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.4, Vec3(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const double scale = 1.7;
  const Eigen::Matrix3d A = scale * rot;
  const Vec3 t(3, -2, 1);
  const Mesh target = Transformed(head.mesh, A, t);
  const CloneOperator op = CloneOperator::Build(
      head.mesh, test::TestHeadLandmarks(head.mesh), target,
      test::TestHeadLandmarks(target, A, t), WithAffine());
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  const Vertices expected = m * A.transpose();
  EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(m), expected, 2e-5));
  for (const Mat3& T : op.transforms()) {
    ASSERT_TRUE(test::MatrixNear(T, A, 1e-6));
  }
  // Without the adjustments the motion is copied unchanged: wrong by A − I.
  CloneOptions plain = WithAffine();
  plain.adjustment.adjust_direction = false;
  plain.adjustment.adjust_magnitude = false;
  const CloneOperator copy = CloneOperator::Build(
      head.mesh, test::TestHeadLandmarks(head.mesh), target,
      test::TestHeadLandmarks(target, A, t), plain);
  EXPECT_TRUE(test::MatrixNear(copy.ApplyMotion(m), m, 2e-5));
}

// An anisotropic scale: T = S·R is an approximation of the local linear map;
// it must still be much closer to A·m than the unadjusted copy.
TEST(CloneOperator, AnisotropicTargetIsFollowedByTheAdjustments) {
  const test::TestHead head = test::MakeTestHead(24, 32, false);
  const Eigen::Matrix3d A =
      Eigen::AngleAxisd(12.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix() *
      Eigen::Vector3d(1.3, 0.85, 1.15).asDiagonal();
  const Vec3 t(3, -2, 1);
  const Mesh target = Transformed(head.mesh, A, t);
  const LandmarkSet sl = test::TestHeadLandmarks(head.mesh);
  const LandmarkSet tl = test::TestHeadLandmarks(target, A, t);
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  const Vertices expected = m * A.transpose();
  auto rms = [&](const Vertices& got) {
    return std::sqrt((got - expected).rowwise().squaredNorm().mean());
  };
  CloneOptions frames = WithAffine();
  frames.estimator = AdjustmentEstimator::kFramesAndBoxes;
  const double adjusted =
      rms(CloneOperator::Build(head.mesh, sl, target, tl, frames).ApplyMotion(m));
  CloneOptions plain = WithAffine();
  plain.adjustment.adjust_direction = false;
  plain.adjustment.adjust_magnitude = false;
  const double copied =
      rms(CloneOperator::Build(head.mesh, sl, target, tl, plain).ApplyMotion(m));
  const double motion_rms = std::sqrt(expected.rowwise().squaredNorm().mean());
  // The paper's frames and boxes: better than the copy, not exact (S is
  // diagonal in world axes and R depends on the chosen edge).
  EXPECT_LT(adjusted, 0.8 * copied) << "adjusted " << adjusted << " copied "
                                    << copied << " motion " << motion_rms;
  // The morph-Jacobian and global-affine estimators are exact for an affine
  // target when the landmarks correspond exactly (same vertex ids): the
  // affine RBF term reproduces A, the multiquadric part is zero.
  std::vector<int> ids;
  for (int v = 0; v < head.mesh.num_vertices(); v += 23) ids.push_back(v);
  const LandmarkSet vs = LandmarksFromVertices(head.mesh, ids);
  const LandmarkSet vt = LandmarksFromVertices(target, ids);
  for (AdjustmentEstimator e : {AdjustmentEstimator::kMorphJacobian,
                                AdjustmentEstimator::kGlobalAffine}) {
    CloneOptions o = WithAffine();
    o.estimator = e;
    const CloneOperator op = CloneOperator::Build(head.mesh, vs, target, vt, o);
    EXPECT_LT(rms(op.ApplyMotion(m)), 1e-3 * motion_rms)
        << "estimator " << static_cast<int>(e);
  }
}

TEST(CloneOperator, ApplyEqualsThePerVertexFormula) {
  const test::TestHead src = test::MakeTestHead(18, 24, false);
  const test::TestHead dst = test::MakeTestHead(23, 31, false, 0, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  const CloneOptions o = PaperOptions();  // pure multiquadrics, GCV λ
  CloneSummary s;
  const CloneOperator op =
      CloneOperator::Build(src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
                           test::TestHeadLandmarks(dst.mesh, L), o, &s);
  EXPECT_GT(s.lambda.minCoeff(), 0);
  EXPECT_GT(s.gcv.minCoeff(), 0);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Vertices got = op.ApplyMotion(m);
  const Triangles& tris = src.mesh.topology.triangles();
  ASSERT_EQ(op.target_bindings().size(), static_cast<std::size_t>(dst.mesh.num_vertices()));
  Vertices expected(dst.mesh.num_vertices(), 3);
  for (int i = 0; i < dst.mesh.num_vertices(); ++i) {
    const SurfacePoint& b = op.target_bindings()[i];
    ASSERT_TRUE(b.triangle.is_valid());
    ASSERT_NEAR(b.barycentric.sum(), 1.0, 1e-12);
    Vec3 mt = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      const int v = tris(b.triangle.value(), k);
      mt += b.barycentric[k] * (op.transforms()[v] * m.row(v).transpose());
    }
    expected.row(i) = mt.transpose();
  }
  EXPECT_TRUE(test::MatrixNear(got, expected, 1e-5));
  // And the saved operator applies the same.
  const auto path = test::CreateTestDir() / "op.bin";
  op.Save(path);
  const CloneOperator back = CloneOperator::Load(path);
  EXPECT_TRUE(test::MatrixNear(back.ApplyMotion(m), got, 0));
  EXPECT_TRUE(test::MatrixNear(back.target_neutral(), dst.mesh.positions, 0));
}

TEST(CloneOperator, AnimationIsClonedFrameByFrame) {
  const test::TestHead head = test::MakeTestHead(16, 20, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  const Vec3 t(1, 2, 3);
  const Mesh target = Transformed(head.mesh, Eigen::Matrix3d::Identity(), t);
  const CloneOperator op = CloneOperator::Build(
      head.mesh, lm, target,
      test::TestHeadLandmarks(target, Eigen::Matrix3d::Identity(), t),
      WithAffine());
  Animation a;
  // (Animation's own helpers live in core I/O; set the frames directly.)
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  a.frames.resize(3, 3 * head.mesh.num_vertices());
  for (int f = 0; f < 3; ++f) {
    const Vertices frame = head.mesh.positions + f * m;
    a.frames.row(f) = Eigen::Map<const Eigen::RowVectorXd>(frame.data(), frame.size()).cast<float>();
  }
  const Animation out = op.ApplyAnimation(a);
  ASSERT_EQ(out.num_frames(), 3);
  for (int f = 0; f < 3; ++f) {
    const Vertices want = target.positions + f * m;
    EXPECT_TRUE(test::MatrixNear(
        out.frames.row(f),
        Eigen::Map<const Eigen::RowVectorXd>(want.data(), want.size()), 1e-4));
  }
  Animation wrong;
  wrong.frames.setZero(2, 3 * (head.mesh.num_vertices() + 1));
  EXPECT_THROW(op.ApplyAnimation(wrong), InvalidInputError);
  EXPECT_THROW(op.ApplyMotion(Vertices::Zero(5, 3)), InvalidInputError);
}

TEST(CloneOperator, LoadRejectsDamagedFiles) {
  const test::TestHead head = test::MakeTestHead(10, 12, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  const CloneOperator op = CloneOperator::Build(head.mesh, lm, head.mesh, lm);
  const auto dir = test::CreateTestDir();
  op.Save(dir / "op.bin");
  std::string bytes;
  {
    std::ifstream in(dir / "op.bin", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto write = [&](const std::string& name, const std::string& data) {
    std::ofstream out(dir / name, std::ios::binary);
    out << data;
    return dir / name;
  };
  EXPECT_THROW(CloneOperator::Load(write("short.bin", bytes.substr(0, bytes.size() / 2))), IoError);
  std::string bad_magic = bytes;
  bad_magic[0] = 'X';
  EXPECT_THROW(CloneOperator::Load(write("magic.bin", bad_magic)), IoError);
  EXPECT_THROW(CloneOperator::Load(write("long.bin", bytes + "xx")), IoError);
  EXPECT_THROW(CloneOperator::Load(dir / "missing.bin"), IoError);
}

void ExpectInvalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one mentioning '" << needle << "'";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(CloneOperator, BadInputsGiveClearErrors) {
  const test::TestHead head = test::MakeTestHead(16, 20, false);
  const Mesh& mesh = head.mesh;
  const LandmarkSet lm = test::TestHeadLandmarks(mesh);
  // Names that differ.
  LandmarkSet renamed = lm;
  renamed.landmarks[3].name = "ear_tip";
  ExpectInvalid([&] { CloneOperator::Build(mesh, lm, mesh, renamed); },
                "only in source: p3; only in target: ear_tip");
  // Fewer than 4.
  const LandmarkSet few = LandmarksFromVertices(mesh, {1, 50, 120});
  ExpectInvalid([&] { CloneOperator::Build(mesh, few, mesh, few); },
                "at least 4");
  // Two names at one place.
  const LandmarkSet dup =
      LandmarksFromVertices(mesh, {1, 50, 120, 200, 50}, {"a", "b", "c", "d", "e"});
  ExpectInvalid([&] { CloneOperator::Build(mesh, dup, mesh, dup); },
                "\"b\" and \"e\"");
  // All on the equator ring: coplanar.
  std::vector<int> ring;
  for (int j = 0; j < head.sectors; j += 3) ring.push_back(head.Id(head.rings / 2, j + head.sectors / 4));
  const LandmarkSet flat = LandmarksFromVertices(mesh, ring);
  ExpectInvalid([&] { CloneOperator::Build(mesh, flat, mesh, flat); }, "one plane");
  // NaN in the target.
  Mesh nan = mesh;
  nan.positions(7, 1) = std::nan("");
  ExpectInvalid([&] { CloneOperator::Build(mesh, lm, nan, lm); },
                "target mesh: vertex 7 is not finite");
  // Positions that do not match the topology.
  Mesh short_mesh = mesh;
  short_mesh.positions.conservativeResize(mesh.num_vertices() - 1, 3);
  ExpectInvalid([&] { CloneOperator::Build(short_mesh, lm, mesh, lm); },
                "source mesh");
  // Invalid options.
  CloneOptions bad;
  bad.projection.barycentric_tolerance = -1;
  ExpectInvalid([&] { CloneOperator::Build(mesh, lm, mesh, lm, bad); },
                "barycentric_tolerance");
}

// A target with a second part (an "eyeball": a small tetrahedron inside the
// head) and an isolated vertex: the summary warns about the part, counting
// it and not the isolated vertex; a one-part target has no such warning.
TEST(CloneOperator, TargetsMadeOfSeveralPartsAreReported) {
  const test::TestHead head = test::MakeTestHead(16, 20, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  auto parts_warning = [](const CloneSummary& s) {
    for (const std::string& w : s.warnings) {
      if (w.find("separate parts") != std::string::npos) return w;
    }
    return std::string();
  };
  CloneSummary one;
  CloneOperator::Build(head.mesh, lm, head.mesh, lm, WithAffine(), &one);
  EXPECT_EQ(parts_warning(one), "");

  const int n = head.mesh.num_vertices();
  const Vec3 c = head.mesh.positions.colwise().mean().transpose();
  Vertices p(n + 5, 3);
  p.topRows(n) = head.mesh.positions;
  p.row(n) = (c + Vec3(0.1, 0, 0)).transpose();
  p.row(n + 1) = (c + Vec3(0, 0.1, 0)).transpose();
  p.row(n + 2) = (c + Vec3(0, 0, 0.1)).transpose();
  p.row(n + 3) = c.transpose();
  p.row(n + 4) = (c + Vec3(0.05, 0.05, 0.05)).transpose();  // isolated
  const Triangles& t0 = head.mesh.topology.triangles();
  Triangles t(t0.rows() + 4, 3);
  t.topRows(t0.rows()) = t0;
  t.row(t0.rows()) << n, n + 1, n + 2;
  t.row(t0.rows() + 1) << n + 3, n + 1, n;
  t.row(t0.rows() + 2) << n + 3, n + 2, n + 1;
  t.row(t0.rows() + 3) << n + 3, n, n + 2;
  Mesh with_eye;
  with_eye.positions = p;
  with_eye.topology = MeshTopology::FromTriangles(n + 5, t);
  CloneSummary two;
  CloneOperator::Build(head.mesh, lm, with_eye, lm, WithAffine(), &two);
  const std::string w = parts_warning(two);
  EXPECT_NE(w.find("2 separate parts (" + std::to_string(n) + ", 4 vertices)"),
            std::string::npos) << w;
}

// §2.3 on a closed mouth (duplicated vertices): the source and a differently
// tessellated, differently proportioned target. Upper-lip target vertices
// must never be driven by lower-lip source vertices and vice versa, and a
// jaw-opening motion (lower lip down, upper lip still) must arrive that way.
TEST(CloneOperator, LipsStaySeparatedOnAClosedMouth) {
  const test::TestHead src = test::MakeTestHead(24, 32, true, 4);
  const test::TestHead dst = test::MakeTestHead(30, 40, true, 5, 9, 9, 10);
  const Eigen::Matrix3d L = Eigen::Vector3d(9.0 / 8, 9.0 / 10, 10.0 / 9).asDiagonal();
  CloneSummary s;
  const CloneOperator op = CloneOperator::Build(
      src.mesh, test::TestHeadLandmarks(src.mesh), dst.mesh,
      test::TestHeadLandmarks(dst.mesh, L), CloneOptions{}, &s);
  ASSERT_EQ(s.source_lips, "duplicated");
  ASSERT_EQ(s.target_lips, "duplicated");
  EXPECT_GT(s.num_lip_correspondences, 0);

  // Independent truth from the construction of the heads.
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

  // Jaw open: the lower lip (copies and the rings below) moves down.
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
  for (int v = dst.num_original_vertices; v < dst.mesh.num_vertices(); ++v) {
    if (std::abs(dst.mesh.positions(v, 0)) > 0.5 * std::abs(dst.mesh.positions(
            dst.Id(dst.mouth_ring, dst.mouth_half_width), 0))) {
      continue;  // near the corners the motion fades
    }
    EXPECT_LT(mt(v, 1), -0.3) << "lower lip vertex " << v;
  }

  // The reverse (lower lip up through the upper one): the linear product
  // crosses the lips, the lip contact keeps them touching (gap ≥ 0 up to
  // the sampling, 0.5 % of the mouth width); the saved operator keeps it.
  ASSERT_FALSE(op.lip_contact().empty());
  const Vertices& t0 = dst.mesh.positions;
  const double width = (t0.row(op.target_lips().corner_left) -
                        t0.row(op.target_lips().corner_right)).norm();
  const LipSeparation linear = MeasureLipSeparation(
      t0 + op.ApplyMotion(-m, /*lip_contact=*/false), op.target_lips());
  const Vertices pushed = op.ApplyMotion(-m);
  const LipSeparation contact = MeasureLipSeparation(t0 + pushed, op.target_lips());
  ASSERT_TRUE(linear.valid && contact.valid);
  EXPECT_LT(linear.min, -0.3);
  EXPECT_GE(contact.min, -0.005 * width);
  EXPECT_EQ(CountFlippedTriangles(dst.mesh.topology, t0, t0 + pushed), 0);
  const auto path = test::CreateTestDir() / "lips_op.bin";
  op.Save(path);
  const CloneOperator back = CloneOperator::Load(path);
  EXPECT_EQ(back.lip_contact().vertex, op.lip_contact().vertex);
  EXPECT_TRUE(test::MatrixNear(back.ApplyMotion(-m), pushed, 0));
}

// Every length of a face times u (another unit); landmark surface points
// stay, their positions scale.
Mesh Scaled(const Mesh& m, double u) {
  Mesh out = m;
  out.positions *= u;
  return out;
}
LandmarkSet Scaled(const LandmarkSet& l, double u) {
  LandmarkSet out = l;
  for (Landmark& k : out.landmarks) k.position *= u;
  return out;
}

TEST(CloneOperator, DetectFaceUnitFindsThePowerOfTen) {
  const test::TestHead head = test::MakeTestHead(12, 16, false);
  const LandmarkSet lm = test::TestHeadLandmarks(head.mesh);
  Vertices p(lm.size(), 3);
  for (int i = 0; i < lm.size(); ++i) p.row(i) = lm.landmarks[i].position.transpose();
  // The test head (semi-axes 8–10 cm) is a face in centimetres.
  EXPECT_EQ(DetectFaceUnit(p), 1.0);
  EXPECT_EQ(DetectFaceUnit(10.0 * p), 10.0);       // mm
  EXPECT_EQ(DetectFaceUnit(0.01 * p), 0.01);       // m
  EXPECT_EQ(DetectFaceUnit(0.1 * p), 0.1);         // dm
  EXPECT_EQ(DetectFaceUnit(p / 2.54), 1.0);  // inches: not a power of ten
  EXPECT_EQ(DetectFaceUnit((10.0 * p).rowwise() + Eigen::RowVector3d(300, 0, 0)),
            10.0);  // the position of the face does not matter
  EXPECT_EQ(DetectFaceUnit(Vertices(0, 3)), 1.0);
  EXPECT_EQ(DetectFaceUnit(Vertices::Ones(4, 3)), 1.0);  // one point
}

// The same two faces in mm, cm or m (and source and target in different
// units) give the same operator: the cloned motion of the same source
// motion differs only by the target's unit. The options' absolute
// quantities (GCV start and tolerance, lip duplicate tolerance) are for
// faces in cm and follow the detected units; before, the GCV iteration of
// the same faces ran a different number of steps in mm.
TEST(CloneOperator, SameFacesInOtherUnitsGiveTheSameOperator) {
  // A non-affine change of shape, so that the RBF's λ matters.
  const auto [src, dst, sl, tl] = WarpedPair(0.6, 0.25, 0.4);
  const CloneOptions o;  // the default pipeline
  CloneSummary base_summary;
  const CloneOperator base =
      CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &base_summary);
  EXPECT_EQ(base_summary.source_unit, 1.0);
  EXPECT_EQ(base_summary.target_unit, 1.0);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Vertices expected = base.ApplyMotion(m);
  const double size = expected.cwiseAbs().maxCoeff();
  ASSERT_GT(size, 0.05);
  for (const auto& [su, tu] : std::vector<std::pair<double, double>>{
           {10.0, 10.0}, {0.01, 0.01}, {1.0, 10.0}, {100.0, 1.0}}) {
    SCOPED_TRACE(testing::Message() << "source unit " << su << ", target unit " << tu);
    CloneSummary s;
    const CloneOperator op =
        CloneOperator::Build(Scaled(src.mesh, su), Scaled(sl, su),
                             Scaled(dst.mesh, tu), Scaled(tl, tu), o, &s);
    EXPECT_EQ(s.source_unit, su);
    EXPECT_EQ(s.target_unit, tu);
    EXPECT_EQ(s.gcv_iterations, base_summary.gcv_iterations);
    EXPECT_NEAR(s.lambda.x() / (su * su), base_summary.lambda.x(),
                1e-6 * base_summary.lambda.x());
    // float operator entries: ~1e-7 relative rounding.
    EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(su * m) / tu, expected, 1e-5 * size));
  }
}

// The default estimates the morph's λ along the source's axes carried onto
// the target, and takes the target's up for its lips from the landmarks, so
// a target turned in its file gets the turned clone (the paper's λ per
// x, y, z of the file does not: the same faces turned by 30° got a clone 8 %
// of its largest motion off on MakeHuman).
TEST(CloneOperator, TurnedTargetGetsTheTurnedClone) {
  // A non-affine, anisotropic change of shape, so that the λ differ per axis.
  const auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  // Turned by 30° about its up; and into Z-up (+Y → +Z), as some tools
  // export: its lips' up then comes from the landmarks too.
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(30.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d z_up =
      (Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX()) * Eigen::AngleAxisd(0.3, Vec3::UnitY()))
          .toRotationMatrix();
  for (const auto& [q, along_source] : std::vector<std::pair<Eigen::Matrix3d, bool>>{
           {yaw, true}, {yaw, false}, {z_up, true}}) {
    SCOPED_TRACE(testing::Message() << "turn\n" << q << "\nlambda_along_source_axes " << along_source);
    const Vec3 t(2, -1, 4);
    const Mesh turned = Transformed(dst.mesh, q, t);
    const LandmarkSet tl_turned = Transformed(tl, q, t);
    CloneOptions o;
    o.lambda_along_source_axes = along_source;
    // The paper's frame: the target's own (in the source's frame, the
    // default, the turn is undone before any λ is estimated).
    o.correspond_in_source_frame = along_source;
    CloneSummary s, st;
    const Vertices upright =
        CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &s).ApplyMotion(m);
    const Vertices got =
        CloneOperator::Build(src.mesh, sl, turned, tl_turned, o, &st).ApplyMotion(m);
    const double size = upright.cwiseAbs().maxCoeff();
    ASSERT_GT(size, 0.05);
    // Vertices off the turned clone by more than the float entries' rounding.
    const Eigen::VectorXd off = (got - upright * q.transpose()).rowwise().norm();
    const int num_off = static_cast<int>((off.array() > 1e-5 * size).count());
    if (along_source) {
      EXPECT_TRUE(test::MatrixNear(st.lambda, s.lambda, 1e-6 * s.lambda.maxCoeff()))
          << st.lambda.transpose() << " vs " << s.lambda.transpose();
      // A target vertex equidistant from two deformed-source triangles may
      // take the other one in the turned frame (the search tree's ties):
      // a handful of vertices, by a fraction of a percent.
      EXPECT_LE(num_off, got.rows() / 200) << num_off << " of " << got.rows();
      EXPECT_LT(off.maxCoeff(), 5e-3 * size);
    } else {
      EXPECT_GT(num_off, got.rows() / 10) << "the paper's per-file-axis λ should see the turn";
    }
  }
}

// The correspondence is computed with the target mapped into the source's
// frame by the inverse of the landmarks' affine map (default), so a target
// moved by any affine map (turned, stretched per axis, translated) gets the
// moved clone: the copy of the target the builder works on is the same
// whatever the map. In the target's own frame (the paper's) closest points
// and GCV see the stretch.
TEST(CloneOperator, AffinelyMovedTargetGetsTheMovedClone) {
  const auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Eigen::Matrix3d A =
      Eigen::AngleAxisd(20.0 * M_PI / 180, Vec3(0.2, 1, 0.1).normalized()).toRotationMatrix() *
      Vec3(1.3, 0.8, 1.15).asDiagonal();
  const Vec3 t(3, -2, 1);
  const Mesh moved = Transformed(dst.mesh, A, t);
  const LandmarkSet tl_moved = Transformed(tl, A, t);
  for (const bool in_source_frame : {true, false}) {
    SCOPED_TRACE(testing::Message() << "correspond_in_source_frame " << in_source_frame);
    CloneOptions o;
    o.correspond_in_source_frame = in_source_frame;
    CloneSummary s, sm;
    const Vertices plain = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &s).ApplyMotion(m);
    const Vertices got =
        CloneOperator::Build(src.mesh, sl, moved, tl_moved, o, &sm).ApplyMotion(m);
    EXPECT_EQ(sm.in_source_frame, in_source_frame);
    const double size = plain.cwiseAbs().maxCoeff();
    ASSERT_GT(size, 0.05);
    const Eigen::VectorXd off = (got - plain * A.transpose()).rowwise().norm();
    const int num_off = static_cast<int>((off.array() > 1e-5 * size).count());
    std::cout << "[affine target] in_source_frame " << in_source_frame << ": " << num_off
              << " of " << got.rows() << " vertices off, largest " << off.maxCoeff() / size
              << " of the largest motion\n";
    if (in_source_frame) {
      // The frame the builder found is the moved one: A times the plain one.
      EXPECT_TRUE(test::MatrixNear(sm.frame_linear, A * s.frame_linear, 1e-9));
      EXPECT_TRUE(test::MatrixNear(sm.frame_translation, A * s.frame_translation + t, 1e-9));
      // Equidistant ties of the closest-point searches may go the other way.
      EXPECT_LE(num_off, got.rows() / 200) << num_off << " of " << got.rows();
      EXPECT_LT(off.maxCoeff(), 5e-3 * size);
    } else {
      EXPECT_GT(num_off, got.rows() / 10) << "the target's own frame should see the stretch";
    }
  }
}

// Without the adjustments the motion is copied in the target's frame, with
// the correspondence in the source's frame too: the direction adjustment
// is the rotation of the whole map, the magnitude adjustment its stretch.
TEST(CloneOperator, SourceFrameKeepsTheAdjustmentsMeaning) {
  const auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  const Eigen::Matrix3d A =
      Eigen::AngleAxisd(25.0 * M_PI / 180, Vec3::UnitY()).toRotationMatrix() *
      Vec3(1.4, 0.9, 1.2).asDiagonal();
  const Mesh moved = Transformed(dst.mesh, A, Vec3(1, 2, -3));
  const LandmarkSet tl_moved = Transformed(tl, A, Vec3(1, 2, -3));
  CloneOptions full;
  CloneOptions copy;
  copy.adjustment.adjust_direction = copy.adjustment.adjust_magnitude = false;
  CloneOptions turn = copy;
  turn.adjustment.adjust_direction = true;
  const CloneOperator op_full = CloneOperator::Build(src.mesh, sl, moved, tl_moved, full);
  const CloneOperator op_copy = CloneOperator::Build(src.mesh, sl, moved, tl_moved, copy);
  const CloneOperator op_turn = CloneOperator::Build(src.mesh, sl, moved, tl_moved, turn);
  const Mat3 G = op_full.transforms()[0];  // the global-affine T: one for all
  const Mat3 R = PolarRotation(G);
  for (int v = 0; v < src.mesh.num_vertices(); v += 97) {
    EXPECT_TRUE(test::MatrixNear(op_full.transforms()[v], G, 1e-12));
    EXPECT_TRUE(test::MatrixNear(op_copy.transforms()[v], Mat3::Identity(), 1e-12));
    EXPECT_TRUE(test::MatrixNear(op_turn.transforms()[v], R, 1e-9));
  }
  // The global-affine T is the landmarks' map: A times the unmoved one's.
  const CloneOperator op_plain = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, full);
  EXPECT_TRUE(test::MatrixNear(G, A * op_plain.transforms()[0], 1e-9));
  // The copied motion is the unmoved target's copy (the same bindings): the
  // source motion unchanged, in the moved target's frame too.
  const Vertices a = op_copy.ApplyMotion(m);
  const Vertices b = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, copy).ApplyMotion(m);
  const double size = b.cwiseAbs().maxCoeff();
  const Eigen::VectorXd off = (a - b).rowwise().norm();
  EXPECT_LE((off.array() > 1e-5 * size).count(), a.rows() / 200);
  EXPECT_LT(off.maxCoeff(), 5e-3 * size);
}

// A landmark set mirrored against the source's (det < 0) is no proper map
// into the source's frame: the build says so and uses the target's frame.
TEST(CloneOperator, MirroredLandmarksFallBackToTheTargetsFrame) {
  const auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  const Eigen::Matrix3d M = Vec3(-1, 1, 1).asDiagonal();
  Mesh mirrored = Transformed(dst.mesh, M, Vec3::Zero());
  const LandmarkSet tl_mirrored = Transformed(tl, M, Vec3::Zero());
  CloneSummary s;
  CloneOptions o;
  o.use_lip_contact_line = false;
  const CloneOperator op = CloneOperator::Build(src.mesh, sl, mirrored, tl_mirrored, o, &s);
  EXPECT_FALSE(s.in_source_frame);
  EXPECT_TRUE(std::any_of(s.warnings.begin(), s.warnings.end(), [](const std::string& w) {
    return w.find("det <= 0") != std::string::npos;
  })) << ::testing::PrintToString(s.warnings);
  CloneOptions plain = o;
  plain.correspond_in_source_frame = false;
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  EXPECT_TRUE(test::MatrixNear(
      op.ApplyMotion(m),
      CloneOperator::Build(src.mesh, sl, mirrored, tl_mirrored, plain).ApplyMotion(m), 0.0));
}

// A map that one landmark decides (leave-one-out change above
// source_frame_max_change) is no frame to measure distances in either: the
// build names the landmark, says so and uses the target's frame.
TEST(CloneOperator, UndeterminedLandmarkMapFallsBackToTheTargetsFrame) {
  const auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  CloneOptions o;
  CloneSummary s;
  const Vertices used = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &s).ApplyMotion(m);
  ASSERT_TRUE(s.in_source_frame);
  ASSERT_GT(s.frame_change, 0);
  ASSERT_LT(s.frame_change, o.source_frame_max_change);
  o.source_frame_max_change = 0.5 * s.frame_change;
  CloneSummary r;
  const Vertices refused = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &r).ApplyMotion(m);
  EXPECT_TRUE(r.frame_fitted);
  EXPECT_FALSE(r.in_source_frame);
  EXPECT_EQ(r.frame_change, s.frame_change);
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
    return w.find("the landmarks do not determine it: without ") != std::string::npos;
  })) << ::testing::PrintToString(r.warnings);
  CloneOptions plain;
  plain.correspond_in_source_frame = false;
  EXPECT_TRUE(test::MatrixNear(
      refused, CloneOperator::Build(src.mesh, sl, dst.mesh, tl, plain).ApplyMotion(m), 0.0));
}

// Four landmarks fix an affine map exactly, and without any one of them
// none is fixed: that map is not used as the frame either.
TEST(CloneOperator, FourLandmarksKeepTheTargetsFrame) {
  auto [src, dst, sl, tl] = WarpedPair(0.9, 0.35, 0.2);
  ASSERT_GT(sl.size(), 4);
  // Four spread, non-coplanar landmarks of the set.
  std::vector<std::string> keep = {sl.landmarks[0].name, sl.landmarks[sl.size() / 3].name,
                                   sl.landmarks[2 * sl.size() / 3].name,
                                   sl.landmarks[sl.size() - 1].name};
  auto only = [&](const LandmarkSet& set) {
    LandmarkSet out;
    for (const Landmark& l : set.landmarks) {
      if (std::find(keep.begin(), keep.end(), l.name) != keep.end()) out.landmarks.push_back(l);
    }
    return out;
  };
  CloneOptions o;
  o.use_lip_contact_line = false;  // no lip points: the four landmarks alone
  o.boundary_loop_points = false;
  o.morph.affine = false;  // the affine term needs a fifth centre
  CloneSummary s;
  CloneOperator::Build(src.mesh, only(sl), dst.mesh, only(tl), o, &s);
  EXPECT_TRUE(s.frame_fitted);
  EXPECT_FALSE(s.in_source_frame);
  EXPECT_FALSE(std::isfinite(s.frame_change));
  EXPECT_TRUE(std::any_of(s.warnings.begin(), s.warnings.end(), [](const std::string& w) {
    return w.find("4 landmarks") != std::string::npos;
  })) << ::testing::PrintToString(s.warnings);
}

// A source that reaches past the target's boundary (a whole head onto one
// cut below the mouth): the ICP samples whose closest target point is on
// the cut have no partner and are not pulled onto it. The target is the
// source's own surface above the cut, so the clone is the source's motion
// at the same vertices; pulled onto the cut, the samples below it drag the
// skin above it down.
TEST(CloneOperator, SourcePastTheTargetsBoundaryIsNotPulledOntoIt) {
  const test::TestHead head = test::MakeTestHead(24, 32, false);
  const double cut = -4.0;
  std::vector<int> new_id(static_cast<std::size_t>(head.mesh.num_vertices()), -1);
  std::vector<int> old_id;
  std::vector<std::vector<int>> faces;
  for (int f = 0; f < head.mesh.topology.num_faces(); ++f) {
    std::vector<int> poly;
    bool keep = true;
    for (int v : head.mesh.topology.FaceVertices(FaceId(f))) {
      keep = keep && head.mesh.positions(v, 1) > cut;
      poly.push_back(v);
    }
    if (!keep) continue;
    for (int& v : poly) {
      if (new_id[v] < 0) {
        new_id[v] = static_cast<int>(old_id.size());
        old_id.push_back(v);
      }
      v = new_id[v];
    }
    faces.push_back(poly);
  }
  Mesh target;
  target.positions.resize(static_cast<Eigen::Index>(old_id.size()), 3);
  for (std::size_t i = 0; i < old_id.size(); ++i) {
    target.positions.row(static_cast<Eigen::Index>(i)) = head.mesh.positions.row(old_id[i]);
  }
  target.topology = MeshTopology::FromPolygons(static_cast<int>(old_id.size()), faces);
  ASSERT_EQ(target.topology.BoundaryLoops().size(), 1u);
  // Sparse landmarks on the kept part, the same points on both meshes.
  std::vector<int> src_ids, dst_ids;
  for (std::size_t i = 0; i < old_id.size(); i += 37) {
    src_ids.push_back(old_id[i]);
    dst_ids.push_back(static_cast<int>(i));
  }
  const LandmarkSet sl = LandmarksFromVertices(head.mesh, src_ids);
  const LandmarkSet tl = LandmarksFromVertices(target, dst_ids);
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  Vertices truth(target.num_vertices(), 3);
  for (std::size_t i = 0; i < old_id.size(); ++i) {
    truth.row(static_cast<Eigen::Index>(i)) = m.row(old_id[i]);
  }
  const double size = truth.cwiseAbs().maxCoeff();
  double error[2] = {0, 0};
  int on_boundary[2] = {0, 0};
  for (const bool reject : {true, false}) {
    CloneOptions o;
    o.icp_reject_boundary = reject;
    o.boundary_loop_points = false;  // the cut is not on the source
    CloneSummary s;
    const Vertices got =
        CloneOperator::Build(head.mesh, sl, target, tl, o, &s).ApplyMotion(m);
    error[reject] = (got - truth).rowwise().norm().maxCoeff() / size;
    on_boundary[reject] = s.icp_boundary_samples;
  }
  EXPECT_GT(on_boundary[1], 0);
  EXPECT_GT(on_boundary[0], 0);
  EXPECT_LT(error[1], 0.02) << "rejecting: " << error[1] << ", pulling: " << error[0];
  EXPECT_LT(error[1], 0.5 * error[0]) << "rejecting: " << error[1] << ", pulling: " << error[0];
}

TEST(CloneOperator, NaiveBaselineCopiesMotionWithoutAdjustment) {
  const test::TestHead head = test::MakeTestHead(16, 20, false);
  const Eigen::Matrix3d A = 2.0 * Eigen::Matrix3d::Identity();
  const Mesh target = Transformed(head.mesh, A, Vec3::Zero());
  const CloneOperator op = CloneOperator::Build(
      head.mesh, test::TestHeadLandmarks(head.mesh), target,
      test::TestHeadLandmarks(target, A), NaiveBaselineOptions());
  const Vertices m = test::SmoothMotion(head.mesh.positions);
  EXPECT_TRUE(test::MatrixNear(op.ApplyMotion(m), m, 2e-5));
}

}  // namespace
}  // namespace exclone::clone
namespace exclone::clone {
namespace {

// The same surface points triangulated the other way: every quad of the
// test head's grid (emitted as triangles (a, d, c), (a, c, b)) split along
// its other diagonal, as another modelling tool's export of the same quads.
Mesh OtherDiagonals(const Mesh& m) {
  const Triangles& t = m.topology.triangles();
  std::vector<std::vector<int>> polys;
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    if (i + 1 < t.rows() && t(i, 0) == t(i + 1, 0) && t(i, 2) == t(i + 1, 1)) {
      const int a = t(i, 0), d = t(i, 1), c = t(i, 2), b = t(i + 1, 2);
      polys.push_back({a, d, b});
      polys.push_back({d, c, b});
      ++i;
    } else {
      polys.push_back({t(i, 0), t(i, 1), t(i, 2)});
    }
  }
  Mesh out = m;
  out.topology = MeshTopology::FromPolygons(m.num_vertices(), polys);
  return out;
}

// A target whose quads are split along the other diagonals is the same
// face: its clone should be the same up to the small change of surface.
// The ICP refits at one fixed λ (the default) keep it within 0.15 % of the
// RMS motion; re-estimating λ by GCV at every refit (icp_lambda = 0, the
// rule before) picks other λ on the two triangulations and is 3× further.
TEST(CloneOperator, TargetTriangulatedTheOtherWayGetsTheSameClone) {
  const auto [src, dst, sl, tl] = WarpedPair(1.2, 0.3, 0.6);
  const Mesh other = OtherDiagonals(dst.mesh);
  ASSERT_EQ(other.topology.num_triangles(), dst.mesh.topology.num_triangles());
  ASSERT_GT((other.topology.triangles() - dst.mesh.topology.triangles()).cwiseAbs().sum(), 0);
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  for (double icp_lambda : {CloneOptions{}.icp_lambda, 0.0}) {
    SCOPED_TRACE(testing::Message() << "icp_lambda " << icp_lambda);
    CloneOptions o;
    o.icp_lambda = icp_lambda;
    CloneSummary s;
    const Vertices a = CloneOperator::Build(src.mesh, sl, dst.mesh, tl, o, &s).ApplyMotion(m);
    const Vertices b = CloneOperator::Build(src.mesh, sl, other, tl, o).ApplyMotion(m);
    const double rms = (a - b).norm() / a.norm();
    const double worst = (a - b).rowwise().norm().maxCoeff() / a.rowwise().norm().maxCoeff();
    std::cout << "[diagonals] icp_lambda " << icp_lambda << ": RMS difference " << 100 * rms
              << " % of the motion, largest " << 100 * worst << " %\n";
    if (icp_lambda > 0) {
      // One λ, the annealing's end factor × icp_lambda, for x, y and z.
      EXPECT_TRUE(test::MatrixNear(s.icp_lambda, Eigen::Vector3d::Constant(o.icp_lambda_end * icp_lambda),
                                   1e-12));
      EXPECT_LT(rms, 1.5e-3);
      EXPECT_LT(worst, 1.5e-2);
    } else {
      EXPECT_GT(s.icp_lambda.maxCoeff(), s.icp_lambda.minCoeff() * 1.5);
      EXPECT_GT(worst, 1.5e-2);
    }
  }
}

// Every triangle split into four at its edge midpoints: the same surface,
// four times the triangles, the original vertices first. The operator only
// sees the surface (morph, closest points, lip lines), so the clone at the
// original vertices is the same.
Mesh MidpointSubdivided(const Mesh& m) {
  const Triangles& t = m.topology.triangles();
  std::map<std::pair<int, int>, int> mid;
  std::vector<Vec3> extra;
  auto at = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    const auto [it, added] =
        mid.emplace(key, m.num_vertices() + static_cast<int>(extra.size()));
    if (added) {
      extra.push_back(0.5 * (m.positions.row(a) + m.positions.row(b)).transpose());
    }
    return it->second;
  };
  std::vector<std::vector<int>> polys;
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    const int a = t(i, 0), b = t(i, 1), c = t(i, 2);
    const int ab = at(a, b), bc = at(b, c), ca = at(c, a);
    polys.push_back({a, ab, ca});
    polys.push_back({ab, b, bc});
    polys.push_back({ca, bc, c});
    polys.push_back({ab, bc, ca});
  }
  Mesh out;
  out.positions.resize(m.num_vertices() + static_cast<Eigen::Index>(extra.size()), 3);
  out.positions.topRows(m.num_vertices()) = m.positions;
  for (std::size_t k = 0; k < extra.size(); ++k) {
    out.positions.row(m.num_vertices() + static_cast<Eigen::Index>(k)) = extra[k].transpose();
  }
  out.topology = MeshTopology::FromPolygons(static_cast<int>(out.positions.rows()), polys);
  return out;
}

TEST(CloneOperator, SubdividedTargetGetsTheSameCloneAtItsOriginalVertices) {
  const auto [src, dst, sl, tl] = WarpedPair(1.2, 0.3, 0.6);
  const Mesh fine = MidpointSubdivided(dst.mesh);
  ASSERT_EQ(fine.topology.num_triangles(), 4 * dst.mesh.topology.num_triangles());
  const Vertices m = test::SmoothMotion(src.mesh.positions);
  CloneSummary s, sf;
  const Vertices coarse_clone =
      CloneOperator::Build(src.mesh, sl, dst.mesh, tl, CloneOptions{}, &s).ApplyMotion(m);
  const Vertices fine_clone =
      CloneOperator::Build(src.mesh, sl, fine, tl, CloneOptions{}, &sf).ApplyMotion(m);
  const Vertices at_original = fine_clone.topRows(dst.mesh.num_vertices());
  const double diff = (at_original - coarse_clone).rowwise().norm().maxCoeff();
  std::cout << "[subdivided] largest difference " << diff << " of the largest motion "
            << coarse_clone.rowwise().norm().maxCoeff() << "\n";
  EXPECT_EQ(sf.target_lips, s.target_lips);
  EXPECT_LT(diff, 1e-6 * coarse_clone.rowwise().norm().maxCoeff());
}

}  // namespace
}  // namespace exclone::clone
