#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "app/commands.hpp"
#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "output/atomic_file.hpp"

namespace dsr::app {
namespace {

struct CompareArgs {
  std::string test, ref, channels, allow_pixels, report_file, heatmap_file;
  std::vector<std::string> map;
  CompareOptions options;
  uint64_t max_memory_mib = CompareOptions{}.max_memory >> 20;
};

int run_compare(CompareArgs args) {
  CompareOptions &o = args.options;
  o.max_memory = args.max_memory_mib << 20;
  std::istringstream list(args.channels);
  for (std::string name; std::getline(list, name, ',');)
    if (!name.empty()) o.channels.push_back(name);
  for (const std::string &m : args.map) {
    const size_t eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size()) throw Error("--map", "'" + m + "' is not TEST=REF");
    o.map.emplace_back(m.substr(0, eq), m.substr(eq + 1));
  }
  if (!args.allow_pixels.empty()) {
    std::string text = args.allow_pixels;
    o.allow_pixels_percent = text.back() == '%';
    if (o.allow_pixels_percent) text.pop_back();
    try {
      size_t used = 0;
      o.allow_pixels = std::stod(text, &used);
      if (used != text.size() || *o.allow_pixels < 0.0) throw std::invalid_argument(text);
    } catch (const std::exception &) {
      throw Error("--allow-pixels", "'" + args.allow_pixels + "' is not N or P%");
    }
  }
  const CompareReport report = compare_images(args.test, args.ref, o);
  std::cout << report.summary();
  if (!args.report_file.empty()) write_text_atomically(args.report_file, report.to_json());
  if (!args.heatmap_file.empty()) write_heatmap(args.heatmap_file, report);
  return report.passed() ? 0 : 1;
}

} // namespace

std::function<int()> add_compare_command(CLI::App &cli) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App *cmd = cli.add_subcommand("compare", "Compare an image with a reference, channel by channel; exit 1 when "
                                                "a tolerance is exceeded.");
  cmd->add_option("test", args->test, "the image under test (any OpenEXR file)")->required();
  cmd->add_option("ref", args->ref, "the reference (any OpenEXR file)")->required();
  cmd->add_option("--channels", args->channels, "REF channels to compare, e.g. R,G,B,N.X (default: every float one)");
  cmd->add_option("--map", args->map, "compare TEST's channel with REF's of another name: TEST=REF (repeatable)");
  cmd->add_option("--max-abs", args->options.max_abs, "largest absolute error allowed per value");
  cmd->add_option("--max-rel", args->options.max_rel, "largest relative error allowed per value");
  cmd->add_option("--rel-floor", args->options.rel_floor,
                  "relative error = |test - ref| / max(|ref|, this) (default 1e-3)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--rmse", args->options.rmse, "largest RMSE allowed per channel");
  cmd->add_option("--allow-pixels", args->allow_pixels, "pixels allowed over --max-abs/--max-rel: N, or P%");
  cmd->add_flag("--ignore-edges", args->options.ignore_edges,
                "leave out pixels whose REF id.inst/id.prim changes in their 3x3 neighbourhood");
  cmd->add_option("--report", args->report_file, "write every metric as JSON");
  cmd->add_option("--max-memory", args->max_memory_mib, "MiB for the pixels of both images (default 8192)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 30));
  cmd->add_option("--heatmap", args->heatmap_file, "write the per-pixel error: .png (viridis, with legend) or .exr");
  return [args] { return run_compare(*args); };
}

} // namespace dsr::app
