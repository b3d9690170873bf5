#include "exclone/solve/marker_fit.h"

#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "exclone/core/errors.h"
#include "synthetic_face.h"
#include "test_support.h"

namespace exclone::solve {
namespace {

using test::MakeSyntheticFace;
using test::MakeSyntheticTake;
using test::SyntheticFace;

// Head-frame mm → mesh cm.
const Mat3 kMmToCm = 0.1 * Mat3::Identity();

class MarkerFitTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    face_ = new SyntheticFace(MakeSyntheticFace(0.5));
    take_ = new test::SyntheticTake(MakeSyntheticTake(*face_));
  }
  static void TearDownTestSuite() {
    delete face_;
    delete take_;
  }
  static SyntheticFace* face_;
  static test::SyntheticTake* take_;

  int num_sites() const { return static_cast<int>(take_->sites.size()); }
  // Max |displacement| (cm) over a vertex set.
  static double MaxMotion(const Vertices& d, const std::vector<int>& vs) {
    double m = 0;
    for (int v : vs) m = std::max(m, d.row(v).norm());
    return m;
  }
};
SyntheticFace* MarkerFitTest::face_ = nullptr;
test::SyntheticTake* MarkerFitTest::take_ = nullptr;

TEST_F(MarkerFitTest, InterpolatesMarkerDisplacementsWithoutRegularisation) {
  MarkerFitOptions o;
  o.regularization = 0.0;
  o.loss = RobustLoss::kNone;
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm, o);
  Vertices delta(num_sites(), 3);
  for (int j = 0; j < num_sites(); ++j) {
    delta.row(j) << std::sin(j), std::cos(2 * j), 0.5 * j - 3;  // mm
  }
  const FrameFit fit = solver.SolveFrame(delta, std::vector<bool>(num_sites(), true));
  ASSERT_TRUE(fit.solved);
  EXPECT_LT(fit.rms_residual_mm, 1e-6);
  // The dense field at each site (barycentric mix of its triangle's
  // vertices) reproduces the marker displacement (cm = mm / 10) up to the
  // field's variation inside one triangle: check exactly through A at the
  // corners is not possible, so check the site values and finiteness.
  EXPECT_TRUE(test::MatrixNear(fit.site_values, delta, 1e-6));
  EXPECT_TRUE(fit.displacements.allFinite());
}

// First-order interpolation: a translation has no rotation, so the field
// equals the zeroth-order one; a rigid rotation of the whole layout is
// reproduced better over the moving (unpinned) vertices, as every site's
// neighbourhood rotation is the true one.
TEST_F(MarkerFitTest, FirstOrderFollowsARigidRotation) {
  MarkerFitOptions zeroth;
  zeroth.regularization = 0.0;
  zeroth.loss = RobustLoss::kNone;
  MarkerFitOptions first = zeroth;
  first.first_order = true;
  MarkerFitSolver a(face_->mesh, take_->sites, {}, kMmToCm, zeroth);
  MarkerFitSolver b(face_->mesh, take_->sites, {}, kMmToCm, first);
  const std::vector<bool> all(num_sites(), true);
  Vertices shift(num_sites(), 3);
  shift.rowwise() = Eigen::RowVector3d(1.0, -2.0, 0.5);
  EXPECT_TRUE(test::MatrixNear(a.SolveFrame(shift, all).displacements,
                               b.SolveFrame(shift, all).displacements, 1e-9));
  // 0.2 rad about +X through the sites' centroid (head frame, mm = 10 cm).
  Vertices sites_mm(num_sites(), 3);
  for (int j = 0; j < num_sites(); ++j) {
    sites_mm.row(j) =
        10.0 * Evaluate(face_->mesh.topology, face_->mesh.positions, take_->sites[j])
                   .transpose();
  }
  const Eigen::RowVector3d c = sites_mm.colwise().mean();
  const Mat3 g = Eigen::AngleAxisd(0.2, Vec3::UnitX()).toRotationMatrix() -
                 Mat3::Identity();
  const Vertices delta = (sites_mm.rowwise() - c) * g.transpose();
  const Vertices da = a.SolveFrame(delta, all).displacements;
  const Vertices db = b.SolveFrame(delta, all).displacements;
  double ea = 0, eb = 0;
  const Eigen::MatrixXd& A = a.dense_operator();
  for (int v = 0; v < face_->mesh.num_vertices(); ++v) {
    if (A.row(v).cwiseAbs().sum() == 0) continue;  // pinned
    const Eigen::RowVector3d truth =
        0.1 * ((10.0 * face_->mesh.positions.row(v) - c) * g.transpose());
    ea += (da.row(v) - truth).squaredNorm();
    eb += (db.row(v) - truth).squaredNorm();
  }
  std::cout << "[first order] rigid rotation, RMS error ratio first/zeroth "
            << std::sqrt(eb / ea) << "\n";
  EXPECT_LT(eb, 0.5 * ea);
}

// The lip test: upper-lip markers still, lower-lip markers moving
// down 1 cm: upper-lip vertices move less than 5 % of that. The synthetic
// mouth is closed (lips touch in space), so only the surface distance can
// keep them apart.
TEST_F(MarkerFitTest, LowerLipMarkersDoNotDragTheUpperLip) {
  Vertices delta = Vertices::Zero(num_sites(), 3);
  std::vector<int> lower;
  for (int j = 0; j < num_sites(); ++j) {
    if (take_->face_labels[j].rfind("lip_lo", 0) == 0) lower.push_back(j);
  }
  ASSERT_EQ(lower.size(), 3u);
  for (int j : lower) delta(j, 1) = -10.0;  // mm, head frame (= source axes)
  const std::vector<bool> all(num_sites(), true);
  MarkerFitOptions o;
  MarkerFitSolver surface(face_->mesh, take_->sites, {}, kMmToCm, o);
  const FrameFit fit = surface.SolveFrame(delta, all);
  const double upper = MaxMotion(fit.displacements, face_->upper_lip_vertices);
  const double lower_motion = MaxMotion(fit.displacements, face_->lower_lip_vertices);
  EXPECT_LT(upper, 0.05 * 1.0) << "upper lip moved " << upper << " cm";
  EXPECT_GT(lower_motion, 0.8) << "lower lip moved only " << lower_motion << " cm";

  // Control: an RBF over straight-line distances cannot tell the lips apart.
  o.interpolation = Interpolation::kRbf;
  o.distance = KernelDistance::kEuclidean;
  MarkerFitSolver euclidean(face_->mesh, take_->sites, {}, kMmToCm, o);
  const FrameFit bad = euclidean.SolveFrame(delta, all);
  EXPECT_GT(MaxMotion(bad.displacements, face_->upper_lip_vertices), 0.05);
}

TEST_F(MarkerFitTest, RobustLossRejectsAnOutlierMarker) {
  // A smooth true motion plus one marker 40 mm off: Huber keeps the other
  // markers fitted and flags the outlier; the quadratic fit does not.
  Vertices delta(num_sites(), 3);
  for (int j = 0; j < num_sites(); ++j) {
    const Vec3 p = Evaluate(face_->mesh.topology, face_->mesh.positions,
                            take_->sites[j]);
    delta.row(j) << 0.5 * p.x(), 0.3 * p.y(), 0.0;  // mm, smooth
  }
  const int bad = 9;
  delta(bad, 2) += 40.0;
  const std::vector<bool> all(num_sites(), true);
  // λ from GCV on smooth frames with 1 mm noise: smoothing set for noise,
  // under which an isolated 40 mm spike cannot be fitted. (The
  // leave-one-out test would drop the spike before the fit: off here.)
  MarkerFitOptions o;
  o.outlier_threshold_mm = 0;
  {
    MarkerFitSolver probe(face_->mesh, take_->sites, {}, kMmToCm);
    std::mt19937 rng(42);
    std::normal_distribution<double> n01;
    std::vector<Vertices> frames;
    for (int k = 0; k < 8; ++k) {
      Vertices d = delta;
      d(bad, 2) -= 40.0;
      d *= 0.2 * (k + 1);
      for (int i = 0; i < d.size(); ++i) d.data()[i] += n01(rng);
      frames.push_back(d);
    }
    o.regularization = probe.EstimateRegularizationGcv(frames);
  }
  MarkerFitSolver robust(face_->mesh, take_->sites, {}, kMmToCm, o);
  const FrameFit fit = robust.SolveFrame(delta, all);
  EXPECT_GT(fit.iterations, 0);  // Ceres ran (a residual left the Huber core)
  ASSERT_EQ(fit.rejected.size(), 1u);
  EXPECT_EQ(fit.rejected[0], bad);
  o.loss = RobustLoss::kNone;
  MarkerFitSolver quadratic(face_->mesh, take_->sites, {}, kMmToCm, o);
  const FrameFit q = quadratic.SolveFrame(delta, all);
  // Huber's influence is bounded: the outlier's site moves less toward the
  // outlier than with the quadratic loss.
  EXPECT_LT(fit.site_values(bad, 2), q.site_values(bad, 2));
}

// With an interpolating fit (λ ≈ 0, as GCV picks on clean data) the robust
// loss sees no residual and the spike tears the face; the leave-one-out
// test drops it, and only it.
TEST_F(MarkerFitTest, LeaveOneOutDropsASwappedMarkerEvenWhenInterpolating) {
  Vertices delta(num_sites(), 3);
  for (int j = 0; j < num_sites(); ++j) {
    const Vec3 p = Evaluate(face_->mesh.topology, face_->mesh.positions,
                            take_->sites[j]);
    delta.row(j) << 0.5 * p.x(), 0.3 * p.y(), 0.0;  // mm, smooth
  }
  const int bad = 9;
  delta(bad, 2) += 40.0;
  const std::vector<bool> all(num_sites(), true);
  MarkerFitOptions o;
  o.regularization = 1e-9;
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm, o);
  const FrameFit fit = solver.SolveFrame(delta, all);
  ASSERT_EQ(fit.outliers.size(), 1u);
  EXPECT_EQ(fit.outliers[0], bad);
  EXPECT_EQ(fit.num_markers, num_sites() - 1);
  // The dropped site follows the smooth field: far below the 40 mm spike.
  EXPECT_LT(std::abs(fit.site_values(bad, 2)), 5.0);
  o.outlier_threshold_mm = 0;
  MarkerFitSolver plain(face_->mesh, take_->sites, {}, kMmToCm, o);
  EXPECT_GT(plain.SolveFrame(delta, all).site_values(bad, 2), 35.0);
}

TEST_F(MarkerFitTest, MissingMarkersDropOutAndTooFewAreFlagged) {
  Vertices delta = Vertices::Constant(num_sites(), 3, 2.0);  // uniform 2 mm
  std::vector<bool> vis(num_sites(), true);
  vis[3] = false;
  delta.row(3).setConstant(std::numeric_limits<double>::quiet_NaN());
  delta(5, 0) = std::numeric_limits<double>::infinity();  // treated as missing
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm);
  const FrameFit fit = solver.SolveFrame(delta, vis);
  ASSERT_TRUE(fit.solved);
  EXPECT_EQ(fit.num_markers, num_sites() - 2);
  EXPECT_TRUE(fit.displacements.allFinite());
  // The missing site follows its neighbours' uniform motion: the Gaussian
  // field has no constant term, so it sags between sites but stays between
  // rest and the neighbours' 2 mm.
  EXPECT_GT(fit.site_values(3, 1), 0.3);
  EXPECT_LT(fit.site_values(3, 1), 2.0 + 1e-6);

  std::vector<bool> two(num_sites(), false);
  two[0] = two[1] = true;
  const FrameFit none = solver.SolveFrame(delta, two);
  EXPECT_FALSE(none.solved);
  EXPECT_TRUE(none.displacements.allFinite());
  EXPECT_EQ(none.displacements.norm(), 0.0);
}

TEST_F(MarkerFitTest, TemporalTermDampsTheStep) {
  MarkerFitOptions o;
  o.temporal_weight = 1.0;
  o.regularization = 1e-6;
  o.loss = RobustLoss::kNone;
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm, o);
  const std::vector<bool> all(num_sites(), true);
  solver.SolveFrame(Vertices::Zero(num_sites(), 3), all);
  const FrameFit f = solver.SolveFrame(Vertices::Constant(num_sites(), 3, 4.0), all);
  // Data weight 1, temporal weight 1: each site lands halfway (≈ 2 mm).
  EXPECT_NEAR(f.site_values.mean(), 2.0, 0.05);
  solver.ResetTemporal();
  const FrameFit g = solver.SolveFrame(Vertices::Constant(num_sites(), 3, 4.0), all);
  EXPECT_NEAR(g.site_values.mean(), 4.0, 0.05);
}

TEST_F(MarkerFitTest, GcvPicksMoreSmoothingForNoisierData) {
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm);
  std::mt19937 rng(42);
  std::normal_distribution<double> n01;
  std::vector<Vertices> clean, noisy;
  for (int k = 0; k < 6; ++k) {
    Vertices d(num_sites(), 3);
    for (int j = 0; j < num_sites(); ++j) {
      const Vec3 p = Evaluate(face_->mesh.topology, face_->mesh.positions,
                              take_->sites[j]);
      d.row(j) << std::sin(0.3 * p.x() + k), std::cos(0.2 * p.y()), 0.1 * k * p.x();
    }
    clean.push_back(d);
    Vertices n = d;
    for (int i = 0; i < n.size(); ++i) n.data()[i] += 2.0 * n01(rng);
    noisy.push_back(n);
  }
  const double l_clean = solver.EstimateRegularizationGcv(clean);
  const double l_noisy = solver.EstimateRegularizationGcv(noisy);
  EXPECT_GT(l_noisy, 10 * l_clean);
  EXPECT_TRUE(std::isfinite(l_clean));
}

TEST_F(MarkerFitTest, RejectsBadInput) {
  EXPECT_THROW(MarkerFitSolver(face_->mesh, {}, {}, kMmToCm), InvalidInputError);
  std::vector<SurfacePoint> bad = take_->sites;
  bad[0].triangle = TriangleId(1 << 28);
  EXPECT_THROW(MarkerFitSolver(face_->mesh, bad, {}, kMmToCm), InvalidInputError);
  MarkerFitOptions o;
  o.loss_scale_mm = -1;
  EXPECT_THROW(MarkerFitSolver(face_->mesh, take_->sites, {}, kMmToCm, o),
               InvalidInputError);
  MarkerFitSolver solver(face_->mesh, take_->sites, {}, kMmToCm);
  EXPECT_THROW(solver.SolveFrame(Vertices::Zero(2, 3), {true, true}),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::solve
