// Per-frame marker fit speed (issue 6): ~40 markers on the 11k-vertex ICT
// face (../shared/data/faces/ict_facekit, or $EXCLONE_SHARED_DATA), or on a
// synthetic 11k-vertex face when the data is absent. One iteration = one
// SolveFrame (small solve + dense product); items/s = frames/s.
// BM_LayeredFrame: the blendshape layer (blendshape_fit.h) with all of the
// source's shapes (ICT: 55) on the ICT take's marker displacements (0.5 mm
// noise): weights, the thin shell on their residual, Σ w D + field.
//   solve_benchmark --benchmark_format=json
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>

#include <benchmark/benchmark.h>

#include "exclone/solve/blendshape_fit.h"
#include "exclone/solve/marker_fit.h"
#include "exclone/solve/marker_map.h"
#include "ict_take.h"
#include "synthetic_face.h"

namespace {

using namespace exclone;

struct Setup {
  Mesh mesh;
  std::vector<SurfacePoint> sites;
  std::string name;
  BlendshapeSet shapes;
  /// Head-frame (= source axes) marker displacements of a take made of
  /// the shapes (mm), one per frame.
  std::vector<Vertices> take;
};

const Setup& GetSetup() {
  static const Setup setup = [] {
    Setup s;
    const char* env = std::getenv("EXCLONE_SHARED_DATA");
    const std::filesystem::path data = env && *env ? env : "../shared/data";
    const auto ict = data / "faces/ict_facekit";
    if (std::filesystem::exists(ict / "neutral.obj")) {
      const test::IctFace face = test::LoadIctFace(ict);
      s.mesh = face.mesh;
      for (const auto& m : test::IctFaceMarkers(face)) {
        s.sites.push_back(solve::MarkerBinding::AtVertex(VertexId(m.vertex))
                              .AsSurfacePoint(face.mesh.topology));
      }
      s.name = "ict";
      s.shapes = face.shapes;
      const test::IctTake take = test::MakeIctTake(face);
      const auto markers = test::IctFaceMarkers(face);
      for (const Vertices& t : take.truth) {
        Vertices d(markers.size(), 3);
        for (std::size_t j = 0; j < markers.size(); ++j) {
          d.row(j) = 10.0 * (t.row(markers[j].vertex) -
                             face.mesh.positions.row(markers[j].vertex));
        }
        s.take.push_back(d);
      }
    } else {
      const test::SyntheticFace face = test::MakeSyntheticFace(0.15);
      const test::SyntheticTake take = test::MakeSyntheticTake(face);
      s.mesh = face.mesh;
      s.sites = take.sites;
      s.name = "synthetic";
      for (int e = 0; e < test::kNumSyntheticExpressions; ++e) {
        s.shapes.names.push_back("e" + std::to_string(e));
        s.shapes.deltas.push_back(test::ExpressionField(face, e));
      }
      for (int f = 0; f < static_cast<int>(take.truth.size()); ++f) {
        Vertices d(take.sites.size(), 3);
        for (std::size_t j = 0; j < take.sites.size(); ++j) {
          d.row(j) = 10.0 * (Evaluate(face.mesh.topology, take.truth[f], take.sites[j]) -
                             Evaluate(face.mesh.topology, face.mesh.positions, take.sites[j]))
                                .transpose();
        }
        s.take.push_back(d);
      }
    }
    return s;
  }();
  return setup;
}

// 256 frames of smooth displacements (mm) with 0.5 mm noise; with
// `outlier`, one marker per frame is 30 mm off so the robust (Ceres) path
// runs every frame.
std::vector<Vertices> Frames(int m, bool outlier) {
  std::mt19937 rng(42);
  std::normal_distribution<double> n01;
  std::vector<Vertices> frames;
  for (int f = 0; f < 256; ++f) {
    Vertices d(m, 3);
    for (int j = 0; j < m; ++j) {
      d.row(j) << 3 * std::sin(0.1 * f + j), 4 * std::cos(0.07 * f + 2 * j),
          2 * std::sin(0.05 * f - j);
      d.row(j) += 0.5 * Eigen::RowVector3d(n01(rng), n01(rng), n01(rng));
    }
    if (outlier) d(f % m, 2) += 30.0;
    frames.push_back(d);
  }
  return frames;
}

void BM_SolveFrame(benchmark::State& state, bool outlier) {
  const Setup& s = GetSetup();
  solve::MarkerFitOptions o;
  o.regularization = 0.05;
  solve::MarkerFitSolver solver(s.mesh, s.sites, {}, 0.1 * Mat3::Identity(), o);
  const int m = static_cast<int>(s.sites.size());
  const std::vector<Vertices> frames = Frames(m, outlier);
  const std::vector<bool> visible(m, true);
  std::size_t f = 0;
  int ceres_frames = 0;
  for (auto _ : state) {
    const solve::FrameFit fit = solver.SolveFrame(frames[f++ % frames.size()], visible);
    ceres_frames += fit.iterations > 0;
    benchmark::DoNotOptimize(fit.displacements.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["vertices"] = s.mesh.num_vertices();
  state.counters["markers"] = m;
  state.counters["ceres_fraction"] =
      static_cast<double>(ceres_frames) / std::max<std::int64_t>(1, state.iterations());
  state.SetLabel(s.name);
}

void BM_Setup(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) {
    solve::MarkerFitSolver solver(s.mesh, s.sites, {}, 0.1 * Mat3::Identity());
    benchmark::DoNotOptimize(solver.dense_operator().data());
  }
  state.SetLabel(s.name);
}

void BM_LayeredFrame(benchmark::State& state, bool outlier) {
  const Setup& s = GetSetup();
  solve::MarkerFitOptions o;
  o.regularization = 0.05;
  const Mat3 source_from_head = 0.1 * Mat3::Identity();
  solve::MarkerFitSolver field(s.mesh, s.sites, {}, source_from_head, o);
  solve::BlendshapeFitSolver layer(s.mesh, s.shapes, s.sites, {}, source_from_head);
  const int m = static_cast<int>(s.sites.size());
  std::mt19937 rng(42);
  std::normal_distribution<double> n01;
  std::vector<Vertices> frames;
  for (std::size_t f = 0; f < s.take.size(); ++f) {
    Vertices d = s.take[f];
    for (int j = 0; j < m; ++j) {
      d.row(j) += 0.5 * Eigen::RowVector3d(n01(rng), n01(rng), n01(rng));
    }
    if (outlier) d(f % m, 2) += 30.0;
    frames.push_back(d);
  }
  const std::vector<bool> visible(m, true);
  std::size_t f = 0;
  int robust_frames = 0;  // frames where the robust refinement ran
  for (auto _ : state) {
    const solve::LayeredFrameFit fit =
        solve::SolveLayeredFrame(layer, field, frames[f++ % frames.size()], visible);
    robust_frames += fit.blendshapes.iterations > 0;
    benchmark::DoNotOptimize(fit.field.displacements.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["vertices"] = s.mesh.num_vertices();
  state.counters["markers"] = m;
  state.counters["shapes"] = s.shapes.size();
  state.counters["robust_fraction"] =
      static_cast<double>(robust_frames) / std::max<std::int64_t>(1, state.iterations());
  state.SetLabel(s.name);
}

BENCHMARK_CAPTURE(BM_SolveFrame, noisy, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SolveFrame, outlier_every_frame, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LayeredFrame, noisy, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_LayeredFrame, outlier_every_frame, true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Setup)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
