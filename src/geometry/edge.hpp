// Edge functions in 24.8 fixed point and where a pixel is sampled (docs/design.md §3).
#pragma once

#include <cstdint>

#include "geometry/bins.hpp"

namespace dsr {

struct Edge {
  int64_t a, b, c; // E(px, py) = a * px + b * py + c, at sample positions in 1/256 pixel
  bool top_left;
};

// E_ij(p) = (x_j - x_i)(p_y - y_i) - (y_j - y_i)(p_x - x_i): >= 0 inside for positive area.
// Top-left rule (y down): left edges go up (dy < 0), top edges are horizontal going right.
inline Edge make_edge(int32_t xi, int32_t yi, int32_t xj, int32_t yj) {
  const int64_t dx = int64_t(xj) - xi, dy = int64_t(yj) - yi;
  return {-dy, dx, dy * xi - dx * yi, dy < 0 || (dy == 0 && dx > 0)};
}

// Where pixel `pixel` is sampled, in 1/256 pixel: `offset` from its top-left corner.
inline int64_t sample_coordinate(int pixel, int offset) { return int64_t(pixel) * kSubpixel + offset; }

} // namespace dsr
