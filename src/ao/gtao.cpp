// Ground-truth ambient occlusion as Intel's XeGTAO computes it (XeGTAO.hlsli, version 1.30, after
// Jimenez et al., "Practical Real-Time Strategies for Accurate Indirect Occlusion", 2016): the
// depth MIP chain of XeGTAO_PrefilterDepths16x16, XeGTAO_MainPass with its default constants,
// 32-bit depths and noise index 0, and XeGTAO_Denoise, with the GPU's storage (an 8-bit working
// term over XE_GTAO_OCCLUSION_TERM_SCALE, 2-bit edges) and HLSL's semantics (max of a NaN is the
// other operand, saturate of a NaN is 0, round to nearest even). Written here, not taken from a
// library: the reference is the shader's arithmetic in its order.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include <tbb/parallel_for.h>

#include "ao/shader_functions.hpp"
#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"

namespace dsr {
namespace {

constexpr float kPi = 3.1415926535897932384626433832795f;     // XE_GTAO_PI
constexpr float kHalfPi = 1.5707963267948966192313216916398f; // XE_GTAO_PI_HALF
constexpr int kDepthMipLevels = 5;                            // XE_GTAO_DEPTH_MIP_LEVELS
constexpr int kPrefilterGroup = 16;                           // pixels per side of XeGTAO_PrefilterDepths16x16's group
constexpr float kOcclusionTermScale = 1.5f;                   // XE_GTAO_OCCLUSION_TERM_SCALE
constexpr float kPixelTooCloseThreshold = 1.3f;               // pixels: the nearest step's distance
constexpr float kFp32DepthNudge = 0.99999f;                   // centre moved toward the camera (XE_GTAO_FP32_DEPTHS)
constexpr float kDepthRangeScaleFactor = 0.75f;               // XeGTAO_DepthMIPFilter's radius scale
constexpr float kMinVisibility = 0.03f;                       // "disallow total occlusion"
constexpr float kNormalLengthFudge = 0.05f;                   // projectedNormalVecLength toward 1
constexpr float kEdgeDepthScale = 0.011f;                     // XeGTAO_CalculateEdges: depth-relative edge
constexpr float kDenoiseBeta = 1.2f;                          // DenoiseBlurBeta with denoising on
constexpr float kNoDenoiseBeta = 1e4f;                        // DenoiseBlurBeta with denoising off
constexpr float kDiagonalWeight = 0.85f * 0.5f;               // XeGTAO_Denoise's diagonal taps
constexpr float kLeakThreshold = 2.5f, kLeakStrength = 0.5f;  // XeGTAO_Denoise's leak through 3-4 edges
constexpr float kR2x = 0.75487766624669276005f, kR2y = 0.5698402909980532659114f; // R2 (Roberts 2018)
constexpr float kR1 = 0.6180339887498948482f;                                     // R1: the golden ratio's fraction
constexpr uint32_t kHilbertWidth = 64;                                            // XE_HILBERT_WIDTH

using shader::frac, shader::lerp, shader::saturate, shader::sign;

// [Drobot2014a] via XeGTAO_FastSqrt: the float's bits halved plus a magic constant.
float fast_sqrt(float x) { return std::bit_cast<float>(0x1fbd1df5 + (std::bit_cast<int32_t>(x) >> 1)); }

// Lagarde 2014 via XeGTAO_FastACos: input [-1, 1], output [0, pi].
float fast_acos(float in) {
  const float x = std::abs(in);
  float res = -0.156583f * x + 1.570796f;
  res *= fast_sqrt(1.0f - x);
  return in >= 0.0f ? res : 3.141593f - res;
}

// XeGTAO's HilbertIndex: the pixel's place along a Hilbert curve through a 64 x 64 tile.
uint32_t hilbert_index(uint32_t x, uint32_t y) {
  uint32_t index = 0;
  for (uint32_t level = kHilbertWidth / 2; level > 0; level /= 2) {
    const uint32_t rx = (x & level) > 0, ry = (y & level) > 0;
    index += level * level * ((3 * rx) ^ ry);
    if (ry == 0) {
      if (rx == 1) {
        x = kHilbertWidth - 1 - x;
        y = kHilbertWidth - 1 - y;
      }
      std::swap(x, y);
    }
  }
  return index;
}

// One level of the depth MIP chain; `width` x `height` the texture's, `stride` the rows as the
// prefilter's groups computed them (at least the width).
struct DepthLevel {
  int width = 0, height = 0, stride = 0, rows = 0;
  std::vector<float> z;
  float at(int x, int y) const { return z[size_t(y) * size_t(stride) + size_t(x)]; }
};

struct View {
  int width, height;
  glm::vec2 pixel_size;       // ViewportPixelSize
  float depth_mul, depth_add; // DepthUnpackConsts
  glm::vec2 ndc_to_view_mul, ndc_to_view_add, ndc_to_view_mul_x_pixel_size;
};

glm::vec3 view_position(const View &v, glm::vec2 uv, float z) { // XeGTAO_ComputeViewspacePosition
  return {(v.ndc_to_view_mul.x * uv.x + v.ndc_to_view_add.x) * z,
          (v.ndc_to_view_mul.y * uv.y + v.ndc_to_view_add.y) * z, z};
}

// XeGTAO_DepthMIPFilter: the average of four depths weighted by their closeness to the farthest.
float depth_mip_filter(float d0, float d1, float d2, float d3, float effect_radius, float falloff_range_share) {
  const float max_depth = std::fmax(std::fmax(d0, d1), std::fmax(d2, d3));
  const float radius = kDepthRangeScaleFactor * effect_radius;
  const float falloff_range = falloff_range_share * radius;
  const float falloff_from = radius * (1.0f - falloff_range_share);
  const float mul = -1.0f / falloff_range, add = falloff_from / falloff_range + 1.0f;
  const float w0 = saturate((max_depth - d0) * mul + add), w1 = saturate((max_depth - d1) * mul + add);
  const float w2 = saturate((max_depth - d2) * mul + add), w3 = saturate((max_depth - d3) * mul + add);
  return (w0 * d0 + w1 * d1 + w2 * d2 + w3 * d3) / (w0 + w1 + w2 + w3);
}

// XeGTAO_PrefilterDepths16x16: level 0 the view depth of every pixel (clamped addressing past the
// image, as the group's gathers read), each next level filtered from the 2 x 2 below it as the
// groups compute it, past the texture's edge too (a group's last row feeds the level above).
std::array<DepthLevel, kDepthMipLevels> depth_chain(const GBuffer &gb, const View &v, float effect_radius,
                                                    float falloff_range) {
  std::array<DepthLevel, kDepthMipLevels> chain;
  const int groups_x = (v.width + kPrefilterGroup - 1) / kPrefilterGroup;
  const int groups_y = (v.height + kPrefilterGroup - 1) / kPrefilterGroup;
  for (int l = 0; l < kDepthMipLevels; ++l) {
    DepthLevel &level = chain[size_t(l)];
    level.width = std::max(1, v.width >> l);
    level.height = std::max(1, v.height >> l);
    level.stride = groups_x * (kPrefilterGroup >> l);
    level.rows = groups_y * (kPrefilterGroup >> l);
    level.z.resize(size_t(level.stride) * size_t(level.rows));
  }
  DepthLevel &base = chain[0];
  tbb::parallel_for(0, base.rows, [&](int y) {
    const size_t row = size_t(std::min(y, v.height - 1)) * size_t(v.width);
    for (int x = 0; x < base.stride; ++x) {
      const float d = gb.depth[row + size_t(std::min(x, v.width - 1))];
      base.z[size_t(y) * size_t(base.stride) + size_t(x)] =
          shader::clamp(v.depth_mul / (v.depth_add - d), 0.0f, 3.402823466e+38f); // XeGTAO_ClampDepth
    }
  });
  for (int l = 1; l < kDepthMipLevels; ++l) {
    const DepthLevel &below = chain[size_t(l - 1)];
    DepthLevel &level = chain[size_t(l)];
    tbb::parallel_for(0, level.rows, [&](int y) {
      for (int x = 0; x < level.stride; ++x)
        level.z[size_t(y) * size_t(level.stride) + size_t(x)] =
            depth_mip_filter(below.at(2 * x, 2 * y), below.at(2 * x + 1, 2 * y), below.at(2 * x, 2 * y + 1),
                             below.at(2 * x + 1, 2 * y + 1), effect_radius, falloff_range);
    });
  }
  return chain;
}

// SampleLevel with a point-clamp sampler: the nearest level (a boundary rounds down, as dsr's
// textures do), the texel holding uv, clamped to the level's size.
float sample_depth(const std::array<DepthLevel, kDepthMipLevels> &chain, glm::vec2 uv, float lod) {
  const int l = std::clamp(int(std::ceil(lod + 0.5f)) - 1, 0, kDepthMipLevels - 1);
  const DepthLevel &level = chain[size_t(l)];
  const int x = std::clamp(int(std::floor(uv.x * float(level.width))), 0, level.width - 1);
  const int y = std::clamp(int(std::floor(uv.y * float(level.height))), 0, level.height - 1);
  return level.at(x, y);
}

// XeGTAO_CalculateEdges: each of left, right, top and bottom's continuity with the centre, in [0, 1].
glm::vec4 calculate_edges(float c, float l, float r, float t, float b) {
  glm::vec4 e = glm::vec4(l, r, t, b) - c;
  const float slope_lr = (e.y - e.x) * 0.5f, slope_tb = (e.w - e.z) * 0.5f;
  const glm::vec4 adjusted = e + glm::vec4(slope_lr, -slope_lr, slope_tb, -slope_tb);
  glm::vec4 out;
  for (int i = 0; i < 4; ++i)
    out[i] = saturate(1.25f - std::fmin(std::abs(e[i]), std::abs(adjusted[i])) / (c * kEdgeDepthScale));
  return out;
}

// XeGTAO_PackEdges and the R8_UNORM store: 2 bits per edge, left in the high bits.
uint8_t pack_edges(glm::vec4 e) {
  uint32_t packed = 0;
  for (int i = 0; i < 4; ++i)
    packed = packed * 4 + uint32_t(std::nearbyint(saturate(e[i]) * 2.9f));
  return uint8_t(packed);
}

glm::vec4 unpack_edges(uint8_t packed) { // XeGTAO_UnpackEdges
  return {float((packed >> 6) & 3) / 3.0f, float((packed >> 4) & 3) / 3.0f, float((packed >> 2) & 3) / 3.0f,
          float(packed & 3) / 3.0f};
}

// An R8_UINT store of uint(v * 255 + 0.5); a value past 255 is kept at 255.
uint8_t store_unorm8(float v) { return uint8_t(std::min(255.0f, std::floor(std::fmax(v, 0.0f) * 255.0f + 0.5f))); }

struct Constants {
  float effect_radius, falloff_mul, falloff_add, sample_distribution_power, final_value_power, mip_offset;
  float slices, steps;
};

// XeGTAO_MainPass for one pixel: the working term (visibility / 1.5 in 8 bits) and its packed edges.
std::pair<uint8_t, uint8_t> main_pass(const std::array<DepthLevel, kDepthMipLevels> &chain, const View &v,
                                      const Constants &k, int px, int py, glm::vec3 normal) {
  const DepthLevel &d0 = chain[0];
  const glm::vec2 uv = (glm::vec2(float(px), float(py)) + 0.5f) * v.pixel_size;
  float z = d0.at(px, py);
  const float lz = d0.at(std::max(px - 1, 0), py), rz = d0.at(std::min(px + 1, v.width - 1), py);
  const float tz = d0.at(px, std::max(py - 1, 0)), bz = d0.at(px, std::min(py + 1, v.height - 1));
  const uint8_t edges = pack_edges(calculate_edges(z, lz, rz, tz, bz));

  z *= kFp32DepthNudge;
  const glm::vec3 centre = view_position(v, uv, z);
  const glm::vec3 view_vec = glm::normalize(-centre);

  float visibility = 0.0f;
  const uint32_t noise_index = hilbert_index(uint32_t(px) % kHilbertWidth, uint32_t(py) % kHilbertWidth);
  const float noise_slice = frac(0.5f + float(noise_index) * kR2x);
  const float noise_sample = frac(0.5f + float(noise_index) * kR2y);

  const float pixel_view_size = z * v.ndc_to_view_mul_x_pixel_size.x;
  const float screen_radius = k.effect_radius / pixel_view_size;
  visibility += saturate((10.0f - screen_radius) / 100.0f) * 0.5f; // fade out for small screen radii
  const float min_s = kPixelTooCloseThreshold / screen_radius;

  for (float slice = 0.0f; slice < k.slices; slice++) {
    const float slice_k = (slice + noise_slice) / k.slices;
    const float phi = slice_k * kPi;
    const float cos_phi = std::cos(phi), sin_phi = std::sin(phi);
    const glm::vec2 omega = glm::vec2(cos_phi, -sin_phi) * screen_radius;
    const glm::vec3 direction(cos_phi, sin_phi, 0.0f);
    const glm::vec3 ortho_direction = direction - glm::dot(direction, view_vec) * view_vec;
    const glm::vec3 axis = glm::normalize(glm::cross(ortho_direction, view_vec));
    const glm::vec3 projected_normal = normal - axis * glm::dot(normal, axis);
    const float sign_norm = sign(glm::dot(ortho_direction, projected_normal));
    float projected_length = glm::length(projected_normal);
    const float cos_norm = saturate(glm::dot(projected_normal, view_vec) / projected_length);
    const float n = sign_norm * fast_acos(cos_norm);
    const float low_horizon_cos0 = std::cos(n + kHalfPi), low_horizon_cos1 = std::cos(n - kHalfPi);
    float horizon_cos0 = low_horizon_cos0, horizon_cos1 = low_horizon_cos1;

    for (float step = 0.0f; step < k.steps; step++) {
      const float step_base_noise = (slice + step * k.steps) * kR1;
      const float step_noise = frac(noise_sample + step_base_noise);
      float s = (step + step_noise) / k.steps;
      s = std::pow(s, k.sample_distribution_power);
      s += min_s;
      glm::vec2 offset = s * omega;
      const float lod = shader::clamp(std::log2(glm::length(offset)) - k.mip_offset, 0.0f, float(kDepthMipLevels));
      offset = glm::vec2(std::nearbyint(offset.x), std::nearbyint(offset.y)) * v.pixel_size; // to pixel centres

      const glm::vec2 uv0 = uv + offset, uv1 = uv - offset;
      const glm::vec3 delta0 = view_position(v, uv0, sample_depth(chain, uv0, lod)) - centre;
      const glm::vec3 delta1 = view_position(v, uv1, sample_depth(chain, uv1, lod)) - centre;
      const float dist0 = glm::length(delta0), dist1 = glm::length(delta1);
      const glm::vec3 horizon_vec0 = delta0 / dist0, horizon_vec1 = delta1 / dist1;
      const float weight0 = saturate(dist0 * k.falloff_mul + k.falloff_add);
      const float weight1 = saturate(dist1 * k.falloff_mul + k.falloff_add);
      const float shc0 = lerp(low_horizon_cos0, glm::dot(horizon_vec0, view_vec), weight0);
      const float shc1 = lerp(low_horizon_cos1, glm::dot(horizon_vec1, view_vec), weight1);
      horizon_cos0 = std::fmax(horizon_cos0, shc0);
      horizon_cos1 = std::fmax(horizon_cos1, shc1);
    }
    projected_length = lerp(projected_length, 1.0f, kNormalLengthFudge);
    const float h0 = -fast_acos(horizon_cos1), h1 = fast_acos(horizon_cos0);
    visibility += projected_length * (gtao_arc_integral(h0, n, cos_norm) + gtao_arc_integral(h1, n, cos_norm));
  }
  visibility /= k.slices;
  visibility = std::pow(visibility, k.final_value_power);
  visibility = std::fmax(kMinVisibility, visibility);
  return {store_unorm8(saturate(visibility / kOcclusionTermScale)), edges}; // XeGTAO_OutputWorkingTerm
}

// XeGTAO_Denoise over the image: each pixel's 3 x 3 neighbourhood weighted by the edges both
// sides see, the centre by `blur`; the final pass scales back by XE_GTAO_OCCLUSION_TERM_SCALE.
void denoise(const std::vector<uint8_t> &in, const std::vector<uint8_t> &edges, int w, int h, float blur, bool final,
             std::vector<uint8_t> &out) {
  tbb::parallel_for(0, h, [&](int y) {
    const int yt = std::max(y - 1, 0), yb = std::min(y + 1, h - 1);
    for (int x = 0; x < w; ++x) {
      const int xl = std::max(x - 1, 0), xr = std::min(x + 1, w - 1);
      const auto at = [w](int i, int j) { return size_t(j) * size_t(w) + size_t(i); };
      const glm::vec4 el = unpack_edges(edges[at(xl, y)]), er = unpack_edges(edges[at(xr, y)]);
      const glm::vec4 et = unpack_edges(edges[at(x, yt)]), eb = unpack_edges(edges[at(x, yb)]);
      glm::vec4 c = unpack_edges(edges[at(x, y)]) * glm::vec4(el.y, er.x, et.w, eb.z);
      const float edginess =
          (saturate(4.0f - kLeakThreshold - (c.x + c.y + c.z + c.w)) / (4.0f - kLeakThreshold)) * kLeakStrength;
      for (int i = 0; i < 4; ++i)
        c[i] = saturate(c[i] + edginess);
      const float w_tl = kDiagonalWeight * (c.x * el.z + c.z * et.x);
      const float w_tr = kDiagonalWeight * (c.z * et.y + c.y * er.z);
      const float w_bl = kDiagonalWeight * (c.w * eb.x + c.x * el.w);
      const float w_br = kDiagonalWeight * (c.y * er.w + c.w * eb.y);
      const auto vis = [&](int i, int j) { return float(in[at(i, j)]) / 255.0f; };
      float sum_weight = blur;
      float sum = vis(x, y) * sum_weight;
      const std::pair<float, float> taps[] = {{vis(xl, y), c.x},   {vis(xr, y), c.y},   {vis(x, yt), c.z},
                                              {vis(x, yb), c.w},   {vis(xl, yt), w_tl}, {vis(xr, yt), w_tr},
                                              {vis(xl, yb), w_bl}, {vis(xr, yb), w_br}};
      for (const auto &[value, weight] : taps) { // XeGTAO_AddSample, in its order
        sum += weight * value;
        sum_weight += weight;
      }
      out[at(x, y)] = store_unorm8((sum / sum_weight) * (final ? kOcclusionTermScale : 1.0f)); // XeGTAO_Output
    }
  });
}

} // namespace

float gtao_arc_integral(float h, float n, float cos_n) {
  return (cos_n + 2.0f * h * std::sin(n) - std::cos(2.0f * h - n)) / 4.0f;
}

void gtao(const GBuffer &gb, const Camera &camera, const AoSettings &s, Plane<float> &ao) {
  const GtaoSettings &g = s.gtao;
  if (!(s.radius > 0.0f) || !std::isfinite(s.radius)) throw Error("ao.radius", "must be a finite number > 0");
  if (g.slices < 1 || g.slices > kMaxGtaoSlices || g.steps < 1 || g.steps > kMaxGtaoSteps)
    throw Error("ao.gtao", "slices must be 1.." + std::to_string(kMaxGtaoSlices) + " and steps 1.." +
                               std::to_string(kMaxGtaoSteps) + ", not " + std::to_string(g.slices) + " x " +
                               std::to_string(g.steps));
  if (g.denoise_passes < 0 || g.denoise_passes > kMaxGtaoDenoisePasses)
    throw Error("ao.gtao.denoise_passes", "must be 0.." + std::to_string(kMaxGtaoDenoisePasses));
  if (camera.type != ProjectionType::Perspective)
    throw Error("ao.method", "gtao needs a perspective camera (XeGTAO reconstructs positions from one)");
  const Layer normal_layer = s.normal == AoNormal::Geometric ? Layer::Ng : Layer::N;
  if (!gb.layers.contains(normal_layer)) throw Error("ao", "the G-buffer has no normals");

  // GTAOUpdateConstants, from dsr's Direct3D-clip projection (column-major: p[col][row]).
  View v;
  v.width = gb.width;
  v.height = gb.height;
  v.pixel_size = {1.0f / float(gb.width), 1.0f / float(gb.height)};
  const glm::mat4 &p = camera.projection;
  v.depth_mul = -p[3][2];
  v.depth_add = -p[2][2];
  if (v.depth_mul * v.depth_add < 0.0f) v.depth_add = -v.depth_add;
  const glm::vec2 tan_half_fov(1.0f / p[0][0], 1.0f / p[1][1]);
  v.ndc_to_view_mul = {tan_half_fov.x * 2.0f, tan_half_fov.y * -2.0f};
  v.ndc_to_view_add = {tan_half_fov.x * -1.0f, tan_half_fov.y * 1.0f};
  v.ndc_to_view_mul_x_pixel_size = v.ndc_to_view_mul * v.pixel_size;

  Constants k;
  k.effect_radius = s.radius * g.radius_multiplier;
  const float falloff_range = g.falloff_range * k.effect_radius;
  const float falloff_from = k.effect_radius * (1.0f - g.falloff_range);
  k.falloff_mul = -1.0f / falloff_range;
  k.falloff_add = falloff_from / falloff_range + 1.0f;
  k.sample_distribution_power = g.sample_distribution_power;
  k.final_value_power = g.final_value_power;
  k.mip_offset = g.depth_mip_sampling_offset;
  k.slices = float(g.slices);
  k.steps = float(g.steps);

  const auto chain = depth_chain(gb, v, k.effect_radius, g.falloff_range);
  const int w = gb.width, h = gb.height;
  const size_t n = gb.pixel_count();
  std::vector<uint8_t> working(n), edges(n), denoised(n);
  const glm::mat3 to_view(camera.world_to_camera);
  tbb::parallel_for(0, h, [&](int y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      // XeGTAO's view space looks down +z (Direct3D's left-handed convention): dsr's -z.
      glm::vec3 nv =
          to_view * glm::vec3(gb.plane(normal_layer, 0)[i], gb.plane(normal_layer, 1)[i], gb.plane(normal_layer, 2)[i]);
      nv.z = -nv.z;
      // A sky pixel has no normal (its plane holds none): the GPU's cleared one, (0, 0, 0), gives
      // the same working term as any other, unused but read by its neighbours' denoise.
      if (!gb.covered(i))
        nv = glm::vec3(0.0f);
      else
        nv = glm::normalize(nv);
      std::tie(working[i], edges[i]) = main_pass(chain, v, k, x, y, nv);
    }
  });
  const int passes = std::max(1, g.denoise_passes);
  const float beta = g.denoise_passes == 0 ? kNoDenoiseBeta : kDenoiseBeta;
  for (int pass = 0; pass < passes; ++pass) {
    const bool final = pass == passes - 1;
    denoise(working, edges, w, h, final ? beta : beta / 5.0f, final, denoised);
    working.swap(denoised);
  }
  size_plane(ao, n);
  for (size_t i = 0; i < n; ++i)
    ao[i] = gb.covered(i) ? float(working[i]) / 255.0f : 1.0f;
}

} // namespace dsr
