// The lips of cloned expressions (issue 3 case 5): with the §3 automatic
// landmarks on both meshes (what `exclone clone` does without landmark
// files), the target's lips must open on jaw opening and must not pass
// through each other when the source closes them.
//
// Gaps are MeasureLipSeparation (upper minus lower lip line along +Y over
// the inner 60 % of the lips). Bounds:
//  - open: the cloned jaw opening widens the gap by at least half the
//    source's widening, scaled by the ratio of the mouth widths (the
//    clone's own scale; the measured ratios are 0.8–1.1);
//  - no crossing: the gap stays above −0.5 % of the target's mouth width
//    (the contact push is exact at its samples; the measure's samples lie
//    between them on the piecewise-linear lines).
#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>

#include "exclone/clone/clone_operator.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/clone/lip_contact_line.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/procedural_head.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

namespace fs = std::filesystem;

constexpr double kMinOpeningFraction = 0.5;
constexpr double kCrossingTolerance = 0.005;  // of the mouth width

double MouthWidth(const Vertices& p, const LipLines& lines) {
  return (p.row(lines.corner_left) - p.row(lines.corner_right)).norm();
}

struct LipCheck {
  double source_neutral = 0, source_open = 0;
  double target_neutral = 0, target_open = 0, target_closed = 0;
  double target_closed_linear = 0;
  double source_width = 0, target_width = 0;
};

// Clones `open` (a jaw opening) and `closed` (a motion that brings the lips
// together) and measures the gaps on both meshes.
LipCheck CloneAndMeasure(const Mesh& source, const Mesh& target,
                         const Vertices& open, const Vertices& closed,
                         const std::string& what) {
  const AutomaticCorrespondences c = FindCorrespondences(source, target);
  CloneSummary s;
  const CloneOperator op =
      CloneOperator::Build(source, c.source, target, c.target, {}, &s);
  EXPECT_TRUE(op.source_lips().found()) << what;
  EXPECT_TRUE(op.target_lips().found()) << what;
  LipCheck r;
  if (!op.source_lips().found() || !op.target_lips().found()) return r;
  EXPECT_FALSE(op.lip_contact().empty()) << what;
  auto gap = [](const Vertices& p, const LipLines& l) {
    const LipSeparation g = MeasureLipSeparation(p, l);
    EXPECT_TRUE(g.valid);
    return g.min;
  };
  const Vertices& t0 = target.positions;
  r.source_neutral = gap(source.positions, op.source_lips());
  r.source_open = gap(source.positions + open, op.source_lips());
  r.target_neutral = gap(t0, op.target_lips());
  r.target_open = gap(t0 + op.ApplyMotion(open), op.target_lips());
  r.target_closed = gap(t0 + op.ApplyMotion(closed), op.target_lips());
  r.target_closed_linear =
      gap(t0 + op.ApplyMotion(closed, /*lip_contact=*/false), op.target_lips());
  r.source_width = MouthWidth(source.positions, op.source_lips());
  r.target_width = MouthWidth(t0, op.target_lips());
  std::cout << what << ": " << s.num_landmarks << " landmarks, lips "
            << s.source_lips << " / " << s.target_lips << "; source gap "
            << r.source_neutral << " -> " << r.source_open
            << "; target gap " << r.target_neutral << " -> open "
            << r.target_open << ", closed " << r.target_closed
            << " (without contact " << r.target_closed_linear
            << "), mouth width " << r.target_width << "\n";
  return r;
}

void ExpectLipsBehave(const LipCheck& r, const std::string& what) {
  const double scale = r.target_width / r.source_width;
  EXPECT_GE(r.target_open - r.target_neutral,
            kMinOpeningFraction * scale * (r.source_open - r.source_neutral))
      << what << ": the lips do not open";
  EXPECT_GE(r.target_closed, -kCrossingTolerance * r.target_width)
      << what << ": the lips cross";
}

// No data needed: built-in human → each built-in style (jittered
// tessellation), closed mouths of duplicated vertices on both sides. The
// closing motion is the jaw opening reversed, which drives the lips into
// each other: without the contact they cross by about the opening.
TEST(LipGap, BuiltInHeadsOpenAndDoNotCross) {
  synth::HeadOptions so;
  const synth::SynthHead source = synth::MakeHead(so);
  const int jaw = source.expressions.Find("jaw_open");
  ASSERT_GE(jaw, 0);
  const Vertices open = source.expressions.deltas[jaw];
  const Vertices closed = -open;
  for (synth::HeadStyle style :
       {synth::HeadStyle::kHuman, synth::HeadStyle::kWideMouth}) {
    synth::HeadOptions to;
    to.style = style;
    to.tessellation = synth::Tessellation::kJittered;
    const synth::SynthHead target = synth::MakeHead(to);
    const std::string what = "built-in human -> " + synth::StyleName(style);
    const LipCheck r =
        CloneAndMeasure(source.mesh, target.mesh, open, closed, what);
    ExpectLipsBehave(r, what);
    // The closing motion does cross without the contact: the check above
    // is the contact's doing.
    EXPECT_LT(r.target_closed_linear, -kCrossingTolerance * r.target_width)
        << what;
  }
}

// ICT (open slit, ≈ 0.9 cm apart) → the shared targets and the built-in
// heads: jawOpen, and mouthClose + jawOpen, which brings ICT's lips
// together (and slightly past each other at the inner edge of the slit).
class IctLipGap : public ::testing::Test {
 protected:
  void SetUp() override {
    if (test::SharedDataDir().empty()) return;
    const fs::path ict = test::SharedData("faces/ict_facekit");
    source_ = ReadObj(ict / "neutral.obj");
    auto delta = [&](const std::string& e) {
      return Vertices(ReadObjPositions(ict / "expressions" / (e + ".obj"),
                                       source_.num_vertices()) -
                      source_.positions);
    };
    open_ = delta("jawOpen");
    closed_ = open_ + delta("mouthClose");
  }
  void Check(const Mesh& target, const std::string& what) {
    ExpectLipsBehave(CloneAndMeasure(source_, target, open_, closed_, what),
                     what);
  }
  Mesh source_;
  Vertices open_, closed_;
};

// Also the former singular RBF: ICT's open slit onto a closed mouth maps
// both source lip lines onto one contact line.
TEST_F(IctLipGap, OntoBuiltInHeads) {
  EXCLONE_REQUIRE_SHARED_DATA();
  for (synth::HeadStyle style :
       {synth::HeadStyle::kHuman, synth::HeadStyle::kBigEars,
        synth::HeadStyle::kWideMouth, synth::HeadStyle::kLongSnout}) {
    synth::HeadOptions o;
    o.style = style;
    Check(synth::MakeHead(o).mesh, "ICT -> built-in " + synth::StyleName(style));
  }
}

TEST_F(IctLipGap, OntoMakeHumanAndMediaPipe) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const fs::path mh = test::SharedData("faces/makehuman_hm08/head_open_mouth.obj");
  const fs::path mp = test::SharedData(
      "faces/mediapipe_canonical_face/canonical_face_open_mouth_eyes.obj");
  if (!fs::exists(mh) || !fs::exists(mp)) {
    GTEST_SKIP() << "MakeHuman or MediaPipe mesh absent under ../shared/data";
  }
  Check(ReadObj(mh), "ICT -> MakeHuman open mouth");
  Check(ReadObj(mp), "ICT -> MediaPipe opened");
}

}  // namespace
}  // namespace exclone::clone
