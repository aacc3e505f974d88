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

// Marks each element within `radius` steps of a marked one along its line: `lines` lines of
// `length` elements, the first of line l at l * line_stride, consecutive ones `step` apart.
void dilate_lines(const std::vector<uint8_t> &in, std::vector<uint8_t> &out, int lines, int length, size_t line_stride,
                  size_t step, int radius) {
  for (int l = 0; l < lines; ++l)
    for (int k = 0; k < length; ++k) {
      uint8_t any = 0;
      for (int j = std::max(0, k - radius); j <= std::min(length - 1, k + radius) && !any; ++j)
        any = in[size_t(l) * line_stride + size_t(j) * step];
      out[size_t(l) * line_stride + size_t(k) * step] = any;
    }
}

// Marks the pixels within `radius` (Chebyshev distance) of a marked one: a row pass, then a column pass.
std::vector<uint8_t> dilate(const std::vector<uint8_t> &in, int w, int h, int radius) {
  std::vector<uint8_t> rows(in.size()), out(in.size());
  dilate_lines(in, rows, h, w, size_t(w), 1, radius);
  dilate_lines(rows, out, w, h, 1, size_t(w), radius);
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
