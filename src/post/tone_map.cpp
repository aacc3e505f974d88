// Tone curves: Reinhard's global operators on luminance, and the per-channel curves engines use.
#include <algorithm>
#include <cmath>

#include "dsr/post.hpp"

namespace dsr {
namespace {

glm::vec3 saturate(glm::vec3 c) { return glm::clamp(c, glm::vec3(0.0f), glm::vec3(1.0f)); }

// The colour scaled so that its luminance becomes `mapped`; black stays black.
glm::vec3 with_luminance(glm::vec3 color, float mapped) {
  const float l = luminance(color);
  return l > 0.0f ? color * (mapped / l) : glm::vec3(0.0f);
}

} // namespace

// Reinhard et al., "Photographic Tone Reproduction for Digital Images", 2002, eq. 3.
float reinhard(float l) { return l / (1.0f + l); }

// Reinhard et al. 2002, eq. 4: luminance `white` (and above) maps to 1.
float reinhard_extended(float l, float white) { return l * (1.0f + l / (white * white)) / (1.0f + l); }

// Khronos PBR Neutral tone mapper (Khronos 3D Commerce, 2024), its reference GLSL.
glm::vec3 pbr_neutral(glm::vec3 color) {
  constexpr float kStartCompression = 0.8f - 0.04f;
  constexpr float kDesaturation = 0.15f;
  const float x = std::min(color.r, std::min(color.g, color.b));
  const float offset = x < 0.08f ? x - 6.25f * x * x : 0.04f;
  color -= offset;
  const float peak = std::max(color.r, std::max(color.g, color.b));
  if (peak < kStartCompression) return color;
  constexpr float d = 1.0f - kStartCompression;
  const float new_peak = 1.0f - d * d / (peak + d - kStartCompression);
  color *= new_peak / peak;
  const float g = 1.0f - 1.0f / (kDesaturation * (peak - new_peak) + 1.0f);
  return glm::mix(color, glm::vec3(new_peak), g);
}

// Narkowicz, "ACES Filmic Tone Mapping Curve", 2016: saturate(x (a x + b) / (x (c x + d) + e)).
glm::vec3 aces_narkowicz(glm::vec3 x) {
  constexpr float a = 2.51f, b = 0.03f, c = 2.43f, d = 0.59f, e = 0.14f;
  return saturate(x * (a * x + b) / (x * (c * x + d) + e));
}

// Hill's ACES fit (MJP's BakingLab, ACES.hlsl, 2016): sRGB to the RRT's space, the RRT + ODT fit,
// back to sRGB, saturated. Matrices row by row as published (mul(M, v)).
glm::vec3 aces_hill(glm::vec3 color) {
  const glm::mat3 input = glm::transpose(glm::mat3(0.59719f, 0.35458f, 0.04823f, //
                                                   0.07600f, 0.90834f, 0.01566f, //
                                                   0.02840f, 0.13383f, 0.83777f));
  const glm::mat3 output = glm::transpose(glm::mat3(1.60475f, -0.53108f, -0.07367f, //
                                                    -0.10208f, 1.10813f, -0.00605f, //
                                                    -0.00327f, -0.07276f, 1.07602f));
  const glm::vec3 v = input * color;
  const glm::vec3 a = v * (v + 0.0245786f) - 0.000090537f;
  const glm::vec3 b = v * (0.983729f * v + 0.4329510f) + 0.238081f;
  return saturate(output * (a / b));
}

glm::vec3 tone_map(ToneCurve curve, glm::vec3 color, float white) {
  switch (curve) {
  case ToneCurve::Reinhard: return with_luminance(color, reinhard(luminance(color)));
  case ToneCurve::ReinhardExtended: return with_luminance(color, reinhard_extended(luminance(color), white));
  case ToneCurve::PbrNeutral: return pbr_neutral(color);
  case ToneCurve::AcesNarkowicz: return aces_narkowicz(color);
  case ToneCurve::AcesHill: return aces_hill(color);
  }
  return color;
}

} // namespace dsr
