// The material values of a point on a triangle, from its barycentrics: shared by the geometry
// pass (barycentrics from the rasterizer, with screen derivatives for the texture LOD) and by
// Embree's alpha-mask filter (barycentrics of a ray hit, LOD 0).
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "dsr/scene.hpp"
#include "dsr/texture.hpp"

namespace dsr {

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
    return sample_texture(scene.mip_chains[size_t(ref.mip_chain)], s, st, d);
  }

  glm::vec4 base_color(const Material &m) const {
    glm::vec4 c = m.base_color_factor * sample(m.base_color, glm::vec4(1.0f));
    if (!prim.colors.empty()) c *= blend(prim.colors, tri, ip.b);
    return c;
  }
};

} // namespace dsr
