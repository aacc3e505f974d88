// Clocks any stage may read: wall time for the per-phase counters of a stage, process CPU time,
// and the timer of a stage in the stats.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "dsr/stats.hpp"

namespace dsr {

// Nanoseconds of wall time since `since`.
inline uint64_t elapsed_ns(std::chrono::steady_clock::time_point since) {
  return uint64_t(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - since).count());
}

// Process CPU time in milliseconds (all threads).
double process_cpu_ms();

// Adds the wall and CPU time between construction and destruction to stats.stages[stage].
class StageTimer {
public:
  StageTimer(RenderStats &stats, std::string stage);
  ~StageTimer();
  StageTimer(const StageTimer &) = delete;
  StageTimer &operator=(const StageTimer &) = delete;

private:
  RenderStats &stats_;
  std::string stage_;
  std::chrono::steady_clock::time_point wall_start_;
  double cpu_start_;
};

} // namespace dsr
