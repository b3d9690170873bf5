#include "exclone/capture_video/track_session.h"

#include <fstream>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "exclone/capture/recording_io.h"
#include "exclone/core/errors.h"
#include "synthetic_video.h"
#include "test_support.h"

namespace exclone {
namespace {

constexpr int kFrames = 30;
constexpr int kMarkers = 24;

// Two cameras 600 mm in front of a face-sized cloud of markers, ±20° apart,
// slight lens distortion; the cloud turns and shifts over the take.
struct Session {
  CameraRig rig;
  std::vector<Vec3> rest;  ///< marker positions at frame 0 (mm)

  Vec3 Truth(int frame, int m) const {
    const double t = frame / double(kFrames);
    const Mat3 r =
        Eigen::AngleAxisd(0.3 * std::sin(2 * M_PI * t), Vec3::UnitY())
            .toRotationMatrix();
    return r * rest[m] + Vec3(10 * t, -5 * t, 0);
  }
};

Session MakeSession() {
  Session s;
  for (double yaw : {-20.0, 20.0}) {
    Camera c;
    c.name = yaw < 0 ? "left" : "right";
    c.image_width = 640;
    c.image_height = 480;
    c.camera_matrix << 900, 0, 320, 0, 900, 240, 0, 0, 1;
    c.distortion.resize(5);
    c.distortion << -0.05, 0.01, 0, 0, 0;
    c.rotation = Eigen::AngleAxisd(yaw * M_PI / 180, Vec3::UnitY())
                     .toRotationMatrix();
    c.translation = Vec3(0, 0, 600);
    s.rig.cameras.push_back(c);
  }
  // A 6×4 grid on a sphere cap of radius 120 mm: 30 mm apart, ≥ 35 px in
  // the images, so no two dots ever touch.
  for (int i = 0; i < kMarkers; ++i) {
    const double x = -75 + 30 * (i % 6), y = -45 + 30 * (i / 6);
    s.rest.emplace_back(x, y, std::sqrt(120.0 * 120 - x * x - y * y) - 120);
  }
  return s;
}

void WriteSession(const Session& s, const std::filesystem::path& dir) {
  for (int c = 0; c < 2; ++c) {
    const Camera& cam = s.rig.cameras[c];
    cv::VideoWriter writer(
        (dir / (cam.name + ".avi")).string(),
        cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
        cv::Size(cam.image_width, cam.image_height));
    ASSERT_TRUE(writer.isOpened());
    const cv::Mat background =
        video::MakeBackground(cam.image_width, cam.image_height, 11 + c);
    for (int f = 0; f < kFrames; ++f) {
      std::vector<Vec2> dots;
      for (int m = 0; m < kMarkers; ++m) {
        dots.push_back(ProjectPoint(cam, s.Truth(f, m)));
      }
      cv::Mat image = background.clone();
      video::DrawDots(dots, 3.5, cv::Vec3d(255, 255, 255), &image);
      writer.write(image);
    }
  }
  WriteCameraRig(dir / "rig.yml", s.rig);
  std::ofstream map(dir / "map.json");
  map << "{\"markers\": {";
  for (int m = 0; m < kMarkers; ++m) {
    const Vec3 p = s.Truth(0, m);
    map << (m ? ", " : "") << "\"mk" << m << "\": [" << p.x() << ", " << p.y()
        << ", " << p.z() << "]";
  }
  map << "}}";
}

TEST(TrackSession, TwoCameraVideosTriangulateToTruth) {
  const Session s = MakeSession();
  const auto dir = test::CreateTestDir();
  WriteSession(s, dir);
  TrackSessionOptions o;
  o.videos = {dir / "left.avi", dir / "right.avi"};
  o.calibration = dir / "rig.yml";
  o.marker_map = dir / "map.json";
  const TrackSessionResult r = RunTrackSession(o);
  ASSERT_TRUE(r.is_3d);
  ASSERT_EQ(r.recording.num_markers(), kMarkers);
  ASSERT_EQ(r.recording.num_frames(), kFrames);
  double sum_sq = 0, worst = 0;
  int n = 0;
  for (int m = 0; m < kMarkers; ++m) {
    const auto id = r.recording.FindMarker("mk" + std::to_string(m));
    ASSERT_TRUE(id);
    for (int f = 0; f < kFrames; ++f) {
      ASSERT_TRUE(r.recording.IsValid(f, *id)) << "mk" << m << " frame " << f;
      const double e = (r.recording.Position(f, *id) - s.Truth(f, m)).norm();
      sum_sq += e * e;
      worst = std::max(worst, e);
      ++n;
    }
  }
  const double rms = std::sqrt(sum_sq / n);
  std::printf("2-camera MJPG session: 3D error RMS %.3f mm, max %.3f mm; "
              "reprojection RMS %.3f px\n%s",
              rms, worst, r.triangulation.rms_error_px, r.BriefReport().c_str());
  // 0.1 px of centroid error at f = 900 px, 600 mm is 0.07 mm across the
  // ray; with a 40° baseline the depth error is ~1.5× that.
  EXPECT_LT(rms, 0.25);
  EXPECT_LT(worst, 1.0);
  EXPECT_EQ(r.triangulation.rejected, 0);

  // The recording survives a C3D round trip (float32 storage: 1e-4 mm).
  capture::WriteRecording(dir / "rec.c3d", r.recording);
  const capture::RecordingReadResult back =
      capture::ReadRecording(dir / "rec.c3d");
  ASSERT_EQ(back.sequence.labels, r.recording.labels);
  ASSERT_EQ(back.sequence.num_frames(), kFrames);
  EXPECT_TRUE(test::MatrixNear(back.sequence.positions, r.recording.positions,
                               1e-4));
}

TEST(TrackSession, MismatchedInputsGiveClearErrors) {
  const Session s = MakeSession();
  const auto dir = test::CreateTestDir();
  WriteSession(s, dir);
  TrackSessionOptions o;
  o.videos = {dir / "left.avi"};
  o.calibration = dir / "rig.yml";
  try {
    RunTrackSession(o);
    ADD_FAILURE();
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 cameras but 1 videos"),
              std::string::npos)
        << e.what();
  }
  o.videos = {dir / "left.avi", dir / "right.avi"};
  o.calibration = dir / "missing.yml";
  EXPECT_THROW(RunTrackSession(o), IoError);
  o.calibration.clear();
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_THROW(RunTrackSession(o), InvalidInputError);
  // Frame size differs from the calibration.
  CameraRig small = s.rig;
  for (Camera& c : small.cameras) c.image_width = 320;
  WriteCameraRig(dir / "small.yml", small);
  o.calibration = dir / "small.yml";
  EXPECT_THROW(RunTrackSession(o), InvalidInputError);
}

}  // namespace
}  // namespace exclone
