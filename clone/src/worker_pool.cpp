// The worker pool of the threaded apply (worker_pool.h).
#include "worker_pool.h"

#include <algorithm>
#include <chrono>
#include <system_error>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace exclone::clone::internal {

namespace {

// state_: generation (24 bits) | workers allowed (8) | workers joined (8) |
// number of chunks (12) | next chunk (12).
constexpr int kChunkBits = 12;
constexpr std::uint64_t kChunkMask = (std::uint64_t{1} << kChunkBits) - 1;
constexpr int kJoinedShift = 2 * kChunkBits;
constexpr int kAllowedShift = kJoinedShift + 8;
constexpr int kGenerationShift = kAllowedShift + 8;

inline std::uint64_t Generation(std::uint64_t s) {
  return s >> kGenerationShift;
}
inline int NumChunks(std::uint64_t s) {
  return static_cast<int>((s >> kChunkBits) & kChunkMask);
}
inline int NextChunk(std::uint64_t s) {
  return static_cast<int>(s & kChunkMask);
}
inline int Joined(std::uint64_t s) {
  return static_cast<int>((s >> kJoinedShift) & 0xFF);
}
inline int Allowed(std::uint64_t s) {
  return static_cast<int>((s >> kAllowedShift) & 0xFF);
}
inline bool Claimable(std::uint64_t s) { return NextChunk(s) < NumChunks(s); }

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

}  // namespace

WorkerPool& WorkerPool::Instance() {
  static WorkerPool* const pool = [] {
    const unsigned hw = std::thread::hardware_concurrency();
    return new WorkerPool(hw > 1 ? static_cast<int>(hw) - 1 : 0);
  }();
  return *pool;
}

WorkerPool::WorkerPool(int num_workers) {
  workers_.reserve(static_cast<std::size_t>(num_workers));
  for (int i = 0; i < num_workers; ++i) {
    try {
      workers_.emplace_back([this] { WorkerLoop(); });
    } catch (const std::system_error&) {
      break;  // fewer workers (the callers run the rest of each job)
    }
  }
  // The workers are never joined (the pool lives until the process ends).
  for (std::thread& t : workers_) t.detach();
}

bool WorkerPool::TryClaim(std::uint64_t generation, int* chunk) {
  std::uint64_t s = state_.load(std::memory_order_acquire);
  while (Generation(s) == generation && Claimable(s)) {
    if (state_.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel,
                                     std::memory_order_acquire)) {
      *chunk = NextChunk(s);
      return true;
    }
  }
  return false;
}

bool WorkerPool::TryJoin(std::uint64_t* generation) {
  std::uint64_t s = state_.load(std::memory_order_acquire);
  while (Claimable(s) && Joined(s) < Allowed(s)) {
    if (state_.compare_exchange_weak(s, s + (std::uint64_t{1} << kJoinedShift),
                                     std::memory_order_acq_rel,
                                     std::memory_order_acquire)) {
      *generation = Generation(s);
      return true;
    }
  }
  return false;
}

int WorkerPool::Run(int num_chunks,
                    ChunkFn fn,
                    void* context,
                    int max_workers) {
  if (num_chunks <= 0) return 0;
  max_workers = std::min({max_workers, num_workers(), num_chunks - 1, 255});
  if (num_chunks == 1 || num_chunks > kMaxChunks || max_workers <= 0 ||
      !job_mutex_.try_lock()) {
    for (int c = 0; c < num_chunks; ++c) fn(context, c);
    return 0;
  }
  fn_ = fn;
  context_ = context;
  done_.store(0, std::memory_order_relaxed);
  const std::uint64_t generation =
      (Generation(state_.load(std::memory_order_relaxed)) + 1) & 0xFFFFFF;
  // seq_cst with the load of sleepers_ below and a sleeping worker's
  // increment of sleepers_ before it checks state_: either the worker sees
  // this job, or this thread sees the sleeper and wakes it.
  state_.store((generation << kGenerationShift) |
                   (static_cast<std::uint64_t>(max_workers) << kAllowedShift) |
                   (static_cast<std::uint64_t>(num_chunks) << kChunkBits),
               std::memory_order_seq_cst);
  if (sleepers_.load(std::memory_order_seq_cst) > 0) {
    // Taking the mutex once orders this with a worker between its check of
    // state_ and its wait; notified after unlocking, a woken worker does
    // not block on the mutex this thread still holds.
    { std::lock_guard<std::mutex> lock(sleep_mutex_); }
    wake_.notify_all();
  }
  int mine = 0, chunk = 0;
  while (TryClaim(generation, &chunk)) {
    fn(context, chunk);
    ++mine;
    done_.fetch_add(1, std::memory_order_release);
  }
  // The chunks the workers claimed: spin ≈ 10 µs, then yield (the worker
  // may have been woken onto this thread's CPU, or preempted by another
  // process: spinning would keep it from running).
  using Clock = std::chrono::steady_clock;
  const auto spin_until = Clock::now() + std::chrono::microseconds(10);
  for (int polls = 0; done_.load(std::memory_order_acquire) < num_chunks;
       ++polls) {
    if (polls < 64 || Clock::now() < spin_until) {
      CpuRelax();
    } else {
      std::this_thread::yield();
    }
  }
  job_mutex_.unlock();
  return num_chunks - mine;
}

void WorkerPool::WorkerLoop() {
  using Clock = std::chrono::steady_clock;
  const auto spin = std::chrono::microseconds(kSpinMicroseconds);
  const auto yield_every = std::chrono::microseconds(20);
  auto idle_since = Clock::now(), last_yield = idle_since;
  std::uint64_t seen = Generation(state_.load(std::memory_order_relaxed));
  for (int polls = 0;; ++polls) {
    std::uint64_t generation = 0;
    if (TryJoin(&generation)) {
      int chunk = 0;
      while (TryClaim(generation, &chunk)) {
        fn_(context_, chunk);
        done_.fetch_add(1, std::memory_order_release);
      }
      idle_since = Clock::now();
      polls = 0;
      continue;
    }
    CpuRelax();
    if (polls % 64 != 63) continue;
    const auto now = Clock::now();
    // Jobs keep coming (even ones the callers ran alone): stay awake.
    const std::uint64_t g = Generation(state_.load(std::memory_order_relaxed));
    if (g != seen) {
      seen = g;
      idle_since = now;
    }
    if (now - idle_since < spin) {
      // Let a thread waiting for this CPU run now and then (the caller,
      // when this worker was woken onto its CPU).
      if (now - last_yield > yield_every) {
        std::this_thread::yield();
        last_yield = now;
      }
      continue;
    }
    std::unique_lock<std::mutex> lock(sleep_mutex_);
    sleepers_.fetch_add(1, std::memory_order_seq_cst);
    wake_.wait(lock, [this] {
      const std::uint64_t s = state_.load(std::memory_order_seq_cst);
      return Claimable(s) && Joined(s) < Allowed(s);
    });
    sleepers_.fetch_sub(1, std::memory_order_relaxed);
    idle_since = Clock::now();
    polls = 0;
  }
}

}  // namespace exclone::clone::internal
