// `dsr compare TEST.exr REF.exr`: a GPU image checked against the reference, channel by channel.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace dsr {

struct CompareOptions {
  std::vector<std::string> channels;                    // empty: every channel of REF
  std::vector<std::pair<std::string, std::string>> map; // TEST channel name -> REF channel name
  std::optional<double> max_abs, max_rel, rmse;         // tolerances
  std::optional<double> allow_pixels;                   // pixels allowed over max_abs / max_rel ...
  bool allow_pixels_percent = false;                    // ... as a share of compared pixels (%)
  bool ignore_edges = false;               // leave out pixels whose REF id.inst / id.prim changes in the 3x3
  double rel_floor = 1e-3;                 // relative error = |test - ref| / max(|ref|, rel_floor)
  uint64_t max_memory = uint64_t(8) << 30; // --max-memory: for both images' pixels, checked before reading them
};

// Error statistics of one channel, or of a layer (its channels together), over the compared
// pixels: both values finite, not left out by --ignore-edges. Non-finite values are counted per
// image and never enter the metrics.
struct ErrorStats {
  std::string name;
  uint64_t compared = 0;
  double max_abs = 0.0;
  int max_abs_x = -1, max_abs_y = -1;
  double max_rel = 0.0;
  double mean_abs = 0.0, rmse = 0.0;
  double psnr = 0.0;                   // 20 log10(1 / rmse), peak 1 as OpenImageIO's compare; inf if rmse = 0
  uint64_t over_abs = 0, over_rel = 0; // values over --max-abs, --max-rel
  uint64_t test_nan = 0, test_inf = 0, ref_nan = 0, ref_inf = 0;
};

struct CompareReport {
  int width = 0, height = 0;
  std::vector<ErrorStats> channels, layers;
  uint64_t pixels = 0, pixels_compared = 0, pixels_ignored_edges = 0;
  uint64_t pixels_over = 0;          // a compared channel over --max-abs or --max-rel, or non-finite in TEST only
  uint64_t pixels_allowed = 0;       // from --allow-pixels
  std::vector<std::string> failures; // one line per exceeded tolerance; empty: passed
  std::vector<float> error;          // per pixel, the largest absolute error over the compared channels

  bool passed() const { return failures.empty(); }
  std::string to_json() const;
  std::string summary() const; // one screen for a terminal
};

// Reads both files (any OpenEXR, not only dsr's) and compares the chosen channels. Throws
// dsr::Error for unreadable files, different sizes or a missing channel (naming which).
CompareReport compare_images(const std::filesystem::path &test, const std::filesystem::path &ref,
                             const CompareOptions &options);

// The per-pixel error as a heat map: .exr (the raw error, one channel) or .png (viridis, 0 to
// the largest error, with a legend of the scale). Written atomically.
void write_heatmap(const std::filesystem::path &file, const CompareReport &report);

} // namespace dsr
