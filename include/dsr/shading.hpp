// dsr's shading math: the glTF 2.0 metallic-roughness BRDF and KHR_lights_punctual light terms of
// docs/design.md §5, one small function per term, for float and double over GLM vectors.
//
// Header-only, depends on GLM alone: include it in your own tests to check a GPU shader's terms
// against the reference. Numerical rules (identical in every dsr code path, so a GPU port can copy
// them): perceptual roughness >= a floor that is 0 by default (glTF 2.0 has none; 0.045 is
// Filament's), NoV >= 1e-4, d^2 >= 1e-8 m^2, D = 0 where alpha = 0 (a mirror reflects no punctual
// light, as the Khronos sample viewer shows); a NaN or infinity never leaves evaluate_light() for
// finite input (it is replaced by 0 and reported).
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

#include <glm/glm.hpp>

#include "dsr/settings.hpp"

namespace dsr {

template <typename T> inline constexpr T kPi = std::numbers::pi_v<T>;
// The perceptual-roughness floor of Filament and the engines that follow it (the smallest value
// its half-float D_GGX keeps finite); dsr's default floor is 0, the glTF specification's.
template <typename T> inline constexpr T kFilamentMinRoughness = T(0.045);
template <typename T> inline constexpr T kMinNoV = T(1e-4);
template <typename T> inline constexpr T kMinDistanceSquared = T(1e-8);
// Specular reflectance of every glTF dielectric at normal incidence (IOR 1.5).
template <typename T> inline constexpr T kDielectricF0 = T(0.04);

template <typename T> using Vec3 = glm::vec<3, T, glm::defaultp>;

// alpha = perceptual roughness^2 (glTF 2.0 Appendix B), the roughness clamped to [floor, 1].
template <typename T> T alpha_from_roughness(T perceptual_roughness, T floor = T(0)) {
  const T r = std::clamp(perceptual_roughness, floor, T(1));
  return r * r;
}

// GGX / Trowbridge-Reitz (Walter et al. 2007; glTF 2.0 Appendix B):
//   D = alpha^2 / (pi ((NoH^2 (alpha^2 - 1) + 1)^2)).
// The denominator is written as (NoH alpha)^2 + (1 - NoH^2) with 1 - NoH^2 passed in as |N x H|^2
// (Lagrange's identity), which does not cancel near the highlight as 1 - NoH^2 does in float.
// At alpha = 0 the lobe is a delta that no punctual light hits: D = 0 (also at H = N, 0 / 0).
template <typename T> T D_GGX(T NoH, T NxH_squared, T alpha) {
  const T a = NoH * alpha;
  const T denominator = NxH_squared + a * a;
  const T k = denominator > T(0) ? alpha / denominator : T(0);
  return k * k / kPi<T>;
}

template <typename T> T D_GGX(const Vec3<T> &n, const Vec3<T> &h, T alpha) {
  const Vec3<T> c = glm::cross(n, h);
  return D_GGX(glm::dot(n, h), glm::dot(c, c), alpha);
}

// Height-correlated Smith visibility, including 1 / (4 NoL NoV) (Heitz 2014; glTF 2.0 Appendix B):
//   Vis = 0.5 / (NoL sqrt(NoV^2 (1 - alpha^2) + alpha^2) + NoV sqrt(NoL^2 (1 - alpha^2) + alpha^2)).
template <typename T> T V_SmithGGXCorrelated(T NoV, T NoL, T alpha) {
  const T a2 = alpha * alpha;
  const T gv = NoL * std::sqrt(NoV * NoV * (T(1) - a2) + a2);
  const T gl = NoV * std::sqrt(NoL * NoL * (T(1) - a2) + a2);
  const T denominator = gv + gl;
  return denominator > T(0) ? T(0.5) / denominator : T(0);
}

// Schlick's Fresnel approximation (Schlick 1994): F = f0 + (f90 - f0) (1 - VoH)^5.
template <typename T, typename U> U F_Schlick(const U &f0, const U &f90, T VoH) {
  const T x = T(1) - std::clamp(VoH, T(0), T(1));
  const T x2 = x * x;
  return f0 + (f90 - f0) * (x2 * x2 * x);
}

// Lambertian diffuse: 1 / pi.
template <typename T> T Fd_Lambert() { return T(1) / kPi<T>; }

// The BRDF split into its diffuse and specular halves (f = diffuse + specular).
template <typename T> struct BrdfValue {
  Vec3<T> diffuse{T(0)};
  Vec3<T> specular{T(0)};
  Vec3<T> total() const { return diffuse + specular; }
};

// The dot products one BRDF evaluation needs; NoV is clamped to kMinNoV, NoL must be > 0.
template <typename T> struct BrdfAngles { T NoV, NoL, NoH, NxH_squared, VoH; };

template <typename T> BrdfAngles<T> brdf_angles(const Vec3<T> &n, const Vec3<T> &v, const Vec3<T> &l) {
  Vec3<T> h = l + v;
  const T len2 = glm::dot(h, h);
  h = len2 > T(0) ? h / std::sqrt(len2) : n; // l = -v: no half vector; any finite choice
  const Vec3<T> c = glm::cross(n, h);
  return {std::max(glm::dot(n, v), kMinNoV<T>), glm::dot(n, l), glm::dot(n, h), glm::dot(c, c),
          std::clamp(glm::dot(v, h), T(0), T(1))};
}

// The glTF 2.0 specification's material (Appendix B, dsr's default):
//   f = mix(dielectric, metal, metallic), dielectric = mix(baseColor / pi, D Vis, F_d),
//   metal = F_m D Vis, F_d = 0.04 + 0.96 (1 - VoH)^5, F_m = baseColor + (1 - baseColor) (1 - VoH)^5.
template <typename T>
BrdfValue<T> brdf_specification(const BrdfAngles<T> &a, const Vec3<T> &base_color, T metallic, T alpha) {
  const T specular = D_GGX(a.NoH, a.NxH_squared, alpha) * V_SmithGGXCorrelated(a.NoV, a.NoL, alpha);
  const T f_dielectric = F_Schlick(kDielectricF0<T>, T(1), a.VoH);
  const Vec3<T> f_metal = F_Schlick(base_color, Vec3<T>(T(1)), a.VoH);
  BrdfValue<T> out;
  out.diffuse = (T(1) - metallic) * (T(1) - f_dielectric) * base_color * Fd_Lambert<T>();
  out.specular = ((T(1) - metallic) * f_dielectric + metallic * f_metal) * specular;
  return out;
}

// The common simplified form (Filament, three.js and most engines; not the Khronos sample viewer,
// which implements the specification's):
//   F0 = mix(0.04, baseColor, metallic), F = F0 + (1 - F0) (1 - VoH)^5,
//   f = (1 - F) mix(baseColor, 0, metallic) / pi + F D Vis. Equal to the specification's at metallic 0 or 1.
template <typename T>
BrdfValue<T> brdf_simplified(const BrdfAngles<T> &a, const Vec3<T> &base_color, T metallic, T alpha) {
  const T specular = D_GGX(a.NoH, a.NxH_squared, alpha) * V_SmithGGXCorrelated(a.NoV, a.NoL, alpha);
  const Vec3<T> f0 = glm::mix(Vec3<T>(kDielectricF0<T>), base_color, metallic);
  const Vec3<T> f = F_Schlick(f0, Vec3<T>(T(1)), a.VoH);
  BrdfValue<T> out;
  out.diffuse = (Vec3<T>(T(1)) - f) * ((T(1) - metallic) * base_color) * Fd_Lambert<T>();
  out.specular = f * specular;
  return out;
}

// KHR_lights_punctual's recommended range window: clamp(1 - (d / range)^4, 0, 1) (not squared as
// in Filament). No range: 1.
template <typename T> T range_window(T distance, T range) {
  if (!(range > T(0)) || std::isinf(range)) return T(1);
  const T r = distance / range;
  const T r2 = r * r;
  return std::clamp(T(1) - r2 * r2, T(0), T(1));
}

// Inverse-square falloff with d^2 clamped to kMinDistanceSquared.
template <typename T> T inverse_square(T distance_squared) {
  return T(1) / std::max(distance_squared, kMinDistanceSquared<T>);
}

// KHR_lights_punctual spot cone: scale = 1 / max(0.001, cos inner - cos outer), offset = -cos outer
// * scale, t = clamp(dot(spot direction, -L) scale + offset, 0, 1), factor t^2.
template <typename T> T spot_factor(const Vec3<T> &spot_direction, const Vec3<T> &to_light, T cos_inner, T cos_outer) {
  const T scale = T(1) / std::max(T(0.001), cos_inner - cos_outer);
  const T offset = -cos_outer * scale;
  const T t = std::clamp(glm::dot(spot_direction, -to_light) * scale + offset, T(0), T(1));
  return t * t;
}

// A shadow ray's origin moved off its surface against self-intersection (Wachter and Binder, Ray
// Tracing Gems ch. 6): by 256 ulps along n in integer space, or by n / 65536 for a coordinate
// below 1/32 in magnitude, where ulps are too small. The offset scales with the point's magnitude.
inline glm::vec3 offset_ray_origin(const glm::vec3 &p, const glm::vec3 &n) {
  constexpr float kOrigin = 1.0f / 32.0f, kFloatScale = 1.0f / 65536.0f, kIntScale = 256.0f;
  glm::vec3 out;
  for (int c = 0; c < 3; ++c) {
    const int32_t ulps = int32_t(kIntScale * n[c]);
    const int32_t bits = std::bit_cast<int32_t>(p[c]) + (p[c] < 0.0f ? -ulps : ulps);
    out[c] = std::abs(p[c]) < kOrigin ? p[c] + kFloatScale * n[c] : std::bit_cast<float>(bits);
  }
  return out;
}

enum class PunctualType { Directional, Point, Spot };

// A KHR_lights_punctual light in world space; `direction` is where it shines (its node's -Z).
template <typename T> struct PunctualLight {
  PunctualType type = PunctualType::Point;
  Vec3<T> color{T(1)};
  T intensity = T(1); // candela (point, spot) or lux (directional)
  T range = T(0);     // <= 0: no range
  Vec3<T> position{T(0)};
  Vec3<T> direction{T(0), T(0), T(-1)};
  T cos_inner = T(1);                   // cos(innerConeAngle = 0)
  T cos_outer = T(0.70710678118654752); // cos(outerConeAngle = pi / 4)
};

// One G-buffer sample, as the lighting stage reads it.
template <typename T> struct SurfaceSample {
  Vec3<T> position{T(0)};
  Vec3<T> normal{T(0), T(0), T(1)}; // unit shading normal
  Vec3<T> to_eye{T(0), T(0), T(1)}; // unit vector V
  Vec3<T> base_color{T(1)};
  T metallic = T(0);
  T perceptual_roughness = T(1);
};

template <typename T> struct LightContribution {
  BrdfValue<T> radiance;  // f * NoL * color * intensity * attenuation * spot factor, split in halves
  bool reached = false;   // NoL > 0 and inside range and cone: a shadow ray would be cast
  bool nonfinite = false; // a NaN or infinity was replaced by 0
};

// Outgoing radiance from one light at one sample (unshadowed; multiply by the light's visibility):
//   L_o = f(l, v) NoL color intensity attenuation spot.
template <typename T>
LightContribution<T> evaluate_light(const SurfaceSample<T> &s, const PunctualLight<T> &light, MaterialMix mix,
                                    T min_roughness = T(0)) {
  LightContribution<T> out;
  Vec3<T> l;
  T attenuation = T(1);
  if (light.type == PunctualType::Directional) {
    l = -light.direction;
  } else {
    const Vec3<T> d = light.position - s.position;
    const T d2 = glm::dot(d, d);
    const T distance = std::sqrt(d2);
    if (!(distance > T(0))) return out; // the light is at the sample: no direction to light from
    l = d / distance;
    attenuation = range_window(distance, light.range) * inverse_square(d2);
    if (light.type == PunctualType::Spot)
      attenuation *= spot_factor(light.direction, l, light.cos_inner, light.cos_outer);
  }
  const BrdfAngles<T> a = brdf_angles(s.normal, s.to_eye, l);
  if (!(a.NoL > T(0)) || !(attenuation > T(0))) return out;
  out.reached = true;
  const T alpha = alpha_from_roughness(s.perceptual_roughness, min_roughness);
  const BrdfValue<T> f = mix == MaterialMix::Specification ? brdf_specification(a, s.base_color, s.metallic, alpha)
                                                           : brdf_simplified(a, s.base_color, s.metallic, alpha);
  const Vec3<T> scale = light.color * (light.intensity * attenuation * a.NoL);
  out.radiance.diffuse = f.diffuse * scale;
  out.radiance.specular = f.specular * scale;
  for (Vec3<T> *v : {&out.radiance.diffuse, &out.radiance.specular})
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite((*v)[c])) {
        (*v)[c] = T(0);
        out.nonfinite = true;
      }
  return out;
}

} // namespace dsr
