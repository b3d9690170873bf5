// The fully automatic pipeline (issue 4): ICT neutral → the remeshed
// identity_sample benchmark target with §3 landmarks found on both sides,
// scored with eq. 20 against the benchmark's references, compared to the
// same cloning with hand-given landmarks (ICT's 68 Multi-PIE vertices + the
// mouth corners, read on identity_sample and snapped onto the target).
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>

#include "exclone/clone/clone_operator.h"
#include "exclone/clone/evaluate.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/core/aabb_tree.h"
#include "exclone/core/mesh_io.h"
#include "ict_facts.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

namespace fs = std::filesystem;

// The bound: automatic eq. 20 error within 1.2× the hand-given one.
constexpr double kMaxRatio = 1.2;

LandmarkSet HandLandmarks(const Mesh& ict_topology_mesh, const Mesh& on) {
  std::vector<int> ids;
  std::vector<std::string> names;
  test::ReadIctFacts(
      test::SharedData("faces/ict_facekit/regions_and_landmarks.txt"))
      .HandLandmarks(&ids, &names);
  LandmarkSet set = LandmarksFromVertices(ict_topology_mesh, ids, names);
  if (&ict_topology_mesh == &on) return set;
  // Snap each position onto the other mesh (as a "position" entry would).
  const AabbTree tree(on.topology, on.positions);
  for (Landmark& lm : set.landmarks) {
    const auto hit = tree.ClosestPoint(lm.position);
    lm.point.triangle = hit->triangle;
    lm.point.barycentric = hit->barycentric;
    lm.position = hit->point;
    lm.vertex = -1;
  }
  return set;
}

double MeanEq20(const CloneOperator& op, const Mesh& source,
                const Mesh& target) {
  const fs::path expressions = test::SharedData("faces/ict_facekit/expressions");
  const fs::path reference =
      test::SharedData("bench/ict_remeshed/identity_sample/reference");
  std::vector<ExpressionError> errors;
  for (const auto& entry : fs::directory_iterator(reference)) {
    if (entry.path().extension() != ".obj") continue;
    const std::string name = entry.path().stem().string();
    const Vertices e = ReadObjPositions(expressions / (name + ".obj"),
                                        source.num_vertices());
    const Vertices ref = ReadObjPositions(entry.path(), target.num_vertices());
    // The linear operator (no lip contact push): ICT's reference crosses
    // its own lips on some single shapes (mouthClose), which the push
    // would undo; the ratio measures the correspondence.
    const Vertices result =
        target.positions +
        op.ApplyMotion(e - source.positions, /*lip_contact=*/false);
    errors.push_back(
        EvaluateExpression(target.positions, ref, result, {}, name));
  }
  return Summarise(errors).mean_percent_of_motion;
}

// Measured 2026-12-13: with the clone defaults before the RBF side-condition
// fix, hand-given 43.09 %, automatic 45.40 %, ratio 1.05 (session 1: 1.38).
// With the current defaults (affine RBF with side conditions, boundary
// loops, ICP, global-affine T) hand-given landmarks improve to 6.98 % but
// automatic ones give 16.08 %, ratio 2.30: the global-affine T fitted to the
// 25 automatic landmarks (side_left lands near the shoulder on ICT) is off.
// 2026-12-13 (session 3), rules 3–4 searched at ear height (side_left was on
// ICT's shoulder): hand-given 6.98 %, automatic 11.55 %, ratio 1.65 (with
// the lip contact push in ApplyMotion: 7.49 / 12.05 %, 1.61; the global
// affine T fitted to the dense morph instead of the landmarks: 7.58 /
// 11.79 %, 1.55, and worse on cases 3–4, so not adopted).
// 2026-12-13 (session 4), the ICP annealed (8 iterations, λ from 1e7 to
// 30 × GCV; before: 3 at the GCV λ): hand-given 6.61 %, automatic 7.42 %,
// ratio 1.12 (enabled). With T = identity in both (adjust_direction =
// adjust_magnitude = false, the truth on this case): 3.72 / 5.82 %, ratio
// 1.56 (before: 4.05 / 10.42 %, 2.57): the correspondence gap is halved,
// not closed; the default global-affine T costs the hand-given operator
// more, which narrows the default ratio. The end stiffness then lowered to
// 10 × GCV (fewer folds on the targets without a reference): hand-given
// 6.57 %, automatic 7.63 %, ratio 1.16.
TEST(AutomaticPipeline, IctToRemeshedIdentityWithinBoundOfHandLandmarks) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const Mesh source = ReadObj(test::SharedData("faces/ict_facekit/neutral.obj"));
  const Mesh identity = ReadObj(
      test::SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  const Mesh target = ReadObj(
      test::SharedData("bench/ict_remeshed/identity_sample/target.obj"));

  const AutomaticCorrespondences automatic =
      FindCorrespondences(source, target);
  std::cout << automatic.BriefReport();
  ASSERT_GE(automatic.source.size(), 20);
  // How well the two searches agree: the source landmark's ICT surface
  // point read on identity_sample (same topology; the target is its remeshing) against
  // the target's landmark, in cm.
  for (int i = 0; i < automatic.source.size(); ++i) {
    const Landmark& s = automatic.source.landmarks[i];
    const Landmark& t = automatic.target.landmarks[i];
    std::cout << "  " << s.name << ": target landmark "
              << (Evaluate(identity.topology, identity.positions, s.point) -
                  t.position)
                     .norm()
              << " cm from the source landmark's place on the target "
              << "(confidence "
              << automatic.source_search
                     .found[automatic.source_search.Find(s.name)]
                     .confidence
              << " / "
              << automatic.target_search
                     .found[automatic.target_search.Find(s.name)]
                     .confidence
              << ")\n";
  }

  CloneSummary hand_summary, auto_summary;
  const CloneOperator hand = CloneOperator::Build(
      source, HandLandmarks(source, source), target,
      HandLandmarks(identity, target), {}, &hand_summary);
  const CloneOperator autom =
      CloneOperator::Build(source, automatic.source, target, automatic.target,
                           {}, &auto_summary);
  const double hand_error = MeanEq20(hand, source, target);
  const double auto_error = MeanEq20(autom, source, target);
  std::cout << "eq. 20 mean over 55 expressions: hand-given landmarks ("
            << hand_summary.num_landmarks << ") " << hand_error
            << " %, automatic landmarks (" << auto_summary.num_landmarks
            << ") " << auto_error << " %, ratio " << auto_error / hand_error
            << "\n";
  EXPECT_LE(auto_error, kMaxRatio * hand_error);

  // Variants for the report (EXCLONE_PIPELINE_VARIANTS=1): more lip-line
  // points, and leaving the ears out as well.
  if (!std::getenv("EXCLONE_PIPELINE_VARIANTS")) return;
  for (int lips : {5, 10}) {
    for (bool no_sides : {false, true}) {
      FindLandmarksOptions o;
      o.search.lip_points_per_side = lips;
      if (no_sides) {
        o.exclude_from_correspondences.push_back("side_left");
        o.exclude_from_correspondences.push_back("side_right");
      }
      const AutomaticCorrespondences c = FindCorrespondences(source, target, o, o);
      CloneSummary summary;
      const CloneOperator op = CloneOperator::Build(source, c.source, target,
                                                    c.target, {}, &summary);
      std::cout << "variant lip points " << lips << (no_sides ? ", no sides" : "")
                << ": " << summary.num_landmarks << " landmarks, eq. 20 "
                << MeanEq20(op, source, target) << " %\n";
    }
  }
}

}  // namespace
}  // namespace exclone::clone
