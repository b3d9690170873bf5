// End to end on a rendered session (`exclone synth video`): painted markers
// on the built-in head seen by two calibrated virtual cameras, tracked in
// the MJPG videos, triangulated, and solved from both cameras (3D) and from
// one (monocular), all against the session's truth. Needs an X display
// (ctest runs it under xvfb-run).
#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "commands/synth_video.h"
#include "commands/video_eval.h"
#include "exclone/capture_video/track_session.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"
#include "exclone/solve/marker_map.h"
#include "exclone/solve/monocular_fit.h"
#include "exclone/solve/take.h"
#include "exclone/viewer/scene.h"
#include "run_command.h"
#include "test_support.h"

namespace exclone::cli {
namespace {

#define EXCLONE_REQUIRE_DISPLAY()                                       \
  do {                                                                  \
    std::string why;                                                    \
    if (!::exclone::viewer::DisplayAvailable(&why))                     \
      GTEST_SKIP() << "no display, rendering test skipped: " << why;    \
  } while (0)

solve::PinholeCamera ToPinhole(const Camera& c) {
  solve::PinholeCamera p;
  p.image_width = c.image_width;
  p.image_height = c.image_height;
  p.fx = c.camera_matrix(0, 0);
  p.fy = c.camera_matrix(1, 1);
  p.cx = c.camera_matrix(0, 2);
  p.cy = c.camera_matrix(1, 2);
  p.rotation = c.rotation;
  p.translation = c.translation;
  return p;
}

MarkerSequence Project(const MarkerSequence& world, const Camera& c) {
  MarkerSequence s = world;
  for (int f = 0; f < s.num_frames(); ++f) {
    for (int m = 0; m < s.num_markers(); ++m) {
      const Vec2 px = ProjectPoint(c, world.Position(f, MarkerId(m)));
      s.SetPosition(f, MarkerId(m), Vec3(px.x(), px.y(), 0));
    }
  }
  return s;
}

class VideoSession : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!viewer::DisplayAvailable()) return;
    dir_ = new std::filesystem::path(test::CreateTestDir());
    SynthVideoOptions o;
    o.out = *dir_;
    o.resolution = 64;
    o.duration = 1.5;
    o.frame_rate = 20;
    o.width = 480;
    o.height = 360;
    o.focal_px = 750;
    session_ = new SynthVideoResult(RunSynthVideoImpl(o));
    TrackSessionOptions t;
    t.videos = session_->videos;
    t.calibration = session_->calibration;
    t.marker_map = session_->labels_map;
    t.tracker.detector.polarity = BlobPolarity::kDark;
    t.tracker.detector.threshold = 60;
    tracked_ = new TrackSessionResult(RunTrackSession(t));
  }
  static void TearDownTestSuite() {
    delete tracked_;
    delete session_;
    delete dir_;
  }
  static std::filesystem::path* dir_;
  static SynthVideoResult* session_;
  static TrackSessionResult* tracked_;
};
std::filesystem::path* VideoSession::dir_ = nullptr;
SynthVideoResult* VideoSession::session_ = nullptr;
TrackSessionResult* VideoSession::tracked_ = nullptr;

TEST_F(VideoSession, FilesAndCalibrationAreWritten) {
  EXCLONE_REQUIRE_DISPLAY();
  ASSERT_EQ(session_->videos.size(), 2u);
  for (const auto& v : session_->videos) {
    EXPECT_GT(std::filesystem::file_size(v), 10000u) << v;
  }
  const CameraRig rig = ReadCameraRig(session_->calibration);
  ASSERT_EQ(rig.num_cameras(), 2);
  EXPECT_EQ(rig.cameras[0].image_width, 480);
  EXPECT_NEAR(rig.cameras[1].camera_matrix(0, 0), 750, 1e-9);
  // The rig looks at the head: every marker of frame 0 projects inside.
  const MarkerSequence& m = session_->recording.clean_markers;
  for (const Camera& c : rig.cameras) {
    for (int j = 0; j < m.num_markers(); ++j) {
      bool front = false;
      const Vec2 px = ProjectPoint(c, m.Position(0, MarkerId(j)), &front);
      EXPECT_TRUE(front);
      EXPECT_GT(px.x(), 0);
      EXPECT_LT(px.x(), 480);
    }
  }
}

TEST_F(VideoSession, TracksLandOnTheProjectedMarkers) {
  EXCLONE_REQUIRE_DISPLAY();
  for (int c = 0; c < 2; ++c) {
    const MarkerSequence truth = Project(session_->recording.clean_markers,
                                         session_->rig.cameras[c]);
    const TrackError e = CompareTracks(tracked_->tracks_2d[c], truth, 2);
    std::cout << "[rendered session] camera " << c << ": 2D error RMS "
              << e.rms << " px, median " << e.median << ", p95 " << e.p95
              << ", max " << e.max << " (" << e.samples << " samples)\n";
    // Most of the 45 markers are tracked in most frames ...
    EXPECT_GT(e.samples, 0.75 * 45 * truth.num_frames());
    // ... at sub-pixel accuracy: the centroid of a shaded, MJPG-compressed
    // dot of ~2.9 px radius; a wrong blob would be ≥ 8 px away.
    EXPECT_LT(e.median, 0.5);
    EXPECT_LT(e.p95, 1.5);
  }
}

TEST_F(VideoSession, TriangulatedMarkersMatchTheTruth) {
  EXCLONE_REQUIRE_DISPLAY();
  ASSERT_TRUE(tracked_->is_3d);
  const TrackError e =
      CompareTracks(tracked_->recording, session_->recording.clean_markers, 3);
  std::cout << "[rendered session] 3D error RMS " << e.rms << " mm, median "
            << e.median << ", p95 " << e.p95 << ", max " << e.max << " ("
            << e.samples << " samples)\n";
  EXPECT_GT(e.samples, 0.6 * 45 * tracked_->recording.num_frames());
  // 0.3 px at 650 mm and f = 750 px is ~0.3 mm across the image and ~1 mm
  // in depth for a 30° baseline.
  EXPECT_LT(e.median, 1.0);
}

TEST_F(VideoSession, MonocularSolveTracksTheFaceWorseThanTwoCameras) {
  EXCLONE_REQUIRE_DISPLAY();
  const Mesh head = ReadMesh(session_->head);
  const solve::MarkerMap map = solve::ReadMarkerMap(session_->solve_map);
  solve::SolveTakeOptions so;
  const solve::TakeSolution two =
      solve::SolveTake(tracked_->recording, head, map, so);
  const solve::MonocularSolution mono = solve::SolveMonocular(
      tracked_->tracks_2d[0], head, map, ToPinhole(session_->rig.cameras[0]));
  const Animation& truth = session_->recording.dense;
  const double e_two = DenseRelativeError(two.animation, truth, head.positions);
  const double e_mono =
      DenseRelativeError(mono.animation, truth, head.positions);
  std::cout << "[rendered session] dense error / motion: two cameras "
            << 100 * e_two << " %, monocular " << 100 * e_mono
            << " %; monocular reprojection RMS " << mono.rms_reprojection_px
            << " px\n";
  EXPECT_TRUE(mono.animation.frames.allFinite());
  EXPECT_EQ(mono.num_unsolved_frames, 0);
  // The fit explains the tracks to about their own accuracy.
  EXPECT_LT(mono.rms_reprojection_px, 1.0);
  // Both recover most of the motion (a neutral face scores 100 %).
  EXPECT_LT(e_two, 0.6);
  EXPECT_LT(e_mono, 0.8);
}

TEST_F(VideoSession, CliSolveMonocularAndBadCalibration) {
  EXCLONE_REQUIRE_DISPLAY();
  const auto out = *dir_ / "mono";
  const std::string tracks = (*dir_ / "tracks0.csv").string();
  WriteTracksCsv(tracks, tracked_->tracks_2d[0]);
  EXPECT_EQ(RunCommand("solve-monocular",
                       {"--tracks2d", tracks, "--camera",
                        session_->calibration.string(), "--source",
                        session_->head.string(), "--map",
                        session_->solve_map.string(), "--out", out.string()}),
            0);
  EXPECT_TRUE(std::filesystem::exists(out / "animation.pc2"));
  EXPECT_TRUE(std::filesystem::exists(out / "summary.json"));
  // A camera index the rig does not have.
  EXPECT_THROW(RunCommand("solve-monocular",
                          {"--tracks2d", tracks, "--camera",
                           session_->calibration.string(), "--camera-index",
                           "5", "--source", session_->head.string(), "--map",
                           session_->solve_map.string(), "--out",
                           out.string()}),
               InvalidInputError);
  // No camera at all.
  EXPECT_THROW(RunCommand("solve-monocular",
                          {"--tracks2d", tracks, "--source",
                           session_->head.string(), "--map",
                           session_->solve_map.string(), "--out",
                           out.string()}),
               InvalidInputError);
}

}  // namespace
}  // namespace exclone::cli
