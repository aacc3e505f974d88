// Exposure: a manual factor, a camera's EV100, or Reinhard's automatic key over the log average.
#include <algorithm>
#include <cmath>
#include <iterator>
#include <vector>

#include <tbb/parallel_for.h>

#include "dsr/error.hpp"
#include "dsr/post.hpp"

namespace dsr {
namespace {

// Lagarde & de Rousiers 2014, eq. 19: the saturation-based sensitivity's 78 / (100 K) with K =
// 12.5 and q = 0.65 gives a maximum luminance of 1.2 2^EV100.
constexpr double kEv100MaxLuminanceFactor = 1.2;

// The value at rank floor(p / 100 (n - 1)) of `values` (reordered).
float value_at_percentile(std::vector<float> &values, float percentile) {
  const size_t rank = size_t(std::floor(double(percentile) / 100.0 * double(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(rank), values.end());
  return values[rank];
}

bool valid_luminance(float l) { return std::isfinite(l) && l >= 0.0f; }

} // namespace

LogAverage log_average_luminance(const RgbImage &image, float delta, float low_percentile, float high_percentile) {
  const size_t w = size_t(image.width), h = size_t(image.height);
  std::vector<float> lum(w * h);
  for (size_t i = 0; i < lum.size(); ++i)
    lum[i] = luminance(image.at(i));
  float low = 0.0f, high = INFINITY;
  if (low_percentile > 0.0f || high_percentile < 100.0f) {
    std::vector<float> ranked;
    std::copy_if(lum.begin(), lum.end(), std::back_inserter(ranked), valid_luminance);
    if (!ranked.empty()) {
      low = value_at_percentile(ranked, low_percentile);
      high = value_at_percentile(ranked, high_percentile);
    }
  }
  // Each row summed in double, then the rows in order: the same sum for any thread count.
  std::vector<double> row_sum(h, 0.0);
  std::vector<size_t> row_kept(h, 0), row_invalid(h, 0);
  tbb::parallel_for(size_t(0), h, [&](size_t y) {
    for (size_t x = 0; x < w; ++x) {
      const float l = lum[y * w + x];
      if (!valid_luminance(l)) {
        ++row_invalid[y];
      } else if (l >= low && l <= high) {
        row_sum[y] += std::log(double(delta) + double(l));
        ++row_kept[y];
      }
    }
  });
  LogAverage a;
  double sum = 0.0;
  for (size_t y = 0; y < h; ++y) {
    sum += row_sum[y];
    a.pixels += row_kept[y];
    a.invalid += row_invalid[y];
  }
  a.luminance = a.pixels == 0 ? 0.0 : std::exp(sum / double(a.pixels));
  return a;
}

Exposure expose(const ExposureStage &s, const RgbImage &image) {
  Exposure e;
  double scale = std::exp2(double(s.compensation));
  if (s.mode == ExposureMode::Ev100) scale /= kEv100MaxLuminanceFactor * std::exp2(double(s.ev100));
  if (s.mode == ExposureMode::Auto) {
    e.average = log_average_luminance(image, s.delta, s.low_percentile, s.high_percentile);
    scale *= double(s.key) / e.average.luminance;
  }
  e.scale = float(scale);
  if (!std::isfinite(e.scale) || !(e.scale > 0.0f))
    throw Error("post stage exposure",
                "gives a factor of " + std::to_string(scale) +
                    (s.mode == ExposureMode::Auto ? " (the image's log-average luminance is not positive)" : "") +
                    ": not a finite positive number");
  return e;
}

} // namespace dsr
