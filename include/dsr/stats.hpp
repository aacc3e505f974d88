// Render statistics: stage timings (wall and CPU summed over threads) and named counters,
// written as the `--stats` JSON of docs/formats.md.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

namespace dsr {

struct StageTime {
  double wall_ms = 0.0;
  double cpu_ms = 0.0; // process CPU time over the stage: the sum over all threads
};

struct RenderStats {
  std::map<std::string, StageTime> stages;
  std::map<std::string, uint64_t> counters;
  std::map<std::string, double> measures; // non-integer statistics (averages, ratios)
  std::map<std::string, std::string> run; // how the render ran (e.g. the SIMD target)

  void add(const std::string &counter, uint64_t value) { counters[counter] += value; }
  std::string to_json() const;
};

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

// Written atomically (temporary file, then rename).
void write_stats_json(const std::filesystem::path &file, const RenderStats &stats);

} // namespace dsr
