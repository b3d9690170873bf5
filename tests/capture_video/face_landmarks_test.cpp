#include "exclone/capture_video/face_landmarks.h"

#include "exclone/core/errors.h"

#include <cmath>
#include <cstdio>

#include "one_euro.h"
#include "test_support.h"
#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

namespace exclone {
namespace {

TEST(FaceLandmarks, LabelsFollowTheMultiPieOrder) {
  const auto labels = FaceLandmarkLabels();
  ASSERT_EQ(labels.size(), 68u);
  EXPECT_EQ(labels.front(), "lm00");
  EXPECT_EQ(labels[36], "lm36");
  EXPECT_EQ(labels.back(), "lm67");
}

TEST(OneEuroFilter, SmoothsStillNoiseAndFollowsSteps) {
  video::OneEuroFilter filter(1.0, 0.05, 1.0);
  std::srand(5);
  double raw_var = 0, out_var = 0;
  const double dt = 1.0 / 30;
  for (int i = 0; i < 300; ++i) {
    const double noise = (std::rand() / double(RAND_MAX) - 0.5) * 2.0;
    const double y = filter.Filter(100 + noise, dt);
    if (i >= 30) {
      raw_var += noise * noise;
      out_var += (y - 100) * (y - 100);
    }
  }
  EXPECT_LT(out_var, 0.2 * raw_var);  // still: noise strongly reduced
  double y = 0;
  for (int i = 0; i < 30; ++i) y = filter.Filter(200, dt);  // a 100 px step
  EXPECT_NEAR(y, 200, 1.0);  // speed raises the cutoff: caught up in 1 s
}

TEST(FaceLandmarks, FramesWithoutFaceAreInvalidAndCounted) {
  if (!MarkerlessAvailable()) {
    EXPECT_THROW(TrackFaceLandmarksInVideo("x.avi"), InvalidInputError);
    GTEST_SKIP() << "built without dlib";
  }
  const auto dir = test::CreateTestDir();
  cv::VideoWriter writer((dir / "noface.avi").string(),
                         cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                         cv::Size(160, 120));
  cv::Mat frame(120, 160, CV_8UC3);
  for (int f = 0; f < 6; ++f) {
    cv::randu(frame, 0, 255);
    writer.write(frame);
  }
  writer.release();
  FaceTrackingSummary s;
  const MarkerSequence lm =
      TrackFaceLandmarksInVideo(dir / "noface.avi", {}, {}, &s);
  EXPECT_EQ(s.num_frames, 6);
  EXPECT_EQ(s.frames_without_face, 6);
  EXPECT_EQ(lm.num_markers(), 68);
  EXPECT_EQ(lm.InvalidSampleCount(), 6 * 68);
  FaceTrackerOptions bad;
  bad.shape_predictor = dir / "missing.dat";
  EXPECT_THROW(TrackFaceLandmarksInVideo(dir / "noface.avi", bad), IoError);
  EXPECT_THROW(TrackFaceLandmarksInVideo(dir / "missing.avi"), IoError);
}

// Frame-to-frame landmark motion on "still" stretches: runs of valid frames
// in one shot where the face centre moves < 1 px per frame. Jitter is the
// RMS of the second difference of every landmark (px), which is zero for a
// still or uniformly moving face.
struct Jitter {
  double rms_px = 0;
  int samples = 0;
};
Jitter StillJitter(const MarkerSequence& lm) {
  Jitter j;
  double sum = 0;
  for (int f = 1; f + 1 < lm.num_frames(); ++f) {
    if (!lm.IsValid(f - 1, MarkerId(0)) || !lm.IsValid(f, MarkerId(0)) ||
        !lm.IsValid(f + 1, MarkerId(0))) {
      continue;
    }
    Vec2 c[3] = {Vec2::Zero(), Vec2::Zero(), Vec2::Zero()};
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 68; ++i) {
        c[k] += lm.Position(f - 1 + k, MarkerId(i)).head<2>() / 68.0;
      }
    }
    if ((c[1] - c[0]).norm() > 1.0 || (c[2] - c[1]).norm() > 1.0) continue;
    for (int i = 0; i < 68; ++i) {
      const Vec2 a = lm.Position(f - 1, MarkerId(i)).head<2>();
      const Vec2 b = lm.Position(f, MarkerId(i)).head<2>();
      const Vec2 d = lm.Position(f + 1, MarkerId(i)).head<2>();
      sum += (a - 2 * b + d).squaredNorm();
      ++j.samples;
    }
  }
  j.rms_px = j.samples ? std::sqrt(sum / j.samples) : 0;
  return j;
}

Vec2 LandmarkCentroid(const MarkerSequence& lm, int f) {
  Vec2 c = Vec2::Zero();
  for (int i = 0; i < 68; ++i) c += lm.Position(f, MarkerId(i)).head<2>();
  return c / 68.0;
}

TEST(FaceLandmarks, MegamindClip) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const auto path = test::SharedData("video/Megamind.avi");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  if (!MarkerlessAvailable()) GTEST_SKIP() << "built without dlib";
  FaceTrackerOptions options;
  options.max_frames = 72;  // 3 s of video: two dlib runs stay under 30 s
  FaceTrackingSummary s;
  const MarkerSequence smooth =
      TrackFaceLandmarksInVideo(path, options, {}, &s);
  options.smoothing = false;
  FaceTrackingSummary raw_summary;
  const MarkerSequence raw =
      TrackFaceLandmarksInVideo(path, options, {}, &raw_summary);
  std::string why;
  ASSERT_TRUE(smooth.Check(&why)) << why;
  const Jitter js = StillJitter(smooth), jr = StillJitter(raw);
  std::printf(
      "Megamind (%dx%d, %.2f fps): %d frames, face in %d, without %d (other "
      "faces only %d), cuts %d, max faces/frame %d, %.1f frames/s\n"
      "still-stretch jitter (RMS 2nd difference): raw %.3f px, smoothed "
      "%.3f px over %d landmark samples\n",
      s.image_width, s.image_height, s.frame_rate, s.num_frames,
      s.frames_with_face, s.frames_without_face, s.frames_other_faces, s.cuts,
      s.max_faces_in_frame, s.num_frames / s.seconds, jr.rms_px, js.rms_px,
      js.samples);
  EXPECT_EQ(s.num_frames, 72);
  EXPECT_GT(s.frames_with_face, 0);
  EXPECT_EQ(s.frames_with_face + s.frames_without_face, s.num_frames);
  // Smoothing changes neither which frames have the face nor (on average)
  // where it is, and it reduces the jitter.
  EXPECT_EQ(raw_summary.frames_with_face, s.frames_with_face);
  for (int f = 0; f < s.num_frames; ++f) {
    for (int i = 0; i < 68; ++i) {
      ASSERT_EQ(smooth.IsValid(f, MarkerId(i)), raw.IsValid(f, MarkerId(i)));
      if (!smooth.IsValid(f, MarkerId(i))) continue;
      const Vec3 p = smooth.Position(f, MarkerId(i));
      EXPECT_TRUE(p.x() > -50 && p.x() < s.image_width + 50 && p.y() > -50 &&
                  p.y() < s.image_height + 50);
      EXPECT_EQ(p.z(), 0.0);
    }
  }
  if (jr.samples > 0) {
    EXPECT_LT(js.rms_px, jr.rms_px);
  }
  // Frames 1–71 are one shot of the woman in front, a man small in the
  // background right (looked at: her face spans x ≈ 200–370 px, his
  // x ≈ 430–550). The followed face is hers in every frame that has one.
  for (int f = 0; f < s.num_frames; ++f) {
    if (!smooth.IsValid(f, MarkerId(30))) continue;
    EXPECT_LT(LandmarkCentroid(smooth, f).x(), 400) << "frame " << f;
  }
}

// The whole clip, four shots (looked at frame by frame; cuts before frames
// 98, 154 and 200; frame 0 is black): the woman (frames 1–97), the man
// (98–153), the woman (154–199), the man in glasses close up (200–269).
// Followed is the first frame's largest face, the woman: her shots have
// her, and the man's shots are marked without the face, however good his
// detections are (before identity by shape and colour per tracklet the
// follower switched to him at the cuts).
TEST(FaceLandmarks, MegamindClipFollowsOneCharacterThroughCuts) {
  EXCLONE_REQUIRE_SHARED_DATA();
  const auto path = test::SharedData("video/Megamind.avi");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  if (!MarkerlessAvailable()) GTEST_SKIP() << "built without dlib";
  FaceTrackerOptions options;
  options.smoothing = false;
  FaceTrackingSummary s;
  const MarkerSequence lm = TrackFaceLandmarksInVideo(path, options, {}, &s);
  ASSERT_EQ(s.num_frames, 270);
  auto woman = [](int f) {
    return (f >= 1 && f <= 97) || (f >= 154 && f <= 199);
  };
  int woman_frames = 0, woman_found = 0, man_found = 0;
  for (int f = 0; f < s.num_frames; ++f) {
    const bool found = lm.IsValid(f, MarkerId(30));
    if (woman(f)) {
      ++woman_frames;
      woman_found += found;
      // Shot 1: never the man in the background (x ≈ 430–550).
      if (found && f <= 97) {
        EXPECT_LT(LandmarkCentroid(lm, f).x(), 400) << "frame " << f;
      }
    } else {
      man_found += found;
      EXPECT_FALSE(found) << "frame " << f << " follows the other character";
    }
  }
  std::printf(
      "Megamind whole clip: woman's frames %d, followed in %d; man's "
      "frames %d, followed in %d; %d cuts; %zu tracklets\n",
      woman_frames, woman_found, s.num_frames - woman_frames, man_found, s.cuts,
      s.tracklets.size());
  // The detector misses her in a few frames (eyes closed, turned away).
  EXPECT_GT(woman_found, 0.9 * woman_frames);
  EXPECT_GE(s.cuts, 3);
  EXPECT_EQ(s.frames_with_face, woman_found + man_found);
}

}  // namespace
}  // namespace exclone
