// Private helper of exclone::clone: a process-wide pool of persistent
// worker threads for short parallel jobs (a threaded CloneOperator::Apply
// of one frame takes 50–200 µs; creating a std::thread costs tens of µs,
// so the workers are made once and kept).
//
// A job is `num_chunks` calls fn(context, c), c = 0 … num_chunks − 1, each
// run exactly once, by the calling thread or an idle worker, whichever
// claims it first (an atomic counter): the caller always works on its own
// job, so a late or busy worker only means the caller runs more chunks.
// Which thread runs a chunk must not change its result (the callers' chunks
// write disjoint outputs).
//
// One job at a time: a Run while another thread's Run is in progress runs
// all its chunks on its own thread (several callers at once are correct,
// each just single-threaded apart from the one holding the pool).
//
// Hand-off: after its last chunk a worker spins (pause) for kSpinMicroseconds
// looking for the next job, then sleeps on a condition variable; Run wakes
// sleeping workers (≈ the cost of a futex wake). The workers are created on
// the first Instance() call and never destroyed (the pool is leaked on
// purpose: no thread is joined during static destruction, and Apply stays
// usable from other static destructors).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace exclone::clone::internal {

class WorkerPool {
 public:
  /// Must not throw (a worker would std::terminate).
  using ChunkFn = void (*)(void* context, int chunk);
  /// How long an idle worker spins before it sleeps.
  static constexpr int kSpinMicroseconds = 200;
  /// Chunks of one job (more are run on the calling thread alone).
  static constexpr int kMaxChunks = 4095;

  /// The pool: std::thread::hardware_concurrency() − 1 workers (0 on a
  /// single hardware thread, or when threads cannot be created), made on
  /// the first call. Thread-safe.
  static WorkerPool& Instance();

  int num_workers() const { return static_cast<int>(workers_.size()); }

  /// Runs fn(context, c) for every c in [0, num_chunks) and returns when
  /// all have returned, on this thread and at most `max_workers` workers
  /// (and fewer than num_chunks). Returns how many chunks workers ran (0:
  /// all on this thread). Safe to call from several threads at once.
  int Run(int num_chunks, ChunkFn fn, void* context, int max_workers);

  /// Run with a callable f(int chunk). An exception thrown by a chunk is
  /// caught where it was thrown (the other chunks still run) and rethrown
  /// here after all returned: the lowest chunk's, which is what a serial
  /// loop over the chunks would have thrown first.
  template <typename F>
  int RunChunks(int num_chunks, F& f, int max_workers = kMaxChunks) {
    struct Context {
      F* f;
      std::mutex mutex;
      int failed_chunk = -1;
      std::exception_ptr error;
    } ctx{&f, {}, -1, nullptr};
    const int by_workers = Run(
        num_chunks,
        [](void* p, int c) {
          Context& x = *static_cast<Context*>(p);
          try {
            (*x.f)(c);
          } catch (...) {
            std::lock_guard<std::mutex> lock(x.mutex);
            if (x.failed_chunk < 0 || c < x.failed_chunk) {
              x.failed_chunk = c;
              x.error = std::current_exception();
            }
          }
        },
        static_cast<void*>(&ctx), max_workers);
    if (ctx.error) std::rethrow_exception(ctx.error);
    return by_workers;
  }

  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

 private:
  explicit WorkerPool(int num_workers);
  void WorkerLoop();
  // Claims the next chunk of job `generation` (false: none left, or
  // another job).
  bool TryClaim(std::uint64_t generation, int* chunk);
  // A worker joins the current job if it has chunks left and fewer workers
  // than it allows (its generation in *generation).
  bool TryJoin(std::uint64_t* generation);

  // state_ = generation (24 bits) | workers allowed (8) | workers joined (8)
  // | number of chunks (12) | next chunk (12). A join or a claim is a
  // compare-exchange on the whole word, so it can only take a chunk of the
  // job it saw.
  std::atomic<std::uint64_t> state_{0};
  std::atomic<int> done_{0};
  // Written by the job's owner before it publishes state_, read by a worker
  // only after it claimed a chunk of that job (the job then cannot end).
  ChunkFn fn_ = nullptr;
  void* context_ = nullptr;
  std::mutex job_mutex_;  // held by the owner of the current job
  std::mutex sleep_mutex_;
  std::condition_variable wake_;
  std::atomic<int> sleepers_{0};
  std::vector<std::thread> workers_;
};

}  // namespace exclone::clone::internal
