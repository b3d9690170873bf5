// Viewer playback with live cloning (issue 8: a ~100k-vertex target,
// target >= 30 frames/s under Xvfb with Mesa llvmpipe).
//
// The scene is built exactly as `exclone view --operator` builds it
// (BuildViewScene): source = the ICT neutral (11,248 vertices) animated by 4
// of its blendshapes (60 frames, written as PC2); target = the remeshed ICT
// identity (bench/ict_remeshed, 7,519 vertices) midpoint-subdivided twice
// (119,368 vertices, 238,096 triangles); the clone operator is built once
// with the ICT Multi-PIE landmarks (CloneOperator::Build, ~6 s, cached in
// the temp folder) and loaded from its file. Every shown frame applies it
// to the source frame (live cloning), updates VTK and renders both views.
//
// Counters (per frame): fps (wall clock), cpu_ms (process CPU: every thread,
// llvmpipe's included), and the stages: positions (animation + live clone),
// update (VTK points, normals, overlays), render (Render + glFinish), each
// *_cpu_ms and *_wall_ms; load1 = the 1-minute load average at the end.
// On a loaded machine wall fps is bounded by the share of the cores we get;
// cpu_ms is what a frame costs.
//
//   xvfb-run -a -s "-screen 0 1600x1200x24"
//     build/release/benchmarks/viewer_playback_benchmark
//     --benchmark_format=json --benchmark_out=playback.json
#include "exclone/clone/clone_operator.h"
#include "exclone/clone/landmarks.h"
#include "exclone/core/geometry.h"
#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"
#include "exclone/viewer/viewer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "ict_facts.h"
#include "view_scene.h"
#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

namespace exclone {
namespace {
namespace fs = std::filesystem;

fs::path SharedData(const std::string& relative) {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
  const fs::path dir =
      env && *env ? fs::path(env) : fs::path(EXCLONE_SHARED_DATA_DEFAULT);
  return dir / relative;
}

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// ICT's 68 Multi-PIE landmarks + mouth corners: vertex ids on the source;
// on the target the identity's positions at those ids, snapped onto it.
clone::LandmarkSet IctLandmarks(const Mesh& mesh, bool source) {
  static const Vertices identity = ReadObjPositions(
      SharedData("faces/ict_facekit/identities/identity_sample.obj"));
  nlohmann::json list = nlohmann::json::array();
  std::vector<int> ids;
  std::vector<std::string> names;
  test::ReadIctFacts(SharedData("faces/ict_facekit/regions_and_landmarks.txt"))
      .HandLandmarks(&ids, &names);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const int v = ids[i];
    if (source) {
      list.push_back({{"name", names[i]}, {"vertex", v}});
    } else {
      list.push_back(
          {{"name", names[i]},
           {"position", {identity(v, 0), identity(v, 1), identity(v, 2)}}});
    }
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  return clone::ParseLandmarks(doc.dump(), source ? "source" : "target", mesh);
}

struct Fixture {
  cli::ViewSceneOptions inputs;
  int target_vertices = 0;
  int target_triangles = 0;
  std::string error;
};

// Writes the inputs of `exclone view --operator` once per temp folder.
const Fixture& GetFixture() {
  static std::unique_ptr<Fixture> cache;
  if (cache) return *cache;
  cache = std::make_unique<Fixture>();
  Fixture& fx = *cache;
  const fs::path neutral_path = SharedData("faces/ict_facekit/neutral.obj");
  const fs::path target_path =
      SharedData("bench/ict_remeshed/identity_sample/target.obj");
  if (!fs::exists(neutral_path) || !fs::exists(target_path)) {
    fx.error = "shared data absent (set EXCLONE_SHARED_DATA)";
    return fx;
  }
  const fs::path dir = fs::temp_directory_path() / "exclone_viewer_benchmark";
  fs::create_directories(dir);
  const Mesh source = ReadMesh(neutral_path);
  const fs::path target_file = dir / "target_119k.obj";
  const fs::path op_file = dir / "ict_to_target_119k.op";
  const fs::path anim_file = dir / "source.pc2";
  if (!fs::exists(target_file) || !fs::exists(op_file)) {
    const Mesh target = SubdivideMidpoint(SubdivideMidpoint(ReadMesh(target_path)));
    clone::CloneOptions options;
    options.morph.affine = true;
    const clone::CloneOperator op =
        clone::CloneOperator::Build(source, IctLandmarks(source, true), target,
                                    IctLandmarks(target, false), options);
    WriteObj(target_file, target);
    op.Save(op_file);
  }
  if (!fs::exists(anim_file)) {
    Animation animation;
    animation.frame_rate = 30;
    const int kFrames = 60;
    animation.frames.resize(kFrames, 3 * source.num_vertices());
    std::vector<Vertices> deltas;
    for (const char* name :
         {"jawOpen", "mouthSmile_L", "mouthSmile_R", "browInnerUp_L"}) {
      deltas.push_back(
          ReadObjPositions(
              SharedData(std::string("faces/ict_facekit/expressions/") + name +
                         ".obj"),
              source.num_vertices()) -
          source.positions);
    }
    for (int f = 0; f < kFrames; ++f) {
      Vertices p = source.positions;
      for (std::size_t k = 0; k < deltas.size(); ++k) {
        const double w =
            0.5 - 0.5 * std::cos(2 * M_PI * (f + 7.0 * k) / kFrames);
        p += w * deltas[k];
      }
      animation.SetFrame(f, p);
    }
    WritePc2(anim_file, animation);
  }
  fx.inputs.files.source = neutral_path;
  fx.inputs.files.source_animation = anim_file;
  fx.inputs.files.target = target_file;
  fx.inputs.operator_path = op_file;
  const cli::ViewScene probe = cli::BuildViewScene(fx.inputs);
  fx.target_vertices = probe.scene.meshes[cli::kTargetMesh].num_vertices();
  fx.target_triangles =
      probe.scene.meshes[cli::kTargetMesh].topology.num_triangles();
  return fx;
}

// Args: window width, height, deformed-source third view (0/1), normals
// (0: rest normals kept, 1: recomputed per frame), backface culling (0/1:
// fewer fragments, but the background shows through the mouth and eyes),
// playback level of detail (ViewerOptions::playback_lod_vertices; 0: every
// vertex drawn). The live clone always computes all target vertices.
void BM_PlaybackLiveClone(benchmark::State& state) {
  std::string why;
  if (!viewer::DisplayAvailable(&why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  const Fixture& fx = GetFixture();
  if (!fx.error.empty()) {
    state.SkipWithError(fx.error.c_str());
    return;
  }
  cli::ViewScene setup = cli::BuildViewScene(fx.inputs);
  if (state.range(2) == 0) {
    // Only source and target (the deformed source is a third 11k mesh).
    setup.scene.meshes.resize(2);
    setup.scene.view_titles.resize(2);
  }
  viewer::ViewerOptions options;
  options.width = static_cast<int>(state.range(0));
  options.height = static_cast<int>(state.range(1));
  options.start_playing = false;
  options.offscreen = true;
  options.recompute_normals = state.range(3) != 0;
  options.playback_lod_vertices = static_cast<int>(state.range(5));
  for (auto& m : setup.scene.meshes) m.cull_backfaces = state.range(4) != 0;
  const int frames = setup.scene.num_frames();
  viewer::Viewer view(std::move(setup.scene), options);
  view.PlayFrame(0);
  view.PlayFrame(1);  // first uploads done
  const viewer::FrameStageTimes before = view.summary().times;
  int frame = 1;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    frame = (frame + 1) % frames;
    view.PlayFrame(frame);  // live clone + VTK update + render + glFinish
  }
  const double n = static_cast<double>(
      std::max<benchmark::IterationCount>(1, state.iterations()));
  const viewer::FrameStageTimes& t = view.summary().times;
  state.counters["cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu_start) / n;
  state.counters["positions_cpu_ms"] =
      (t.positions_cpu_ms - before.positions_cpu_ms) / n;
  state.counters["positions_wall_ms"] =
      (t.positions_wall_ms - before.positions_wall_ms) / n;
  state.counters["update_cpu_ms"] =
      (t.update_cpu_ms - before.update_cpu_ms) / n;
  state.counters["update_wall_ms"] =
      (t.update_wall_ms - before.update_wall_ms) / n;
  state.counters["render_cpu_ms"] =
      (t.render_cpu_ms - before.render_cpu_ms) / n;
  state.counters["render_wall_ms"] =
      (t.render_wall_ms - before.render_wall_ms) / n;
  state.counters["fps"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["target_vertices"] = fx.target_vertices;
  state.counters["target_triangles"] = fx.target_triangles;
  state.counters["drawn_target_vertices"] =
      view.PlaybackVertices(cli::kTargetMesh);
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) > 0) state.counters["load1"] = load[0];
}

// The live clone alone (LiveCloneMapper: the sparse product and the copies
// around it), no rendering.
void BM_LiveCloneMapper(benchmark::State& state) {
  const Fixture& fx = GetFixture();
  if (!fx.error.empty()) {
    state.SkipWithError(fx.error.c_str());
    return;
  }
  const cli::ViewScene setup = cli::BuildViewScene(fx.inputs);
  const viewer::SceneMesh& source = setup.scene.meshes[cli::kSourceMesh];
  const viewer::FrameMapper& live = setup.scene.meshes[cli::kTargetMesh].derive;
  int f = 0;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    const Vertices src = source.animation->Frame(f++ % 60);
    Vertices out = live(src);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["cpu_ms"] =
      1e3 * (ProcessCpuSeconds() - cpu_start) /
      static_cast<double>(
          std::max<benchmark::IterationCount>(1, state.iterations()));
  state.counters["fps"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_PlaybackLiveClone)
    ->ArgNames({"w", "h", "deformed", "normals", "cull", "lod"})
    // Full detail: what session 1 measured, and its variants.
    ->Args({1280, 720, 1, 1, 0, 0})
    ->Args({1280, 720, 0, 1, 0, 0})
    ->Args({1280, 720, 0, 0, 0, 0})
    ->Args({1280, 720, 0, 0, 1, 0})
    ->Args({640, 360, 0, 0, 1, 0})
    // The playback level of detail (the viewer's default is 40000).
    ->Args({1280, 720, 1, 1, 0, 40000})  // `exclone view --clone` defaults
    ->Args({1280, 720, 0, 1, 0, 40000})
    ->Args({1280, 720, 0, 1, 0, 20000})
    ->Args({1280, 720, 0, 1, 1, 20000})
    ->Args({960, 540, 1, 1, 0, 40000})
    ->Args({640, 360, 1, 1, 1, 40000})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0)
    ->UseRealTime();
BENCHMARK(BM_LiveCloneMapper)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace exclone

BENCHMARK_MAIN();
