// How the post stages read an image, as a GPU sampler with clamped addressing does: texel (x, y)
// with the coordinates clamped to the image, and bilinear filtering at (u, v) in texel units,
// texel centres at half-integers, in float.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace dsr {

struct ClampedTexels {
  int width = 0, height = 0;
  size_t operator()(int x, int y) const {
    return size_t(std::clamp(y, 0, height - 1)) * size_t(width) + size_t(std::clamp(x, 0, width - 1));
  }
};

// fetch(x, y) of the 2 x 2 texels around (u, v), weighted bilinearly.
template <typename Fetch> auto bilinear(float u, float v, Fetch fetch) {
  const float x0 = std::floor(u - 0.5f), y0 = std::floor(v - 0.5f);
  const float fx = u - 0.5f - x0, fy = v - 0.5f - y0;
  const int x = int(x0), y = int(y0);
  const auto top = fetch(x, y) * (1.0f - fx) + fetch(x + 1, y) * fx;
  const auto bottom = fetch(x, y + 1) * (1.0f - fx) + fetch(x + 1, y + 1) * fx;
  return top * (1.0f - fy) + bottom * fy;
}

} // namespace dsr
