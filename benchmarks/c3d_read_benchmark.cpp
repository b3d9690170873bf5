// Read throughput of the C3D reader: the whole file parsed into a
// MarkerSequence with its analog data, from a file in the page cache
// (ReadC3d) and from bytes already in memory (ParseC3d). Counters: bytes/s
// (file bytes) and frames/s. Skips (with a message) when ../shared/data is
// absent. Run:
//   build/benchmarks/c3d_read_benchmark --benchmark_format=json
#include "exclone/capture/c3d.h"
#include "exclone/core/atomic_file.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

namespace {

namespace fs = std::filesystem;

fs::path MocapFile(const std::string& relative) {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
#ifdef EXCLONE_SHARED_DATA_DEFAULT
  const fs::path fallback = EXCLONE_SHARED_DATA_DEFAULT;
#else
  const fs::path fallback = "../shared/data";
#endif
  const fs::path dir = env && *env ? fs::path(env) : fallback;
  return dir / "mocap" / relative;
}

const char* const kFiles[] = {
    "c3d/c3dorg_sample29/Facial-Sing.c3d",
    "c3d/ezc3d_testFiles/Vicon.c3d",
    "c3d/ezc3d_testFiles/Qualisys.c3d",
    "c3d/c3dorg_sample01/Eb015pi.c3d",
};

void ReportCounters(benchmark::State& state,
                    std::size_t bytes,
                    std::int64_t frames) {
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(bytes));
  state.counters["frames_per_second"] =
      benchmark::Counter(static_cast<double>(frames) * state.iterations(),
                         benchmark::Counter::kIsRate);
  state.counters["MB_per_second"] =
      benchmark::Counter(static_cast<double>(bytes) * state.iterations() / 1e6,
                         benchmark::Counter::kIsRate);
}

void BM_ReadC3dFile(benchmark::State& state, const char* relative) {
  const fs::path path = MocapFile(relative);
  if (!fs::exists(path)) {
    state.SkipWithError(("shared data absent: " + path.string()).c_str());
    return;
  }
  const std::size_t bytes = fs::file_size(path);
  std::int64_t frames = 0;
  for (auto _ : state) {
    exclone::capture::C3dRecording rec = exclone::capture::ReadC3d(path);
    frames = rec.sequence.num_frames();
    benchmark::DoNotOptimize(rec.sequence.positions.data());
    benchmark::DoNotOptimize(rec.sequence.analog.samples.data());
  }
  ReportCounters(state, bytes, frames);
}

void BM_ParseC3dMemory(benchmark::State& state, const char* relative) {
  const fs::path path = MocapFile(relative);
  if (!fs::exists(path)) {
    state.SkipWithError(("shared data absent: " + path.string()).c_str());
    return;
  }
  const std::string bytes = exclone::ReadFileToString(path);
  std::int64_t frames = 0;
  for (auto _ : state) {
    exclone::capture::C3dRecording rec = exclone::capture::ParseC3d(
        reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(),
        path.string());
    frames = rec.sequence.num_frames();
    benchmark::DoNotOptimize(rec.sequence.positions.data());
    benchmark::DoNotOptimize(rec.sequence.analog.samples.data());
  }
  ReportCounters(state, bytes.size(), frames);
}

struct Register {
  Register() {
    for (const char* f : kFiles) {
      const std::string name = fs::path(f).filename().string();
      benchmark::RegisterBenchmark(("ReadC3dFile/" + name).c_str(),
                                   BM_ReadC3dFile, f)
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark(("ParseC3dMemory/" + name).c_str(),
                                   BM_ParseC3dMemory, f)
          ->Unit(benchmark::kMicrosecond);
    }
  }
} register_benchmarks;

}  // namespace

BENCHMARK_MAIN();
