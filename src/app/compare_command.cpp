#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>

#include "app/commands.hpp"
#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "output/atomic_file.hpp"
#include "output/output_paths.hpp"

namespace dsr::app {
namespace {

struct CompareArgs {
  std::string test, ref, channels, allow_pixels, min_compared = "50%", ignore_edges, report_file, heatmap_file,
                                                 html_file;
  std::vector<std::string> map;
  HeatmapScale heatmap_scale = HeatmapScale::P99;
  CompareOptions options;
  uint64_t max_memory_mib = CompareOptions{}.max_memory >> 20;
};

// "N" or "P%" (a share when `percent` is given), non-negative.
double parse_count(const std::string &flag, const std::string &value, bool *percent) {
  std::string text = value;
  const bool is_percent = !text.empty() && text.back() == '%';
  if (is_percent) text.pop_back();
  if (percent) *percent = is_percent;
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !(v >= 0.0)) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception &) {
    throw Error(flag, "'" + value + "' is not " + (percent ? "N or P%" : "P%"));
  }
}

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
  if (!args.allow_pixels.empty())
    o.allow_pixels = parse_count("--allow-pixels", args.allow_pixels, &o.allow_pixels_percent);
  if (args.min_compared.empty() || args.min_compared.back() != '%')
    throw Error("--min-compared", "'" + args.min_compared + "' is not P% (a share of the covered pixels)");
  o.min_compared_percent = parse_count("--min-compared", args.min_compared, nullptr);
  if (!args.ignore_edges.empty()) {
    if (args.ignore_edges == "silhouettes")
      o.ignore_edges = EdgeMask::Silhouettes;
    else if (args.ignore_edges == "triangles")
      o.ignore_edges = EdgeMask::Triangles;
    else
      throw Error("--ignore-edges", "'" + args.ignore_edges + "' is not silhouettes or triangles");
  }
  if (o.display == DisplayEncoding::Linear && o.max_codes)
    throw Error("--max-codes", "needs --display srgb or gamma2.2 (code values of a display encoding)");
  if (o.display != DisplayEncoding::Linear && (o.max_abs || o.max_rel))
    throw Error(o.max_abs ? "--max-abs" : "--max-rel",
                "is a linear tolerance; with --display the tolerance is --max-codes");
  refuse_clobbering({{"--report", args.report_file}, {"--heatmap", args.heatmap_file}, {"--html", args.html_file}},
                    {{"TEST", args.test}, {"REF", args.ref}});
  o.keep_values = !args.html_file.empty();
  const CompareReport report = compare_images(args.test, args.ref, o);
  std::cout << report.summary();
  if (!args.report_file.empty()) write_text_atomically(args.report_file, report.to_json());
  if (!args.heatmap_file.empty()) write_heatmap(args.heatmap_file, report, args.heatmap_scale);
  if (!args.html_file.empty()) write_html_report(args.html_file, report, args.test, args.ref, args.heatmap_scale);
  return report.verdict() == Verdict::Failed ? 1 : 0;
}

} // namespace

std::function<int()> add_compare_command(CLI::App &cli) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App *cmd = cli.add_subcommand(
      "compare", "Compare an image with a reference, channel by channel. Exit 1 when a tolerance is exceeded or too "
                 "few pixels were compared; with no tolerance nothing is checked (exit 0, and it says so).");
  cmd->add_option("test", args->test,
                  "the image under test: EXR (data window placed in its display window), PFM (bottom-up rows "
                  "turned), PNG, JPEG, HDR, TIFF")
      ->required();
  cmd->add_option("ref", args->ref, "the reference, in any of the same formats (dsr's EXR gives coverage and ids)")
      ->required();
  cmd->add_option("--channels", args->channels,
                  "REF channels to compare, e.g. R,G,B,N.X (default: every float one; R,G,B with --display)");
  cmd->add_option("--map", args->map, "compare TEST's channel with REF's of another name: TEST=REF (repeatable)");
  cmd->add_option("--max-abs", args->options.max_abs, "largest absolute error allowed per value (linear)");
  cmd->add_option("--max-rel", args->options.max_rel, "largest relative error allowed per value (linear)");
  cmd->add_option("--rel-floor", args->options.rel_floor,
                  "relative error = |test - ref| / max(|ref|, this) (default 1e-3)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--rmse", args->options.rmse, "largest RMSE allowed per channel");
  cmd->add_option("--max-codes", args->options.max_codes,
                  "largest error allowed per value in display code values (with --display srgb|gamma2.2)");
  cmd->add_option("--allow-pixels", args->allow_pixels,
                  "pixels allowed over --max-abs/--max-rel/--max-codes: N, or P% of the compared pixels");
  cmd->add_option("--shift-tolerance", args->options.shift_tolerance,
                  "measure each TEST value against REF's range over the (2N+1)^2 neighbourhood (default 0)")
      ->check(CLI::Range(0, 16));
  cmd->add_flag("--ignore-edges{silhouettes}", args->ignore_edges,
                "leave out REF's silhouettes: where id.inst, id.mat or coverage changes in the 3x3 neighbourhood or Z "
                "jumps by more than --edge-depth; --ignore-edges=triangles leaves out every triangle edge");
  cmd->add_option("--edge-depth", args->options.edge_depth,
                  "relative view-depth jump that makes a silhouette (default 0.01)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--min-compared", args->min_compared,
                  "fail unless at least this share of the covered pixels was compared (default 50%)");
  cmd->add_flag("--all-pixels", args->options.all_pixels,
                "count every pixel, background too (default: the pixels REF covers, A > 0)");
  static const std::map<std::string, DisplayEncoding> displays = {
      {"linear", DisplayEncoding::Linear}, {"srgb", DisplayEncoding::Srgb}, {"gamma2.2", DisplayEncoding::Gamma22}};
  cmd->add_option_function<std::string>(
         "--display", [args](const std::string &name) { args->options.display = displays.at(name); },
         "compare as: linear (float values; an 8-bit image is refused), srgb or gamma2.2 (display code "
         "values: float clamped to [0, 1], encoded, rounded; an 8-bit image taken as encoded) (default linear)")
      ->check(CLI::IsMember({"linear", "srgb", "gamma2.2"}));
  cmd->add_option("--bits", args->options.display_bits, "bits per display code value: 8, 10 or 16 (default 8)")
      ->check(CLI::IsMember({8, 10, 16}));
  cmd->add_option("--report", args->report_file, "write every metric as JSON");
  cmd->add_option("--max-memory", args->max_memory_mib, "MiB for the pixels of both images (default 8192)")
      ->check(CLI::Range(uint64_t(1), uint64_t(1) << 30));
  cmd->add_option("--heatmap", args->heatmap_file,
                  "write the per-pixel error: .png (viridis, pixels not compared grey, with legend) or .exr");
  cmd->add_option("--html", args->html_file,
                  "write one self-contained page for a reviewer: TEST, REF and the heat map, wipe and flip, zoom "
                  "with pixel values, the checks and tables, the verdict");
  static const std::map<std::string, HeatmapScale> scales = {
      {"linear", HeatmapScale::Linear}, {"log", HeatmapScale::Log}, {"p99", HeatmapScale::P99}};
  cmd->add_option_function<std::string>(
         "--heatmap-scale", [args](const std::string &name) { args->heatmap_scale = scales.at(name); },
         "heat map colours: linear (0 to max), log (4 decades below max), p99 (0 to the 99th percentile; "
         "default)")
      ->check(CLI::IsMember({"linear", "log", "p99"}));
  return [args] { return run_compare(*args); };
}

} // namespace dsr::app
