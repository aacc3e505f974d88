#include "dsr/texture.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace dsr {

double srgb_to_linear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

double linear_to_srgb(double c) { return c <= 0.0031308 ? c * 12.92 : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055; }

MipChain build_mip_chain(int width, int height, std::vector<glm::vec4> texels, bool srgb, bool eight_bit) {
  MipChain chain;
  chain.srgb = srgb;
  MipLevel base{width, height, std::move(texels)};
  if (srgb) {
    static const std::array<float, 256> table = [] {
      std::array<float, 256> t{};
      for (int i = 0; i < 256; ++i)
        t[size_t(i)] = float(srgb_to_linear(double(i) / 255.0));
      return t;
    }();
    const auto decode = [&](float c) {
      return eight_bit ? table[size_t(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f))] : float(srgb_to_linear(c));
    };
    for (glm::vec4 &t : base.texels)
      t = glm::vec4(decode(t.r), decode(t.g), decode(t.b), t.a);
  }
  chain.levels.push_back(std::move(base));
  while (chain.levels.back().width > 1 || chain.levels.back().height > 1) {
    const MipLevel &src = chain.levels.back();
    MipLevel dst;
    dst.width = std::max(1, src.width / 2);
    dst.height = std::max(1, src.height / 2);
    dst.texels.resize(size_t(dst.width) * size_t(dst.height));
    for (int y = 0; y < dst.height; ++y) {
      const int y0 = std::min(2 * y, src.height - 1), y1 = std::min(2 * y + 1, src.height - 1);
      for (int x = 0; x < dst.width; ++x) {
        const int x0 = std::min(2 * x, src.width - 1), x1 = std::min(2 * x + 1, src.width - 1);
        const auto at = [&](int xx, int yy) { return src.texels[size_t(yy) * size_t(src.width) + size_t(xx)]; };
        dst.texels[size_t(y) * size_t(dst.width) + size_t(x)] =
            0.25f * (at(x0, y0) + at(x1, y0) + at(x0, y1) + at(x1, y1));
      }
    }
    chain.levels.push_back(std::move(dst));
  }
  return chain;
}

namespace {

bool is_mipmapped(Filter f) { return f != Filter::Nearest && f != Filter::Linear; }
bool is_linear_texel(Filter f) {
  return f == Filter::Linear || f == Filter::LinearMipmapNearest || f == Filter::LinearMipmapLinear;
}

// Reduces a coordinate to one period first, so that huge or tiny values cannot overflow the
// integer texel index; the wrap then applies Vulkan's addressing rule to the texel index.
float reduce_coordinate(float u, Wrap wrap) {
  switch (wrap) {
  case Wrap::Repeat: return u - std::floor(u);
  case Wrap::MirroredRepeat: return u - 2.0f * std::floor(0.5f * u);
  case Wrap::ClampToEdge: return std::clamp(u, -1.0f, 2.0f);
  }
  return u;
}

// Vulkan's addressing rule for a texel index. The coordinate was reduced to one period, so the
// index lies within a period of it (at most one away): the common case needs no division.
int wrap_index(int i, int size, Wrap wrap) {
  switch (wrap) {
  case Wrap::Repeat:
    if (i >= 0 && i < size) return i;
    if (i >= -size && i < 0) return i + size;
    if (i >= size && i < 2 * size) return i - size;
    return ((i % size) + size) % size;
  case Wrap::MirroredRepeat: {
    const int period = 2 * size;
    const int t = i >= 0 && i < period ? i : ((i % period) + period) % period;
    return t < size ? t : period - 1 - t;
  }
  case Wrap::ClampToEdge: return std::clamp(i, 0, size - 1);
  }
  return 0;
}

glm::vec4 texel(const MipLevel &level, int x, int y) {
  return level.texels[size_t(y) * size_t(level.width) + size_t(x)];
}

glm::vec4 sample_level(const MipLevel &level, const Sampler &s, glm::vec2 uv, bool linear) {
  const float u = reduce_coordinate(uv.x, s.wrap_s) * float(level.width);
  const float v = reduce_coordinate(uv.y, s.wrap_t) * float(level.height);
  if (!linear)
    return texel(level, wrap_index(int(std::floor(u)), level.width, s.wrap_s),
                 wrap_index(int(std::floor(v)), level.height, s.wrap_t));
  const float fu = u - 0.5f, fv = v - 0.5f;
  const float iu = std::floor(fu), iv = std::floor(fv);
  const float a = fu - iu, b = fv - iv;
  const int x0 = wrap_index(int(iu), level.width, s.wrap_s), x1 = wrap_index(int(iu) + 1, level.width, s.wrap_s);
  const int y0 = wrap_index(int(iv), level.height, s.wrap_t), y1 = wrap_index(int(iv) + 1, level.height, s.wrap_t);
  return (1.0f - a) * (1.0f - b) * texel(level, x0, y0) + a * (1.0f - b) * texel(level, x1, y0) +
         (1.0f - a) * b * texel(level, x0, y1) + a * b * texel(level, x1, y1);
}

} // namespace

float texture_lod(const MipChain &chain, const UvDerivatives &d) {
  const auto &base = chain.levels.front();
  const glm::vec2 size(float(base.width), float(base.height));
  const float rho = std::max(glm::length(d.ddx * size), glm::length(d.ddy * size));
  return std::log2(rho); // -inf for rho = 0: magnification
}

namespace {

// The filtered value at `uv` for level of detail `lambda` (Vulkan §16: magnification for
// lambda <= 0, else the minification filter on the mip chain).
glm::vec4 sample_at_lod(const MipChain &chain, const Sampler &s, glm::vec2 uv, float lambda) {
  if (!(lambda > 0.0f) || !is_mipmapped(s.min)) {
    const Filter f = lambda > 0.0f ? s.min : s.mag;
    return sample_level(chain.levels.front(), s, uv, is_linear_texel(f));
  }
  const int q = int(chain.levels.size()) - 1;
  const bool linear_texel = is_linear_texel(s.min);
  const float lod = std::min(lambda, float(q));
  if (s.min == Filter::NearestMipmapNearest || s.min == Filter::LinearMipmapNearest) {
    // Vulkan: d = ceil(lambda + 0.5) - 1, so that a level boundary rounds down.
    const int level = std::clamp(int(std::ceil(lod + 0.5f)) - 1, 0, q);
    return sample_level(chain.levels[size_t(level)], s, uv, linear_texel);
  }
  const int lo = int(std::floor(lod));
  const int hi = std::min(lo + 1, q);
  const float t = lod - float(lo);
  const glm::vec4 a = sample_level(chain.levels[size_t(lo)], s, uv, linear_texel);
  if (t == 0.0f || hi == lo) return a;
  return glm::mix(a, sample_level(chain.levels[size_t(hi)], s, uv, linear_texel), t);
}

} // namespace

AnisotropicFootprint anisotropic_footprint(const MipChain &chain, const UvDerivatives &d, int max_anisotropy) {
  const auto &base = chain.levels.front();
  const glm::vec2 size(float(base.width), float(base.height));
  const float px = glm::length(d.ddx * size), py = glm::length(d.ddy * size);
  const float p_max = std::max(px, py), p_min = std::min(px, py);
  AnisotropicFootprint f;
  f.major_is_x = px > py;
  if (max_anisotropy > 1 && p_max > 0.0f && std::isfinite(p_max)) {
    const float ratio = p_min > 0.0f ? std::ceil(p_max / p_min) : float(max_anisotropy);
    f.probes = ratio < float(max_anisotropy) ? std::max(1, int(ratio)) : max_anisotropy;
  }
  f.lambda = std::log2(p_max / float(f.probes)); // -inf for p_max = 0: magnification
  return f;
}

glm::vec4 sample_texture(const MipChain &chain, const Sampler &s, glm::vec2 uv, const UvDerivatives &d,
                         int max_anisotropy) {
  if (!std::isfinite(uv.x) || !std::isfinite(uv.y)) uv = glm::vec2(0.0f);
  if (max_anisotropy <= 1) return sample_at_lod(chain, s, uv, texture_lod(chain, d));
  const AnisotropicFootprint f = anisotropic_footprint(chain, d, max_anisotropy);
  if (f.probes == 1) return sample_at_lod(chain, s, uv, f.lambda);
  // EXT_texture_filter_anisotropic: the mean of N probes at x - 1/2 + i / (N + 1), i = 1..N, along
  // the window axis of the major derivative.
  const glm::vec2 axis = f.major_is_x ? d.ddx : d.ddy;
  glm::vec4 sum(0.0f);
  for (int i = 1; i <= f.probes; ++i)
    sum += sample_at_lod(chain, s, uv + axis * (float(i) / float(f.probes + 1) - 0.5f), f.lambda);
  return sum / float(f.probes);
}

} // namespace dsr
