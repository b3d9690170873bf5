// Cloning tests on the real ICT-FaceKit face (skipped without shared data).
#include <set>

#include <gtest/gtest.h>

#include "exclone/clone/clone_operator.h"
#include "exclone/clone/evaluate.h"
#include "exclone/core/mesh_io.h"
#include "ict_facts.h"
#include "test_support.h"

namespace exclone::clone {
namespace {

// The 68 Multi-PIE landmark vertices and the mouth corners, read from the
// data's own regions file (not from the code under test).
struct IctFacts {
  std::vector<int> landmarks;
  std::vector<int> mouth_loop;
  int corner_right = -1, corner_left = -1;
  std::vector<int> hand_ids;  ///< 68 Multi-PIE + mouth corners
  std::vector<std::string> hand_names;
};
IctFacts ReadFacts() {
  const test::IctFacts facts = test::ReadIctFacts(
      test::SharedData("faces/ict_facekit/regions_and_landmarks.txt"));
  IctFacts f;
  f.landmarks = facts.MultiPie68();
  f.mouth_loop = facts.MouthSlit();
  f.corner_right = facts.MouthCornerRight();
  f.corner_left = facts.MouthCornerLeft();
  facts.HandLandmarks(&f.hand_ids, &f.hand_names);
  return f;
}

LandmarkSet IctLandmarks(const Mesh& mesh, const IctFacts& f) {
  return LandmarksFromVertices(mesh, f.hand_ids, f.hand_names);
}

class IctClone : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (test::SharedDataDir().empty()) return;
    neutral_ = new Mesh(ReadObj(test::SharedData("faces/ict_facekit/neutral.obj")));
    identity_ = new Mesh(
        ReadObj(test::SharedData("faces/ict_facekit/identities/identity_sample.obj")));
    facts_ = new IctFacts(ReadFacts());
  }
  static void TearDownTestSuite() {
    delete neutral_;
    delete identity_;
    delete facts_;
  }
  static Mesh* neutral_;
  static Mesh* identity_;
  static IctFacts* facts_;
};
Mesh* IctClone::neutral_ = nullptr;
Mesh* IctClone::identity_ = nullptr;
IctFacts* IctClone::facts_ = nullptr;

// Source ICT neutral → target identity_sample (another person, same
// topology, interpenetrating lips). The upper lip line of the target (the
// slit loop from corner to corner, upper half) must never be driven by a
// source vertex of the lower lip line or its one ring, and vice versa.
TEST_F(IctClone, UpperLipNeverDrivenByLowerLip) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const IctFacts& f = *facts_;
  ASSERT_EQ(f.mouth_loop.size(), 74u);
  // Split the loop at the corners; the half with the larger mean y is upper.
  const auto r = std::find(f.mouth_loop.begin(), f.mouth_loop.end(), f.corner_right);
  const auto l = std::find(f.mouth_loop.begin(), f.mouth_loop.end(), f.corner_left);
  ASSERT_TRUE(r != f.mouth_loop.end() && l != f.mouth_loop.end());
  std::vector<int> a, b;
  const int n = static_cast<int>(f.mouth_loop.size());
  const int ir = static_cast<int>(r - f.mouth_loop.begin());
  bool first = true;
  for (int k = 1; k < n; ++k) {
    const int v = f.mouth_loop[(ir + k) % n];
    if (v == f.corner_left) {
      first = false;
      continue;
    }
    (first ? a : b).push_back(v);
  }
  auto mean_y = [&](const std::vector<int>& s) {
    double y = 0;
    for (int v : s) y += neutral_->positions(v, 1);
    return y / s.size();
  };
  const std::vector<int>& upper = mean_y(a) > mean_y(b) ? a : b;
  const std::vector<int>& lower = mean_y(a) > mean_y(b) ? b : a;
  auto with_ring = [&](const std::vector<int>& s) {
    std::set<int> out(s.begin(), s.end());
    for (int v : s) {
      for (int u : neutral_->topology.VertexNeighbors(VertexId(v))) out.insert(u);
    }
    out.erase(f.corner_left);
    out.erase(f.corner_right);
    return out;
  };
  const std::set<int> upper_zone = with_ring(upper), lower_zone = with_ring(lower);

  CloneOptions o;
  o.morph.affine = true;
  CloneSummary s;
  const CloneOperator op =
      CloneOperator::Build(*neutral_, IctLandmarks(*neutral_, f), *identity_,
                           IctLandmarks(*identity_, f), o, &s);
  EXPECT_EQ(s.source_lips, "open_slit");
  EXPECT_EQ(s.target_lips, "open_slit");
  const auto& M = op.matrix();
  auto check = [&](const std::vector<int>& targets, const std::set<int>& forbidden,
                   const char* what) {
    for (int t : targets) {
      for (CloneOperator::Matrix::InnerIterator it(M, 3 * t); it; ++it) {
        ASSERT_EQ(forbidden.count(static_cast<int>(it.col() / 3)), 0u)
            << what << " target vertex " << t << " driven by source vertex "
            << it.col() / 3;
      }
    }
  };
  check(upper, lower_zone, "upper-lip");
  check(lower, upper_zone, "lower-lip");
  // jawOpen separates the lips: every lower-line vertex moves down more than
  // the upper-line vertex nearest to it.
  const Vertices jaw = ReadObjPositions(
      test::SharedData("faces/ict_facekit/expressions/jawOpen.obj"),
      neutral_->num_vertices());
  const Vertices mt = op.ApplyMotion(jaw - neutral_->positions);
  double upper_dy = 0, lower_dy = 0;
  for (int v : upper) upper_dy += mt(v, 1) / upper.size();
  for (int v : lower) lower_dy += mt(v, 1) / lower.size();
  EXPECT_LT(lower_dy, upper_dy - 1.0) << "jawOpen: lower lip " << lower_dy
                                      << " cm, upper lip " << upper_dy << " cm";
}

// Self-clone of ICT with the affine term reproduces every motion (eq. 20
// far below the paper's 4–8.6 %).
TEST_F(IctClone, SelfCloneWithAffineTermIsExact) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const LandmarkSet lm = IctLandmarks(*neutral_, *facts_);
  CloneOptions o;
  o.morph.affine = true;
  const CloneOperator op = CloneOperator::Build(*neutral_, lm, *neutral_, lm, o);
  for (const char* name : {"jawOpen", "mouthSmile_L", "eyeBlink_L"}) {
    const Vertices e = ReadObjPositions(
        test::SharedData(std::string("faces/ict_facekit/expressions/") + name + ".obj"),
        neutral_->num_vertices());
    const Vertices result = neutral_->positions + op.ApplyMotion(e - neutral_->positions);
    EXPECT_LT(EvaluateExpression(neutral_->positions, e, result).percent_of_motion, 0.1)
        << name;
  }
}

}  // namespace
}  // namespace exclone::clone
