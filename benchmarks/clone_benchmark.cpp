// Clone operator speed (issue 3, "Speed"). Source: ICT neutral.obj. Targets:
//   0–2  the built-in human head (synth) at ≈3k, ≈20k, ≈100k vertices, with
//        automatic landmarks (§3 search on both meshes);
//   3–5  ICT identity_sample remeshed (bench/ict_remeshed, 7.5k) and its
//        1→4 midpoint subdivisions (30k, 119k) with the 68 Multi-PIE
//        landmarks + mouth corners (session 1's measurement).
// Build: wall time per build, process CPU time of all threads per build
// (`cpu_seconds_per_build`), stage wall times. Apply (BM_CloneApply/case/
// kernel/interpolation): frames/s and effective GB/s of CloneOperator::Apply
// for the linear operator (compact kernels) and the gradient-corrected one
// (factored kernels), with the bytes counted honestly (the compact operator,
// or the factored layout plus its scratch written and read back, + source
// motion read once + target motion written), next to a STREAM triad
// a = b + s·c over the same number of bytes measured alternately in the
// same run (`fraction_of_triad`, min time of each over the rounds, so load
// from other processes hits both alike; EXCLONE_BENCH_ROUNDS rounds,
// default 15).
//
//   clone_benchmark --benchmark_format=json --benchmark_out=clone.json
//   ($EXCLONE_SHARED_DATA or the configured EXCLONE_SHARED_DATA folder; the
//   benchmarks skip with a message without it). See benchmarks/README.md.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "exclone/clone/clone_job.h"
#include "exclone/clone/clone_operator.h"
#include "exclone/core/animation.h"
#include "exclone/clone/landmark_search.h"
#include "exclone/core/geometry.h"
#include "exclone/core/mesh_io.h"
#include "exclone/synth/procedural_head.h"
#include "ict_facts.h"
#include "worker_pool.h"  // clone/src: the threaded triad uses the same pool

#include <nlohmann/json.hpp>

namespace {

using namespace exclone;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

fs::path DataDir() {
  if (const char* env = std::getenv("EXCLONE_SHARED_DATA")) return env;
  return EXCLONE_SHARED_DATA_DEFAULT;
}

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double LoadAverage() {
  double l[1] = {0};
  return getloadavg(l, 1) == 1 ? l[0] : -1;
}

// The 68 Multi-PIE vertices + mouth corners of ICT's regions file; on the
// source as vertex ids, on a target as the identity's positions at the same
// ids, snapped onto the target (read at run time: data stays in shared/).
std::vector<std::pair<std::string, int>> IctLandmarkIds() {
  const fs::path file = DataDir() / "faces/ict_facekit/regions_and_landmarks.txt";
  std::vector<std::pair<std::string, int>> out;
  if (!fs::exists(file)) return out;
  std::vector<int> ids;
  std::vector<std::string> names;
  test::ReadIctFacts(file).HandLandmarks(&ids, &names);
  for (std::size_t i = 0; i < ids.size(); ++i) out.push_back({names[i], ids[i]});
  return out;
}

clone::LandmarkSet IctLandmarks(const Mesh& mesh, bool source) {
  static const Vertices identity =
      ReadObjPositions(DataDir() / "faces/ict_facekit/identities/identity_sample.obj");
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [name, v] : IctLandmarkIds()) {
    if (source) {
      list.push_back({{"name", name}, {"vertex", v}});
    } else {
      list.push_back({{"name", name},
                      {"position", {identity(v, 0), identity(v, 1), identity(v, 2)}}});
    }
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  return clone::ParseLandmarks(doc.dump(), source ? "source" : "target", mesh);
}

struct Case {
  std::string name;
  Mesh target;
  clone::LandmarkSet source_landmarks, target_landmarks;
  std::unique_ptr<clone::CloneOperator> op;
};

// Grid resolutions of the built-in head for ≈3k, ≈20k, ≈100k vertices.
constexpr int kHeadResolutions[3] = {68, 176, 394};
constexpr int kNumCases = 6;

struct Setup {
  bool ok = false;
  Mesh source;
  std::vector<std::unique_ptr<Case>> cases = std::vector<std::unique_ptr<Case>>(kNumCases);
};

Setup& Data() {
  static Setup s = [] {
    Setup s;
    const fs::path d = DataDir();
    if (!fs::exists(d / "faces/ict_facekit/neutral.obj") ||
        !fs::exists(d / "bench/ict_remeshed/identity_sample/target.obj")) {
      return s;
    }
    s.source = ReadObj(d / "faces/ict_facekit/neutral.obj");
    s.ok = true;
    return s;
  }();
  return s;
}

// Cases are made on first use (a filtered run prepares only its own).
Case* GetCase(int k) {
  Setup& s = Data();
  if (!s.ok) return nullptr;
  if (s.cases[k]) return s.cases[k].get();
  auto c = std::make_unique<Case>();
  if (k < 3) {
    synth::HeadOptions ho;
    ho.resolution = kHeadResolutions[k];
    c->target = synth::MakeHead(ho).mesh;
    const clone::AutomaticCorrespondences ac =
        clone::FindCorrespondences(s.source, c->target);
    c->source_landmarks = ac.source;
    c->target_landmarks = ac.target;
    c->name = "synth_head_r" + std::to_string(ho.resolution);
  } else {
    Mesh t = ReadObj(DataDir() / "bench/ict_remeshed/identity_sample/target.obj");
    for (int i = 3; i < k; ++i) t = SubdivideMidpoint(t);
    c->target = std::move(t);
    c->source_landmarks = IctLandmarks(s.source, true);
    c->target_landmarks = IctLandmarks(c->target, false);
    c->name = "ict_remeshed_subdiv" + std::to_string(k - 3);
  }
  s.cases[k] = std::move(c);
  return s.cases[k].get();
}

// The built-in head has a closed mouth (duplicated contact line) and ICT an
// open slit: eq. 19 then pairs both ICT lips with one target line, which
// makes the RBF system singular ("lip_upper_02 and lip_lower_17 at the
// same place"), so the lip points stay out of the morph for those cases.
clone::CloneOptions Options(int k, int threads) {
  clone::CloneOptions o;
  o.morph.affine = true;
  o.lip_points_in_morph = k >= 3;
  o.num_threads = threads;
  // EXCLONE_BENCH_INTERPOLATION=linear|gradient overrides the default
  // CloneOptions::interpolation (to measure both with the same binary).
  if (const char* e = std::getenv("EXCLONE_BENCH_INTERPOLATION")) {
    const std::string v = e;
    if (v == "linear") o.interpolation = clone::MotionInterpolation::kLinear;
    if (v == "gradient") {
      o.interpolation = clone::MotionInterpolation::kGradientCorrected;
    }
  }
  return o;
}

// Args: case, threads (0 = hardware).
void BM_CloneBuild(benchmark::State& state) {
  Case* c = GetCase(static_cast<int>(state.range(0)));
  if (!c) {
    state.SkipWithError("../shared/data is absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  const Mesh& source = Data().source;
  const clone::CloneOptions options =
      Options(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  clone::CloneSummary summary;
  double cpu = 0, wall = 0, matrix_wall = 0;
  for (auto _ : state) {
    const double c0 = ProcessCpuSeconds();
    const auto w0 = Clock::now();
    auto op = clone::CloneOperator::Build(source, c->source_landmarks, c->target,
                                          c->target_landmarks, options, &summary);
    benchmark::DoNotOptimize(op.num_target_vertices());
    wall += std::chrono::duration<double>(Clock::now() - w0).count();
    cpu += ProcessCpuSeconds() - c0;
    // A gradient-corrected operator assembles its CSR matrix on the first
    // matrix() call (Apply does not need it): timed apart, outside the build.
    state.PauseTiming();
    const auto m0 = Clock::now();
    benchmark::DoNotOptimize(op.matrix().nonZeros());
    matrix_wall += std::chrono::duration<double>(Clock::now() - m0).count();
    state.ResumeTiming();
  }
  const double n = static_cast<double>(state.iterations());
  state.SetLabel(c->name);
  state.counters["target_vertices"] = c->target.num_vertices();
  state.counters["source_vertices"] = source.num_vertices();
  state.counters["threads"] = static_cast<double>(state.range(1));
  state.counters["cpu_seconds_per_build"] = cpu / n;
  state.counters["wall_seconds_per_build"] = wall / n;
  state.counters["wall_seconds_first_matrix"] = matrix_wall / n;
  state.counters["load_average_1min"] = LoadAverage();
  state.counters["seconds_validation"] = summary.seconds_validation;
  state.counters["seconds_morph"] = summary.seconds_morph;
  state.counters["seconds_projection"] = summary.seconds_projection;
  state.counters["seconds_lips"] = summary.seconds_lips;
  state.counters["seconds_reverse"] = summary.seconds_reverse;
  state.counters["seconds_adjustment"] = summary.seconds_adjustment;
  state.counters["seconds_assembly"] = summary.seconds_assembly;
}
BENCHMARK(BM_CloneBuild)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0}})
    ->Args({2, 1})
    ->Args({5, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->UseRealTime();

// The operator of case k with the given interpolation (built once).
const clone::CloneOperator* GetOp(int k, clone::MotionInterpolation interpolation) {
  Case* c = GetCase(k);
  if (!c) return nullptr;
  static std::map<std::pair<int, int>, std::unique_ptr<clone::CloneOperator>> ops;
  auto& op = ops[{k, static_cast<int>(interpolation)}];
  if (!op) {
    clone::CloneOptions o = Options(k, 0);
    o.interpolation = interpolation;
    op = std::make_unique<clone::CloneOperator>(clone::CloneOperator::Build(
        Data().source, c->source_landmarks, c->target, c->target_landmarks, o));
  }
  return op.get();
}

// What one Apply moves: the compact operator, or the factored gradient
// layout plus its scratch (written by the gradient pass, read back by the
// target pass: counted twice), or the CSR arrays when the operator has
// neither; the source motion read once, the target motion written once.
// Gathers that hit a line already read count once; write-allocate reads
// are not counted (as in STREAM).
double ApplyBytes(const clone::CloneOperator& op) {
  const auto& m = op.matrix();
  double matrix_bytes =
      static_cast<double>(m.nonZeros()) * (sizeof(float) + sizeof(int)) +
      static_cast<double>(m.rows() + 1) * sizeof(int);
  if (op.compact_bytes() > 0) {
    matrix_bytes = static_cast<double>(op.compact_bytes());
  } else if (op.gradient_bytes() > 0) {
    matrix_bytes = static_cast<double>(op.gradient_bytes()) +
                   2.0 * static_cast<double>(op.gradient_scratch_bytes());
  }
  return matrix_bytes + static_cast<double>(m.cols() + m.rows()) * sizeof(float);
}

double CsrBytes(const clone::CloneOperator& op) {
  const auto& m = op.matrix();
  return static_cast<double>(m.nonZeros()) * (sizeof(float) + sizeof(int)) +
         static_cast<double>(m.rows() + 1) * sizeof(int) +
         static_cast<double>(m.cols() + m.rows()) * sizeof(float);
}

// Rounds of the best-of-N Apply measurements (EXCLONE_BENCH_ROUNDS, default
// 15): more rounds find quieter moments on a loaded machine.
int Rounds() {
  const char* e = std::getenv("EXCLONE_BENCH_ROUNDS");
  const int n = e ? std::atoi(e) : 15;
  return n > 0 ? n : 15;
}

// Mean wall seconds per call of f over `reps` calls.
template <typename F>
double MeanSecondsPerCall(F&& f, int reps) {
  const auto t0 = Clock::now();
  for (int r = 0; r < reps; ++r) f();
  return std::chrono::duration<double>(Clock::now() - t0).count() / reps;
}

// a = b + s·c; compiled for the default target (SSE2) and, as Apply has an
// AVX2 path, for AVX2 too (the faster of the two is the reference).
inline __attribute__((always_inline)) void TriadBody(float* a, const float* b,
                                                     const float* c,
                                                     std::size_t n) {
  const float s = 0.5f;
  for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}
void TriadDefault(float* a, const float* b, const float* c, std::size_t n) {
  TriadBody(a, b, c, n);
}
#if defined(__x86_64__)
__attribute__((target("avx2"))) void TriadAvx2(float* a, const float* b,
                                               const float* c, std::size_t n) {
  TriadBody(a, b, c, n);
}
bool HasAvx2() { return __builtin_cpu_supports("avx2"); }
#else
void TriadAvx2(float* a, const float* b, const float* c, std::size_t n) {
  TriadBody(a, b, c, n);
}
bool HasAvx2() { return false; }
#endif

// threads > 1: the arrays split into `threads` contiguous ranges run by the
// threaded Apply's worker pool (clone/src/worker_pool.h), so the triad and
// the threaded Apply pay the same hand-off.
struct Triad {
  std::vector<float> a, b, c;
  bool avx2 = false;
  int threads = 1;
  explicit Triad(double bytes)
      : a(static_cast<std::size_t>(bytes / (3 * sizeof(float)))),
        b(a.size(), 1.0f),
        c(a.size(), 2.0f) {}
  void Range(std::size_t i0, std::size_t i1) {
    if (avx2) {
      TriadAvx2(a.data() + i0, b.data() + i0, c.data() + i0, i1 - i0);
    } else {
      TriadDefault(a.data() + i0, b.data() + i0, c.data() + i0, i1 - i0);
    }
  }
  void Run() {
    if (threads <= 1) {
      Range(0, a.size());
    } else {
      // Chunk boundaries on 64-byte lines.
      const std::size_t n = a.size();
      auto chunk = [&](int k) {
        const std::size_t i0 = (n * k / threads) & ~std::size_t{15};
        const std::size_t i1 =
            k + 1 == threads ? n : (n * (k + 1) / threads) & ~std::size_t{15};
        Range(i0, i1);
      };
      clone::internal::WorkerPool::Instance().RunChunks(threads, chunk);
    }
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
  }
  double bytes() const { return 3.0 * static_cast<double>(a.size()) * sizeof(float); }
};

// Args: case, kernel (0 = CloneOperator::Apply, 1 = Eigen CSR product,
// 2 = Apply with its SSE2 kernel, the fallback on CPUs without AVX2,
// 3 = Apply with its AVX2 kernel, the fallback on CPUs without AVX-512F),
// interpolation (0 = linear: the compact kernels; 1 = gradient-corrected:
// the factored kernels), threads (1: the single-threaded Apply and a
// single-threaded triad, as before session 8; 0: the threaded Apply with
// one thread per hardware thread, ApplyOptions, and a triad on as many
// threads; the CSR product stays single-threaded).
void BM_CloneApply(benchmark::State& state) {
  const bool gradient = state.range(2) == 1;
  const clone::CloneOperator* op =
      GetOp(static_cast<int>(state.range(0)),
            gradient ? clone::MotionInterpolation::kGradientCorrected
                     : clone::MotionInterpolation::kLinear);
  if (!op) {
    state.SkipWithError("../shared/data is absent (set EXCLONE_SHARED_DATA)");
    return;
  }
  const bool csr = state.range(1) == 1;
  const clone::CloneOperator::Kernel kernel =
      state.range(1) == 2   ? clone::CloneOperator::Kernel::kSse2
      : state.range(1) == 3 ? clone::CloneOperator::Kernel::kAvx2
                            : clone::CloneOperator::Kernel::kAuto;
  if (!clone::CloneOperator::KernelAvailable(kernel)) {
    state.SkipWithError("the requested kernel is not available on this CPU/build");
    return;
  }
  const auto& m = op->matrix();
  std::vector<float> x(static_cast<std::size_t>(m.cols())), y(static_cast<std::size_t>(m.rows()));
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 0.01f * static_cast<float>(i % 97);
  clone::CloneOperator::ApplyOptions threaded;
  threaded.kernel = kernel;
  threaded.num_threads = static_cast<int>(state.range(3));
  // EXCLONE_BENCH_MIN_PER_THREAD overrides
  // ApplyOptions::min_target_vertices_per_thread (to measure where
  // threading starts to pay).
  if (const char* e = std::getenv("EXCLONE_BENCH_MIN_PER_THREAD")) {
    threaded.min_target_vertices_per_thread = std::max(1, std::atoi(e));
  }
  const int apply_threads =
      csr || threaded.num_threads == 1 ? 1 : op->ApplyChunks(threaded);
  const int triad_threads =
      threaded.num_threads == 1
          ? 1
          : 1 + clone::internal::WorkerPool::Instance().num_workers();
  auto apply = [&] {
    if (csr) {
      Eigen::Map<Eigen::VectorXf>(y.data(), m.rows()).noalias() =
          m * Eigen::Map<const Eigen::VectorXf>(x.data(), m.cols());
    } else if (apply_threads > 1) {
      op->Apply(x.data(), y.data(), threaded);
    } else {
      op->Apply(x.data(), y.data(), kernel);
    }
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  };
  for (auto _ : state) apply();
  const double bytes = csr ? CsrBytes(*op) : ApplyBytes(*op);
  // Alternating rounds of the kernel and the triad (same bytes), each
  // round ≈ 10 ms; the best round of each is kept (Rounds()).
  Triad triad(bytes);
  triad.threads = triad_threads;
  const int reps = std::max(1, static_cast<int>(1e-2 * 2e9 / bytes));
  const bool has_avx2 = HasAvx2();
  double best_apply = 1e30, best_triad = 1e30, best_triad_sse2 = 1e30;
  for (int round = 0; round < Rounds(); ++round) {
    best_apply = std::min(best_apply, MeanSecondsPerCall(apply, reps));
    triad.avx2 = false;
    best_triad_sse2 =
        std::min(best_triad_sse2, MeanSecondsPerCall([&] { triad.Run(); }, reps));
    if (has_avx2) {
      triad.avx2 = true;
      best_triad = std::min(best_triad, MeanSecondsPerCall([&] { triad.Run(); }, reps));
    }
  }
  best_triad = std::min(best_triad, best_triad_sse2);
  const char* kernel_name = csr                    ? " csr"
                            : state.range(1) == 2 ? " sse2"
                            : state.range(1) == 3 ? " avx2"
                                                  : " auto";
  state.SetLabel(
      GetCase(static_cast<int>(state.range(0)))->name +
      (gradient ? " gradient" : " linear") + kernel_name +
      (apply_threads > 1 ? " threads=" + std::to_string(apply_threads) : ""));
  state.counters["target_vertices"] = op->num_target_vertices();
  state.counters["threads"] = apply_threads;
  state.counters["triad_threads"] = triad_threads;
  state.counters["bytes_per_frame"] = bytes;
  state.counters["frames_per_second"] =
      benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GB_per_second"] = benchmark::Counter(
      bytes * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["best_frames_per_second"] = 1.0 / best_apply;
  state.counters["best_GB_per_second"] = bytes * 1e-9 / best_apply;
  state.counters["triad_GB_per_second"] = triad.bytes() * 1e-9 / best_triad;
  state.counters["triad_sse2_GB_per_second"] = triad.bytes() * 1e-9 / best_triad_sse2;
  state.counters["fraction_of_triad"] = (bytes / best_apply) / (triad.bytes() / best_triad);
  state.counters["load_average_1min"] = LoadAverage();
}
BENCHMARK(BM_CloneApply)
    ->ArgsProduct({{0, 1, 2, 4, 5}, {0, 1}, {0}, {1}})
    ->Args({1, 2, 0, 1})
    ->Args({2, 2, 0, 1})
    ->ArgsProduct({{1, 2, 4, 5}, {0, 1, 2, 3}, {1}, {1}})
    ->ArgsProduct({{0, 3}, {0}, {1}, {1}})
    ->Args({3, 0, 0, 1})
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0}, {0, 1}, {0}})
    ->ArgsProduct({{1, 2}, {3}, {1}, {0}})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// The gradient-corrected operator of case state.range(0), or nullptr after
// marking the benchmark skipped (no shared data).
const clone::CloneOperator* GradientOperatorOrSkip(benchmark::State& state) {
  const clone::CloneOperator* op =
      GetOp(static_cast<int>(state.range(0)),
            clone::MotionInterpolation::kGradientCorrected);
  if (!op) state.SkipWithError("../shared/data is absent (set EXCLONE_SHARED_DATA)");
  return op;
}

// `frames` frames of absolute source positions, each the neutral plus a
// small deterministic motion (up to 0.01 mesh units).
Animation SourceAnimation(const clone::CloneOperator& op, int frames) {
  Animation source;
  source.frames.resize(frames, 3 * op.num_source_vertices());
  for (int f = 0; f < frames; ++f) {
    for (int i = 0; i < source.frames.cols(); ++i) {
      source.frames(f, i) = static_cast<float>(
          op.source_neutral().data()[i] + 0.01 * ((i + 7 * f) % 97) / 97.0);
    }
  }
  return source;
}

// ApplyAnimation of 300 frames (the gradient-corrected operator of case
// k; the lip contact push included, as `exclone clone --animation` runs
// it): frames/s with `threads` (1: serial; 0: one per hardware thread,
// the frames split into ranges, each frame single-threaded).
void BM_CloneApplyAnimation(benchmark::State& state) {
  const clone::CloneOperator* op = GradientOperatorOrSkip(state);
  if (!op) return;
  const Animation source = SourceAnimation(*op, 300);
  const int threads = static_cast<int>(state.range(1));
  for (auto _ : state) {
    Animation out = op->ApplyAnimation(source, threads);
    benchmark::DoNotOptimize(out.frames.data());
  }
  state.counters["target_vertices"] = op->num_target_vertices();
  state.counters["threads"] =
      threads == 0 ? static_cast<double>(std::thread::hardware_concurrency())
                   : threads;
  state.counters["frames_per_second"] = benchmark::Counter(
      static_cast<double>(source.num_frames()),
      benchmark::Counter::kIsIterationInvariantRate);
  state.counters["load_average_1min"] = LoadAverage();
}
BENCHMARK(BM_CloneApplyAnimation)
    ->ArgsProduct({{1, 2}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// `exclone clone --animation` from file to file: a PC2 of F frames of the
// source (EXCLONE_BENCH_PC2_FRAMES, default 600) cloned onto case k's target
// and written as a PC2, in a child process (fork) so that its peak resident
// memory is its own: `streamed` 1 = ClonePc2Animation (blocks of 64 MB,
// what the job runs), 0 = ReadPc2 + ApplyAnimation + WritePc2 (the whole
// take in memory, what the job ran before session 9). The child applies on
// one thread (a forked child has no worker pool). Counters: the child's
// peak RSS (`child_peak_rss_MB`, getrusage of the child: it includes the
// pages it shares with the parent, `parent_rss_MB` at the fork), and
// frames/s including reading and writing the files (page cache, no fsync).
std::size_t ResidentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

void BM_ClonePc2File(benchmark::State& state) {
  const clone::CloneOperator* op = GradientOperatorOrSkip(state);
  if (!op) return;
  const bool streamed = state.range(1) != 0;
  int frames = 600;
  if (const char* e = std::getenv("EXCLONE_BENCH_PC2_FRAMES")) frames = std::atoi(e);
  const fs::path dir = fs::temp_directory_path() /
                       ("exclone_bench_pc2_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path in = dir / "source.pc2", out = dir / "target.pc2";
  WritePc2(in, SourceAnimation(*op, frames));
  double peak_mb = 0, wall = 0;
  bool failed = false;
  const double parent_mb = static_cast<double>(ResidentBytes()) / (1 << 20);
  for (auto _ : state) {
    const auto start = Clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
      try {
        if (streamed) {
          clone::ClonePc2Animation(*op, in, out, 30.0, 1);
        } else {
          WritePc2(out, op->ApplyAnimation(ReadPc2(in), 1));
        }
      } catch (...) {
        _exit(1);
      }
      _exit(0);
    }
    int status = 0;
    rusage ru{};
    if (pid < 0 || wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) ||
        WEXITSTATUS(status) != 0) {
      failed = true;
      break;
    }
    wall += std::chrono::duration<double>(Clock::now() - start).count();
    peak_mb = std::max(peak_mb, static_cast<double>(ru.ru_maxrss) / 1024.0);
  }
  std::error_code ec;
  const double out_mb = static_cast<double>(fs::file_size(out, ec)) / (1 << 20);
  fs::remove_all(dir, ec);
  if (failed) {
    state.SkipWithError("the child process failed");
    return;
  }
  state.counters["target_vertices"] = op->num_target_vertices();
  state.counters["frames"] = frames;
  state.counters["streamed"] = streamed;
  state.counters["child_peak_rss_MB"] = peak_mb;
  state.counters["parent_rss_MB"] = parent_mb;
  state.counters["output_MB"] = out_mb;
  state.counters["frames_per_second"] =
      frames * static_cast<double>(state.iterations()) / wall;
  state.counters["load_average_1min"] = LoadAverage();
}
BENCHMARK(BM_ClonePc2File)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The worker pool's hand-off (what a threaded Apply pays per frame beyond
// its work): a job of 2 chunks, after `pause_us` µs of sleep (0: back to
// back, the worker spinning; 1000: it has gone to sleep and the job wakes
// it). The first chunk to start waits (up to 200 µs) for the other to
// start on another thread: `median_us` / `mean_us` / `p90_us` is the time
// from the Run call until both chunks run, i.e. until a worker took one;
// `worker_fraction` the share of jobs in which a worker did within 200 µs.
void BM_PoolHandoff(benchmark::State& state) {
  clone::internal::WorkerPool& pool = clone::internal::WorkerPool::Instance();
  const auto pause = std::chrono::microseconds(state.range(0));
  std::atomic<int> started{0};
  Clock::time_point t0, both;
  bool handed = false;
  auto chunk = [&](int) {
    if (started.fetch_add(1) == 0) {
      const auto limit = Clock::now() + std::chrono::microseconds(200);
      while (started.load() < 2 && Clock::now() < limit) {
      }
      handed = started.load() == 2;
      both = Clock::now();
    }
  };
  std::vector<double> us;
  double handed_jobs = 0;
  for (auto _ : state) {
    if (pause.count() > 0) {
      state.PauseTiming();
      std::this_thread::sleep_for(pause);
      state.ResumeTiming();
    }
    started = 0;
    t0 = Clock::now();
    pool.RunChunks(2, chunk);
    if (handed) {
      us.push_back(1e6 * std::chrono::duration<double>(both - t0).count());
      handed_jobs += 1;
    }
  }
  std::sort(us.begin(), us.end());
  double mean = 0;
  for (double u : us) mean += u;
  state.counters["workers"] = pool.num_workers();
  if (!us.empty()) {
    state.counters["median_us"] = us[us.size() / 2];
    state.counters["p90_us"] = us[us.size() * 9 / 10];
    state.counters["mean_us"] = mean / static_cast<double>(us.size());
  }
  state.counters["worker_fraction"] =
      handed_jobs / static_cast<double>(state.iterations());
  state.counters["load_average_1min"] = LoadAverage();
}
BENCHMARK(BM_PoolHandoff)
    ->Arg(0)
    ->Arg(1000)
    ->Iterations(2000)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
