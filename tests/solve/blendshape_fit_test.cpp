// The blendshape layer (blendshape_fit.h) against analytic truth: a take
// recorded on the built-in human head from a known weight sequence of its
// own expressions (synth::MakeRecording keeps the weights and the dense
// truth), so the solve must give back those weights and that motion.
#include "exclone/solve/blendshape_fit.h"

#include "exclone/core/errors.h"
#include "exclone/solve/take.h"
#include "exclone/synth/expressions.h"
#include "exclone/synth/procedural_head.h"
#include "exclone/synth/synthetic_recording.h"

#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>

#include "true_marker_map.h"
#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::solve {
namespace {

// The error floor of the noise-free take is the head stabilisation, which
// leaves up to 5e-4 mm RMS on the rigid markers, over the weakest direction
// of the basis at the 40 sites, which moves them 0.41 mm per unit weight
// (smallest singular value of B: surprise against brow_raise + ½ jaw_open,
// i.e. the widened eyes, seen by the lid markers only): ~1e-3 of weight,
// more with markers missing. 5e-3 (0.5 % of the range) still fails any
// wrong fit: the weights change by ≥ 0.03 per frame in this take.
constexpr double kWeightTolerance = 5e-3;
// Dense error / RMS motion of an exact in-basis fit, same float floor.
constexpr double kDenseTolerance = 1e-3;

// Known weights (ExpressionNames() order is the head's expression order):
// every shape is used, several at once, some overlapping in time.
synth::Performance KnownPerformance() {
  synth::Performance p;
  p.frame_rate = 30;
  p.duration = 3.0;
  p.weight_keys = {
      {0.0, {}},
      {0.5, {{"jaw_open", 0.6}, {"smile_left", 0.4}}},
      {1.0, {{"brow_raise", 0.8}, {"pucker", 0.5}, {"squint", 0.3}}},
      {1.5, {{"frown", 0.7}, {"cheek_puff", 0.5}, {"nose_wrinkle", 0.4}}},
      {2.0,
       {{"smile_right", 0.9},
        {"brow_furrow", 0.6},
        {"lip_corner_down", 0.3},
        {"surprise", 0.5}}},
      {2.5, {{"jaw_open", 1.0}, {"smile_left", 1.0}, {"smile_right", 1.0}}},
      {3.0, {}}};
  p.pose_keys = {{0.0, Vec3::Zero(), Vec3::Zero()},
                 {1.5, Vec3(5, -8, 3), Vec3(10, -5, 4)},
                 {3.0, Vec3(-4, 6, 0), Vec3(-6, 3, 0)}};
  return p;
}

struct HeadCase {
  synth::SynthHead head;
  synth::SyntheticRecording recording;
};

const HeadCase& Case(double dropout = 0.0) {
  static std::map<double, std::unique_ptr<HeadCase>> cache;
  auto& c = cache[dropout];
  if (!c) {
    c = std::make_unique<HeadCase>();
    c->head = synth::MakeHead();
    synth::RecordingOptions o;
    o.dropout_fraction = dropout;
    o.seed = 3;
    c->recording =
        synth::MakeRecording(c->head, synth::DefaultMarkerLayout(c->head.style),
                             KnownPerformance(), o);
    // The neutral frame complete: a marker missing there takes its neutral
    // from the nearest frame that sees it, which offsets it for the whole
    // take (with or without the layer); the dropouts are about the others.
    MarkerSequence& s = c->recording.markers;
    for (int j = 0; j < s.num_markers(); ++j) {
      s.SetPosition(0, MarkerId(j),
                    c->recording.clean_markers.Position(0, MarkerId(j)));
    }
  }
  return *c;
}

// The true displacements (mm; the head is in cm) of the given sites in frame
// f of the recording's dense truth: #sites×3, head frame.
Vertices SiteDisplacementsMm(const HeadCase& c,
                             const std::vector<SurfacePoint>& sites, int f) {
  const Vertices dense = c.recording.dense.Frame(f);
  Vertices delta(static_cast<Eigen::Index>(sites.size()), 3);
  for (std::size_t j = 0; j < sites.size(); ++j) {
    delta.row(static_cast<Eigen::Index>(j)) =
        10.0 * (Evaluate(c.head.mesh.topology, dense, sites[j]) -
                Evaluate(c.head.mesh.topology, c.head.mesh.positions, sites[j]))
                   .transpose();
  }
  return delta;
}

// RMS ‖solved − truth‖ / RMS ‖truth − neutral‖ over all vertices and frames.
double DenseError(const HeadCase& c, const TakeSolution& sol) {
  const Vertices& neutral = c.head.mesh.positions;
  double e2 = 0, m2 = 0;
  for (int f = 0; f < static_cast<int>(sol.frames.size()); ++f) {
    const Vertices t = c.recording.dense.Frame(f);
    e2 += (sol.animation.Frame(f) - t).squaredNorm();
    m2 += (t - neutral).squaredNorm();
  }
  return std::sqrt(e2 / m2);
}

SolveTakeOptions LayerOptions(const BlendshapeSet& shapes) {
  SolveTakeOptions o;
  o.neutral_frame = 0;
  // The truth is exactly a weight sequence: no temporal smoothing, and a
  // prior too small to bias it (α in mm², shapes move sites by ≥ mm).
  o.smooth_trajectories = false;
  o.blendshapes = std::make_shared<const BlendshapeSet>(shapes);
  o.blendshape_fit.regularization = 1e-8;
  return o;
}

double MaxWeightError(const HeadCase& c,
                      const TakeSolution& sol,
                      const std::vector<int>& columns = {}) {
  double worst = 0;
  const int k = static_cast<int>(c.recording.weights.front().size());
  for (int f = 0; f < static_cast<int>(sol.frames.size()); ++f) {
    for (int i = 0; i < k; ++i) {
      const int col = columns.empty() ? i : columns[i];
      worst = std::max(worst, std::abs(sol.shape_weights(f, col) -
                                       c.recording.weights[f][i]));
    }
  }
  return worst;
}

TEST(BlendshapeLayer, RecoversKnownWeightsAndDenseMotion) {
  const HeadCase& c = Case();
  ASSERT_EQ(c.head.expressions.names, synth::ExpressionNames());
  const TakeSolution sol = SolveTake(c.recording.markers, c.head.mesh,
                                     test::TrueMarkerMap(c.recording),
                                     LayerOptions(c.head.expressions));
  ASSERT_EQ(sol.shape_names, c.head.expressions.names);
  ASSERT_EQ(sol.shape_weights.rows(), c.recording.markers.num_frames());
  EXPECT_EQ(sol.num_unsolved_frames, 0);
  const double w_err = MaxWeightError(c, sol);
  const double d_err = DenseError(c, sol);
  SolveTakeOptions thin = LayerOptions(c.head.expressions);
  thin.blendshapes.reset();
  const double thin_err =
      DenseError(c, SolveTake(c.recording.markers, c.head.mesh,
                              test::TrueMarkerMap(c.recording), thin));
  std::cout << "[blendshape layer] known weights: max weight error " << w_err
            << ", dense error " << 100 * d_err << " % (thin shell alone "
            << 100 * thin_err << " %), basis RMS " << sol.basis_rms_residual_mm
            << " mm\n";
  EXPECT_LT(w_err, kWeightTolerance);
  EXPECT_LT(d_err, kDenseTolerance);
  EXPECT_LT(sol.basis_rms_residual_mm, 1e-2);
  EXPECT_TRUE(sol.unobserved_shapes.empty());
  EXPECT_TRUE(sol.animation.frames.allFinite());
}

// Dropouts in bursts (10 % of the samples): the missing markers drop out of
// the weight fit, which stays exact while the remaining sites determine the
// shapes; the dense result still follows the rig.
TEST(BlendshapeLayer, MissingMarkersDropOut) {
  const HeadCase& c = Case(0.1);
  ASSERT_GT(c.recording.markers.InvalidSampleCount(), 0);
  const TakeSolution sol = SolveTake(c.recording.markers, c.head.mesh,
                                     test::TrueMarkerMap(c.recording),
                                     LayerOptions(c.head.expressions));
  const double w_err = MaxWeightError(c, sol);
  const double d_err = DenseError(c, sol);
  std::cout << "[blendshape layer] 10 % dropouts: max weight error " << w_err
            << ", dense error " << 100 * d_err << " %\n";
  EXPECT_LT(w_err, kWeightTolerance);
  EXPECT_LT(d_err, kDenseTolerance);
}

// A zero shape is seen by no marker: its weight stays 0, it is reported,
// the others are unaffected. A duplicated shape cannot be told from its
// twin: the prior splits the weight equally and the dense motion is the
// same; without a prior the basis is rejected, naming both.
TEST(BlendshapeLayer, ZeroAndDuplicatedShapes) {
  const HeadCase& c = Case();
  BlendshapeSet shapes = c.head.expressions;
  const int smile = shapes.Find("smile_left");
  shapes.names.push_back("nothing");
  shapes.deltas.push_back(Vertices::Zero(c.head.mesh.num_vertices(), 3));
  shapes.names.push_back("smile_left_copy");
  shapes.deltas.push_back(shapes.deltas[smile]);
  SolveTakeOptions o = LayerOptions(shapes);
  o.blendshape_fit.regularization = 1e-4;
  const TakeSolution sol = SolveTake(c.recording.markers, c.head.mesh,
                                     test::TrueMarkerMap(c.recording), o);
  ASSERT_EQ(sol.unobserved_shapes, std::vector<std::string>{"nothing"});
  bool warned = false;
  for (const std::string& w : sol.warnings) {
    warned = warned || (w.find("smile_left_copy") != std::string::npos &&
                        w.find("'smile_left'") != std::string::npos);
  }
  EXPECT_TRUE(warned);
  const int k = c.head.expressions.size();
  double split = 0, zero = 0, others = 0;
  for (int f = 0; f < sol.shape_weights.rows(); ++f) {
    const double a = sol.shape_weights(f, smile),
                 b = sol.shape_weights(f, k + 1);
    split = std::max(split, std::abs(a - b));
    others = std::max(others, std::abs(a + b - c.recording.weights[f][smile]));
    zero = std::max(zero, std::abs(sol.shape_weights(f, k)));
    for (int i = 0; i < k; ++i) {
      if (i == smile) continue;
      others = std::max(others, std::abs(sol.shape_weights(f, i) -
                                         c.recording.weights[f][i]));
    }
  }
  // α = 1e-4 mm² against site motions of mm: a bias of ~1e-4 relative.
  EXPECT_LT(split, 1e-6);
  EXPECT_EQ(zero, 0.0);
  EXPECT_LT(others, kWeightTolerance);
  EXPECT_LT(DenseError(c, sol), kDenseTolerance);

  SolveTakeOptions no_prior = o;
  no_prior.blendshape_fit.regularization = 0;
  try {
    SolveTake(c.recording.markers, c.head.mesh,
              test::TrueMarkerMap(c.recording), no_prior);
    ADD_FAILURE() << "a duplicated basis without a prior was accepted";
  } catch (const InvalidInputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("smile_left_copy"), std::string::npos) << what;
    EXPECT_NE(what.find("regularization"), std::string::npos) << what;
  }
}

// Weights beyond the bounds: a take at 1.5× the known weights. With the
// default bounds [0, 1] the weights stop at 1 and the thin shell takes the
// rest, so the markers are still matched; with [0, 2] they come back exact.
TEST(BlendshapeLayer, BoundsClampAndTheFieldTakesTheRest) {
  synth::SynthHead head = synth::MakeHead();
  synth::Performance p = KnownPerformance();
  for (auto& key : p.weight_keys) {
    for (auto& [name, w] : key.weights) w *= 1.5;
  }
  const synth::SyntheticRecording rec =
      synth::MakeRecording(head, synth::DefaultMarkerLayout(head.style), p, {});
  HeadCase c{head, rec};
  SolveTakeOptions o = LayerOptions(head.expressions);
  const TakeSolution clamped =
      SolveTake(rec.markers, head.mesh, test::TrueMarkerMap(c.recording), o);
  EXPECT_LE(clamped.shape_weights.maxCoeff(), 1.0);
  EXPECT_GE(clamped.shape_weights.minCoeff(), 0.0);
  EXPECT_EQ(clamped.shape_weights.maxCoeff(), 1.0);  // the bound is reached
  double worst_site = 0;
  for (const FrameReport& r : clamped.frames) {
    worst_site = std::max(worst_site, r.max_residual_mm);
  }
  EXPECT_GT(clamped.basis_rms_residual_mm, 0.1);  // the basis alone cannot
  EXPECT_LT(worst_site, 0.01);  // the field interpolates what is left (λ≈0)
  o.blendshape_fit.upper_bound = 2.0;
  const TakeSolution wide =
      SolveTake(rec.markers, head.mesh, test::TrueMarkerMap(c.recording), o);
  EXPECT_LT(MaxWeightError(c, wide), kWeightTolerance);
  std::cout << "[blendshape layer] 1.5x weights: clamped basis RMS "
            << clamped.basis_rms_residual_mm << " mm, dense error "
            << 100 * DenseError(c, clamped)
            << " %; bounds [0, 2]: " << 100 * DenseError(c, wide) << " %\n";
}

// A swapped marker (30 mm off) against the robust losses, on the true site
// displacements (head frame = source frame here, mm). Huber bounds the pull
// of the marker to its scale but not what a bounded pull does along weakly
// observed directions (0.41 mm per unit weight, see kWeightTolerance), so
// it only reduces the error; Cauchy (redescending) all but ignores it. An
// outlier test (outlier_threshold_mm) below the error drops the marker.
TEST(BlendshapeLayer, RobustLossResistsAnOutlier) {
  const HeadCase& c = Case();
  std::vector<SurfacePoint> sites;
  for (const auto& b : c.recording.marker_map) {
    if (!b.rigid) sites.push_back(b.point);
  }
  const int m = static_cast<int>(sites.size());
  auto run = [&](RobustLoss loss, int bad, double threshold = 0.0) {
    BlendshapeFitOptions o;
    o.loss = loss;
    o.regularization = 1e-8;
    o.outlier_threshold_mm = threshold;  // 0: the losses alone
    BlendshapeFitSolver solver(c.head.mesh, c.head.expressions, sites, {},
                               0.1 * Mat3::Identity(), o);
    double worst = 0;
    int iterations = 0;
    for (int f = 1; f < c.recording.markers.num_frames(); f += 4) {
      Vertices delta = SiteDisplacementsMm(c, sites, f);
      delta(bad, 1) += 30.0;
      const BlendshapeFrameFit fit =
          solver.SolveFrame(delta, std::vector<bool>(m, true));
      iterations += fit.iterations;
      for (int i = 0; i < fit.weights.size(); ++i) {
        worst = std::max(worst,
                         std::abs(fit.weights[i] - c.recording.weights[f][i]));
      }
    }
    return std::make_pair(worst, iterations);
  };
  for (int bad : {0, m / 2, m - 1}) {
    const auto huber = run(RobustLoss::kHuber, bad);
    const auto cauchy = run(RobustLoss::kCauchy, bad);
    const auto plain = run(RobustLoss::kNone, bad);
    std::cout << "[blendshape layer] marker " << bad
              << " 30 mm off: max weight error Huber " << huber.first << " ("
              << huber.second << " IRLS steps), Cauchy " << cauchy.first
              << ", least squares " << plain.first << "\n";
    EXPECT_GT(huber.second, 0);  // the robust path ran
    EXPECT_LT(huber.first, 0.7 * plain.first);
    EXPECT_LT(cauchy.first, 0.2 * plain.first);
    // An outlier test below the error (25 mm) drops the marker: exact again.
    EXPECT_LT(run(RobustLoss::kHuber, bad, 25.0).first, kWeightTolerance);
  }
}

// The default robust path (IRLS on the bounded QP) against Ceres (trust
// region with bounds) as an independent minimiser of the same objective
//   Σ_j ρ(‖B_j w − δ_j‖²) + α‖w‖²   (Huber / Cauchy, scale 2 mm):
// IRLS must reach Ceres's objective or lower in every frame, and the same
// weights where Ceres converges. (Measured: Ceres stops early on the
// bounded problem in a few frames, 0.02 above IRLS, weights up to 0.2 off.)
TEST(BlendshapeLayer, IrlsReachesTheMinimumCeresFinds) {
  const HeadCase& c = Case();
  std::vector<SurfacePoint> sites;
  for (const auto& b : c.recording.marker_map) {
    if (!b.rigid) sites.push_back(b.point);
  }
  const int m = static_cast<int>(sites.size());
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    BlendshapeFitOptions o;
    o.loss = loss;
    o.max_iterations = 500;
    BlendshapeFitSolver irls(c.head.mesh, c.head.expressions, sites, {},
                             0.1 * Mat3::Identity(), o);
    o.robust_solver = BlendshapeRobustSolver::kCeres;
    BlendshapeFitSolver ceres(c.head.mesh, c.head.expressions, sites, {},
                              0.1 * Mat3::Identity(), o);
    const double a2 = o.loss_scale_mm * o.loss_scale_mm;
    auto objective = [&](const BlendshapeFrameFit& x) {
      double J = o.regularization * x.weights.squaredNorm();
      for (int j = 0; j < m; ++j) {
        const double s2 = x.residual_in_head.row(j).squaredNorm();
        J += loss == RobustLoss::kHuber
                 ? (s2 <= a2 ? s2 : 2 * std::sqrt(a2 * s2) - a2)
                 : a2 * std::log1p(s2 / a2);
      }
      return J;
    };
    double worst_gap = 0, best_gap = 0, worst_agreeing = 0;
    int irls_steps = 0, frames = 0, agreeing = 0;
    for (int f = 5; f < c.recording.markers.num_frames(); f += 6) {
      Vertices delta = SiteDisplacementsMm(c, sites, f);
      delta((7 * f) % m, 0) -= 20.0;  // a swapped marker
      const std::vector<bool> all(m, true);
      const BlendshapeFrameFit a = irls.SolveFrame(delta, all);
      const BlendshapeFrameFit b = ceres.SolveFrame(delta, all);
      const double gap = objective(b) - objective(a);  // ≥ 0: IRLS as low
      worst_gap = std::min(worst_gap, gap);
      best_gap = std::max(best_gap, gap);
      if (gap < 1e-8 * objective(a)) {
        ++agreeing;
        worst_agreeing = std::max(
            worst_agreeing, (a.weights - b.weights).cwiseAbs().maxCoeff());
      }
      irls_steps += a.iterations;
      ++frames;
    }
    std::cout << "[blendshape layer] "
              << (loss == RobustLoss::kHuber ? "Huber" : "Cauchy")
              << ": Ceres objective − IRLS objective in [" << worst_gap << ", "
              << best_gap << "], weights where they agree (" << agreeing
              << " of " << frames << " frames) within " << worst_agreeing
              << " (" << static_cast<double>(irls_steps) / frames
              << " IRLS steps per frame)\n";
    EXPECT_GT(irls_steps, 0);
    EXPECT_GT(worst_gap, -1e-9 * 100);  // objectives ~20–80 mm²
    // Equal objectives (1e-8 of J ≈ 76 mm²) fix the weights only to
    // √(1e-8 J / σ²) ≈ 2e-3 along the flattest direction (σ = 0.41 mm per
    // unit weight, see kWeightTolerance).
    EXPECT_GE(agreeing, 2);
    EXPECT_LT(worst_agreeing, 5e-3);
  }
}

// The temporal term μ‖w − w⁻‖²: a fixed point (a frame solved again after
// itself gives the same weights) that damps frame-to-frame jitter from
// noise on a held expression.
TEST(BlendshapeLayer, TemporalTermIsAFixedPointAndDampsJitter) {
  const HeadCase& c = Case();
  std::vector<SurfacePoint> sites;
  for (const auto& b : c.recording.marker_map) {
    if (!b.rigid) sites.push_back(b.point);
  }
  const int m = static_cast<int>(sites.size());
  const int f0 = 45;  // brow_raise, pucker, squint, frown, … in between keys
  const Vertices clean = SiteDisplacementsMm(c, sites, f0);
  const std::vector<bool> all(m, true);
  auto jitter = [&](double mu) {
    BlendshapeFitOptions o;
    o.temporal_weight = mu;
    BlendshapeFitSolver solver(c.head.mesh, c.head.expressions, sites, {},
                               0.1 * Mat3::Identity(), o);
    std::mt19937 rng(5);
    std::normal_distribution<double> n01;
    Eigen::VectorXd last;
    double sum2 = 0;
    for (int f = 0; f < 40; ++f) {
      Vertices d = clean;
      for (int i = 0; i < d.size(); ++i) d.data()[i] += 0.5 * n01(rng);
      const Eigen::VectorXd w = solver.SolveFrame(d, all).weights;
      if (f > 0) sum2 += (w - last).squaredNorm();
      last = w;
    }
    return std::sqrt(sum2 / 39);
  };
  const double free = jitter(0.0), damped = jitter(100.0);
  std::cout
      << "[blendshape layer] frame-to-frame weight change, 0.5 mm noise: mu 0 "
      << free << ", mu 100 mm² " << damped << "\n";
  EXPECT_LT(damped, 0.5 * free);

  BlendshapeFitOptions o;
  o.temporal_weight = 100.0;
  BlendshapeFitSolver solver(c.head.mesh, c.head.expressions, sites, {},
                             0.1 * Mat3::Identity(), o);
  solver.SolveFrame(Vertices::Zero(m, 3), all);  // previous: neutral
  solver.ResetTemporal();
  const Eigen::VectorXd first = solver.SolveFrame(clean, all).weights;
  const Eigen::VectorXd again = solver.SolveFrame(clean, all).weights;
  EXPECT_TRUE(test::MatrixNear(first, again, 1e-9));
  // Without the reset the neutral frame would have pulled the weights down.
  BlendshapeFitSolver pulled(c.head.mesh, c.head.expressions, sites, {},
                             0.1 * Mat3::Identity(), o);
  pulled.SolveFrame(Vertices::Zero(m, 3), all);
  EXPECT_LT(pulled.SolveFrame(clean, all).weights.sum(), first.sum());
}

TEST(BlendshapeLayer, OptionsAndInputsAreChecked) {
  BlendshapeFitOptions o;
  EXPECT_TRUE(o.Check());
  o.lower_bound = 1;
  o.upper_bound = 0;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("bounds"), std::string::npos);
  o = {};
  o.upper_bound = std::nan("");
  EXPECT_FALSE(o.Check());
  o = {};
  o.regularization = -1;
  EXPECT_FALSE(o.Check());
  o = {};
  o.lower_bound = -std::numeric_limits<double>::infinity();
  o.upper_bound = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(o.Check());  // unbounded is allowed

  const HeadCase& c = Case();
  const std::vector<SurfacePoint> sites = {c.recording.marker_map[0].point};
  BlendshapeSet wrong;
  wrong.names = {"short"};
  wrong.deltas = {Vertices::Zero(3, 3)};
  EXPECT_THROW(BlendshapeFitSolver(c.head.mesh, wrong, sites, {},
                                   0.1 * Mat3::Identity()),
               InvalidInputError);
  EXPECT_THROW(BlendshapeFitSolver(c.head.mesh, BlendshapeSet{}, sites, {},
                                   0.1 * Mat3::Identity()),
               InvalidInputError);
  EXPECT_THROW(BlendshapeFitSolver(c.head.mesh, c.head.expressions, sites, {},
                                   Mat3::Zero()),
               InvalidInputError);
  BlendshapeFitSolver solver(c.head.mesh, c.head.expressions, sites, {},
                             0.1 * Mat3::Identity());
  EXPECT_THROW(solver.SolveFrame(Vertices::Zero(2, 3), {true, true}),
               InvalidInputError);
  EXPECT_THROW(solver.DenseDisplacements(Eigen::VectorXd::Zero(3)),
               InvalidInputError);
  // Every marker missing: nothing solved, weights at the neutral, no NaN.
  const BlendshapeFrameFit none =
      solver.SolveFrame(Vertices::Constant(1, 3, std::nan("")), {false});
  EXPECT_FALSE(none.solved);
  EXPECT_TRUE(none.weights.isZero());
}

// The quadratic fit is exact against an independent solution: with one
// marker site per shape direction, unbounded weights and α = 0 the weights
// are B⁺δ (least squares by QR), here on random displacements.
TEST(BlendshapeLayer, UnboundedQuadraticFitIsLeastSquares) {
  const HeadCase& c = Case();
  std::vector<SurfacePoint> sites;
  for (const auto& b : c.recording.marker_map) {
    if (!b.rigid) sites.push_back(b.point);
  }
  BlendshapeSet shapes = c.head.expressions;
  shapes.names.resize(6);
  shapes.deltas.resize(6);
  BlendshapeFitOptions o;
  o.lower_bound = -std::numeric_limits<double>::infinity();
  o.upper_bound = std::numeric_limits<double>::infinity();
  o.regularization = 0;
  o.loss = RobustLoss::kNone;
  BlendshapeFitSolver solver(c.head.mesh, shapes, sites, {},
                             0.1 * Mat3::Identity(), o);
  const int m = static_cast<int>(sites.size());
  Vertices delta = Vertices::Random(m, 3) * 5.0;
  const Eigen::MatrixXd& B = solver.site_basis();
  const Eigen::VectorXd y = Eigen::Map<const Eigen::VectorXd>(
      Eigen::Matrix<double, -1, -1, Eigen::RowMajor>(delta).data(), 3 * m);
  const Eigen::VectorXd expected = B.colPivHouseholderQr().solve(y);
  const BlendshapeFrameFit fit =
      solver.SolveFrame(delta, std::vector<bool>(m, true));
  EXPECT_TRUE(test::MatrixNear(fit.weights, expected, 1e-9));
  // The bounded fit with bounds far outside the solution is the same.
  o.lower_bound = -100;
  o.upper_bound = 100;
  BlendshapeFitSolver bounded(c.head.mesh, shapes, sites, {},
                              0.1 * Mat3::Identity(), o);
  EXPECT_TRUE(test::MatrixNear(
      bounded.SolveFrame(delta, std::vector<bool>(m, true)).weights, expected,
      1e-9));
  // Bounds that bind: the KKT conditions of the box problem hold.
  o.lower_bound = -0.05;
  o.upper_bound = 0.05;
  BlendshapeFitSolver tight(c.head.mesh, shapes, sites, {},
                            0.1 * Mat3::Identity(), o);
  const Eigen::VectorXd w =
      tight.SolveFrame(delta, std::vector<bool>(m, true)).weights;
  const Eigen::VectorXd grad = B.transpose() * (B * w - y);
  const double scale = (B.transpose() * y).cwiseAbs().maxCoeff();
  for (int i = 0; i < w.size(); ++i) {
    if (w[i] <= o.lower_bound)
      EXPECT_GE(grad[i], -1e-9 * scale) << i;
    else if (w[i] >= o.upper_bound)
      EXPECT_LE(grad[i], 1e-9 * scale) << i;
    else
      EXPECT_NEAR(grad[i], 0.0, 1e-9 * scale) << i;
  }
}

}  // namespace
}  // namespace exclone::solve
