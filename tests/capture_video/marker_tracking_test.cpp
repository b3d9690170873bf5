#include "exclone/capture_video/marker_tracking.h"

#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "blob_detector.h"
#include "exclone/core/errors.h"
#include "marker_tracker.h"
#include "synthetic_video.h"
#include "test_support.h"

namespace exclone {
namespace {

using video::SyntheticMarkerVideo;
using video::SyntheticMarkerVideoOptions;

constexpr int kFrames = 60;

SyntheticMarkerVideoOptions SceneOptions() {
  SyntheticMarkerVideoOptions o;
  o.width = 320;
  o.height = 240;
  o.num_markers = 12;
  o.occluder_first_frame = 20;  // a bar sweeps across frames 20..45
  o.occluder_last_frame = 45;
  return o;
}

std::filesystem::path WriteVideo(const SyntheticMarkerVideo& scene,
                                 const std::filesystem::path& path, int w,
                                 int h, int frames) {
  cv::VideoWriter writer(path.string(),
                         cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                         cv::Size(w, h));
  EXPECT_TRUE(writer.isOpened());
  for (int f = 0; f < frames; ++f) writer.write(scene.Render(f));
  return path;
}

InitialLabels TruthLabels(const SyntheticMarkerVideo& scene) {
  InitialLabels labels;
  for (int m = 0; m < scene.num_markers(); ++m) {
    labels.labels.push_back("m" + std::to_string(m));
    labels.pixels.push_back(scene.Truth(0, m) + Vec2(2.0, -1.5));  // sloppy
  }
  return labels;
}

struct TrackError {
  double mean = 0, max = 0;
  int compared = 0, hidden_but_valid = 0, visible_but_missing = 0;
};

// Compares labelled 2D tracks with the scene's truth; partly covered dots
// (whose visible centroid is not the true centre) are left out.
TrackError Compare(const MarkerSequence& tracks,
                   const SyntheticMarkerVideo& scene) {
  TrackError e;
  double sum = 0;
  for (int m = 0; m < scene.num_markers(); ++m) {
    const auto id = tracks.FindMarker("m" + std::to_string(m));
    EXPECT_TRUE(id.has_value());
    if (!id) continue;
    for (int f = 0; f < tracks.num_frames(); ++f) {
      const int occlusion = scene.Occlusion(f, m);
      if (occlusion == 2) {
        e.hidden_but_valid += tracks.IsValid(f, *id);
      } else if (occlusion == 0) {
        if (!tracks.IsValid(f, *id)) {
          ++e.visible_but_missing;
          continue;
        }
        const double d =
            (tracks.Position(f, *id).head<2>() - scene.Truth(f, m)).norm();
        sum += d;
        e.max = std::max(e.max, d);
        ++e.compared;
      }
    }
  }
  e.mean = e.compared ? sum / e.compared : 0;
  return e;
}

TEST(BlobDetector, FindsSubPixelCentroids) {
  // On a flat background the thresholded intensity weights are symmetric
  // about the centre, so the centroid is exact up to the coverage
  // quantisation of the rendering (8×8 samples per pixel) and 8-bit values.
  SyntheticMarkerVideoOptions o = SceneOptions();
  o.occluder_last_frame = 0;
  o.textured = false;
  const SyntheticMarkerVideo scene(o);
  video::BlobDetector detector(BlobDetectorOptions{});
  const std::vector<video::Blob> blobs = detector.Detect(scene.Render(3));
  ASSERT_EQ(int(blobs.size()), scene.num_markers());
  double worst = 0;
  for (int m = 0; m < scene.num_markers(); ++m) {
    double best = 1e9;
    for (const auto& b : blobs) best = std::min(best, (b.center - scene.Truth(3, m)).norm());
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.05);
}

TEST(BlobDetector, FindsColouredDots) {
  SyntheticMarkerVideoOptions o = SceneOptions();
  o.coloured = true;
  o.occluder_last_frame = 0;
  const SyntheticMarkerVideo scene(o);
  BlobDetectorOptions d;
  d.polarity = BlobPolarity::kColour;
  d.hsv_min = {50, 120, 120};
  d.hsv_max = {70, 255, 255};
  video::BlobDetector detector(d);
  const auto blobs = detector.Detect(scene.Render(0));
  EXPECT_EQ(int(blobs.size()), scene.num_markers());
  d.threshold = 300;
  std::string why;
  EXPECT_FALSE(d.Check(&why));
}

TEST(MarkerTracker, InMemoryFramesTrackToTruthThroughOcclusion) {
  const SyntheticMarkerVideo scene(SceneOptions());
  const InitialLabels labels = TruthLabels(scene);
  video::MarkerTracker tracker(MarkerTrackerOptions{}, &labels);
  for (int f = 0; f < kFrames; ++f) tracker.Process(scene.Render(f));
  TrackingSummary s;
  const MarkerSequence tracks = tracker.Result(30.0, &s);
  std::string why;
  ASSERT_TRUE(tracks.Check(&why)) << why;
  const TrackError e = Compare(tracks, scene);
  EXPECT_GT(e.compared, kFrames * 10);
  EXPECT_LT(e.mean, 0.1);
  EXPECT_LT(e.max, 0.3);
  EXPECT_EQ(e.hidden_but_valid, 0);  // occlusion gives gaps, not guesses
  EXPECT_EQ(e.visible_but_missing, 0);  // every marker re-acquired
  EXPECT_GT(s.reacquired, 0);
  EXPECT_GT(s.gaps, 0);
  EXPECT_EQ(s.labels_not_found, 0);
}

TEST(MarkerTracker, MjpgVideoTracksToTruth) {
  const SyntheticMarkerVideo scene(SceneOptions());
  const auto dir = test::CreateTestDir();
  const auto path = WriteVideo(scene, dir / "dots.avi", 320, 240, kFrames);
  const InitialLabels labels = TruthLabels(scene);
  TrackingSummary s;
  int calls = 0;
  const MarkerSequence tracks = TrackMarkersInVideo(
      path, {}, &labels, nullptr,
      [&](const Progress& p) {
        ++calls;
        EXPECT_EQ(p.total, std::size_t(kFrames));
        return true;
      },
      &s);
  EXPECT_EQ(calls, kFrames);
  EXPECT_EQ(s.num_frames, kFrames);
  EXPECT_NEAR(tracks.frame_rate, 30.0, 1e-6);
  const TrackError e = Compare(tracks, scene);
  std::printf("MJPG tracking error: mean %.3f px, max %.3f px over %d samples\n",
              e.mean, e.max, e.compared);
  EXPECT_LT(e.mean, 0.25);
  EXPECT_LT(e.max, 1.0);
  EXPECT_EQ(e.hidden_but_valid, 0);
  EXPECT_EQ(e.visible_but_missing, 0);

  // The 2D CSV has one row per frame and an empty cell pair for gaps.
  WriteTracksCsv(dir / "tracks.csv", tracks);
  std::ifstream in(dir / "tracks.csv");
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("frame,time,m0_u,m0_v,m1_u", 0), 0u) << header;
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, kFrames);
}

TEST(MarkerTracker, WithoutLabelsEveryDotBecomesOneTrack) {
  SyntheticMarkerVideoOptions o = SceneOptions();
  o.occluder_last_frame = 0;  // no occlusion: exactly one track per dot
  const SyntheticMarkerVideo scene(o);
  video::MarkerTracker tracker(MarkerTrackerOptions{}, nullptr);
  for (int f = 0; f < kFrames; ++f) tracker.Process(scene.Render(f));
  const MarkerSequence tracks = tracker.Result(30.0, nullptr);
  ASSERT_EQ(tracks.num_markers(), scene.num_markers());
  for (int t = 0; t < tracks.num_markers(); ++t) {
    EXPECT_EQ(tracks.ValidCount(MarkerId(t)), kFrames) << tracks.labels[t];
  }
}

TEST(MarkerTracker, LabelsFromProjectedMarkerMap) {
  // A camera looking down +Z at a plane 500 mm away: projecting the map
  // gives exactly the pixels the map was made from.
  Camera camera;
  camera.image_width = 320;
  camera.image_height = 240;
  camera.camera_matrix << 400, 0, 160, 0, 400, 120, 0, 0, 1;
  const SyntheticMarkerVideo scene(SceneOptions());
  MarkerMap map;
  for (int m = 0; m < scene.num_markers(); ++m) {
    const Vec2 p = scene.Truth(0, m);
    map.labels.push_back("m" + std::to_string(m));
    map.positions_in_world.emplace_back((p.x() - 160) / 400 * 500,
                                        (p.y() - 120) / 400 * 500, 500);
  }
  map.labels.push_back("behind");
  map.positions_in_world.emplace_back(0, 0, -100);
  const InitialLabels labels = ProjectMarkerMap(map, camera);
  ASSERT_EQ(int(labels.labels.size()), scene.num_markers());
  for (int m = 0; m < scene.num_markers(); ++m) {
    EXPECT_TRUE(test::MatrixNear(labels.pixels[m], scene.Truth(0, m), 1e-9));
  }
}

TEST(MarkerTracker, LabelAndMapFiles) {
  const auto dir = test::CreateTestDir();
  {
    std::ofstream(dir / "one.json") << R"({"frame": 0, "labels": {"a": [1.5, 2], "b": [3, 4]}})";
    std::ofstream(dir / "rig.json") << R"({"cameras": [{"labels": {"a": [1, 2]}}, {"a": [5, 6]}]})";
    std::ofstream(dir / "bad.json") << R"({"a": [1, 2,)";
    std::ofstream(dir / "map.json") << R"({"markers": {"nose": [0, 10.5, 3]}})";
    std::ofstream(dir / "badmap.json") << R"({"markers": {"nose": [0, "x", 3]}})";
  }
  const InitialLabels one = ReadLabelsFile(dir / "one.json");
  EXPECT_EQ(one.labels, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(one.pixels[0], Vec2(1.5, 2));
  EXPECT_EQ(ReadLabelsFile(dir / "rig.json", 1).pixels[0], Vec2(5, 6));
  EXPECT_THROW(ReadLabelsFile(dir / "rig.json", 2), IoError);
  EXPECT_THROW(ReadLabelsFile(dir / "one.json", 1), IoError);
  try {
    ReadLabelsFile(dir / "bad.json");
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("byte"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadMarkerMap(dir / "map.json").positions_in_world[0],
            Vec3(0, 10.5, 3));
  EXPECT_THROW(ReadMarkerMap(dir / "badmap.json"), IoError);
  EXPECT_THROW(ReadMarkerMap(dir / "missing.json"), IoError);
}

TEST(MarkerTracker, BadVideosGiveClearErrors) {
  const auto dir = test::CreateTestDir();
  EXPECT_THROW(TrackMarkersInVideo(dir / "missing.avi"), IoError);
  std::ofstream(dir / "empty.avi").close();
  try {
    TrackMarkersInVideo(dir / "empty.avi");
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("empty"), std::string::npos);
  }
  std::ofstream(dir / "garbage.avi") << std::string(5000, 'x');
  EXPECT_THROW(TrackMarkersInVideo(dir / "garbage.avi"), IoError);

  // Frame size differs from the calibration.
  const SyntheticMarkerVideo scene(SceneOptions());
  const auto path = WriteVideo(scene, dir / "dots.avi", 320, 240, 5);
  Camera camera;
  camera.name = "cam0";
  camera.image_width = 640;
  camera.image_height = 480;
  try {
    TrackMarkersInVideo(path, {}, nullptr, &camera);
    ADD_FAILURE();
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos);
  }
  MarkerTrackerOptions bad;
  bad.gate_px = -1;
  EXPECT_THROW(TrackMarkersInVideo(path, bad), InvalidInputError);
}

TEST(MarkerTracker, FramesWithoutMarkersAreCounted) {
  const auto dir = test::CreateTestDir();
  const SyntheticMarkerVideo scene(SceneOptions());
  cv::VideoWriter writer((dir / "blank.avi").string(),
                         cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                         cv::Size(320, 240));
  for (int f = 0; f < 10; ++f) {
    writer.write(f < 4 ? cv::Mat(240, 320, CV_8UC3, cv::Scalar(60, 60, 60))
                       : scene.Render(f));
  }
  writer.release();
  const InitialLabels labels = TruthLabels(scene);
  TrackingSummary s;
  const MarkerSequence tracks =
      TrackMarkersInVideo(dir / "blank.avi", {}, &labels, nullptr, {}, &s);
  EXPECT_EQ(s.frames_without_detections, 4);
  EXPECT_EQ(s.labels_not_found, scene.num_markers());
  for (int m = 0; m < tracks.num_markers(); ++m) {
    EXPECT_FALSE(tracks.IsValid(0, MarkerId(m)));
  }
}

}  // namespace
}  // namespace exclone
