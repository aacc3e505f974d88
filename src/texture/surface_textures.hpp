// The material values of a point on a triangle, from its barycentrics: shared by the geometry
// pass (barycentrics from the rasterizer, with screen derivatives for the texture LOD) and by
// Embree's alpha-mask filter (barycentrics of a ray hit, LOD 0).
#pragma once

#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/scene.hpp"
#include "dsr/texture.hpp"

namespace dsr {

// v / |v|, or 0 for a zero or non-finite vector.
inline glm::vec3 safe_normalize(const glm::vec3 &v) {
  const float len2 = glm::dot(v, v);
  return len2 > 0.0f && std::isfinite(len2) ? v / std::sqrt(len2) : glm::vec3(0.0f);
}

// The world-space normal of triangle `tri` of `prim` placed by `inst`, not normalized: the normal
// matrix times the cross product of its counter-clockwise edges (glTF's front face).
inline glm::vec3 face_normal(const Primitive &prim, const Instance &inst, const uint32_t *tri) {
  const glm::vec3 &a = prim.positions[tri[0]], &b = prim.positions[tri[1]], &c = prim.positions[tri[2]];
  return inst.normal_matrix * glm::cross(b - a, c - a);
}

// Barycentrics of a triangle's vertices at a sample, with their derivatives along window x and y
// (zero where no screen exists, as for a ray hit: the texture is then sampled at level 0).
struct Interpolant {
  glm::vec3 b, ddx, ddy;
};

template <typename T> T blend(const std::vector<T> &values, const uint32_t *tri, const glm::vec3 &w) {
  return w.x * values[tri[0]] + w.y * values[tri[1]] + w.z * values[tri[2]];
}

struct TextureContext {
  const Scene &scene;
  const Primitive &prim;
  const uint32_t *tri;
  const Interpolant &ip;
  int max_anisotropy = 1; // texture filtering (RenderSettings::anisotropy)

  bool has_texcoord(int set) const { return !prim.texcoords[size_t(set)].empty(); }

  // The texture's value, or `fallback` when the texture or its TEXCOORD set is absent.
  glm::vec4 sample(const TextureRef &ref, glm::vec4 fallback) const {
    if (!ref.present() || !has_texcoord(ref.texcoord)) return fallback;
    const auto &uv = prim.texcoords[size_t(ref.texcoord)];
    glm::vec2 st = blend(uv, tri, ip.b);
    UvDerivatives d{blend(uv, tri, ip.ddx), blend(uv, tri, ip.ddy)};
    if (!ref.transform.identity) {
      st = ref.transform.linear * st + ref.transform.offset;
      d = {ref.transform.linear * d.ddx, ref.transform.linear * d.ddy};
    }
    static const Sampler default_sampler;
    const Sampler &s = ref.sampler >= 0 ? scene.samplers[size_t(ref.sampler)] : default_sampler;
    return sample_texture(scene.mip_chains[size_t(ref.mip_chain)], s, st, d, max_anisotropy);
  }

  glm::vec4 base_color(const Material &m) const {
    glm::vec4 c = m.base_color_factor * sample(m.base_color, glm::vec4(1.0f));
    if (!prim.colors.empty()) c *= blend(prim.colors, tri, ip.b);
    return c;
  }

  // (perceptual roughness, metallic): the factors times the texture's G and B channels.
  glm::vec2 roughness_metallic(const Material &m) const {
    const glm::vec4 mr = sample(m.metallic_roughness, glm::vec4(1.0f));
    return {m.roughness_factor * mr.g, m.metallic_factor * mr.b};
  }

  float occlusion(const Material &m) const {
    return 1.0f + m.occlusion_strength * (sample(m.occlusion, glm::vec4(1.0f)).r - 1.0f);
  }

  glm::vec3 emission(const Material &m) const {
    return m.emissive_factor * glm::vec3(sample(m.emissive, glm::vec4(1.0f)));
  }

  // Tangent-space normal mapping of the unit normal n with the interpolated TANGENT (glTF 2.0
  // §3.9.3: bitangent = cross(normal, tangent.xyz) * tangent.w).
  glm::vec3 normal_mapped(const Material &m, const glm::mat4 &world, const glm::vec3 &n) const {
    const glm::vec4 t4 = blend(prim.tangents, tri, ip.b);
    glm::vec3 t = glm::vec3(world * glm::vec4(glm::vec3(t4), 0.0f));
    t = safe_normalize(t - n * glm::dot(n, t));
    const glm::vec3 b = glm::cross(n, t) * (t4.w < 0.0f ? -1.0f : 1.0f);
    const glm::vec3 tex = glm::vec3(sample(m.normal, glm::vec4(0.5f, 0.5f, 1.0f, 1.0f))) * 2.0f - 1.0f;
    const glm::vec3 ts(tex.x * m.normal_scale, tex.y * m.normal_scale, tex.z);
    return safe_normalize(t * ts.x + b * ts.y + n * ts.z);
  }
};

} // namespace dsr
