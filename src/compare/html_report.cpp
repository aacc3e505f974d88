#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

#include "compare/report_page.hpp" // kReportPage: src/compare/report_page.html, embedded by CMake
#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

namespace {

// RFC 4648 base64, for the pixels the page embeds.
std::string base64(const unsigned char *data, size_t size) {
  static const char table[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  for (size_t i = 0; i < size; i += 3) {
    const uint32_t a = data[i], b = i + 1 < size ? data[i + 1] : 0, c = i + 2 < size ? data[i + 2] : 0;
    const uint32_t v = (a << 16) | (b << 8) | c;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < size ? table[(v >> 6) & 63] : '=';
    out += i + 2 < size ? table[v & 63] : '=';
  }
  return out;
}

// JSON inside a <script> element: "</" would end the element early.
std::string script_safe(std::string json) {
  for (size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at + 3))
    json.replace(at, 2, "<\\/");
  return json;
}

void replace_once(std::string &page, const std::string &key, const std::string &with) {
  const size_t at = page.find(key);
  if (at != std::string::npos) page.replace(at, key.size(), with);
}

} // namespace

void write_html_report(const std::filesystem::path &file, const CompareReport &report,
                       const std::filesystem::path &test, const std::filesystem::path &ref, HeatmapScale scale) {
  if (report.kept_channels.empty())
    throw Error(file.string(), "the HTML report needs the compared values (compare with keep_values)");
  const size_t n = size_t(report.width) * size_t(report.height), K = report.kept_channels.size();
  // Planes: TEST's channels, REF's, the per-pixel error, the compared mask (0 or 1).
  std::vector<float> planes;
  planes.reserve(n * (2 * K + 2));
  for (const auto *set : {&report.test_values, &report.ref_values})
    for (const std::vector<float> &p : *set)
      planes.insert(planes.end(), p.begin(), p.end());
  planes.insert(planes.end(), report.error.begin(), report.error.end());
  for (const uint8_t c : report.compared)
    planes.push_back(float(c));

  const std::string summary = report.summary();
  const std::string first_line = summary.substr(0, summary.find('\n'));
  std::string last_line = summary;
  while (!last_line.empty() && last_line.back() == '\n')
    last_line.pop_back();
  last_line = last_line.substr(last_line.rfind('\n') + 1);
  nlohmann::ordered_json meta;
  meta["test"] = test.string();
  meta["ref"] = ref.string();
  meta["channels"] = report.kept_channels;
  meta["display"] = report.display == DisplayEncoding::Linear ? "linear"
                    : report.display == DisplayEncoding::Srgb ? "srgb"
                                                              : "gamma2.2";
  meta["max_code"] = double((uint64_t(1) << report.display_bits) - 1);
  meta["heatmap_scale"] = scale == HeatmapScale::Log ? "log" : scale == HeatmapScale::P99 ? "p99" : "linear";
  meta["heatmap_top"] = scale == HeatmapScale::P99 ? report.pixel_error.p99 : report.pixel_error.max_abs;
  meta["verdict_line"] = last_line;
  meta["summary_line"] = first_line;

  std::string page = kReportPage;
  const auto replace = nlohmann::json::error_handler_t::replace;
  replace_once(page, "@TITLE@", last_line.substr(0, last_line.find(' ')));
  replace_once(page, "@REPORT@", script_safe(report.to_json()));
  replace_once(page, "@META@", script_safe(meta.dump(-1, ' ', false, replace)));
  replace_once(page, "@PIXELS@",
               base64(reinterpret_cast<const unsigned char *>(planes.data()), planes.size() * sizeof(float)));
  write_text_atomically(file, page);
}

} // namespace dsr
