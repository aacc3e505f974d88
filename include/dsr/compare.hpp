// `dsr compare TEST REF`: an image checked against the reference, channel by channel, with a
// verdict that says what was compared and which tolerance decided it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dsr/display.hpp"

namespace dsr {

// Which pixels near edges are left out of the comparison (REF's layers decide).
// Silhouettes: where REF's id.inst, id.mat or coverage (A > 0) changes in the 3x3
// neighbourhood, or its view depth Z jumps by more than `edge_depth` (relative); an object's
// interior is always compared. Triangles: where id.inst or id.prim changes (every triangle edge:
// on a dense mesh that is every pixel, which `min_compared_percent` then refuses to pass).
enum class EdgeMask : uint8_t { None, Silhouettes, Triangles };

// How the heat map scales the error to colours: Linear from 0 to the largest error; Log over
// four decades below it; P99 from 0 to the 99th percentile (a single hot pixel cannot wash the
// map out). Pixels not compared are grey.
enum class HeatmapScale : uint8_t { Linear, Log, P99 };

struct CompareOptions {
  std::vector<std::string> channels;                    // empty: every float channel of REF (R,G,B in display mode)
  std::vector<std::pair<std::string, std::string>> map; // TEST channel name -> REF channel name
  // Tolerances; with none of them, nothing is checked and the report says so.
  std::optional<double> max_abs, max_rel, rmse; // linear values
  std::optional<double> max_codes;              // display code values (display Srgb or Gamma22)
  std::optional<double> allow_pixels;           // pixels allowed over max_abs / max_rel / max_codes ...
  bool allow_pixels_percent = false;            // ... as a share of compared pixels (%)
  EdgeMask ignore_edges = EdgeMask::None;
  // Silhouettes: a pixel whose 1/Z departs from the line through its two neighbours (row, column
  // or diagonal) by more than edge_depth / Z is at a depth edge (a step of about that relative
  // size; planes and smooth slopes are not edges).
  double edge_depth = 0.01;
  double min_compared_percent = 50.0; // a verdict needs at least this share of the counted pixels compared
  // Each TEST value is measured against the range [min, max] of REF over the (2N+1)^2
  // neighbourhood (per channel): a one-pixel shift of an edge costs nothing, a wrong colour does.
  int shift_tolerance = 0;
  bool all_pixels = false; // count the background too; default: only pixels REF covers (A > 0)
  // How values are compared. Linear: as stored (float); an 8- or 16-bit integer image is refused,
  // since it holds display code values, not radiance. Srgb, Gamma22: both images as display code
  // values of `display_bits` (display_code()); an integer image of that depth is taken as already
  // encoded.
  DisplayEncoding display = DisplayEncoding::Linear;
  int display_bits = 8;                    // 8, 10 or 16
  double rel_floor = 1e-3;                 // relative error = |test - ref| / max(|ref|, rel_floor)
  uint64_t max_memory = uint64_t(8) << 30; // for both images' pixels, checked before reading them
  bool keep_values = false; // keep the first three compared channels of both images (for write_html_report)
};

// Error statistics of one channel, of a layer (its channels together), or of the pixels of one
// material or instance (their largest channel error), over the compared pixels.
struct ErrorStats {
  std::string name;
  uint64_t compared = 0; // values (channels) or pixels (materials, instances)
  double max_abs = 0.0;
  int max_abs_x = -1, max_abs_y = -1;
  double max_rel = 0.0;
  double mean_abs = 0.0, rmse = 0.0;
  double psnr = 0.0; // 20 log10(peak / rmse): peak 1 (linear) or the largest code; inf if rmse = 0
  // Nearest-rank percentiles of the absolute error: p50, p90, p99, p99.9 (channels only).
  double p50 = 0.0, p90 = 0.0, p99 = 0.0, p999 = 0.0;
  uint64_t over_abs = 0, over_rel = 0; // values (or pixels) over the absolute / relative tolerance
  uint64_t test_nan = 0, test_inf = 0, ref_nan = 0, ref_inf = 0;
};

// Pixels left out of the comparison, by the first rule that left each out.
struct LeftOut {
  uint64_t coverage = 0, instance = 0, material = 0, depth = 0; // EdgeMask::Silhouettes
  uint64_t triangle = 0;                                        // EdgeMask::Triangles
  uint64_t nonfinite = 0;                                       // no channel finite in both images
  bool depth_rule = false;                                      // Silhouettes found REF's Z and applied the depth rule
  uint64_t total() const { return coverage + instance + material + depth + triangle + nonfinite; }
};

// One tolerance and what it decided.
struct Check {
  std::string tolerance; // "max_abs", "max_rel", "max_codes", "rmse", "min_compared"
  double value = 0.0;
  bool passed = false;
  std::string detail; // e.g. "12 pixels over, 40 allowed"
};

enum class Verdict : uint8_t { NotChecked, Passed, Failed };

struct CompareReport {
  int width = 0, height = 0;
  DisplayEncoding display = DisplayEncoding::Linear;
  int display_bits = 8, shift_tolerance = 0;
  EdgeMask ignore_edges = EdgeMask::None;
  bool all_pixels = false, ref_has_alpha = false;
  std::vector<ErrorStats> channels, layers, materials, instances;
  uint64_t pixels = 0;
  uint64_t pixels_counted = 0; // REF covers them (A > 0), or every pixel with all_pixels
  uint64_t pixels_compared = 0;
  LeftOut left_out;
  uint64_t pixels_over = 0;    // a compared channel over a tolerance, or non-finite in TEST only
  uint64_t pixels_allowed = 0; // from allow_pixels
  ErrorStats pixel_error;      // the largest channel error of each compared pixel, with percentiles
  std::vector<Check> checks;   // one per tolerance given; empty: nothing was checked
  // Per pixel: the largest absolute error over the compared channels, and whether it was compared.
  std::vector<float> error;
  std::vector<uint8_t> compared;
  // With keep_values: the first (up to) three compared channels' values, as compared (linear or
  // display codes), of TEST and REF.
  std::vector<std::string> kept_channels;
  std::vector<std::vector<float>> test_values, ref_values;

  Verdict verdict() const;
  bool passed() const { return verdict() == Verdict::Passed; }
  std::string to_json() const;
  std::string summary() const; // one screen for a terminal
};

// Reads both files (EXR, PFM, PNG, JPEG, HDR, TIFF: whatever OpenImageIO reads; each EXR's data
// window placed in its display window) and compares the chosen channels. Throws dsr::Error for
// unreadable files, different sizes, a missing channel or an 8-bit image compared as linear
// (naming the file and the channel).
CompareReport compare_images(const std::filesystem::path &test, const std::filesystem::path &ref,
                             const CompareOptions &options);

// The per-pixel error as a heat map: .exr (the raw error, one channel) or .png (viridis on
// `scale`, pixels not compared grey, with a legend). Written atomically.
void write_heatmap(const std::filesystem::path &file, const CompareReport &report,
                   HeatmapScale scale = HeatmapScale::P99);

// One self-contained HTML page for the person reviewing a comparison (no network access, the
// pixels embedded): TEST, REF and the heat map side by side, a wipe and a flip between TEST and REF,
// zoom with the values of the pixel under the pointer, the checks, channel, material and instance
// tables and the verdict, all from the report's JSON. Needs a report made with keep_values.
// Written atomically.
void write_html_report(const std::filesystem::path &file, const CompareReport &report,
                       const std::filesystem::path &test, const std::filesystem::path &ref,
                       HeatmapScale scale = HeatmapScale::P99);

} // namespace dsr
