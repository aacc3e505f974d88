// Moment shadow maps: the moments of each texel's depth, their Gaussian prefilter, their storage
// format's rounding, and the bounds that turn sampled moments into a visibility.
#include "moment_maps.hpp"

#include <algorithm>
#include <cmath>

#include <Imath/half.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "dsr/sampling.hpp"

namespace dsr {

namespace {

// EVSM exponents' limits: e^(2c) must stay finite in the format (Lauritzen & McCool 2008; the
// values of MJP's Shadows sample).
constexpr float kEvsmLimitFloat32 = 42.0f, kEvsmLimitFloat16 = 5.54f;
constexpr glm::vec2 kEvsmDefaultFloat32{40.0f, 5.0f};

// Peters & Klein's optimized 4-moment quantization (Moment Shadow Mapping, 2015, §4.3): the
// moments (z, z^2, z^3, z^4) times kMsmQuantize, plus kMsmQuantizeOffset to the first, spread over
// [0, 1] for 16-bit storage; kMsmDequantize undoes it. As glm matrices, M * v is HLSL's mul(v, M).
const glm::mat4 kMsmQuantize(-2.07224649f, 13.7948857237f, 0.105877704f, 9.7924062118f, 32.23703778f, -59.4683975703f,
                             -1.9077466311f, -33.7652110555f, -68.571074599f, 82.0359750338f, 9.3496555107f,
                             47.9456096605f, 39.3703274134f, -35.364903257f, -6.6543490743f, -23.9728048165f);
const glm::mat4 kMsmDequantize(0.2227744146f, 0.1549679261f, 0.1451988946f, 0.163127443f, 0.0771972861f, 0.1394629426f,
                               0.2120202157f, 0.2591432266f, 0.7926986636f, 0.7963415838f, 0.7258694464f, 0.6539092497f,
                               0.0319417555f, -0.1722823173f, -0.2758014811f, -0.3376131734f);
constexpr float kMsmQuantizeOffset = 0.035955884801f;

// A value as the moment format stores it: float16 rounds to the nearest half, ties to even (Imath).
float store(float v, MomentFormat format) { return format == MomentFormat::Float16 ? float(Imath::half(v)) : v; }

// Direct3D's saturate: clamped to [0, 1], NaN to 0.
float saturate(float v) { return v > 0.0f ? std::min(v, 1.0f) : 0.0f; }

float linstep(float lo, float hi, float v) { return saturate((v - lo) / (hi - lo)); }

// One pass of the separable prefilter over `plane` (size x size) into `out`: along rows when
// `across`, else along columns; edge texels repeat (address mode CLAMP). Each texel sums its taps
// in order, k = -radius..radius, in float; the loops run along rows so that they vectorize.
void gaussian_pass(const Plane<float> &plane, Plane<float> &out, int size, const std::vector<float> &weights,
                   bool across, MomentFormat format) {
  const int radius = int(weights.size() / 2);
  const size_t width = size_t(size);
  tbb::parallel_for(tbb::blocked_range<int>(0, size, 16), [&](const tbb::blocked_range<int> &rows) {
    std::vector<float> line(width + 2 * size_t(radius)), sum(width);
    for (int y = rows.begin(); y < rows.end(); ++y) {
      std::fill(sum.begin(), sum.end(), 0.0f);
      if (across) { // the row with its edge texels repeated radius times on either side
        const float *row = plane.data() + size_t(y) * width;
        std::fill_n(line.begin(), radius, row[0]);
        std::copy_n(row, width, line.begin() + radius);
        std::fill_n(line.begin() + radius + ptrdiff_t(width), radius, row[width - 1]);
        for (size_t k = 0; k < weights.size(); ++k)
          for (size_t x = 0; x < width; ++x)
            sum[x] += weights[k] * line[x + k];
      } else {
        for (int k = -radius; k <= radius; ++k) {
          const float *row = plane.data() + size_t(std::clamp(y + k, 0, size - 1)) * width;
          for (size_t x = 0; x < width; ++x)
            sum[x] += weights[size_t(k + radius)] * row[x];
        }
      }
      float *dst = out.data() + size_t(y) * width;
      for (size_t x = 0; x < width; ++x)
        dst[x] = store(sum[x], format);
    }
  });
}

} // namespace

int moment_count(ShadowFilter filter) {
  switch (filter) {
  case ShadowFilter::Vsm:
  case ShadowFilter::Evsm2: return 2;
  case ShadowFilter::Evsm4:
  case ShadowFilter::Msm: return 4;
  default: return 0;
  }
}

float evsm_exponent_limit(MomentFormat format) {
  return format == MomentFormat::Float16 ? kEvsmLimitFloat16 : kEvsmLimitFloat32;
}

glm::vec2 evsm_exponents(const MomentSettings &settings) {
  if (settings.evsm_exponents) return *settings.evsm_exponents;
  return settings.format == MomentFormat::Float16 ? glm::vec2(kEvsmLimitFloat16) : kEvsmDefaultFloat32;
}

glm::vec2 evsm_warp(float z, glm::vec2 exponents) {
  const float centred = 2.0f * z - 1.0f;
  return {std::exp(exponents.x * centred), -std::exp(-exponents.y * centred)};
}

glm::vec4 depth_moments(ShadowFilter filter, float z, glm::vec2 exponents, MomentFormat format) {
  switch (filter) {
  case ShadowFilter::Vsm: return {z, z * z, 0.0f, 0.0f};
  case ShadowFilter::Evsm2: {
    const float w = evsm_warp(z, exponents).x;
    return {w, w * w, 0.0f, 0.0f};
  }
  case ShadowFilter::Evsm4: {
    const glm::vec2 w = evsm_warp(z, exponents);
    return {w.x, w.y, w.x * w.x, w.y * w.y};
  }
  case ShadowFilter::Msm: {
    const float z2 = z * z;
    const glm::vec4 m(z, z2, z2 * z, z2 * z2);
    if (format != MomentFormat::Float16) return m;
    glm::vec4 q = kMsmQuantize * m;
    q[0] += kMsmQuantizeOffset;
    return q;
  }
  default: return glm::vec4(0.0f);
  }
}

float chebyshev_upper_bound(glm::vec2 m, float t, float min_variance, float light_bleeding_reduction) {
  if (t <= m.x) return 1.0f;
  const float variance = std::max(m.y - m.x * m.x, min_variance);
  const float d = t - m.x;
  return linstep(light_bleeding_reduction, 1.0f, variance / (variance + d * d));
}

float msm_hamburger_visibility(glm::vec4 moments, float z, float depth_bias, float moment_bias) {
  // The biased moments' Hankel matrix B = [1 b0 b1; b0 b1 b2; b1 b2 b3], factored as L D L^T.
  const glm::vec4 b = glm::mix(moments, glm::vec4(0.5f), moment_bias);
  const float z0 = z - depth_bias;
  const float d22 = b[1] - b[0] * b[0];
  const float l32_d22 = b[2] - b[0] * b[1];
  const float l32 = l32_d22 / d22;
  const float d33_d22 = (b[3] - b[1] * b[1]) * d22 - l32_d22 * l32_d22;
  // c solves B c = (1, z0, z0^2): forward substitution, the diagonal, backward substitution.
  float c1 = z0 - b[0];
  float c2 = z0 * z0 - b[1] - l32 * c1;
  c1 /= d22;
  c2 *= d22 / d33_d22;
  c1 -= l32 * c2;
  const float c0 = 1.0f - (c1 * b[0] + c2 * b[1]);
  // The roots z1 <= z2 of c0 + c1 x + c2 x^2: with z0, the support of the bounding distribution.
  const float p = c1 / c2, q = c0 / c2;
  const float r = std::sqrt(p * p * 0.25f - q);
  const float z1 = -0.5f * p - r, z2 = -0.5f * p + r;
  // The weight of the support in front of z0 (all of it, two of three points, or none).
  float shadow = 0.0f;
  if (z2 < z0)
    shadow = 1.0f + (z1 * z2 - b[0] * (z1 + z2) + b[1]) / ((z2 - z0) * (z0 - z1));
  else if (z1 < z0)
    shadow = (z0 * z2 - b[0] * (z0 + z2) + b[1]) / ((z2 - z1) * (z0 - z1));
  return 1.0f - saturate(shadow);
}

float moment_depth(const Camera &light, float z) {
  if (light.type == ProjectionType::Orthographic) return z;
  // clip z = P22 zv + P32, clip w = -zv (camera.hpp's Direct3D projection): w = P32 / (z + P22).
  const float w = light.projection[3][2] / (z + light.projection[2][2]);
  return (w - light.znear) / (light.zfar - light.znear);
}

void build_moment_map(ShadowMapView &map, const ShadowMapSettings &settings) {
  const MomentSettings &ms = settings.moments;
  const int count = moment_count(settings.filter);
  const size_t texels = size_t(map.size) * size_t(map.size);
  const glm::vec2 exponents = evsm_exponents(ms);
  map.moments.assign(size_t(count), {});
  for (Plane<float> &plane : map.moments)
    size_plane(plane, texels);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, texels, 4096), [&](const tbb::blocked_range<size_t> &r) {
    for (size_t i = r.begin(); i < r.end(); ++i) {
      const glm::vec4 m = depth_moments(settings.filter, moment_depth(map.camera, map.depth[i]), exponents, ms.format);
      for (int c = 0; c < count; ++c)
        map.moments[size_t(c)][i] = store(m[c], ms.format);
    }
  });
  if (!(ms.prefilter_sigma > 0.0f)) return;
  const std::vector<float> weights = gaussian_weights(ms.prefilter_sigma);
  Plane<float> across;
  size_plane(across, texels);
  for (Plane<float> &plane : map.moments) {
    gaussian_pass(plane, across, map.size, weights, true, ms.format);
    gaussian_pass(across, plane, map.size, weights, false, ms.format);
  }
}

float moment_visibility(const ShadowMapSettings &settings, glm::vec4 m, float z) {
  const MomentSettings &ms = settings.moments;
  const float deviation = ms.min_depth_deviation, bleeding = ms.light_bleeding_reduction;
  switch (settings.filter) {
  case ShadowFilter::Vsm: return chebyshev_upper_bound({m.x, m.y}, z, deviation * deviation, bleeding);
  case ShadowFilter::Evsm2:
  case ShadowFilter::Evsm4: {
    const glm::vec2 c = evsm_exponents(ms), w = evsm_warp(z, c);
    // The variance floor carried through the warp's slope at z: (deviation * c * w)^2.
    const glm::vec2 scale = deviation * c * w, min_variance = scale * scale;
    if (settings.filter == ShadowFilter::Evsm2) return chebyshev_upper_bound({m.x, m.y}, w.x, min_variance.x, bleeding);
    // EVSM4's layout (MJP's): R, G the positive and negative warps, B, A their squares.
    return std::min(chebyshev_upper_bound({m.x, m.z}, w.x, min_variance.x, bleeding),
                    chebyshev_upper_bound({m.y, m.w}, w.y, min_variance.y, bleeding));
  }
  case ShadowFilter::Msm: {
    glm::vec4 b = m;
    if (ms.format == MomentFormat::Float16) {
      b[0] -= kMsmQuantizeOffset;
      b = kMsmDequantize * b;
    }
    return msm_hamburger_visibility(b, z, ms.msm_depth_bias, ms.msm_moment_bias);
  }
  default: return 1.0f;
  }
}

} // namespace dsr
