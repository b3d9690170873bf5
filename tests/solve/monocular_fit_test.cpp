// Monocular solve: a synthetic take with known dense truth seen by one
// virtual camera (exact pinhole projection of the markers), solved from the
// 2D tracks alone; compared with the 3D solve of the same take.
#include "exclone/solve/monocular_fit.h"

#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/take.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>

#include "cost_functions/reprojection_cost.h"
#include "ict_take.h"
#include "synthetic_face.h"
#include "test_support.h"
#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace exclone::solve {
namespace {

// The true map (face markers on their true sites; rigid markers of the
// synthetic take float off the surface, so they are ignored here).
MarkerMap TrueMap(const test::SyntheticFace& face,
                  const test::SyntheticTake& take) {
  MarkerMap map;
  map.mesh = MeshSignature::Of(face.mesh.topology, face.mesh.positions);
  map.source_from_capture = take.capture_from_source.Inverse();
  map.neutral_frame = 0;
  for (std::size_t j = 0; j < take.sites.size(); ++j) {
    MarkerMapEntry e;
    e.label = take.face_labels[j];
    e.binding = MarkerBinding::AtSurface(take.sites[j]);
    map.markers.push_back(e);
  }
  for (const std::string& l : take.rigid_labels) {
    map.markers.push_back({l, MarkerRole::kIgnore, {}, 1.0});
  }
  return map;
}

// A camera 600 mm in front of the face (along the source's +Z), 1000 px
// focal length, mild radial distortion, 640×480.
PinholeCamera FrontCamera(const test::SyntheticTake& take) {
  const Sim3& cfs = take.capture_from_source;
  const Vec3 face = cfs.Apply(Vec3(0, 0, 0));
  const Vec3 centre = cfs.Apply(Vec3(0, 0, 60));  // source units: cm
  const Vec3 up = cfs.rotation * Vec3::UnitY();
  const Vec3 z = (face - centre).normalized();
  const Vec3 y = (-up - z * z.dot(-up)).normalized();
  const Vec3 x = y.cross(z);
  PinholeCamera c;
  c.image_width = 640;
  c.image_height = 480;
  c.fx = c.fy = 1000;
  c.cx = 322.0;
  c.cy = 236.0;
  c.distortion[0] = -0.05;  // k1
  c.rotation.row(0) = x.transpose();
  c.rotation.row(1) = y.transpose();
  c.rotation.row(2) = z.transpose();
  c.translation = -c.rotation * centre;
  return c;
}

MarkerSequence Project(const MarkerSequence& markers, const PinholeCamera& c) {
  MarkerSequence s = markers;
  for (int f = 0; f < s.num_frames(); ++f) {
    for (int m = 0; m < s.num_markers(); ++m) {
      if (!markers.IsValid(f, MarkerId(m))) continue;
      const Vec2 px = c.Project(markers.Position(f, MarkerId(m)));
      s.SetPosition(f, MarkerId(m), Vec3(px.x(), px.y(), 0));
    }
  }
  return s;
}

double RelativeError(const test::SyntheticTake& take, const Mesh& mesh,
                     const Animation& animation) {
  return test::DenseRelativeError(take, mesh, animation);
}

class MonocularTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    face_ = new test::SyntheticFace(test::MakeSyntheticFace(0.5));
  }
  static void TearDownTestSuite() { delete face_; }
  static test::SyntheticFace* face_;
};
test::SyntheticFace* MonocularTest::face_ = nullptr;

TEST(PinholeProjection, MatchesTheOpenCvFormula) {
  // p = (30, −20, 500) mm, K: f 800, c (320, 240); k1 = 0.1, p1 = 0.01.
  PinholeIntrinsics k;
  k.fx = k.fy = 800;
  k.cx = 320;
  k.cy = 240;
  k.distortion[0] = 0.1;
  k.distortion[2] = 0.01;
  const Eigen::Vector3d p(30, -20, 500);
  const double x = 0.06, y = -0.04, r2 = x * x + y * y;
  const double radial = 1 + 0.1 * r2;
  const double xd = x * radial + 2 * 0.01 * x * y;
  const double yd = y * radial + 0.01 * (r2 + 2 * y * y);
  const Eigen::Vector2d px = ProjectPinhole<double>(k, p);
  EXPECT_NEAR(px.x(), 800 * xd + 320, 1e-9);
  EXPECT_NEAR(px.y(), 800 * yd + 240, 1e-9);
}

TEST_F(MonocularTest, RecoversPoseAndFaceFromExactTracks) {
  test::SyntheticTakeOptions to;
  to.num_frames = 40;
  const test::SyntheticTake take = test::MakeSyntheticTake(*face_, to);
  const MarkerMap map = TrueMap(*face_, take);
  const PinholeCamera camera = FrontCamera(take);
  const MarkerSequence tracks = Project(take.sequence, camera);
  const MonocularSolution mono =
      SolveMonocular(tracks, face_->mesh, map, camera);
  EXPECT_EQ(mono.num_unsolved_frames, 0);
  EXPECT_TRUE(mono.animation.frames.allFinite());
  // The priors are weak next to the data: the tracks are explained to well
  // under a pixel (1 mm ≈ 1.7 px here).
  EXPECT_LT(mono.rms_reprojection_px, 0.5);
  // Head pose: world_from_head should be the true capture_from_head (the
  // head frame is the neutral capture frame in both).
  // The head frame's origin lies far from the face (capture origin), so
  // compare where the poses put the neutral face markers (mm).
  double worst_deg = 0, worst_mm = 0;
  for (int f = 0; f < tracks.num_frames(); ++f) {
    const Rigid3& got = mono.world_from_head[f];
    const Rigid3& truth = take.head_motion[f];
    worst_deg = std::max(
        worst_deg, got.rotation.angularDistance(truth.rotation) * 180 / M_PI);
    for (const Vertices& row : {mono.markers_in_head[0]}) {
      for (int j = 0; j < row.rows(); ++j) {
        const Vec3 p = row.row(j).transpose();
        worst_mm = std::max(worst_mm, (got.Apply(p) - truth.Apply(p)).norm());
      }
    }
  }
  std::cout << "[monocular] head pose: worst " << worst_deg << " deg, "
            << worst_mm << " mm at the face markers; reprojection RMS "
            << mono.rms_reprojection_px << " px\n";
  // This take's rigid markers float off the mask and cannot be bound, so
  // nothing anchors the pose but the pull of the sites toward neutral: part
  // of the jaw and brow motion is taken for a nod (measured: 3.8°, 18 mm at
  // the markers). Bound rigid markers remove this (see the rendered-session
  // test in tests/apps).
  EXPECT_LT(worst_deg, 5.0);
  EXPECT_LT(worst_mm, 25.0);

  // Dense error against the truth, beside the 3D solve of the same markers.
  SolveTakeOptions so;
  so.gcv = false;
  MarkerMap map_3d = map;  // rigid markers stabilise the 3D solve
  for (MarkerMapEntry& e : map_3d.markers) {
    if (e.role == MarkerRole::kIgnore) {
      e.role = MarkerRole::kRigid;
      e.binding = MarkerBinding::AtVertex(VertexId(0));  // unused by it
    }
  }
  const TakeSolution three_d =
      SolveTake(take.sequence, face_->mesh, map_3d, so);
  const double e_mono = RelativeError(take, face_->mesh, mono.animation);
  const double e_3d = RelativeError(take, face_->mesh, three_d.animation);
  std::cout << "[monocular] dense error / motion: monocular " << 100 * e_mono
            << " %, 3D markers " << 100 * e_3d << " %\n";
  // One camera cannot see motion along its rays (the depth prior keeps it
  // at neutral) and confuses some expression with head motion, so the
  // monocular face is worse than the 3D one (measured 71 % vs 51 %), yet
  // better than no motion at all (a neutral face scores 100 %).
  EXPECT_LT(e_mono, 0.85);
  EXPECT_GT(e_mono, e_3d);
}

TEST_F(MonocularTest, DepthPriorKeepsSitesAtNeutralDepth) {
  // One camera carries (almost) no information about motion along its
  // axis, so the depth prior holds the sites at their neutral depth while
  // the in-plane motion follows the tracks (no head motion here, so the
  // head frame is the world frame up to the small pose drift).
  test::SyntheticTakeOptions to;
  to.num_frames = 30;
  to.head_motion = false;
  const test::SyntheticTake take = test::MakeSyntheticTake(*face_, to);
  const MarkerMap map = TrueMap(*face_, take);
  const PinholeCamera camera = FrontCamera(take);
  const MarkerSequence tracks = Project(take.sequence, camera);
  const MonocularSolution s = SolveMonocular(tracks, face_->mesh, map, camera);
  const Vec3 axis = camera.rotation.row(2).transpose();
  double fit_depth = 0, true_depth = 0, fit_plane = 0, true_plane = 0;
  for (int f = 0; f < tracks.num_frames(); ++f) {
    for (std::size_t i = 0; i < s.labels.size(); ++i) {
      const MarkerId m = *take.sequence.FindMarker(s.labels[i]);
      const Vec3 t =
          take.sequence.Position(f, m) - take.sequence.Position(0, m);
      const Vec3 u = (s.markers_in_head[f].row(i) - s.markers_in_head[0].row(i))
                         .transpose();
      fit_depth += std::pow(u.dot(axis), 2);
      true_depth += std::pow(t.dot(axis), 2);
      fit_plane += (u - u.dot(axis) * axis).squaredNorm();
      true_plane += (t - t.dot(axis) * axis).squaredNorm();
    }
  }
  std::cout << "[monocular] site motion RMS ratio fitted/true: along the "
            << "axis " << std::sqrt(fit_depth / true_depth) << ", in the "
            << "image plane " << std::sqrt(fit_plane / true_plane) << "\n";
  EXPECT_GT(true_depth, 0.0);
  EXPECT_LT(fit_depth, 0.1 * true_depth);
  EXPECT_GT(fit_plane, 0.5 * true_plane);
  EXPECT_TRUE(s.animation.frames.allFinite());
}

TEST_F(MonocularTest, FramesWithoutMarkersAreCountedAndNeutral) {
  test::SyntheticTakeOptions to;
  to.num_frames = 12;
  const test::SyntheticTake take = test::MakeSyntheticTake(*face_, to);
  const MarkerMap map = TrueMap(*face_, take);
  const PinholeCamera camera = FrontCamera(take);
  MarkerSequence tracks = Project(take.sequence, camera);
  for (int m = 0; m < tracks.num_markers(); ++m) {
    tracks.SetInvalid(4, MarkerId(m));  // a frame without markers (no face)
    tracks.SetInvalid(5, MarkerId(m));
  }
  const MonocularSolution sol =
      SolveMonocular(tracks, face_->mesh, map, camera);
  EXPECT_EQ(sol.num_unsolved_frames, 2);
  EXPECT_FALSE(sol.frames[4].solved);
  EXPECT_TRUE(sol.frames[6].solved);  // re-acquired after the gap
  EXPECT_LT(sol.frames[6].rms_reprojection_px, 0.5);
  EXPECT_TRUE(sol.animation.frames.allFinite());
  EXPECT_TRUE(sol.animation.Frame(4).isApprox(face_->mesh.positions, 1e-6));
  EXPECT_FALSE(sol.warnings.empty());
  EXPECT_NE(MonocularSummaryJson(sol).find("\"num_unsolved_frames\": 2"),
            std::string::npos);
}

TEST_F(MonocularTest, BadInputThrows) {
  test::SyntheticTakeOptions to;
  to.num_frames = 4;
  const test::SyntheticTake take = test::MakeSyntheticTake(*face_, to);
  const MarkerMap map = TrueMap(*face_, take);
  const PinholeCamera camera = FrontCamera(take);
  MarkerSequence tracks = Project(take.sequence, camera);
  MarkerSequence renamed = tracks;
  for (std::string& l : renamed.labels) l = "X" + l;
  EXPECT_THROW(SolveMonocular(renamed, face_->mesh, map, camera),
               InvalidInputError);
  PinholeCamera bad = camera;
  bad.fx = 0;
  EXPECT_THROW(SolveMonocular(tracks, face_->mesh, map, bad),
               InvalidInputError);
  MonocularFitOptions o;
  o.depth_weight = 0;
  o.displacement_weight = 0;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(SolveMonocular(tracks, face_->mesh, map, camera, o),
               InvalidInputError);
  const test::SyntheticFace other = test::MakeSyntheticFace(1.0);
  EXPECT_THROW(SolveMonocular(tracks, other.mesh, map, camera),
               InvalidInputError);
}

// A different actor: the source's sites moved by a smooth identity offset
// (cm, source frame): the face 7 % wider and 6 % shorter about its centre,
// and a 2.5 mm bump in depth around the nose. Its RMS over the synthetic
// take's sites is ≈ 4 mm (printed by the test).
Vec3 IdentityOffset(const Vec3& p, const Vec3& centre) {
  const Vec3 d = p - centre;
  return Vec3(
      0.07 * d.x(), -0.06 * d.y(),
      0.25 * std::exp(-(p.x() * p.x() + (p.y() - 1.0) * (p.y() - 1.0)) / 8.0));
}

// What the identity test measures of a solve (mm, head frame).
struct IdentityScore {
  double rest_rms_mm = 0;   // RMS site motion over the rest hold
  double expr_rms_err = 0;  // RMS ‖solved − true motion‖ over later frames
  double expr_rms_true = 0;  // RMS ‖true motion‖ over those frames
  double dense = 0;          // dense error / motion (RelativeError)
  double worst_pose_mm = 0;  // pose error at the neutral markers
};

class MonocularIdentityTest : public MonocularTest {
 protected:
  // The synthetic take performed by the actor (identity offset added to
  // every face marker, moved with the head), projected by FrontCamera.
  void Build(int num_frames) {
    test::SyntheticTakeOptions to;
    to.num_frames = num_frames;
    take_ = test::MakeSyntheticTake(*face_, to);
    map_ = TrueMap(*face_, take_);
    camera_ = FrontCamera(take_);
    const Sim3& cfs = take_.capture_from_source;
    const int ns = static_cast<int>(take_.sites.size());
    Vec3 centre = Vec3::Zero();
    std::vector<Vec3> site(ns);
    for (int j = 0; j < ns; ++j) {
      site[j] =
          Evaluate(face_->mesh.topology, face_->mesh.positions, take_.sites[j]);
      centre += site[j] / ns;
    }
    MarkerSequence actor = take_.sequence;
    double off2 = 0;
    for (int j = 0; j < ns; ++j) {
      const Vec3 d_head =
          cfs.scale * (cfs.rotation * IdentityOffset(site[j], centre));
      identity_in_head_.push_back(d_head);
      off2 += d_head.squaredNorm();
      const MarkerId m = *actor.FindMarker(take_.face_labels[j]);
      for (int f = 0; f < actor.num_frames(); ++f) {
        const Rigid3& head = take_.head_motion[f];
        actor.SetPosition(f, m, actor.Position(f, m) + head.rotation * d_head);
      }
    }
    identity_rms_mm_ = std::sqrt(off2 / ns);
    tracks_ = Project(actor, camera_);
    hold_ = to.num_frames / 10;
  }

  IdentityScore Score(const MonocularSolution& s) const {
    const Sim3& cfs = take_.capture_from_source;
    IdentityScore r;
    double rest2 = 0, err2 = 0, true2 = 0;
    int nrest = 0, nexpr = 0;
    for (std::size_t i = 0; i < s.labels.size(); ++i) {
      const auto it = std::find(take_.face_labels.begin(),
                                take_.face_labels.end(), s.labels[i]);
      const SurfacePoint& sp = take_.sites[it - take_.face_labels.begin()];
      const Vec3 n = Evaluate(face_->mesh.topology, face_->mesh.positions, sp);
      const Vec3 n_head = cfs.Apply(n);
      for (int f = 0; f < tracks_.num_frames(); ++f) {
        const Vec3 got = s.markers_in_head[f].row(i).transpose() - n_head;
        if (f <= hold_) {
          rest2 += got.squaredNorm();
          ++nrest;
        } else {
          const Vec3 e = Evaluate(face_->mesh.topology, take_.truth[f], sp);
          const Vec3 truth = cfs.scale * (cfs.rotation * (e - n));
          err2 += (got - truth).squaredNorm();
          true2 += truth.squaredNorm();
          ++nexpr;
        }
      }
    }
    r.rest_rms_mm = std::sqrt(rest2 / nrest);
    r.expr_rms_err = std::sqrt(err2 / nexpr);
    r.expr_rms_true = std::sqrt(true2 / nexpr);
    r.dense = RelativeError(take_, face_->mesh, s.animation);
    for (int f = 0; f < tracks_.num_frames(); ++f) {
      for (int j = 0; j < s.markers_in_head[0].rows(); ++j) {
        const Vec3 p = s.markers_in_head[0].row(j).transpose();
        r.worst_pose_mm = std::max(
            r.worst_pose_mm,
            (s.world_from_head[f].Apply(p) - take_.head_motion[f].Apply(p))
                .norm());
      }
    }
    return r;
  }

  static void Print(const char* what, const IdentityScore& r) {
    std::cout << "[monocular identity] " << what << ": rest RMS "
              << r.rest_rms_mm << " mm, expression error " << r.expr_rms_err
              << " mm RMS (true motion " << r.expr_rms_true << " mm), dense "
              << 100 * r.dense << " %, pose worst " << r.worst_pose_mm
              << " mm\n";
  }

  test::SyntheticTake take_;
  MarkerMap map_;
  PinholeCamera camera_;
  MarkerSequence tracks_;
  std::vector<Vec3> identity_in_head_;
  double identity_rms_mm_ = 0;
  int hold_ = 0;
};

TEST_F(MonocularIdentityTest, PerActorNeutralRemovesTheIdentityOffset) {
  Build(40);
  std::cout << "[monocular identity] identity offset RMS " << identity_rms_mm_
            << " mm\n";
  MonocularFitOptions off;
  off.neutral = MonocularNeutral::kOff;
  const MonocularSolution s_off =
      SolveMonocular(tracks_, face_->mesh, map_, camera_, off);
  const IdentityScore r_off = Score(s_off);
  Print("off", r_off);
  EXPECT_EQ(s_off.neutral_mode, MonocularNeutral::kOff);
  EXPECT_DOUBLE_EQ(s_off.rms_neutral_offset_mm, 0.0);
  // Without a per-actor neutral the actor's face shape is taken for
  // expression: at rest the sites sit where the actor's do (measured
  // 3.26 mm RMS of the 3.40 mm offset; the part along the rays is held by
  // the depth prior).
  EXPECT_GT(r_off.rest_rms_mm, 0.5 * identity_rms_mm_);

  const MonocularSolution s_auto =
      SolveMonocular(tracks_, face_->mesh, map_, camera_);  // default: auto
  const IdentityScore r_auto = Score(s_auto);
  Print("auto", r_auto);
  EXPECT_EQ(s_auto.neutral_mode, MonocularNeutral::kAuto);
  std::cout << "[monocular identity] auto: centred on frame "
            << s_auto.neutral_frame << ", RMS |u0| "
            << s_auto.rms_neutral_offset_mm << " mm\n";
  // The take opens with a rest hold (frames 0..hold): the densest
  // configuration is that hold, and the solved rest is the source's neutral
  // (measured 0.002 mm), the offset found is the seen part of the identity.
  EXPECT_LE(s_auto.neutral_frame, hold_);
  EXPECT_LT(r_auto.rest_rms_mm, 0.05 * identity_rms_mm_);
  EXPECT_NEAR(s_auto.rms_neutral_offset_mm, r_off.rest_rms_mm,
              0.1 * identity_rms_mm_);
  // The expression follows the true motion clearly better (measured 1.50 vs
  // 3.48 mm RMS error for 2.30 mm of true motion) and the dense face too
  // (72 % vs 200 %: without it, the offset alone exceeds the motion).
  EXPECT_LT(r_auto.expr_rms_err, 0.6 * r_off.expr_rms_err);
  EXPECT_LT(r_auto.expr_rms_err, r_auto.expr_rms_true);
  EXPECT_LT(r_auto.dense, 0.5 * r_off.dense);
  // The pose does not absorb the offset: no worse than for the source's
  // own identity (RecoversPoseAndFaceFromExactTracks: 18 mm), better than
  // with the priors pulling the actor's face to the source's (30 mm).
  EXPECT_LT(r_auto.worst_pose_mm, 25.0);
  EXPECT_LT(r_auto.worst_pose_mm, r_off.worst_pose_mm);
  EXPECT_NE(MonocularSummaryJson(s_auto).find("\"mode\": \"auto\""),
            std::string::npos);

  MonocularFitOptions one_pass;
  one_pass.recentre_priors = false;
  const IdentityScore r_one =
      Score(SolveMonocular(tracks_, face_->mesh, map_, camera_, one_pass));
  Print("auto, priors not recentred (one pass)", r_one);
  // Subtracting u0 without refitting leaves the priors pulling toward the
  // source's face (and the pose biased by it): measured 1.97 mm error,
  // dense 97 %, pose 31 mm, against 1.50 mm, 72 %, 18 mm with pass 2.
  EXPECT_LT(r_auto.expr_rms_err, 0.9 * r_one.expr_rms_err);
  EXPECT_LT(r_auto.dense, r_one.dense - 0.1);
  EXPECT_LT(r_auto.worst_pose_mm, r_one.worst_pose_mm);

  MonocularFitOptions frame;
  frame.neutral = MonocularNeutral::kFrame;
  frame.neutral_frame = 1;
  const MonocularSolution s_frame =
      SolveMonocular(tracks_, face_->mesh, map_, camera_, frame);
  const IdentityScore r_frame = Score(s_frame);
  Print("frame 1", r_frame);
  EXPECT_EQ(s_frame.neutral_frame, 1);
  EXPECT_LT(r_frame.rest_rms_mm, 0.05 * identity_rms_mm_);
  EXPECT_LT(r_frame.expr_rms_err, 0.6 * r_off.expr_rms_err);

  MonocularFitOptions median;
  median.neutral = MonocularNeutral::kMedian;
  const IdentityScore r_median =
      Score(SolveMonocular(tracks_, face_->mesh, map_, camera_, median));
  Print("median", r_median);
  // The expressions are on in most frames of this take, so the per-site
  // median is pulled toward them (measured rest 1.18 mm) where the densest
  // configuration finds the hold.
  EXPECT_LT(r_auto.rest_rms_mm, r_median.rest_rms_mm);
  EXPECT_LT(r_median.expr_rms_err, r_off.expr_rms_err);
}

TEST_F(MonocularIdentityTest, NeutralFrameOutOfRangeOrUnsolvedThrows) {
  Build(6);
  MonocularFitOptions o;
  o.neutral = MonocularNeutral::kFrame;
  o.neutral_frame = -1;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("neutral_frame"), std::string::npos) << why;
  EXPECT_THROW(SolveMonocular(tracks_, face_->mesh, map_, camera_, o),
               InvalidInputError);
  o.neutral_frame = tracks_.num_frames();  // one past the end
  try {
    SolveMonocular(tracks_, face_->mesh, map_, camera_, o);
    ADD_FAILURE() << "no throw for a neutral frame past the end";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the tracks"),
              std::string::npos)
        << e.what();
  }
  MarkerSequence gap = tracks_;
  for (int m = 0; m < gap.num_markers(); ++m) gap.SetInvalid(2, MarkerId(m));
  o.neutral_frame = 2;  // no markers there: not solved
  try {
    SolveMonocular(gap, face_->mesh, map_, camera_, o);
    ADD_FAILURE() << "no throw for an unsolved neutral frame";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("not solved"), std::string::npos)
        << e.what();
  }
}

// A real other identity with dlib's 68 landmarks: ICT's identity_sample
// (another person, same topology) performs ICT's own blendshapes (the
// model's answer for "expression on that identity") after a rest hold,
// turning its head, seen by one camera; solved onto ICT's neutral.
TEST(MonocularIct, PerActorNeutralOnAnotherIdentity) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const auto dir = test::SharedData("faces/ict_facekit");
  const test::IctFace face = test::LoadIctFace(dir);
  const Vertices identity = ReadObjPositions(
      dir / "identities" / "identity_sample.obj", face.mesh.num_vertices());
  const MarkerMap map = LandmarkMarkerMap(face.landmarks, face.mesh.topology,
                                          face.mesh.positions);
  const std::vector<std::pair<std::string, double>> performance = {
      {"jawOpen", 0.5},       {"mouthSmile_L", 0.8},  {"mouthSmile_R", 0.8},
      {"browInnerUp_L", 0.9}, {"browInnerUp_R", 0.9}, {"mouthPucker", 0.6}};
  const int nf = 24, hold = 5;
  // Head frame = ICT cm × 10 (mm); the camera 600 mm in front of the
  // landmarks' centre, looking along −Z, +Y up.
  Vec3 c = Vec3::Zero();
  for (int v : face.landmarks)
    c += 10.0 * face.mesh.positions.row(v).transpose();
  c /= 68.0;
  PinholeCamera camera;
  camera.image_width = 640;
  camera.image_height = 480;
  camera.fx = camera.fy = 1000;
  camera.cx = 320;
  camera.cy = 240;
  camera.rotation = Vec3(1, -1, -1).asDiagonal();
  camera.translation = -camera.rotation * (c + Vec3(0, 0, 600));
  MarkerSequence tracks;
  for (const MarkerMapEntry& e : map.markers) tracks.labels.push_back(e.label);
  tracks.descriptions.assign(68, "");
  tracks.frame_rate = 30;
  tracks.Allocate(nf);
  std::vector<std::vector<Vec3>> true_motion(nf);  // mm, head frame
  double id2 = 0;
  for (int f = 0; f < nf; ++f) {
    const double t = f <= hold ? 0.0 : double(f - hold) / (nf - 1 - hold);
    Rigid3 world_from_head;
    world_from_head.rotation =
        Eigen::AngleAxisd(0.25 * std::sin(2 * M_PI * f / nf), Vec3::UnitY()) *
        Eigen::AngleAxisd(0.08 * std::sin(4 * M_PI * f / nf), Vec3::UnitX());
    world_from_head.translation = c - world_from_head.rotation * c;
    for (int i = 0; i < 68; ++i) {
      const int v = face.landmarks[i];
      Vec3 e = Vec3::Zero();
      for (std::size_t k = 0; k < performance.size(); ++k) {
        const double w = performance[k].second *
                         std::pow(std::sin(M_PI * t * (1 + 0.5 * k)), 2);
        e += w * face.shapes.deltas[face.shapes.Find(performance[k].first)]
                     .row(v)
                     .transpose();
      }
      true_motion[f].push_back(10.0 * e);
      const Vec3 actor = 10.0 * (identity.row(v).transpose() + e);
      if (f == 0) {
        id2 += (10.0 * (identity.row(v) - face.mesh.positions.row(v)))
                   .squaredNorm();
      }
      const Vec2 px = camera.Project(world_from_head.Apply(actor));
      tracks.SetPosition(f, MarkerId(i), Vec3(px.x(), px.y(), 0));
    }
  }
  const double identity_rms = std::sqrt(id2 / 68);

  // Errors over the 68 landmarks (mm, head frame); *err_xy leaves out the
  // head frame's z (≈ the camera axis: the head turns by at most 14°).
  auto score = [&](const MonocularSolution& s, double* rest, double* err,
                   double* truth, double* err_xy) {
    double r2 = 0, e2 = 0, t2 = 0, xy2 = 0;
    int nr = 0, ne = 0;
    for (int f = 0; f < nf; ++f) {
      for (int i = 0; i < 68; ++i) {
        const Vec3 got = (s.markers_in_head[f].row(i) -
                          10.0 * face.mesh.positions.row(face.landmarks[i]))
                             .transpose();
        if (f <= hold) {
          r2 += got.squaredNorm();
          ++nr;
        } else {
          e2 += (got - true_motion[f][i]).squaredNorm();
          xy2 += (got - true_motion[f][i]).head<2>().squaredNorm();
          t2 += true_motion[f][i].squaredNorm();
          ++ne;
        }
      }
    }
    *rest = std::sqrt(r2 / nr);
    *err = std::sqrt(e2 / ne);
    *truth = std::sqrt(t2 / ne);
    *err_xy = std::sqrt(xy2 / ne);
  };
  MonocularFitOptions off;
  off.neutral = MonocularNeutral::kOff;
  const MonocularSolution s_off =
      SolveMonocular(tracks, face.mesh, map, camera, off);
  const MonocularSolution s_auto =
      SolveMonocular(tracks, face.mesh, map, camera);
  MonocularFitOptions one;
  one.recentre_priors = false;
  const MonocularSolution s_one =
      SolveMonocular(tracks, face.mesh, map, camera, one);
  double rest_off, err_off, rest_auto, err_auto, rest_one, err_one, truth;
  double xy_off, xy_auto, xy_one;
  score(s_off, &rest_off, &err_off, &truth, &xy_off);
  score(s_auto, &rest_auto, &err_auto, &truth, &xy_auto);
  score(s_one, &rest_one, &err_one, &truth, &xy_one);
  std::cout << "[monocular ICT identity] landmark identity offset RMS "
            << identity_rms << " mm; rest RMS off " << rest_off << " / auto "
            << rest_auto << " / one pass " << rest_one
            << " mm; expression error off " << err_off << " / auto " << err_auto
            << " / one pass " << err_one << " mm RMS (true motion " << truth
            << " mm), of it in x, y: off " << xy_off << " / auto " << xy_auto
            << " / one pass " << xy_one << " mm; auto frame "
            << s_auto.neutral_frame << ", RMS |u0| "
            << s_auto.rms_neutral_offset_mm << " mm; reprojection RMS "
            << s_auto.rms_reprojection_px << " px\n";
  EXPECT_EQ(s_auto.num_unsolved_frames, 0);
  EXPECT_TRUE(s_auto.animation.frames.allFinite());
  EXPECT_LE(s_auto.neutral_frame, hold);
  // Of the 3.2 mm landmark offset, the pose and the depth prior absorb most
  // without a per-actor neutral; 1.33 mm RMS stays as motion at rest
  // (measured), 0.10 mm with it.
  EXPECT_GT(rest_off, 0.3 * identity_rms);
  EXPECT_LT(rest_auto, 0.2 * rest_off);
  // The expression error is dominated by what one camera cannot see (the
  // depth of the jaw and lip motion: 3.4 of the 4.2 mm), so the gain is
  // smaller here: measured 4.35 → 4.16 mm, in x, y 2.72 → 2.46 mm.
  EXPECT_LT(err_auto, err_off);
  EXPECT_LT(xy_auto, 0.95 * xy_off);
  EXPECT_LT(err_auto, truth);
}

TEST(LandmarkMap, SixtyEightVerticesInMultiPieOrder) {
  const test::SyntheticFace face = test::MakeSyntheticFace(1.0);
  std::vector<int> v(68);
  for (int i = 0; i < 68; ++i) v[i] = i;
  const MarkerMap map =
      LandmarkMarkerMap(v, face.mesh.topology, face.mesh.positions, 0.3);
  ASSERT_EQ(map.markers.size(), 68u);
  EXPECT_EQ(map.markers[0].label, "lm00");
  EXPECT_EQ(map.markers[67].label, "lm67");
  EXPECT_DOUBLE_EQ(map.markers[16].weight, 0.3);  // jaw contour
  EXPECT_DOUBLE_EQ(map.markers[17].weight, 1.0);
  EXPECT_TRUE(map.Check());
  v.pop_back();
  EXPECT_THROW(LandmarkMarkerMap(v, face.mesh.topology, face.mesh.positions),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::solve
