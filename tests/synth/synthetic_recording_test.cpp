// Synthetic recordings: markers agree with the analytic surface, rigid
// markers follow only the head, noise and dropouts have the asked-for
// statistics, and the JSON forms round-trip.
#include "exclone/synth/synthetic_recording.h"

#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/synth/expressions.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "test_support.h"
#include <gtest/gtest.h>

namespace exclone::synth {
namespace {

const SynthHead& Human() {
  static const SynthHead head = [] {
    HeadOptions o;
    o.tessellation = Tessellation::kJittered;
    return MakeHead(o);
  }();
  return head;
}

Performance Short() {
  Performance p = DefaultPerformance();
  p.duration = 2.0;
  p.frame_rate = 30;
  return p;
}

TEST(SyntheticRecording, DefaultLayoutHasFortyFaceAndFiveRigidMarkers) {
  for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kBigEars,
                      HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
    const MarkerLayout layout = DefaultMarkerLayout(s);
    EXPECT_EQ(layout.markers.size(), 45u);
    EXPECT_EQ(layout.num_rigid(), 5);
    std::set<std::string> labels;
    for (const MarkerSite& m : layout.markers) labels.insert(m.label);
    EXPECT_EQ(labels.size(), layout.markers.size());
  }
}

TEST(SyntheticRecording, RigidMarkersAreUntouchedByEveryExpression) {
  for (HeadStyle s : {HeadStyle::kHuman, HeadStyle::kBigEars,
                      HeadStyle::kWideMouth, HeadStyle::kLongSnout}) {
    for (const MarkerSite& m : DefaultMarkerLayout(s).markers) {
      double largest = 0;
      for (const std::string& e : ExpressionNames()) {
        largest = std::max(
            largest,
            10 * ExpressionDelta(s, e, m.parameter, m.lip_side).norm());
      }
      if (m.rigid) {
        EXPECT_LT(largest, 0.01) << m.label;  // mm
      } else {
        EXPECT_GT(largest, 0.3) << m.label;  // every face marker moves
      }
    }
  }
}

TEST(SyntheticRecording, CleanMarkersAreTheAnalyticSurfaceInTheCaptureFrame) {
  const SynthHead& head = Human();
  const MarkerLayout layout = DefaultMarkerLayout(head.style);
  const Performance perf = Short();
  const SyntheticRecording rec = MakeRecording(head, layout, perf);
  ASSERT_EQ(rec.clean_markers.num_frames(), perf.num_frames());
  ASSERT_EQ(rec.dense.num_frames(), perf.num_frames());
  ASSERT_EQ(rec.dense.num_vertices(), head.mesh.num_vertices());
  std::string why;
  EXPECT_TRUE(rec.clean_markers.Check(&why)) << why;
  EXPECT_EQ(rec.clean_markers.InvalidSampleCount(), 0);
  double worst = 0;
  for (int f = 0; f < perf.num_frames(); f += 7) {
    const std::vector<double>& w = rec.weights[f];
    for (int i = 0; i < rec.clean_markers.num_markers(); ++i) {
      const MarkerSite& site = layout.markers[i];
      Vec3 truth = HeadSurfacePoint(head.style, site.parameter);
      for (std::size_t e = 0; e < w.size(); ++e) {
        if (w[e] != 0) {
          truth += w[e] * ExpressionDelta(head.style, ExpressionNames()[e],
                                          site.parameter, site.lip_side);
        }
      }
      const Vec3 expected = rec.capture_from_head[f].Apply(Vec3(10 * truth));
      worst = std::max(
          worst,
          (rec.clean_markers.Position(f, MarkerId(i)) - expected).norm());
    }
  }
  // Markers ride on the mesh (barycentric on the dense frame), the truth
  // here is the smooth surface: they differ by the mesh's chordal error.
  // Its worst case is on the lips: curvature κ ≈ A/σ² = 0.69 cm / (0.34 cm)²
  // ≈ 6 /cm across rows up to h ≈ 0.34 cm apart (jittered), sagitta
  // h²κ/8 ≈ 0.09 cm; elsewhere it is under 0.3 mm.
  EXPECT_LT(worst, 1.0);
}

TEST(SyntheticRecording, RigidMarkersRecoverTheHeadMotion) {
  const SynthHead& head = Human();
  const MarkerLayout layout = DefaultMarkerLayout(head.style);
  const SyntheticRecording rec = MakeRecording(head, layout, Short());
  std::vector<int> rigid;
  for (int i = 0; i < int(layout.markers.size()); ++i) {
    if (layout.markers[i].rigid) rigid.push_back(i);
  }
  auto points = [&](int f) {
    Vertices x(rigid.size(), 3);
    for (std::size_t k = 0; k < rigid.size(); ++k) {
      x.row(k) = rec.clean_markers.Position(f, MarkerId(rigid[k]));
    }
    return x;
  };
  const Vertices first = points(0);
  for (int f = 1; f < rec.clean_markers.num_frames(); f += 5) {
    const Rigid3 fit = FitRigid(first, points(f));
    const Rigid3 truth =
        rec.capture_from_head[f] * rec.capture_from_head[0].Inverse();
    // Rigid markers move < 0.01 mm with expressions (test above), so the
    // fitted motion reproduces the true one to ~1e-5 rad / 0.01 mm.
    EXPECT_LT(fit.rotation.angularDistance(truth.rotation), 1e-4) << f;
    EXPECT_LT((fit.translation - truth.translation).norm(), 0.02) << f;
  }
  // The head really moves (the test is not about a still head).
  EXPECT_GT(rec.capture_from_head[30].rotation.angularDistance(
                rec.capture_from_head[0].rotation),
            0.1);
}

TEST(SyntheticRecording, JawOpenKeyPartsTheLipMarkers) {
  const SynthHead& head = Human();
  const MarkerLayout layout = DefaultMarkerLayout(head.style);
  const Performance perf = DefaultPerformance();
  const SyntheticRecording rec = MakeRecording(head, layout, perf);
  const int f = static_cast<int>(std::lround(0.4 * perf.frame_rate));
  EXPECT_DOUBLE_EQ(rec.weights[f][FindExpression("jaw_open")], 1.0);
  const MarkerId up = *rec.clean_markers.FindMarker("upper_lip");
  const MarkerId low = *rec.clean_markers.FindMarker("lower_lip");
  const double rest =
      (rec.clean_markers.Position(0, up) - rec.clean_markers.Position(0, low))
          .norm();
  const double open =
      (rec.clean_markers.Position(f, up) - rec.clean_markers.Position(f, low))
          .norm();
  EXPECT_GT(open - rest, 10.0);  // mm
}

TEST(SyntheticRecording, NoiseAndDropoutsHaveTheRequestedStatistics) {
  const SynthHead& head = Human();
  const MarkerLayout layout = DefaultMarkerLayout(head.style);
  Performance perf = DefaultPerformance();
  RecordingOptions o;
  o.noise_mm = 0.5;
  o.dropout_fraction = 0.1;
  o.dropout_mean_frames = 6;
  o.seed = 42;
  const SyntheticRecording rec = MakeRecording(head, layout, perf, o);
  std::string why;
  EXPECT_TRUE(rec.markers.Check(&why)) << why;
  const auto& seq = rec.markers;
  double sum = 0, sum2 = 0;
  long count = 0, bursts = 0;
  for (int i = 0; i < seq.num_markers(); ++i) {
    for (int f = 0; f < seq.num_frames(); ++f) {
      if (!seq.IsValid(f, MarkerId(i))) {
        if (f == 0 || seq.IsValid(f - 1, MarkerId(i))) ++bursts;
        continue;
      }
      const Vec3 d = seq.Position(f, MarkerId(i)) -
                     rec.clean_markers.Position(f, MarkerId(i));
      sum += d.sum();
      sum2 += d.squaredNorm();
      count += 3;
    }
  }
  const double n_samples = double(seq.num_frames()) * seq.num_markers();
  const double missing = seq.InvalidSampleCount() / n_samples;
  // 45 markers × 241 frames, bursts of ~6: ≈ 180 bursts, so the missing
  // fraction has a relative spread of ≈ 8 %: ±0.03 is > 3σ.
  EXPECT_NEAR(missing, 0.1, 0.03);
  EXPECT_NEAR(seq.InvalidSampleCount() / double(bursts), 6.0, 1.8);
  // ≈ 29,000 noisy coordinates: the sample σ is within 2 % of 0.5 mm.
  EXPECT_NEAR(std::sqrt(sum2 / count), 0.5, 0.01);
  EXPECT_NEAR(sum / count, 0.0, 0.02);
  // Reproducible by seed.
  const SyntheticRecording again = MakeRecording(head, layout, perf, o);
  EXPECT_TRUE(again.markers.valid == rec.markers.valid);
  o.seed = 43;
  const SyntheticRecording other = MakeRecording(head, layout, perf, o);
  EXPECT_FALSE(other.markers.valid == rec.markers.valid);
}

TEST(SyntheticRecording, PerformanceInterpolatesAndRoundTrips) {
  const Performance p = DefaultPerformance();
  ASSERT_TRUE(p.Check());
  EXPECT_EQ(p.num_frames(), 241);
  const int jaw = FindExpression("jaw_open");
  EXPECT_DOUBLE_EQ(p.WeightsAt(0.4)[jaw], 1.0);
  EXPECT_DOUBLE_EQ(p.WeightsAt(0.0)[jaw], 0.0);
  const double mid = p.WeightsAt(0.2)[jaw];
  EXPECT_NEAR(mid, 0.5, 1e-12);  // the cubic ease is ½ half way
  EXPECT_DOUBLE_EQ(p.WeightsAt(-1.0)[jaw], 0.0);  // held before the first key
  EXPECT_TRUE(p.MotionAt(0).rotation.isApprox(Eigen::Quaterniond::Identity()));

  const Performance q = ParsePerformance(PerformanceJson(p), "roundtrip");
  ASSERT_EQ(q.weight_keys.size(), p.weight_keys.size());
  for (double t : {0.1, 0.7, 1.33, 2.9, 3.99}) {
    const auto a = p.WeightsAt(t), b = q.WeightsAt(t);
    for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k], b[k], 1e-12);
    EXPECT_TRUE(p.MotionAt(t).rotation.isApprox(q.MotionAt(t).rotation, 1e-12));
  }
  try {
    ParsePerformance(R"({"keys": [{"time": 0, "weights": {"wink": 1}}]})",
                     "perf.json");
    FAIL() << "no error for an unknown expression";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("perf.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("wink"), std::string::npos);
  }
  EXPECT_THROW(ParsePerformance(R"({"keys": [{"time": 1}, {"time": 0}]})", "p"),
               IoError);
  EXPECT_THROW(ParsePerformance("{nope", "p"), IoError);
}

TEST(SyntheticRecording, LayoutJsonRoundTripsAndReportsErrors) {
  const MarkerLayout a = DefaultMarkerLayout(HeadStyle::kWideMouth);
  const MarkerLayout b =
      ParseMarkerLayout(MarkerLayoutJson(a), "layout", HeadStyle::kWideMouth);
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (std::size_t i = 0; i < a.markers.size(); ++i) {
    EXPECT_EQ(a.markers[i].label, b.markers[i].label);
    EXPECT_TRUE(test::MatrixNear(a.markers[i].parameter, b.markers[i].parameter,
                                 1e-15));
    EXPECT_EQ(a.markers[i].rigid, b.markers[i].rigid);
  }
  const MarkerLayout c = ParseMarkerLayout(
      R"({"markers": [{"label": "tip", "landmark": "nose_tip"},
                      {"label": "f", "angles_deg": [0, 55], "rigid": true}]})",
      "l", HeadStyle::kHuman);
  EXPECT_EQ(c.num_rigid(), 1);
  EXPECT_THROW(
      ParseMarkerLayout(R"({"markers": [{"label": "a", "landmark": "tail"}]})",
                        "l", HeadStyle::kHuman),
      IoError);
  EXPECT_THROW(
      ParseMarkerLayout(R"({"markers": [{"label": "a", "parameter": [0.5, 0.5]},
                                                 {"label": "a", "parameter": [0.4, 0.5]}]})",
                        "l", HeadStyle::kHuman),
      IoError);
  EXPECT_THROW(ParseMarkerLayout(R"({"markers": [{"label": "a"}]})", "l",
                                 HeadStyle::kHuman),
               IoError);
}

TEST(SyntheticRecording, LocatesParametersOnTheMesh) {
  const SynthHead& head = Human();
  for (int v = 1; v < head.mesh.num_vertices(); v += 97) {
    const SurfacePoint p =
        LocateParameter(head, head.parameters[v], head.lip_side[v]);
    const Vec3 x = Evaluate(head.mesh.topology, head.mesh.positions, p);
    EXPECT_LT((x - head.mesh.positions.row(v).transpose()).norm(), 1e-7) << v;
  }
  EXPECT_THROW(MakeRecording(head, MarkerLayout{}, Short()), InvalidInputError);
  RecordingOptions bad;
  bad.dropout_fraction = 0.95;
  EXPECT_FALSE(bad.Check());
  EXPECT_THROW(
      MakeRecording(head, DefaultMarkerLayout(head.style), Short(), bad),
      InvalidInputError);
}

TEST(SyntheticRecording, WritesItsTruth) {
  const SynthHead& head = Human();
  const SyntheticRecording rec =
      MakeRecording(head, DefaultMarkerLayout(head.style), Short());
  const auto dir = test::CreateTestDir() / "truth";
  const auto files = WriteRecordingTruth(dir, head, rec);
  EXPECT_EQ(files.size(), 5u);
  const Animation dense = ReadPc2(dir / "truth.pc2", rec.dense.frame_rate);
  ASSERT_EQ(dense.num_frames(), rec.dense.num_frames());
  ASSERT_EQ(dense.num_vertices(), head.mesh.num_vertices());
  EXPECT_TRUE(dense.frames == rec.dense.frames);  // float32 both ways
  const std::string map = ReadFileToString(dir / "marker_map.json");
  EXPECT_NE(map.find("\"mouth_corner_L\""), std::string::npos);
  const std::string poses = ReadFileToString(dir / "head_poses.csv");
  EXPECT_EQ(std::count(poses.begin(), poses.end(), '\n'),
            rec.dense.num_frames() + 1);
}

}  // namespace
}  // namespace exclone::synth
