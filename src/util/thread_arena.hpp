// The threads a stage runs on: a TBB arena of exactly the number asked for.
#pragma once

#include <algorithm>
#include <optional>
#include <thread>
#include <utility>

#include <tbb/global_control.h>
#include <tbb/task_arena.h>

namespace dsr {

// One thread per hardware thread where `threads` is 0, else `threads`.
inline int thread_count(int threads) {
  return threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
}

// A TBB arena of thread_count(threads) threads. TBB caps every arena at the machine's hardware
// threads unless the process's limit is raised (and says so on stderr): where more are asked
// for, this raises it for the arena's lifetime, so that 8 threads are 8 on a 2-core machine too,
// as the tests of identical results for any thread count need.
class ThreadArena {
public:
  explicit ThreadArena(int threads) : threads_(thread_count(threads)), arena_(threads_) {
    if (size_t(threads_) > tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism))
      limit_.emplace(tbb::global_control::max_allowed_parallelism, size_t(threads_));
  }
  int threads() const { return threads_; }
  template <typename F> decltype(auto) execute(F &&f) { return arena_.execute(std::forward<F>(f)); }

private:
  int threads_;
  std::optional<tbb::global_control> limit_;
  tbb::task_arena arena_;
};

} // namespace dsr
