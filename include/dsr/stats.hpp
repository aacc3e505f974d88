// Render statistics: stage timings (wall and CPU summed over threads) and named counters,
// written as the `--stats` JSON of docs/formats.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include "dsr/counters.hpp"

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

// Adds every counter of `c` (a struct declared with DSR_COUNTERS) to the stats by its rule.
template <typename Counters> void add_counters(RenderStats &stats, const Counters &c) {
  Counters::for_each_counter([&](const char *name, CounterRule rule, uint64_t Counters::*m) {
    const uint64_t v = c.*m;
    switch (rule) {
    case CounterRule::Sum: stats.add(name, v); break;
    case CounterRule::Max: stats.counters[name] = std::max(stats.counters[name], v); break;
    case CounterRule::Last: stats.counters[name] = v; break;
    case CounterRule::NsAsMs: stats.measures[name] += double(v) * 1e-6; break;
    }
  });
}

// Written atomically (temporary file, then rename).
void write_stats_json(const std::filesystem::path &file, const RenderStats &stats);

} // namespace dsr
