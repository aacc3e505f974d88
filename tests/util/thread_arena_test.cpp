// A stage's threads are the number asked for, also beyond the machine's hardware threads: the
// tests of identical results for 3 or 8 threads rely on it on a 2-core machine.
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include "util/thread_arena.hpp"

namespace dsr {
namespace {

// The distinct threads that run `tasks` tasks of 2 ms each in `arena`: with a hundred a thread,
// long enough for every worker to join.
size_t threads_that_ran(ThreadArena &arena, int tasks) {
  std::set<std::thread::id> ids;
  std::mutex mutex;
  arena.execute([&] {
    tbb::parallel_for(0, tasks, [&](int) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      const std::lock_guard lock(mutex);
      ids.insert(std::this_thread::get_id());
    });
  });
  return ids.size();
}

TEST(ThreadArena, RunsTheThreadsAskedForBeyondTheHardwareThreads) {
  const int beyond = int(std::thread::hardware_concurrency()) + 2;
  ThreadArena arena(beyond);
  EXPECT_EQ(arena.threads(), beyond);
  EXPECT_EQ(threads_that_ran(arena, 100 * beyond), size_t(beyond));
  ThreadArena one(1);
  EXPECT_EQ(threads_that_ran(one, 20), 1u);
  EXPECT_EQ(ThreadArena(0).threads(), int(std::thread::hardware_concurrency()));
}

} // namespace
} // namespace dsr
