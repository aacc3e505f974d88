// A screen-space technique's ambient occlusion against the rays': over the covered pixels, and
// over the band around depth discontinuities where screen-space methods halo.
#include <algorithm>
#include <cmath>
#include <vector>

#include "dsr/ambient_occlusion.hpp"

namespace dsr {
namespace {

// A covered pixel next to the sky, or whose 3 x 3 neighbour's view depth differs from its own by
// more than this share of the nearer, is a depth discontinuity.
constexpr float kDiscontinuityDepthJump = 0.05f;

// Marks the pixels within `radius` (Chebyshev distance) of a marked one: a row pass, then a column pass.
std::vector<uint8_t> dilate(const std::vector<uint8_t> &in, int w, int h, int radius) {
  std::vector<uint8_t> rows(in.size()), out(in.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t any = 0;
      for (int k = std::max(0, x - radius); k <= std::min(w - 1, x + radius) && !any; ++k)
        any = in[size_t(y) * size_t(w) + size_t(k)];
      rows[size_t(y) * size_t(w) + size_t(x)] = any;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t any = 0;
      for (int k = std::max(0, y - radius); k <= std::min(h - 1, y + radius) && !any; ++k)
        any = rows[size_t(k) * size_t(w) + size_t(x)];
      out[size_t(y) * size_t(w) + size_t(x)] = any;
    }
  return out;
}

} // namespace

std::vector<uint8_t> depth_discontinuity_band(const GBuffer &gb, const Camera &camera, int radius) {
  const int w = gb.width, h = gb.height;
  std::vector<float> z(gb.pixel_count());
  for (size_t i = 0; i < z.size(); ++i)
    z[i] = gb.covered(i) ? camera.view_depth(gb.depth[i]) : INFINITY;
  std::vector<uint8_t> edge(z.size(), 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      if (!gb.covered(i)) continue;
      for (int dy = -1; dy <= 1 && !edge[i]; ++dy)
        for (int dx = -1; dx <= 1 && !edge[i]; ++dx) {
          const int nx = std::clamp(x + dx, 0, w - 1), ny = std::clamp(y + dy, 0, h - 1);
          const float n = z[size_t(ny) * size_t(w) + size_t(nx)];
          edge[i] = !(std::abs(n - z[i]) <= kDiscontinuityDepthJump * std::min(n, z[i]));
        }
    }
  return dilate(edge, w, h, radius);
}

AoError ao_error(const Plane<float> &ao, const Plane<float> &reference, const GBuffer &gb, const Camera &camera) {
  const std::vector<uint8_t> band = depth_discontinuity_band(gb, camera, kAoEdgeBand);
  double squared = 0.0, edge_squared = 0.0;
  AoError e;
  for (size_t i = 0; i < gb.pixel_count(); ++i) {
    if (!gb.covered(i)) continue;
    const double d = double(ao[i]) - double(reference[i]);
    squared += d * d;
    ++e.pixels;
    if (band[i]) {
      edge_squared += d * d;
      ++e.edge_pixels;
    }
  }
  e.rmse = e.pixels ? std::sqrt(squared / double(e.pixels)) : 0.0;
  e.psnr_db = e.rmse > 0.0 ? -20.0 * std::log10(e.rmse) : INFINITY; // the peak is 1
  e.edge_rmse = e.edge_pixels ? std::sqrt(edge_squared / double(e.edge_pixels)) : 0.0;
  return e;
}

} // namespace dsr
