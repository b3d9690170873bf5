// glb export of an ICT-sized dense animation (11,248 vertices, 300 frames
// at 30 fps) driven by the 55 ICT blendshapes with smooth weight curves,
// optionally plus per-vertex capture jitter: time, file size, number of
// PCA morph targets K and the measured max/RMS per-vertex error (cm).
//
//   build/benchmarks/interchange_benchmark --benchmark_format=json
#include "exclone/controls/mixing.h"
#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"
#include "exclone/interchange/gltf_export.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

#include <benchmark/benchmark.h>

namespace exclone {
namespace {
namespace fs = std::filesystem;

fs::path SharedData(const std::string& relative) {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
  const fs::path dir =
      env && *env ? fs::path(env) : fs::path(EXCLONE_SHARED_DATA_DEFAULT);
  return dir / relative;
}

// state.range(0): jitter standard deviation in 1e-4 cm (0 or e.g. 20).
void BM_ExportIctDenseGlb(benchmark::State& state) {
  const fs::path neutral_path = SharedData("faces/ict_facekit/neutral.obj");
  if (!fs::exists(neutral_path)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  interchange::GlbContent content;
  content.neutral = ReadObj(neutral_path);
  const BlendshapeSet shapes = ReadBlendshapeFolder(
      SharedData("faces/ict_facekit/expressions"), content.neutral.positions);
  const int frames = 300;
  Eigen::MatrixXd w(frames, shapes.size());
  for (int t = 0; t < frames; ++t)
    for (int i = 0; i < shapes.size(); ++i)
      w(t, i) = 0.5 + 0.5 * std::sin(2 * M_PI * t / (40.0 + 5.0 * i) + i);
  content.dense =
      controls::AnimateBlendshapes(content.neutral.positions, shapes, w, 30.0);
  const double sigma = state.range(0) * 1e-4;
  if (sigma > 0) {
    std::mt19937 rng(1);
    std::normal_distribution<float> g(0.0f, float(sigma));
    for (Eigen::Index i = 0; i < content.dense.frames.size(); ++i)
      content.dense.frames.data()[i] += g(rng);
  }
  const fs::path out = fs::temp_directory_path() / "exclone_bench_dense.glb";
  interchange::GlbExportSummary s;
  for (auto _ : state) s = interchange::WriteGlb(out, content);
  state.counters["bytes"] = double(s.file_bytes);
  state.counters["K"] = s.num_dense_targets;
  state.counters["max_error_cm"] = s.dense_max_error;
  state.counters["rms_error_cm"] = s.dense_rms_error;
  state.counters["met_tolerance"] = s.dense_met_tolerance;
  fs::remove(out);
}
BENCHMARK(BM_ExportIctDenseGlb)
    ->Arg(0)
    ->Arg(20)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace
}  // namespace exclone

BENCHMARK_MAIN();
