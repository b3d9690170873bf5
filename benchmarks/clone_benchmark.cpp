// Clone operator speed (issue 3): build time for ICT → targets of growing
// size (the remeshed identity_sample target, subdivided 1→4 once and twice),
// apply speed (frames/s, effective GB/s) next to a STREAM-style triad over
// the same number of bytes. Needs ../shared/data (skips without it).
//
//   clone_benchmark --benchmark_format=json   ($EXCLONE_SHARED_DATA or the
//   configured EXCLONE_SHARED_DATA folder)
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <filesystem>
#include <map>
#include <memory>

#include "exclone/clone/clone_operator.h"
#include "exclone/core/mesh_io.h"

#include <nlohmann/json.hpp>

namespace {

using namespace exclone;
namespace fs = std::filesystem;

fs::path DataDir() {
  if (const char* env = std::getenv("EXCLONE_SHARED_DATA")) return env;
  return EXCLONE_SHARED_DATA_DEFAULT;
}

// Midpoint subdivision: every triangle into four (vertices stay on the
// piecewise-linear surface, so the landmarks snap the same).
Mesh Subdivide(const Mesh& m) {
  const Triangles& t = m.topology.triangles();
  std::map<std::pair<int, int>, int> mid;
  std::vector<Vec3> p;
  for (int i = 0; i < m.num_vertices(); ++i) p.push_back(m.positions.row(i).transpose());
  auto midpoint = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    p.push_back(0.5 * (p[a] + p[b]));
    return mid[key] = static_cast<int>(p.size()) - 1;
  };
  Triangles out(4 * t.rows(), 3);
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    const int a = t(i, 0), b = t(i, 1), c = t(i, 2);
    const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.row(4 * i) << a, ab, ca;
    out.row(4 * i + 1) << ab, b, bc;
    out.row(4 * i + 2) << ca, bc, c;
    out.row(4 * i + 3) << ab, bc, ca;
  }
  Mesh s;
  s.positions.resize(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) s.positions.row(i) = p[i].transpose();
  s.topology = MeshTopology::FromTriangles(static_cast<int>(p.size()), out);
  return s;
}

struct Setup {
  Mesh source;
  clone::LandmarkSet source_landmarks;
  std::vector<Mesh> targets;  // 0, 1, 2 subdivisions
  std::vector<clone::LandmarkSet> target_landmarks;
  std::vector<std::unique_ptr<clone::CloneOperator>> ops;
  bool ok = false;
};

Setup& Get() {
  static Setup s = [] {
    Setup s;
    const fs::path d = DataDir();
    if (!fs::exists(d / "faces/ict_facekit/neutral.obj")) return s;
    s.source = ReadObj(d / "faces/ict_facekit/neutral.obj");
    Mesh t = ReadObj(d / "bench/ict_remeshed/identity_sample/target.obj");
    for (int k = 0; k < 3; ++k) {
      s.targets.push_back(t);
      t = Subdivide(t);
    }
    s.ok = true;
    return s;
  }();
  return s;
}

// The 68 Multi-PIE vertices + mouth corners of ICT's regions file; on the
// source as vertex ids, on a target as the identity's positions at the same
// ids, snapped onto the target (read at run time: data stays in shared/).
std::vector<std::pair<std::string, int>> IctLandmarkIds() {
  std::ifstream in(DataDir() / "faces/ict_facekit/regions_and_landmarks.txt");
  std::vector<std::pair<std::string, int>> out;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    int v;
    if (key == "landmarks_multipie68") {
      for (int i = 0; ss >> v; ++i) out.push_back({"mp68_" + std::to_string(i), v});
    } else if (key == "mouth_corner_right_subject" && ss >> v) {
      out.push_back({"mouth_corner_right", v});
    } else if (key == "mouth_corner_left_subject" && ss >> v) {
      out.push_back({"mouth_corner_left", v});
    }
  }
  return out;
}

clone::LandmarkSet Landmarks(const Mesh& mesh, const std::string& which) {
  static const Vertices identity =
      ReadObjPositions(DataDir() / "faces/ict_facekit/identities/identity_sample.obj");
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [name, v] : IctLandmarkIds()) {
    if (which == "source") {
      list.push_back({{"name", name}, {"vertex", v}});
    } else {
      list.push_back({{"name", name},
                      {"position", {identity(v, 0), identity(v, 1), identity(v, 2)}}});
    }
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  return clone::ParseLandmarks(doc.dump(), which, mesh);
}

clone::CloneOptions Options() {
  clone::CloneOptions o;
  o.morph.affine = true;
  return o;
}

void BM_CloneBuild(benchmark::State& state) {
  Setup& s = Get();
  if (!s.ok) {
    state.SkipWithError("../shared/data is absent");
    return;
  }
  const Mesh& target = s.targets[state.range(0)];
  const auto sl = Landmarks(s.source, "source");
  const auto tl = Landmarks(target, "target");
  clone::CloneSummary summary;
  for (auto _ : state) {
    auto op = clone::CloneOperator::Build(s.source, sl, target, tl, Options(), &summary);
    benchmark::DoNotOptimize(op.matrix().nonZeros());
  }
  state.counters["target_vertices"] = target.num_vertices();
  state.counters["source_vertices"] = s.source.num_vertices();
  state.counters["seconds_validation"] = summary.seconds_validation;
  state.counters["seconds_morph"] = summary.seconds_morph;
  state.counters["seconds_projection"] = summary.seconds_projection;
  state.counters["seconds_lips"] = summary.seconds_lips;
  state.counters["seconds_reverse"] = summary.seconds_reverse;
  state.counters["seconds_adjustment"] = summary.seconds_adjustment;
  state.counters["seconds_assembly"] = summary.seconds_assembly;
}
BENCHMARK(BM_CloneBuild)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

// Bytes one apply moves: the CSR values and column indices, the row
// offsets, the source vector once and the target vector written.
double ApplyBytes(const clone::CloneOperator::Matrix& m) {
  return static_cast<double>(m.nonZeros()) * (sizeof(float) + sizeof(int)) +
         static_cast<double>(m.rows() + 1) * sizeof(int) +
         static_cast<double>(m.cols() + m.rows()) * sizeof(float);
}

const clone::CloneOperator& Op(int k) {
  Setup& s = Get();
  if (s.ops.empty()) s.ops.resize(3);
  if (!s.ops[k]) {
    s.ops[k] = std::make_unique<clone::CloneOperator>(clone::CloneOperator::Build(
        s.source, Landmarks(s.source, "source"), s.targets[k],
        Landmarks(s.targets[k], "target"), Options()));
  }
  return *s.ops[k];
}

void BM_CloneApply(benchmark::State& state) {
  if (!Get().ok) {
    state.SkipWithError("../shared/data is absent");
    return;
  }
  const clone::CloneOperator& op = Op(static_cast<int>(state.range(0)));
  std::vector<float> x(op.matrix().cols(), 0.01f), y(op.matrix().rows());
  for (auto _ : state) {
    op.Apply(x.data(), y.data());
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  const double bytes = ApplyBytes(op.matrix());
  state.counters["target_vertices"] = op.num_target_vertices();
  state.counters["nonzeros"] = static_cast<double>(op.matrix().nonZeros());
  state.counters["bytes_per_frame"] = bytes;
  state.counters["frames_per_second"] =
      benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GB_per_second"] = benchmark::Counter(
      bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CloneApply)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond)->UseRealTime();

// STREAM triad a = b + s·c over the same number of bytes as the apply.
void BM_StreamTriad(benchmark::State& state) {
  if (!Get().ok) {
    state.SkipWithError("../shared/data is absent");
    return;
  }
  const double bytes = ApplyBytes(Op(static_cast<int>(state.range(0))).matrix());
  const std::size_t n = static_cast<std::size_t>(bytes / (3 * sizeof(float)));
  std::vector<float> a(n), b(n, 1.0f), c(n, 2.0f);
  const float s = 0.5f;
  for (auto _ : state) {
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  }
  state.counters["bytes_per_pass"] = 3.0 * n * sizeof(float);
  state.counters["GB_per_second"] = benchmark::Counter(
      3.0 * n * sizeof(float) * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_StreamTriad)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
