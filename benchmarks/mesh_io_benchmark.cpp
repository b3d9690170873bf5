// Mesh and animation I/O speed: the ICT neutral OBJ (11,248 vertices,
// 11,144 quads, 1 MB of text), one ICT blendshape file (positions only),
// the whole 55-file blendshape folder, and a PC2 round trip of an
// ICT-sized animation.
//
//   build/benchmarks/mesh_io_benchmark --benchmark_format=json
#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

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

const fs::path kNeutral = SharedData("faces/ict_facekit/neutral.obj");
const fs::path kExpressions = SharedData("faces/ict_facekit/expressions");

void BM_ReadIctNeutralObj(benchmark::State& state) {
  if (!fs::exists(kNeutral)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  for (auto _ : state) {
    Mesh mesh = ReadObj(kNeutral);
    benchmark::DoNotOptimize(mesh.positions.data());
  }
  state.SetBytesProcessed(state.iterations() *
                          static_cast<int64_t>(fs::file_size(kNeutral)));
}
BENCHMARK(BM_ReadIctNeutralObj)->Unit(benchmark::kMillisecond);

// The topology part of BM_ReadIctNeutralObj (adjacency, edges, boundary
// bookkeeping built by MeshTopology), so the parse time is the difference.
void BM_BuildIctNeutralTopology(benchmark::State& state) {
  if (!fs::exists(kNeutral)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  const Mesh mesh = ReadObj(kNeutral);
  std::vector<int> offsets{0};
  std::vector<int> indices;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (const int v : mesh.topology.FaceVertices(FaceId(f))) {
      indices.push_back(v);
    }
    offsets.push_back(static_cast<int>(indices.size()));
  }
  for (auto _ : state) {
    MeshTopology topology(mesh.num_vertices(), offsets, indices);
    benchmark::DoNotOptimize(topology.edges().data());
  }
}
BENCHMARK(BM_BuildIctNeutralTopology)->Unit(benchmark::kMillisecond);

void BM_ReadIctExpressionPositions(benchmark::State& state) {
  const fs::path file = kExpressions / "jawOpen.obj";
  if (!fs::exists(file)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  for (auto _ : state) {
    Vertices v = ReadObjPositions(file, 11248);
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_ReadIctExpressionPositions)->Unit(benchmark::kMillisecond);

void BM_ReadIctBlendshapeFolder(benchmark::State& state) {
  if (!fs::exists(kNeutral)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  const Mesh neutral = ReadObj(kNeutral);
  for (auto _ : state) {
    BlendshapeSet set = ReadBlendshapeFolder(kExpressions, neutral.positions);
    benchmark::DoNotOptimize(set.deltas.data());
  }
}
BENCHMARK(BM_ReadIctBlendshapeFolder)->Unit(benchmark::kMillisecond);

// Writes and reads back state.range(0) frames of 11,248 vertices (about
// 135 kB per frame) through the file system's temporary folder.
void BM_Pc2RoundTrip(benchmark::State& state) {
  const int frames = static_cast<int>(state.range(0));
  Animation animation;
  animation.Resize(frames, 11248);
  animation.frames.setRandom();
  const fs::path path =
      fs::temp_directory_path() / "exclone_mesh_io_benchmark.pc2";
  for (auto _ : state) {
    WritePc2(path, animation);
    Animation back = ReadPc2(path);
    benchmark::DoNotOptimize(back.frames.data());
  }
  state.SetBytesProcessed(state.iterations() * 2 *
                          static_cast<int64_t>(fs::file_size(path)));
  fs::remove(path);
}
BENCHMARK(BM_Pc2RoundTrip)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_WriteIctNeutralObj(benchmark::State& state) {
  if (!fs::exists(kNeutral)) {
    state.SkipWithError("shared data absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  const Mesh neutral = ReadObj(kNeutral);
  const fs::path path =
      fs::temp_directory_path() / "exclone_mesh_io_benchmark.obj";
  for (auto _ : state) WriteObj(path, neutral);
  fs::remove(path);
}
BENCHMARK(BM_WriteIctNeutralObj)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace exclone

BENCHMARK_MAIN();
