// The threaded CloneOperator::Apply (clone/README.md "Session 8") must give
// the single-threaded Apply's bits for any thread count, with every kernel,
// and stay correct when several threads call it at once.
#include "exclone/clone/clone_job.h"
#include "exclone/clone/clone_operator.h"
#include "exclone/core/animation.h"
#include "exclone/core/atomic_file.h"
#include "exclone/core/errors.h"
#include "exclone/core/geometry.h"
#include "exclone/synth/procedural_head.h"
#include "test_heads.h"
#include "test_support.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace exclone::clone {
namespace {

using test::RandomMotion;

LandmarkSet BuiltInLandmarks(const synth::SynthHead& head) {
  nlohmann::json list = nlohmann::json::array();
  for (const synth::SynthLandmark& l : head.landmarks) {
    list.push_back({{"name", l.name}, {"vertex", l.vertex.value()}});
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  return ParseLandmarks(doc.dump(), "built-in", head.mesh);
}

// The built-in human head (regular) onto the built-in big-ears head
// (jittered, ≈9k vertices), or onto the midpoint subdivision of a smaller
// one (its appended edge midpoints make a target order that is not local:
// the threaded Apply then splits the factored form's two passes apart
// instead of running pass 1 per chunk), built once each.
CloneOperator MakeBuiltInOperator(MotionInterpolation mi, bool subdivided) {
  synth::HeadOptions so;
  so.resolution = 72;
  const synth::SynthHead source = synth::MakeHead(so);
  synth::HeadOptions to;
  to.style = synth::HeadStyle::kBigEars;
  to.tessellation = synth::Tessellation::kJittered;
  to.resolution = subdivided ? 60 : 120;
  const synth::SynthHead target = synth::MakeHead(to);
  const LandmarkSet target_landmarks = BuiltInLandmarks(target);
  CloneOptions o;
  o.interpolation = mi;
  if (!subdivided) {
    return CloneOperator::Build(source.mesh, BuiltInLandmarks(source),
                                target.mesh, target_landmarks, o);
  }
  // The landmarks keep their vertex ids (subdivision appends vertices).
  const Mesh fine = SubdivideMidpoint(target.mesh);
  nlohmann::json list = nlohmann::json::array();
  for (const Landmark& l : target_landmarks.landmarks) {
    list.push_back({{"name", l.name}, {"vertex", l.vertex}});
  }
  nlohmann::json doc;
  doc["landmarks"] = list;
  return CloneOperator::Build(source.mesh, BuiltInLandmarks(source), fine,
                              ParseLandmarks(doc.dump(), "fine", fine), o);
}

const CloneOperator& BuiltInOperator(MotionInterpolation interpolation,
                                     bool subdivided = false) {
  static const CloneOperator gradient =
      MakeBuiltInOperator(MotionInterpolation::kGradientCorrected, false);
  static const CloneOperator linear =
      MakeBuiltInOperator(MotionInterpolation::kLinear, false);
  if (subdivided) {
    static const CloneOperator fine =
        MakeBuiltInOperator(MotionInterpolation::kGradientCorrected, true);
    return fine;
  }
  return interpolation == MotionInterpolation::kLinear ? linear : gradient;
}

// Bit-for-bit equality, reporting the first float that differs.
void ExpectSameBits(const std::vector<float>& a,
                    const std::vector<float>& b,
                    const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(float)) != 0) {
      ADD_FAILURE() << what << ": float " << i << " (target vertex " << i / 3
                    << ") is " << b[i] << ", single-threaded " << a[i];
      return;
    }
  }
}

std::vector<CloneOperator::Kernel> AvailableKernels() {
  using K = CloneOperator::Kernel;
  std::vector<K> out;
  for (K k : {K::kAuto, K::kAvx512, K::kAvx2, K::kSse2, K::kPortable}) {
    if (CloneOperator::KernelAvailable(k)) out.push_back(k);
  }
  return out;
}

void ExpectThreadedEqualsSerial(const CloneOperator& op) {
  const std::vector<float> x = RandomMotion(op.num_source_vertices(), 7);
  const std::size_t ny = 3 * static_cast<std::size_t>(op.num_target_vertices());
  for (CloneOperator::Kernel kernel : AvailableKernels()) {
    std::vector<float> serial(ny);
    op.Apply(x.data(), serial.data(), kernel);
    for (int threads : {1, 2, 3}) {
      for (int min_per_thread :
           {1, CloneOperator::kMinTargetVerticesPerThread}) {
        CloneOperator::ApplyOptions o;
        o.kernel = kernel;
        o.num_threads = threads;
        o.min_target_vertices_per_thread = min_per_thread;
        if (min_per_thread == 1) {
          // The split this test means to check really happens.
          EXPECT_EQ(op.ApplyChunks(o), threads);
        }
        // NaN-filled: every output must be written by some chunk.
        std::vector<float> y(ny, std::numeric_limits<float>::quiet_NaN());
        op.Apply(x.data(), y.data(), o);
        ExpectSameBits(serial, y,
                       "kernel " + std::to_string(static_cast<int>(kernel)) +
                           ", " + std::to_string(threads) + " threads, min " +
                           std::to_string(min_per_thread));
      }
    }
  }
}

TEST(ThreadedApply, GradientCorrectedEqualsSingleThreadedBitForBit) {
  const CloneOperator& op =
      BuiltInOperator(MotionInterpolation::kGradientCorrected);
  ASSERT_GT(op.gradient_bytes(), 0u);  // the factored kernels
  ExpectThreadedEqualsSerial(op);
}

TEST(ThreadedApply, NonLocalTargetOrderEqualsSingleThreadedBitForBit) {
  const CloneOperator& op = BuiltInOperator(
      MotionInterpolation::kGradientCorrected, /*subdivided=*/true);
  ASSERT_GT(op.gradient_bytes(), 0u);
  ExpectThreadedEqualsSerial(op);
}

TEST(ThreadedApply, LinearEqualsSingleThreadedBitForBit) {
  const CloneOperator& op = BuiltInOperator(MotionInterpolation::kLinear);
  ASSERT_GT(op.compact_bytes(), 0u);  // the compact kernels
  ExpectThreadedEqualsSerial(op);
}

TEST(ThreadedApply, SmallTargetsStaySingleThreadedByDefault) {
  const CloneOperator& op =
      BuiltInOperator(MotionInterpolation::kGradientCorrected);
  ASSERT_LT(op.num_target_vertices(),
            2 * CloneOperator::kMinTargetVerticesPerThread);
  CloneOperator::ApplyOptions o;
  o.num_threads = 2;
  EXPECT_EQ(op.ApplyChunks(o), 1);
  o.num_threads = -1;
  std::vector<float> x(3 * op.num_source_vertices()),
      y(3 * op.num_target_vertices());
  EXPECT_THROW(op.Apply(x.data(), y.data(), o), InvalidInputError);
}

// Four threads apply different motions through both operators at once,
// each threaded (the pool serves one of them at a time, the others run
// single-threaded): every result is the serial one.
TEST(ThreadedApply, ConcurrentCallersGetCorrectResults) {
  const CloneOperator* ops[2] = {
      &BuiltInOperator(MotionInterpolation::kGradientCorrected),
      &BuiltInOperator(MotionInterpolation::kLinear)};
  constexpr int kCallers = 4, kMotions = 3, kRepeats = 30;
  std::vector<std::vector<float>> x[2], serial[2];
  for (int o = 0; o < 2; ++o) {
    for (int m = 0; m < kMotions; ++m) {
      x[o].push_back(RandomMotion(ops[o]->num_source_vertices(), 100 + m));
      serial[o].emplace_back(
          3 * static_cast<std::size_t>(ops[o]->num_target_vertices()));
      ops[o]->Apply(x[o][m].data(), serial[o][m].data());
    }
  }
  std::vector<int> mismatches(kCallers, 0);
  std::vector<std::thread> callers;
  for (int t = 0; t < kCallers; ++t) {
    callers.emplace_back([&, t] {
      CloneOperator::ApplyOptions options;
      options.num_threads = 2 + t % 2;
      options.min_target_vertices_per_thread = 1;
      for (int r = 0; r < kRepeats; ++r) {
        const int o = (t + r) % 2, m = (t + r) % kMotions;
        std::vector<float> y(serial[o][m].size(),
                             std::numeric_limits<float>::quiet_NaN());
        ops[o]->Apply(x[o][m].data(), y.data(), options);
        if (std::memcmp(y.data(), serial[o][m].data(),
                        y.size() * sizeof(float)) != 0) {
          ++mismatches[t];
        }
      }
    });
  }
  for (std::thread& c : callers) c.join();
  for (int t = 0; t < kCallers; ++t) {
    EXPECT_EQ(mismatches[t], 0) << "caller " << t;
  }
}

// ApplyAnimation and ApplyMotion on threads give the serial frames.
TEST(ThreadedApply, AnimationAndMotionDoNotDependOnThreads) {
  const CloneOperator& op =
      BuiltInOperator(MotionInterpolation::kGradientCorrected);
  Animation source;
  source.frames.resize(5, 3 * op.num_source_vertices());
  for (int f = 0; f < source.num_frames(); ++f) {
    const std::vector<float> m = RandomMotion(op.num_source_vertices(), 30 + f);
    for (int i = 0; i < source.frames.cols(); ++i) {
      source.frames(f, i) = op.source_neutral().data()[i] + m[i];
    }
  }
  // The neutrals are row-major (#V×3): data() is x0 y0 z0 x1 …, the frame
  // layout.
  const Animation serial = op.ApplyAnimation(source);
  for (int threads : {0, 2, 3}) {
    const Animation threaded = op.ApplyAnimation(source, threads);
    ASSERT_EQ(threaded.frames.size(), serial.frames.size());
    EXPECT_EQ(0, std::memcmp(threaded.frames.data(), serial.frames.data(),
                             sizeof(float) * serial.frames.size()))
        << threads << " threads";
    Animation one;
    one.frames = source.frames.topRows(1);
    const Animation first = op.ApplyAnimation(one, threads);
    EXPECT_TRUE(first.frames.row(0) == serial.frames.row(0)) << threads;
  }
  Vertices motion(op.num_source_vertices(), 3);
  Eigen::Map<Eigen::VectorXd>(motion.data(), motion.size()) =
      source.frames.row(1).transpose().cast<double>() -
      Eigen::Map<const Eigen::VectorXd>(op.source_neutral().data(),
                                        op.source_neutral().size());
  const Vertices a = op.ApplyMotion(motion);
  const Vertices b = op.ApplyMotion(motion, true, 2);
  EXPECT_TRUE(a == b);
}

// The streamed PC2 job writes the file the in-memory path writes, whatever
// the block size (1 frame, 3 frames: 7 is not a multiple, the whole take)
// and the threads; each frame is the target neutral plus ApplyMotion of the
// frame's motion. A cancel or a wrong vertex count leaves no file.
TEST(ThreadedApply, StreamedPc2EqualsTheInMemoryAnimation) {
  const CloneOperator& op =
      BuiltInOperator(MotionInterpolation::kGradientCorrected);
  const int ns = op.num_source_vertices(), nt = op.num_target_vertices();
  Animation source;
  source.frame_rate = 60;
  source.start_frame = 3;
  source.frames.resize(7, 3 * ns);
  for (int f = 0; f < source.num_frames(); ++f) {
    const std::vector<float> m = RandomMotion(ns, 50 + f);
    for (int i = 0; i < source.frames.cols(); ++i) {
      source.frames(f, i) = op.source_neutral().data()[i] + m[i];
    }
  }
  const auto dir = test::CreateTestDir();
  WritePc2(dir / "in.pc2", source);
  WritePc2(dir / "memory.pc2", op.ApplyAnimation(ReadPc2(dir / "in.pc2", 60)));
  const std::string expected = ReadFileToString(dir / "memory.pc2");
  const std::size_t frame_bytes = sizeof(float) * 3 * std::size_t(ns + nt);
  for (const auto& [frames, threads] :
       {std::pair{1, 1}, std::pair{3, 2}, std::pair{3, 0}, std::pair{100, 2}}) {
    const auto out = dir / ("streamed_" + std::to_string(frames) + "_" +
                            std::to_string(threads) + ".pc2");
    std::vector<std::size_t> done;
    const StreamedAnimation r = ClonePc2Animation(
        op, dir / "in.pc2", out, 60, threads,
        [&](const Progress& p) {
          done.push_back(p.done);
          EXPECT_EQ(p.total, 7u);
          return true;
        },
        frames * frame_bytes);
    EXPECT_EQ(r.num_frames, 7);
    EXPECT_EQ(r.block_frames, std::min(frames, 7));
    EXPECT_EQ(r.frame_rate, 60.0);
    EXPECT_EQ(done.back(), 7u);
    EXPECT_EQ(done.size(), std::size_t((7 + r.block_frames - 1) / r.block_frames));
    EXPECT_TRUE(ReadFileToString(out) == expected) << out;
  }
  // Independent of ApplyAnimation: frame f = t0 + ApplyMotion(frame − s0).
  const Animation streamed = ReadPc2(dir / "streamed_3_2.pc2");
  for (int f : {0, 4, 6}) {
    Vertices motion(ns, 3);
    Eigen::Map<Eigen::VectorXd>(motion.data(), motion.size()) =
        source.frames.row(f).transpose().cast<double>() -
        Eigen::Map<const Eigen::VectorXd>(op.source_neutral().data(), 3 * ns);
    const Vertices expected_frame = op.target_neutral() + op.ApplyMotion(motion);
    EXPECT_LT((streamed.Frame(f) - expected_frame).cwiseAbs().maxCoeff(), 1e-5) << f;
  }
  // Cancelled after the first block: InvalidInputError, no file.
  EXPECT_THROW(ClonePc2Animation(op, dir / "in.pc2", dir / "cancelled.pc2", 60, 1,
                                 [](const Progress&) { return false; }, frame_bytes),
               InvalidInputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "cancelled.pc2"));
  // The target's animation is not the source's: the error names the file.
  try {
    ClonePc2Animation(op, dir / "memory.pc2", dir / "wrong.pc2");
    ADD_FAILURE() << "no error";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("memory.pc2"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "wrong.pc2"));
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 6);  // in, memory, 4 streamed: no temporary file left
}

}  // namespace
}  // namespace exclone::clone
