// Monocular solve: a synthetic take with known dense truth seen by one
// virtual camera (exact pinhole projection of the markers), solved from the
// 2D tracks alone; compared with the 3D solve of the same take.
#include "exclone/solve/monocular_fit.h"

#include "exclone/core/errors.h"
#include "exclone/solve/take.h"

#include <cmath>
#include <cstdlib>
#include <iostream>

#include "cost_functions/reprojection_cost.h"
#include "synthetic_face.h"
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

// RMS ‖solved − truth‖ / RMS ‖truth − neutral‖ over the moving vertices.
double RelativeError(const test::SyntheticTake& take,
                     const Mesh& mesh,
                     const Animation& animation) {
  const int nv = mesh.num_vertices();
  std::vector<char> moving(nv, 0);
  for (const Vertices& t : take.truth) {
    for (int v = 0; v < nv; ++v) {
      if ((t.row(v) - mesh.positions.row(v)).norm() > 1e-3) moving[v] = 1;
    }
  }
  double err2 = 0, mot2 = 0;
  for (std::size_t f = 0; f < take.truth.size(); ++f) {
    const Vertices got = animation.Frame(static_cast<int>(f));
    for (int v = 0; v < nv; ++v) {
      if (!moving[v]) continue;
      err2 += (got.row(v) - take.truth[f].row(v)).squaredNorm();
      mot2 += (take.truth[f].row(v) - mesh.positions.row(v)).squaredNorm();
    }
  }
  return std::sqrt(err2 / mot2);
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
