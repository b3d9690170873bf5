// exclone video-eval: tracking and solve accuracy against a synthetic
// recording's truth (video_eval.h).
#include "video_eval.h"

#include "exclone/capture/recording_io.h"
#include "exclone/capture_video/marker_tracking.h"
#include "exclone/core/errors.h"
#include "exclone/core/mesh_io.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include "cli_support.h"
#include "command_registry.h"

namespace exclone::cli {

TrackError CompareTracks(const MarkerSequence& measured,
                         const MarkerSequence& truth,
                         int dims) {
  TrackError e;
  std::vector<double> d;
  const int nf = std::min(measured.num_frames(), truth.num_frames());
  for (int m = 0; m < measured.num_markers(); ++m) {
    const auto t = truth.FindMarker(measured.labels[m]);
    if (!t) continue;
    ++e.labels;
    for (int f = 0; f < nf; ++f) {
      if (!measured.IsValid(f, MarkerId(m)) || !truth.IsValid(f, *t)) continue;
      const Vec3 a = measured.Position(f, MarkerId(m));
      const Vec3 b = truth.Position(f, *t);
      const Vec3 diff = a - b;
      d.push_back(dims == 2 ? diff.head<2>().norm() : diff.norm());
    }
  }
  e.samples = static_cast<std::int64_t>(d.size());
  if (d.empty()) return e;
  double s = 0;
  for (double x : d) s += x * x;
  e.rms = std::sqrt(s / d.size());
  std::sort(d.begin(), d.end());
  e.median = d[d.size() / 2];
  e.p95 = d[std::min(d.size() - 1, d.size() * 95 / 100)];
  e.max = d.back();
  return e;
}

double DenseRelativeError(const Animation& solved,
                          const Animation& truth,
                          const Vertices& rest,
                          double min_motion) {
  const int nv = static_cast<int>(rest.rows());
  if (solved.num_vertices() != nv || truth.num_vertices() != nv) {
    throw InvalidInputError("dense error: vertex counts differ (" +
                            std::to_string(solved.num_vertices()) + ", " +
                            std::to_string(truth.num_vertices()) + ", " +
                            std::to_string(nv) + ")");
  }
  const int nf = std::min(solved.num_frames(), truth.num_frames());
  std::vector<char> moving(nv, 0);
  for (int f = 0; f < nf; ++f) {
    const Vertices t = truth.Frame(f);
    for (int v = 0; v < nv; ++v) {
      if ((t.row(v) - rest.row(v)).norm() > min_motion) moving[v] = 1;
    }
  }
  double err2 = 0, mot2 = 0;
  for (int f = 0; f < nf; ++f) {
    const Vertices t = truth.Frame(f);
    const Vertices s = solved.Frame(f);
    for (int v = 0; v < nv; ++v) {
      if (!moving[v]) continue;
      err2 += (s.row(v) - t.row(v)).squaredNorm();
      mot2 += (t.row(v) - rest.row(v)).squaredNorm();
    }
  }
  return mot2 > 0 ? std::sqrt(err2 / mot2) : 0.0;
}

namespace {

MarkerSequence ReadAny(const std::string& path) {
  if (path.size() > 4 && path.substr(path.size() - 4) == ".csv") {
    // 2D tracks CSV (frame,time,<l>_u,<l>_v) first, else capture's CSV.
    try {
      return ReadTracksCsv(path);
    } catch (const IoError&) {
    }
  }
  return capture::ReadRecording(path).sequence;
}

int RunVideoEval(int argc, char** argv) {
  CLI::App app(
      "Accuracy against a synthetic recording's truth: tracks (2D px or 3D "
      "mm) and dense animations (RMS vertex error / RMS motion)");
  std::string tracks, truth, animation, truth_animation, rest;
  int dims = 2;
  app.add_option("--tracks", tracks, "measured tracks (.csv 2D, .c3d 3D)");
  app.add_option("--truth", truth, "truth tracks (same labels)");
  app.add_option("--dims", dims, "2 (pixels) or 3 (mm)")->capture_default_str();
  app.add_option("--animation", animation, "solved PC2");
  app.add_option("--truth-animation", truth_animation, "truth PC2");
  app.add_option("--rest", rest, "neutral mesh of both PC2s");
  if (int rc = Parse(app, argc, argv); rc >= 0) return rc;
  if (!tracks.empty()) {
    const TrackError e = CompareTracks(ReadAny(tracks), ReadAny(truth), dims);
    std::cout << "tracks: " << e.labels << " labels, " << e.samples
              << " samples; error RMS " << e.rms << ", median " << e.median
              << ", p95 " << e.p95 << ", max " << e.max
              << (dims == 2 ? " px" : " mm") << "\n";
  }
  if (!animation.empty()) {
    const double e = DenseRelativeError(
        ReadPc2(animation), ReadPc2(truth_animation), ReadMesh(rest).positions);
    std::cout << "dense: RMS vertex error / RMS motion = " << 100 * e << " %\n";
  }
  return 0;
}

EXCLONE_REGISTER_COMMAND("video-eval",
                         "accuracy of tracks and solves against synthetic "
                         "truth",
                         RunVideoEval);

}  // namespace
}  // namespace exclone::cli
