// Bloom's glow: the bright pass blurred by a full-resolution Gaussian or by the
// downsample/upsample pyramid of Call of Duty: Advanced Warfare (Jimenez 2014).
#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "dsr/post.hpp"
#include "dsr/sampling.hpp"
#include "post/texel_sampling.hpp"

namespace dsr {
namespace {

RgbImage sized(int width, int height) {
  RgbImage image;
  image.width = width;
  image.height = height;
  for (Plane<float> &p : image.rgb)
    size_plane(p, size_t(width) * size_t(height));
  return image;
}

// Texel (x, y) and bilinear samples with clamped addressing.
glm::vec3 texel(const RgbImage &image, int x, int y) {
  return image.at(ClampedTexels{image.width, image.height}(x, y));
}
glm::vec3 sample(const RgbImage &image, float u, float v) {
  const ClampedTexels at{image.width, image.height};
  return bilinear(u, v, [&](int x, int y) { return image.at(at(x, y)); });
}

// Rows of `out` computed in parallel, each pixel by `pixel(x, y)`.
template <typename Pixel> void for_each_pixel(RgbImage &out, Pixel pixel) {
  tbb::parallel_for(0, out.height, [&](int y) {
    for (int x = 0; x < out.width; ++x)
      out.set(size_t(y) * size_t(out.width) + size_t(x), pixel(x, y));
  });
}

// A separable pass of `weights` (taps -r..r) across (dx = 1) or down (dy = 1).
// Each channel's plane row by row, the taps summed in order; clamping only where the taps reach
// past the image.
RgbImage convolve(const RgbImage &in, const std::vector<float> &weights, int dx, int dy) {
  RgbImage out = sized(in.width, in.height);
  const int r = int(weights.size() / 2), w = in.width, h = in.height;
  const ClampedTexels at{w, h};
  const ptrdiff_t stride = dx + ptrdiff_t(dy) * w;
  tbb::parallel_for(0, h, [&](int y) {
    for (size_t c = 0; c < 3; ++c) {
      const float *src = in.rgb[c].data();
      float *dst = out.rgb[c].data() + size_t(y) * size_t(w);
      for (int x = 0; x < w; ++x) {
        const int along = dx ? x : y, length = dx ? w : h;
        float sum = 0.0f;
        if (along >= r && along + r < length) {
          const float *centre = src + size_t(y) * size_t(w) + size_t(x);
          for (int t = -r; t <= r; ++t)
            sum += weights[size_t(t + r)] * centre[t * stride];
        } else {
          for (int t = -r; t <= r; ++t)
            sum += weights[size_t(t + r)] * src[at(x + t * dx, y + t * dy)];
        }
        dst[x] = sum;
      }
    }
  });
  return out;
}

// Jimenez 2014, slide 155: 13 bilinear taps, the centre 2 x 2 box weighted 0.5 and the four
// overlapping corner boxes 0.125 each.
RgbImage downsample_13_tap(const RgbImage &in) {
  RgbImage out = sized((in.width + 1) / 2, (in.height + 1) / 2);
  for_each_pixel(out, [&](int x, int y) {
    const float u = 2.0f * float(x) + 1.0f, v = 2.0f * float(y) + 1.0f;
    const auto s = [&](float du, float dv) { return sample(in, u + du, v + dv); };
    const glm::vec3 a = s(-2, -2), b = s(0, -2), c = s(2, -2), d = s(-1, -1), e = s(1, -1), f = s(-2, 0), g = s(0, 0),
                    h = s(2, 0), i = s(-1, 1), j = s(1, 1), k = s(-2, 2), l = s(0, 2), m = s(2, 2);
    return 0.5f * 0.25f * (d + e + i + j) +
           0.125f * 0.25f * ((a + b + f + g) + (b + c + g + h) + (f + g + k + l) + (g + h + l + m));
  });
  return out;
}

// `fine` plus the coarser level upsampled by a 3 x 3 tent of bilinear taps one coarse texel apart
// (Jimenez 2014, slide 160).
void add_tent_upsample(RgbImage &fine, const RgbImage &coarse) {
  for_each_pixel(fine, [&](int x, int y) {
    const float u = (float(x) + 0.5f) * float(coarse.width) / float(fine.width),
                v = (float(y) + 0.5f) * float(coarse.height) / float(fine.height);
    glm::vec3 sum(0.0f);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        sum += float((2 - std::abs(dx)) * (2 - std::abs(dy))) * sample(coarse, u + float(dx), v + float(dy));
    return fine.at(size_t(y) * size_t(fine.width) + size_t(x)) + sum / 16.0f;
  });
}

} // namespace

RgbImage bloom_glow(const BloomStage &s, const RgbImage &image) {
  RgbImage bright = sized(image.width, image.height);
  for_each_pixel(bright, [&](int x, int y) { return glm::max(texel(image, x, y) - s.threshold, glm::vec3(0.0f)); });
  if (s.method == BloomMethod::Gaussian) {
    const std::vector<float> weights = gaussian_weights(s.sigma);
    return convolve(convolve(bright, weights, 1, 0), weights, 0, 1);
  }
  std::vector<RgbImage> levels;
  levels.push_back(std::move(bright));
  for (int k = 0; k < s.levels && (levels.back().width > 1 || levels.back().height > 1); ++k)
    levels.push_back(downsample_13_tap(levels.back()));
  for (size_t k = levels.size() - 1; k > 0; --k)
    add_tent_upsample(levels[k - 1], levels[k]);
  // The levels summed, averaged: the glow keeps the bright pass's mean.
  RgbImage &glow = levels.front();
  const float levels_summed = float(levels.size());
  for (Plane<float> &p : glow.rgb)
    for (float &v : p)
      v /= levels_summed;
  return std::move(glow);
}

} // namespace dsr
