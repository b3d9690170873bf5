// Video tracking speed (issue 7): marker tracking frames/s on synthetic 720p
// video with 40 markers (target ≥ 60 on 2 cores), in memory and from an
// MJPG file (decoding included), and markerless frames/s on
// ../shared/data/video/Megamind.avi.
//   build/benchmarks/tracking_benchmark --benchmark_format=json
// Times are wall clock; cpu_time is the whole process's CPU time (OpenCV
// runs some steps on a thread pool), the honest number on a shared machine.
#include <cstdlib>
#include <filesystem>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/videoio.hpp>

#include "exclone/capture_video/face_landmarks.h"
#include "exclone/capture_video/marker_tracking.h"
#include "marker_tracker.h"
#include "synthetic_video.h"

namespace {

using exclone::video::SyntheticMarkerVideo;
using exclone::video::SyntheticMarkerVideoOptions;

constexpr int kFrames = 60;

SyntheticMarkerVideoOptions Scene720p() {
  SyntheticMarkerVideoOptions o;
  o.width = 1280;
  o.height = 720;
  o.num_markers = 40;
  o.radius_px = 5;
  o.amplitude_px = 25;
  o.max_speed_px = 6;
  o.occluder_first_frame = 15;  // a bar sweeps across the middle third
  o.occluder_last_frame = 45;
  o.occluder_width_px = 80;
  return o;
}

const std::vector<cv::Mat>& Frames720p() {
  static const std::vector<cv::Mat> frames = [] {
    const SyntheticMarkerVideo scene(Scene720p());
    std::vector<cv::Mat> f;
    for (int i = 0; i < kFrames; ++i) f.push_back(scene.Render(i));
    return f;
  }();
  return frames;
}

exclone::InitialLabels Labels720p() {
  const SyntheticMarkerVideo scene(Scene720p());
  exclone::InitialLabels labels;
  for (int m = 0; m < scene.num_markers(); ++m) {
    labels.labels.push_back("m" + std::to_string(m));
    labels.pixels.push_back(scene.Truth(0, m));
  }
  return labels;
}

// Tracker only: frames already decoded in memory.
void BM_TrackMarkers720pInMemory(benchmark::State& state) {
  const auto& frames = Frames720p();
  const exclone::InitialLabels labels = Labels720p();
  std::int64_t done = 0;
  exclone::MarkerSequence tracks;
  for (auto _ : state) {
    exclone::video::MarkerTracker tracker({}, &labels);
    for (const cv::Mat& f : frames) tracker.Process(f);
    benchmark::DoNotOptimize(tracker.frames_done());
    done += kFrames;
    state.PauseTiming();
    tracks = tracker.Result(30.0, nullptr);
    state.ResumeTiming();
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(double(done), benchmark::Counter::kIsRate);
  // Sanity: the speed is of a tracker that works (fully visible markers).
  const SyntheticMarkerVideo scene(Scene720p());
  double sum = 0;
  int n = 0, missing = 0;
  for (int m = 0; m < scene.num_markers(); ++m) {
    for (int f = 0; f < kFrames; ++f) {
      if (scene.Occlusion(f, m) != 0) continue;
      if (!tracks.IsValid(f, exclone::MarkerId(m))) {
        ++missing;
        continue;
      }
      sum += (tracks.Position(f, exclone::MarkerId(m)).head<2>() -
              scene.Truth(f, m)).norm();
      ++n;
    }
  }
  state.counters["mean_error_px"] = n ? sum / n : -1;
  state.counters["visible_but_missing"] = missing;
}
BENCHMARK(BM_TrackMarkers720pInMemory)->Unit(benchmark::kMillisecond)
    ->UseRealTime()->MeasureProcessCPUTime();

// End to end from an MJPG file: decoding + tracking + result assembly.
void BM_TrackMarkers720pMjpgFile(benchmark::State& state) {
  const auto path =
      std::filesystem::temp_directory_path() / "exclone_tracking_bench.avi";
  {
    cv::VideoWriter writer(path.string(),
                           cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0,
                           cv::Size(1280, 720));
    for (const cv::Mat& f : Frames720p()) writer.write(f);
  }
  const exclone::InitialLabels labels = Labels720p();
  std::int64_t done = 0;
  for (auto _ : state) {
    exclone::TrackingSummary s;
    const auto tracks =
        exclone::TrackMarkersInVideo(path, {}, &labels, nullptr, {}, &s);
    benchmark::DoNotOptimize(tracks.positions.data());
    done += s.num_frames;
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(double(done), benchmark::Counter::kIsRate);
  std::filesystem::remove(path);
}
BENCHMARK(BM_TrackMarkers720pMjpgFile)->Unit(benchmark::kMillisecond)
    ->UseRealTime()->MeasureProcessCPUTime();

// Markerless on the real clip: Arg = redetect interval (1: detector on
// every frame; 5: every 5th frame while the face is followed).
void BM_MarkerlessMegamind(benchmark::State& state) {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
  const std::filesystem::path data =
      env && *env ? env : EXCLONE_SHARED_DATA_DEFAULT;
  const auto path = data / "video" / "Megamind.avi";
  if (!exclone::MarkerlessAvailable() || !std::filesystem::exists(path)) {
    state.SkipWithError("needs dlib and ../shared/data/video/Megamind.avi");
    return;
  }
  exclone::FaceTrackerOptions o;
  o.redetect_interval = static_cast<int>(state.range(0));
  o.max_frames = 120;
  std::int64_t done = 0;
  for (auto _ : state) {
    exclone::FaceTrackingSummary s;
    const auto lm = exclone::TrackFaceLandmarksInVideo(path, o, {}, &s);
    benchmark::DoNotOptimize(lm.positions.data());
    done += s.num_frames;
    state.counters["frames_with_face"] = s.frames_with_face;
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(double(done), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MarkerlessMegamind)->Arg(1)->Arg(5)->Iterations(1)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
