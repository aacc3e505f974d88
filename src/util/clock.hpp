// Clocks any stage may read: wall time for the per-phase counters of a stage.
#pragma once

#include <chrono>
#include <cstdint>

namespace dsr {

// Nanoseconds of wall time since `since`.
inline uint64_t elapsed_ns(std::chrono::steady_clock::time_point since) {
  return uint64_t(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - since).count());
}

} // namespace dsr
