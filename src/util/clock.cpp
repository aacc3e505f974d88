#include "util/clock.hpp"

#include <ctime>

namespace dsr {

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}

StageTimer::StageTimer(RenderStats &stats, std::string stage)
    : stats_(stats), stage_(std::move(stage)), wall_start_(std::chrono::steady_clock::now()),
      cpu_start_(process_cpu_ms()) {}

StageTimer::~StageTimer() {
  StageTime &t = stats_.stages[stage_];
  t.wall_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall_start_).count();
  t.cpu_ms += process_cpu_ms() - cpu_start_;
}

} // namespace dsr
