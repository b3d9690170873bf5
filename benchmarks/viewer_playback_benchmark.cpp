// Viewer playback speed with live cloning (issue 8: a 100k-vertex target,
// target >= 30 frames/s under Xvfb with Mesa llvmpipe).
//
// Source: the ICT neutral (11,248 vertices) animated by 4 of its blendshapes
// (60 precomputed frames). Target: the remeshed ICT identity
// (bench/ict_remeshed, 7,519 vertices) midpoint-subdivided twice, ~119k
// vertices / ~238k triangles. Live cloning stand-in: every target vertex is
// bound to its closest point on the source (barycentric), and a target frame
// is target_rest + A_v · (interpolated source displacement) with a per-vertex
// 3×3 A_v — the per-frame work of the paper's motion transfer (§2.2: the
// displacement of the corresponding source point, rotated and scaled per
// vertex). The real clone operator plugs into the same FrameMapper.
//
//   xvfb-run -a -s "-screen 0 1600x1200x24"
//       build/benchmarks/viewer_playback_benchmark --benchmark_format=json
#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "exclone/core/aabb_tree.h"
#include "exclone/core/animation.h"
#include "exclone/core/mesh_io.h"
#include "exclone/viewer/viewer.h"

namespace exclone {
namespace {
namespace fs = std::filesystem;

fs::path SharedData(const std::string& relative) {
  const char* env = std::getenv("EXCLONE_SHARED_DATA");
  const fs::path dir = env && *env ? fs::path(env)
                                   : fs::path(EXCLONE_SHARED_DATA_DEFAULT);
  return dir / relative;
}

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// One 1→4 midpoint subdivision of a triangle mesh.
Mesh Subdivide(const Mesh& mesh) {
  const Triangles& tris = mesh.topology.triangles();
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Vec3> points;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    points.push_back(mesh.positions.row(v).transpose());
  }
  auto mid = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    points.push_back(0.5 * (points[a] + points[b]));
    const int id = static_cast<int>(points.size()) - 1;
    midpoint.emplace(key, id);
    return id;
  };
  Triangles out(4 * tris.rows(), 3);
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const int a = tris(t, 0), b = tris(t, 1), c = tris(t, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.row(4 * t) << a, ab, ca;
    out.row(4 * t + 1) << ab, b, bc;
    out.row(4 * t + 2) << ca, bc, c;
    out.row(4 * t + 3) << ab, bc, ca;
  }
  Mesh result;
  result.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    result.positions.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
  }
  result.topology =
      MeshTopology::FromTriangles(static_cast<int>(points.size()), out);
  return result;
}

struct Fixture {
  viewer::Scene scene;
  int target_vertices = 0;
  int target_triangles = 0;
  std::string error;
};

// Builds the scene once (binding 119k vertices takes a few seconds).
const Fixture& GetFixture(bool live) {
  static std::map<bool, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[live];
  if (slot) return *slot;
  slot = std::make_unique<Fixture>();
  Fixture& fx = *slot;
  const fs::path neutral_path = SharedData("faces/ict_facekit/neutral.obj");
  const fs::path target_path =
      SharedData("bench/ict_remeshed/identity_sample/target.obj");
  if (!fs::exists(neutral_path) || !fs::exists(target_path)) {
    fx.error = "shared data absent (set EXCLONE_SHARED_DATA)";
    return fx;
  }
  const Mesh source = ReadMesh(neutral_path);
  const Mesh target = Subdivide(Subdivide(ReadMesh(target_path)));
  fx.target_vertices = target.num_vertices();
  fx.target_triangles = target.topology.num_triangles();

  auto animation = std::make_shared<Animation>();
  const int kFrames = 60;
  animation->frames.resize(kFrames, 3 * source.num_vertices());
  std::vector<Vertices> deltas;
  for (const char* name : {"jawOpen", "mouthSmile_L", "mouthSmile_R",
                           "browInnerUp_L"}) {
    deltas.push_back(ReadObjPositions(
                         SharedData(std::string("faces/ict_facekit/expressions/") +
                                    name + ".obj"),
                         source.num_vertices()) -
                     source.positions);
  }
  for (int f = 0; f < kFrames; ++f) {
    Vertices p = source.positions;
    for (std::size_t k = 0; k < deltas.size(); ++k) {
      const double w = 0.5 - 0.5 * std::cos(2 * M_PI * (f + 7.0 * k) / kFrames);
      p += w * deltas[k];
    }
    for (int i = 0; i < 3 * source.num_vertices(); ++i) {
      animation->frames(f, i) = static_cast<float>(p.data()[i]);
    }
  }

  viewer::SceneMesh s;
  s.name = "source";
  s.topology = source.topology;
  s.rest_positions = source.positions;
  s.animation = animation;
  viewer::SceneMesh t;
  t.name = "target";
  t.topology = target.topology;
  t.rest_positions = target.positions;
  t.view = 1;
  if (live) {
    // Bind every target vertex to the closest source surface point.
    const AabbTree tree(source.topology, source.positions);
    const Triangles& stris = source.topology.triangles();
    const int nt = target.num_vertices();
    auto corners = std::make_shared<Eigen::Matrix<int, Eigen::Dynamic, 3,
                                                  Eigen::RowMajor>>(nt, 3);
    auto weights = std::make_shared<Vertices>(nt, 3);
    auto frames = std::make_shared<std::vector<Mat3>>(nt);
    for (int v = 0; v < nt; ++v) {
      const auto hit = tree.ClosestPoint(target.positions.row(v).transpose());
      corners->row(v) = stris.row(hit->triangle.value());
      weights->row(v) = hit->barycentric.transpose();
      // A per-vertex local scale/rotation (here a mild, vertex-dependent
      // scale so the 3×3 product is not the identity the compiler skips).
      (*frames)[v] = Mat3::Identity() * (1.0 + 1e-3 * (v % 7));
    }
    const Vertices source_rest = source.positions;
    const Vertices target_rest = target.positions;
    t.derived_from = 0;
    t.derive = [=](const Vertices& source_frame) {
      Vertices out(target_rest.rows(), 3);
      for (Eigen::Index v = 0; v < out.rows(); ++v) {
        Vec3 d = Vec3::Zero();
        for (int k = 0; k < 3; ++k) {
          const int c = (*corners)(v, k);
          d += (*weights)(v, k) *
               (source_frame.row(c) - source_rest.row(c)).transpose();
        }
        out.row(v) = target_rest.row(v) + ((*frames)[v] * d).transpose();
      }
      return out;
    };
  } else {
    // Pre-baked: the target's own animation (same motion, no mapping).
    auto baked = std::make_shared<Animation>();
    baked->frames.resize(kFrames, 3 * target.num_vertices());
    for (int f = 0; f < kFrames; ++f) {
      for (int i = 0; i < 3 * target.num_vertices(); ++i) {
        baked->frames(f, i) = static_cast<float>(target.positions.data()[i]) +
                              0.01f * std::sin(0.1f * f);
      }
    }
    t.animation = baked;
  }
  fx.scene.view_titles = {"source", "target"};
  fx.scene.meshes = {s, t};
  return fx;
}

void Playback(benchmark::State& state, bool live) {
  const int width = static_cast<int>(state.range(0));
  const int height = static_cast<int>(state.range(1));
  const bool cull = state.range(2) != 0;
  std::string why;
  if (!viewer::DisplayAvailable(&why)) {
    state.SkipWithError(why.c_str());
    return;
  }
  const Fixture& fx = GetFixture(live);
  if (!fx.error.empty()) {
    state.SkipWithError(fx.error.c_str());
    return;
  }
  viewer::ViewerOptions options;
  options.width = width;
  options.height = height;
  options.start_playing = false;
  viewer::Scene scene = fx.scene;
  for (auto& m : scene.meshes) m.cull_backfaces = cull;
  viewer::Viewer view(std::move(scene), options);
  view.ShowFrame(0);
  int frame = 0;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    frame = (frame + 1) % fx.scene.num_frames();
    view.ShowFrame(frame);  // geometry + live clone + render + glFinish
  }
  // CPU time of the whole process (our thread and llvmpipe's) per frame:
  // on a shared machine the wall-clock rate also counts time spent waiting
  // for a core, this does not.
  state.counters["process_cpu_ms_per_frame"] =
      1e3 * (ProcessCpuSeconds() - cpu_start) /
      static_cast<double>(std::max<benchmark::IterationCount>(1, state.iterations()));
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  state.counters["target_vertices"] = fx.target_vertices;
  state.counters["target_triangles"] = fx.target_triangles;
}

void BM_PlaybackLiveClone(benchmark::State& state) { Playback(state, true); }
void BM_PlaybackPrebaked(benchmark::State& state) { Playback(state, false); }

// The live mapping alone (no rendering).
void BM_LiveCloneMapping(benchmark::State& state) {
  const Fixture& fx = GetFixture(true);
  if (!fx.error.empty()) {
    state.SkipWithError(fx.error.c_str());
    return;
  }
  const auto frames = viewer::ScenePositions(fx.scene, 0);
  int f = 0;
  for (auto _ : state) {
    const Vertices src = fx.scene.meshes[0].animation->Frame(f++ % 60);
    Vertices out = fx.scene.meshes[1].derive(src);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["fps"] = benchmark::Counter(
      static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// Args: window width, height (1280×720 is the viewer's default), backface
// culling on/off.
BENCHMARK(BM_PlaybackLiveClone)
    ->Args({1280, 720, 0})
    ->Args({1280, 720, 1})
    ->Args({960, 540, 0})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(5.0)
    ->UseRealTime();
BENCHMARK(BM_PlaybackPrebaked)
    ->Args({1280, 720, 0})
    ->Args({960, 540, 0})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(5.0)
    ->UseRealTime();
BENCHMARK(BM_LiveCloneMapping)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace exclone

BENCHMARK_MAIN();
