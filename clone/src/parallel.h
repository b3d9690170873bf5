// Private helper of exclone::clone: a deterministic parallel loop over
// contiguous index ranges on std::thread (the project does not use OpenMP).
//
// Every per-item result is written to its own slot, so the output does not
// depend on the thread count; reductions (counters) are done by the caller
// per chunk and summed in chunk order. An exception thrown in a chunk is
// rethrown after all threads joined; the lowest chunk's wins, which is the
// exception a serial loop would have thrown first.
#pragma once

#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace exclone::clone::internal {

/// `requested` > 0: that many threads; 0: std::thread::hardware_concurrency
/// (at least 1).
inline int ResolveThreads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

/// Calls fn(chunk, begin, end) for contiguous chunks covering [0, n), one
/// chunk per thread (at most `num_threads` chunks, none smaller than
/// `min_chunk` items unless n is). Chunk c covers a range before chunk c+1.
/// Returns the number of chunks used.
template <typename Fn>
int ParallelChunks(int n, int num_threads, int min_chunk, Fn&& fn) {
  if (n <= 0) return 0;
  const int threads = std::max(
      1, std::min(ResolveThreads(num_threads), n / std::max(1, min_chunk)));
  if (threads == 1) {
    fn(0, 0, n);
    return 1;
  }
  std::vector<std::exception_ptr> errors(threads);
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  auto run = [&](int c) {
    const int begin = static_cast<int>(static_cast<long long>(n) * c / threads);
    const int end =
        static_cast<int>(static_cast<long long>(n) * (c + 1) / threads);
    try {
      fn(c, begin, end);
    } catch (...) {
      errors[c] = std::current_exception();
    }
  };
  for (int c = 1; c < threads; ++c) pool.emplace_back(run, c);
  run(0);
  for (std::thread& t : pool) t.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return threads;
}

/// Runs a() and b() concurrently (b on a second thread when num_threads
/// allows), rethrowing a's exception first, then b's.
template <typename A, typename B>
void ParallelInvoke(int num_threads, A&& a, B&& b) {
  if (ResolveThreads(num_threads) < 2) {
    a();
    b();
    return;
  }
  std::exception_ptr eb;
  std::thread t([&] {
    try {
      b();
    } catch (...) {
      eb = std::current_exception();
    }
  });
  std::exception_ptr ea;
  try {
    a();
  } catch (...) {
    ea = std::current_exception();
  }
  t.join();
  if (ea) std::rethrow_exception(ea);
  if (eb) std::rethrow_exception(eb);
}

}  // namespace exclone::clone::internal
