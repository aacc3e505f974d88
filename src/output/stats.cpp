#include "dsr/stats.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

#include "dsr/error.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

std::string RenderStats::to_json() const {
  nlohmann::ordered_json j;
  j["timings_ms"] = nlohmann::ordered_json::object();
  j["cpu_ms"] = nlohmann::ordered_json::object();
  for (const auto &[name, t] : stages) {
    j["timings_ms"][name] = t.wall_ms;
    j["cpu_ms"][name] = t.cpu_ms;
  }
  j["counters"] = nlohmann::ordered_json::object();
  for (const auto &[name, v] : counters)
    j["counters"][name] = v;
  for (const auto &[name, v] : measures)
    j["counters"][name] = v;
  j["run"] = nlohmann::ordered_json::object();
  for (const auto &[name, v] : run)
    j["run"][name] = v;
  // Channel names, file names and glTF names need not be UTF-8: invalid bytes become U+FFFD.
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
}

void write_stats_json(const std::filesystem::path &file, const RenderStats &stats) {
  write_text_atomically(file, stats.to_json());
}

} // namespace dsr
