// Compiled once per Highway target (foreach_target.h re-includes this file).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "lighting/shade_kernel.cpp"
#include <hwy/foreach_target.h> // IWYU pragma: keep

#include <bit>
#include <cmath>
#include <limits>

#include <hwy/highway.h>

#include "lighting/shade_kernel.hpp"

HWY_BEFORE_NAMESPACE();
namespace dsr::kernel::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using D = hn::ScalableTag<float>;
using V = hn::Vec<D>;

// The per-sample terms that do not depend on the light.
struct Surface {
  V n[3], v[3];
  V base[3];
  V metallic;
  V alpha, alpha2;
  V NoV;
  V lambda_v; // sqrt(NoV^2 (1 - alpha^2) + alpha^2), the view half of V_SmithGGXCorrelated
};

HWY_INLINE V dot3(const V a[3], const V b[3]) {
  return hn::MulAdd(a[2], b[2], hn::MulAdd(a[1], b[1], hn::Mul(a[0], b[0])));
}

// D_GGX(NoH, |N x H|^2, alpha) of shading.hpp.
HWY_INLINE V d_ggx(V NoH, V NxH_squared, V alpha) {
  const D d;
  const V a = hn::Mul(NoH, alpha);
  const V denominator = hn::MulAdd(a, a, NxH_squared);
  const V k = hn::IfThenElseZero(hn::Gt(denominator, hn::Zero(d)), hn::Div(alpha, denominator)); // D = 0 at alpha 0
  return hn::Mul(hn::Mul(k, k), hn::Set(d, 1.0f / kPi<float>));
}

// V_SmithGGXCorrelated of shading.hpp with its NoV half precomputed.
HWY_INLINE V v_smith_ggx_correlated(const Surface &s, V NoL) {
  const D d;
  const V one_minus_a2 = hn::Sub(hn::Set(d, 1.0f), s.alpha2);
  const V lambda_l = hn::Sqrt(hn::MulAdd(hn::Mul(NoL, NoL), one_minus_a2, s.alpha2));
  const V denominator = hn::MulAdd(s.NoV, lambda_l, hn::Mul(NoL, s.lambda_v));
  return hn::IfThenElseZero(hn::Gt(denominator, hn::Zero(d)), hn::Div(hn::Set(d, 0.5f), denominator));
}

// (1 - VoH)^5, the Schlick weight of F_Schlick.
HWY_INLINE V schlick_weight(V VoH) {
  const D d;
  const V x = hn::Sub(hn::Set(d, 1.0f), VoH);
  const V x2 = hn::Mul(x, x);
  return hn::Mul(hn::Mul(x2, x2), x);
}

// The light's direction and attenuation at a vector of samples, and which samples it reaches:
// evaluate_light() up to the BRDF (NoL > 0, attenuation > 0).
struct LightGeometry {
  V l[3];
  V attenuation;
  V NoL;
  hn::Mask<D> reached;
};

HWY_INLINE LightGeometry light_geometry(const KernelLight &light, const V p[3], const V n[3]) {
  const D d;
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  LightGeometry g;
  g.attenuation = one;
  g.reached = hn::FirstN(d, hn::Lanes(d));
  if (light.type == PunctualType::Directional) {
    for (int c = 0; c < 3; ++c)
      g.l[c] = hn::Set(d, light.to_light[c]);
  } else {
    V to_light[3];
    for (int c = 0; c < 3; ++c)
      to_light[c] = hn::Sub(hn::Set(d, light.position[c]), p[c]);
    const V d2 = dot3(to_light, to_light);
    const V distance = hn::Sqrt(d2);
    g.reached = hn::Gt(distance, zero); // the light is at the sample: no direction to light from
    const V inv_distance = hn::Div(one, distance);
    for (int c = 0; c < 3; ++c)
      g.l[c] = hn::Mul(to_light[c], inv_distance);
    // inverse_square()
    g.attenuation = hn::Div(one, hn::Max(d2, hn::Set(d, kMinDistanceSquared<float>)));
    if (light.inv_range > 0.0f) { // range_window()
      const V q = hn::Mul(distance, hn::Set(d, light.inv_range));
      const V q2 = hn::Mul(q, q);
      g.attenuation = hn::Mul(g.attenuation, hn::Clamp(hn::NegMulAdd(q2, q2, one), zero, one));
    }
    if (light.type == PunctualType::Spot) { // spot_factor()
      const V direction[3] = {hn::Set(d, light.direction[0]), hn::Set(d, light.direction[1]),
                              hn::Set(d, light.direction[2])};
      const V cos_angle = hn::Neg(dot3(g.l, direction));
      const V t =
          hn::Clamp(hn::MulAdd(cos_angle, hn::Set(d, light.spot_scale), hn::Set(d, light.spot_offset)), zero, one);
      g.attenuation = hn::Mul(g.attenuation, hn::Mul(t, t));
    }
  }
  g.NoL = dot3(n, g.l);
  g.reached = hn::And(g.reached, hn::And(hn::Gt(g.NoL, zero), hn::Gt(g.attenuation, zero)));
  return g;
}

void MarkReached(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                 float *reached, size_t stride) {
  const D d;
  const size_t lanes = hn::Lanes(d);
  for (size_t i = 0; i < block.count; i += lanes) {
    V p[3], n[3];
    for (int c = 0; c < 3; ++c) {
      p[c] = hn::Load(d, block.position[c] + i);
      n[c] = hn::Load(d, block.normal[c] + i);
    }
    for (size_t k = 0; k < list_size; ++k) {
      const LightGeometry g = light_geometry(lights[list[k]], p, n);
      hn::Store(hn::IfThenElseZero(g.reached, hn::Set(d, 1.0f)), d, reached + k * stride + i);
    }
  }
}

template <MaterialMix kMix>
uint64_t ShadeBlockMix(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                       const float *visibility, size_t stride) {
  const D d;
  const size_t lanes = hn::Lanes(d);
  const V zero = hn::Zero(d), one = hn::Set(d, 1.0f);
  uint64_t nonfinite = 0;
  for (size_t i = 0; i < block.count; i += lanes) {
    Surface s;
    for (int c = 0; c < 3; ++c) {
      s.n[c] = hn::Load(d, block.normal[c] + i);
      s.v[c] = hn::Load(d, block.to_eye[c] + i);
      s.base[c] = hn::Load(d, block.base_color[c] + i);
    }
    V p[3];
    for (int c = 0; c < 3; ++c)
      p[c] = hn::Load(d, block.position[c] + i);
    s.metallic = hn::Load(d, block.metallic + i);
    const V r = hn::Clamp(hn::Load(d, block.perceptual_roughness + i), hn::Set(d, block.min_roughness), one);
    s.alpha = hn::Mul(r, r);
    s.alpha2 = hn::Mul(s.alpha, s.alpha);
    s.NoV = hn::Max(dot3(s.n, s.v), hn::Set(d, kMinNoV<float>));
    s.lambda_v = hn::Sqrt(hn::MulAdd(hn::Mul(s.NoV, s.NoV), hn::Sub(one, s.alpha2), s.alpha2));
    const auto valid = hn::FirstN(d, block.count - i);

    V diffuse[3] = {zero, zero, zero}, specular[3] = {zero, zero, zero};
    for (size_t k = 0; k < list_size; ++k) {
      const KernelLight &light = lights[list[k]];
      const LightGeometry g = light_geometry(light, p, s.n);
      const V(&l)[3] = g.l;
      const V attenuation = g.attenuation, NoL = g.NoL;
      auto reached = g.reached;
      V shadow = one; // the light's visibility: 0 occluded, 1 unoccluded, between through BLEND surfaces
      if (visibility) {
        shadow = hn::Load(d, visibility + k * stride + i);
        reached = hn::And(reached, hn::Gt(shadow, zero));
      }
      if (hn::AllFalse(d, reached)) continue;
      // brdf_angles()
      V h[3];
      for (int c = 0; c < 3; ++c)
        h[c] = hn::Add(l[c], s.v[c]);
      const V h_len2 = dot3(h, h);
      const auto has_half = hn::Gt(h_len2, zero);
      const V inv_h = hn::Div(one, hn::Sqrt(h_len2));
      for (int c = 0; c < 3; ++c) // l = -v: no half vector; any finite choice
        h[c] = hn::IfThenElse(has_half, hn::Mul(h[c], inv_h), s.n[c]);
      const V NoH = dot3(s.n, h);
      const V nxh[3] = {hn::MulSub(s.n[1], h[2], hn::Mul(s.n[2], h[1])),
                        hn::MulSub(s.n[2], h[0], hn::Mul(s.n[0], h[2])),
                        hn::MulSub(s.n[0], h[1], hn::Mul(s.n[1], h[0]))};
      const V VoH = hn::Clamp(dot3(s.v, h), zero, one);

      const V specular_lobe = hn::Mul(d_ggx(NoH, dot3(nxh, nxh), s.alpha), v_smith_ggx_correlated(s, NoL));
      const V w = schlick_weight(VoH);
      const V scale = hn::IfThenElseZero(reached, hn::Mul(hn::Mul(attenuation, NoL), shadow));
      V f_diffuse[3], f_specular[3];
      if constexpr (kMix == MaterialMix::Specification) { // brdf_specification()
        const V dielectric = hn::Sub(one, s.metallic);
        const V f_dielectric = hn::MulAdd(hn::Set(d, 1.0f - kDielectricF0<float>), w, hn::Set(d, kDielectricF0<float>));
        const V diffuse_weight =
            hn::Mul(hn::Mul(dielectric, hn::Sub(one, f_dielectric)), hn::Set(d, 1.0f / kPi<float>));
        for (int c = 0; c < 3; ++c) {
          const V f_metal = hn::MulAdd(hn::Sub(one, s.base[c]), w, s.base[c]);
          f_diffuse[c] = hn::Mul(diffuse_weight, s.base[c]);
          f_specular[c] = hn::Mul(hn::MulAdd(dielectric, f_dielectric, hn::Mul(s.metallic, f_metal)), specular_lobe);
        }
      } else { // brdf_simplified()
        const V dielectric_albedo = hn::Mul(hn::Sub(one, s.metallic), hn::Set(d, 1.0f / kPi<float>));
        for (int c = 0; c < 3; ++c) {
          const V f0 = hn::MulAdd(s.metallic, hn::Sub(s.base[c], hn::Set(d, kDielectricF0<float>)),
                                  hn::Set(d, kDielectricF0<float>));
          const V f = hn::MulAdd(hn::Sub(one, f0), w, f0);
          f_diffuse[c] = hn::Mul(hn::Mul(hn::Sub(one, f), s.base[c]), dielectric_albedo);
          f_specular[c] = hn::Mul(f, specular_lobe);
        }
      }
      V add_diffuse[3], add_specular[3];
      for (int c = 0; c < 3; ++c) {
        const V radiance = hn::Mul(hn::Set(d, light.radiance[c]), scale);
        add_diffuse[c] = hn::Mul(f_diffuse[c], radiance);
        add_specular[c] = hn::Mul(f_specular[c], radiance);
      }
      // A NaN or infinity never reaches the image: each non-finite term becomes 0, and the pair is
      // counted. The sum of the six terms is finite in the common case, checked once.
      const V all = hn::Add(hn::Add(hn::Add(add_diffuse[0], add_diffuse[1]), hn::Add(add_diffuse[2], add_specular[0])),
                            hn::Add(add_specular[1], add_specular[2]));
      if (!hn::AllTrue(d, hn::IsFinite(all))) {
        auto replaced = hn::Not(hn::FirstN(d, lanes)); // all false
        for (V *term : {&add_diffuse[0], &add_diffuse[1], &add_diffuse[2], &add_specular[0], &add_specular[1],
                        &add_specular[2]}) {
          const auto finite = hn::IsFinite(*term);
          replaced = hn::Or(replaced, hn::Not(finite));
          *term = hn::IfThenElseZero(finite, *term);
        }
        nonfinite += hn::CountTrue(d, hn::And(replaced, hn::And(reached, valid)));
      }
      for (int c = 0; c < 3; ++c) {
        diffuse[c] = hn::Add(diffuse[c], add_diffuse[c]);
        specular[c] = hn::Add(specular[c], add_specular[c]);
      }
    }
    for (int c = 0; c < 3; ++c) {
      hn::Store(diffuse[c], d, block.diffuse[c] + i);
      hn::Store(specular[c], d, block.specular[c] + i);
    }
  }
  return nonfinite;
}

uint64_t ShadeBlock(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                    MaterialMix mix, const float *visibility, size_t stride) {
  return mix == MaterialMix::Specification
             ? ShadeBlockMix<MaterialMix::Specification>(block, lights, list, list_size, visibility, stride)
             : ShadeBlockMix<MaterialMix::Simplified>(block, lights, list, list_size, visibility, stride);
}

// offset_ray_origin() of shading.hpp for one coordinate of a vector of points p, normals n.
HWY_INLINE V offset_ray_coordinate(V p, V n) {
  const D d;
  const hn::RebindToSigned<D> di;
  const auto ulps = hn::ConvertTo(di, hn::Mul(hn::Set(d, 256.0f), n)); // truncates, as int32_t(float)
  const auto negative = hn::RebindMask(di, hn::Lt(p, hn::Zero(d)));
  const auto bits = hn::Add(hn::BitCast(di, p), hn::IfThenElse(negative, hn::Neg(ulps), ulps));
  return hn::IfThenElse(hn::Lt(hn::Abs(p), hn::Set(d, 1.0f / 32.0f)),
                        hn::Add(p, hn::Mul(hn::Set(d, 1.0f / 65536.0f), n)), hn::BitCast(d, bits));
}

// The functions below use Mul and Add in GLM's order (no MulAdd): the same operations as
// glm::normalize, glm::length, glm::dot and offset_ray_origin in scalar float, so that their rays
// are those of a scalar loop.
HWY_INLINE V dot3_scalar_order(const V a[3], const V b[3]) {
  return hn::Add(hn::Add(hn::Mul(a[0], b[0]), hn::Mul(a[1], b[1])), hn::Mul(a[2], b[2]));
}

void ViewVectors(size_t count, const float *const position[3], const float eye[3], float *const to_eye[3]) {
  const D d;
  for (size_t i = 0; i < count; i += hn::Lanes(d)) {
    V v[3];
    for (int c = 0; c < 3; ++c)
      v[c] = hn::Sub(hn::Set(d, eye[c]), hn::Load(d, position[c] + i));
    const V inverse_length = hn::Div(hn::Set(d, 1.0f), hn::Sqrt(dot3_scalar_order(v, v)));
    for (int c = 0; c < 3; ++c)
      hn::Store(hn::Mul(v[c], inverse_length), d, to_eye[c] + i);
  }
}

void RayOrigins(size_t count, const float *const position[3], const float *const ng[3], const RayPackets &rays) {
  const D d;
  for (size_t i = 0; i < count; i += hn::Lanes(d)) {
    const size_t lane = i / 16 * rays.stride + i % 16;
    V offset[3];
    for (int c = 0; c < 3; ++c) {
      const V p = hn::Load(d, position[c] + i);
      const V o = offset_ray_coordinate(p, hn::Load(d, ng[c] + i));
      hn::Store(o, d, rays.origin[c] + lane);
      offset[c] = hn::Sub(o, p);
    }
    hn::Store(hn::Sqrt(dot3_scalar_order(offset, offset)), d, rays.tnear + lane);
  }
}

size_t CastLanes(size_t count, const float *reached, const RayPackets &rays, uint32_t *lanes) {
  const D d;
  const hn::RebindToSigned<D> di;
  size_t cast = 0;
  for (size_t first = 0; first < count; first += 16) {
    uint32_t bits = 0;
    for (size_t j = 0; j < 16; j += hn::Lanes(d)) {
      const auto in_block = hn::FirstN(d, count > first + j ? count - first - j : 0);
      const auto m = hn::And(hn::Gt(hn::Load(d, reached + first + j), hn::Zero(d)), in_block);
      hn::Store(hn::VecFromMask(di, hn::RebindMask(di, m)), di, rays.valid + first / 16 * rays.stride + j);
      uint64_t word = 0; // at most 16 lanes: 2 bytes
      hn::StoreMaskBits(d, m, reinterpret_cast<uint8_t *>(&word));
      bits |= uint32_t(word) << j;
    }
    lanes[first / 16] = bits;
    cast += size_t(std::popcount(bits));
  }
  return cast;
}

void ShadowRays(size_t count, const KernelLight &light, const uint32_t *lanes, const RayPackets &rays) {
  const D d;
  for (size_t first = 0; first < count; first += 16) {
    if (lanes[first / 16] == 0) continue;
    for (size_t j = 0; j < 16; j += hn::Lanes(d)) {
      const size_t lane = first / 16 * rays.stride + j;
      V o[3], dir[3];
      for (int c = 0; c < 3; ++c)
        o[c] = hn::Load(d, rays.origin[c] + lane);
      V far = hn::Set(d, std::numeric_limits<float>::infinity());
      if (light.type == PunctualType::Directional) {
        for (int c = 0; c < 3; ++c)
          dir[c] = hn::Set(d, light.to_light[c]);
      } else {
        V v[3];
        for (int c = 0; c < 3; ++c)
          v[c] = hn::Sub(hn::Set(d, light.position[c]), o[c]);
        const V inverse_length = hn::Div(hn::Set(d, 1.0f), hn::Sqrt(dot3_scalar_order(v, v)));
        V to_end[3]; // offset_ray_origin(light position, -dir) - o: the segment ends off the light
        for (int c = 0; c < 3; ++c) {
          dir[c] = hn::Mul(v[c], inverse_length);
          to_end[c] = hn::Sub(offset_ray_coordinate(hn::Set(d, light.position[c]), hn::Neg(dir[c])), o[c]);
        }
        far = dot3_scalar_order(to_end, dir);
      }
      for (int c = 0; c < 3; ++c)
        hn::Store(dir[c], d, rays.direction[c] + lane);
      hn::Store(far, d, rays.tfar + lane);
    }
  }
}

const char *ShadeBlockTarget() { return hwy::TargetName(HWY_TARGET); }

} // namespace dsr::kernel::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include <cmath>

namespace dsr::kernel {

HWY_EXPORT(ShadeBlock);
HWY_EXPORT(MarkReached);
HWY_EXPORT(ShadeBlockTarget);
HWY_EXPORT(ShadowRays);
HWY_EXPORT(RayOrigins);
HWY_EXPORT(CastLanes);
HWY_EXPORT(ViewVectors);

void view_vectors(size_t count, const float *const position[3], const float eye[3], float *const to_eye[3]) {
  HWY_DYNAMIC_DISPATCH(ViewVectors)(count, position, eye, to_eye);
}

void ray_origins(size_t count, const float *const position[3], const float *const ng[3], const RayPackets &rays) {
  HWY_DYNAMIC_DISPATCH(RayOrigins)(count, position, ng, rays);
}

size_t cast_lanes(size_t count, const float *reached, const RayPackets &rays, uint32_t *lanes) {
  return HWY_DYNAMIC_DISPATCH(CastLanes)(count, reached, rays, lanes);
}

void shadow_rays(size_t count, const KernelLight &light, const uint32_t *lanes, const RayPackets &rays) {
  HWY_DYNAMIC_DISPATCH(ShadowRays)(count, light, lanes, rays);
}

uint64_t shade_block(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                     MaterialMix mix, const float *visibility, size_t stride) {
  return HWY_DYNAMIC_DISPATCH(ShadeBlock)(block, lights, list, list_size, mix, visibility, stride);
}

void mark_reached(const SampleBlock &block, const KernelLight *lights, const uint32_t *list, size_t list_size,
                  float *reached, size_t stride) {
  HWY_DYNAMIC_DISPATCH(MarkReached)(block, lights, list, list_size, reached, stride);
}

const char *shade_block_target() { return HWY_DYNAMIC_DISPATCH(ShadeBlockTarget)(); }

KernelLight make_kernel_light(const PunctualLight<float> &light) {
  KernelLight k;
  k.type = light.type;
  for (int c = 0; c < 3; ++c) {
    k.position[c] = light.position[c];
    k.to_light[c] = -light.direction[c];
    k.direction[c] = light.direction[c];
    k.radiance[c] = light.color[c] * light.intensity;
  }
  k.inv_range = light.range > 0.0f && std::isfinite(light.range) ? 1.0f / light.range : 0.0f;
  k.spot_scale = 1.0f / std::max(0.001f, light.cos_inner - light.cos_outer);
  k.spot_offset = -light.cos_outer * k.spot_scale;
  return k;
}

} // namespace dsr::kernel
#endif
