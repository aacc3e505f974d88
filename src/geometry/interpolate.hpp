// Attribute interpolation: the perspective-correct barycentrics of the original triangle at a
// pixel's sample, and their screen derivatives for texture LOD (docs/design.md §3, §4).
#pragma once

#include <glm/glm.hpp>

#include "geometry/bins.hpp"
#include "geometry/edge.hpp"
#include "texture/surface_textures.hpp"

namespace dsr {

// The per-triangle constants of interpolate(), computed once for a run of pixels.
struct InterpolationSetup {
  Edge e[3];
  double inv_area;
  glm::dvec3 q;        // 1 / w of the record's vertices
  glm::dvec3 ldx, ldy; // screen-space barycentric steps per pixel
  double sdx, sdy;
  glm::mat3 to_original; // record barycentrics -> original triangle's (clipping, swapped order)
  bool identity;
  SamplePosition sample; // the sample's offset in the pixel, 1/256 pixel
};

inline InterpolationSetup setup_interpolation(const TriangleRecord &r, const Chunk &chunk, SamplePosition sample) {
  InterpolationSetup s;
  s.sample = sample;
  s.e[0] = make_edge(r.x[1], r.y[1], r.x[2], r.y[2]);
  s.e[1] = make_edge(r.x[2], r.y[2], r.x[0], r.y[0]);
  s.e[2] = make_edge(r.x[0], r.y[0], r.x[1], r.y[1]);
  s.inv_area = 1.0 / double(r.area);
  const double step = double(kSubpixel) * s.inv_area;
  s.ldx = glm::dvec3(double(s.e[0].a), double(s.e[1].a), double(s.e[2].a)) * step;
  s.ldy = glm::dvec3(double(s.e[0].b), double(s.e[1].b), double(s.e[2].b)) * step;
  s.q = glm::dvec3(r.inv_w[0], r.inv_w[1], r.inv_w[2]);
  s.sdx = glm::dot(s.ldx, s.q);
  s.sdy = glm::dot(s.ldy, s.q);
  s.identity = !(r.flags & (kClipped | kSwapped));
  if (r.flags & kClipped)
    s.to_original = chunk.clip_bary[r.clip_bary];
  else if (r.flags & kSwapped)
    s.to_original = glm::mat3(glm::vec3(1, 0, 0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 0));
  else
    s.to_original = glm::mat3(1.0f);
  return s;
}

// Perspective-correct barycentrics of the original triangle at a pixel's sample; their screen
// derivatives only when `derivatives` (texture LOD needs them):
//   beta_i = l_i q_i / S, S = sum l_j q_j, d(beta_i) = (q_i dl_i - beta_i dS) / S.
inline Interpolant interpolate(const InterpolationSetup &s, int px, int py, bool derivatives) {
  const int64_t sx = sample_coordinate(px, s.sample.x), sy = sample_coordinate(py, s.sample.y);
  const glm::dvec3 l(double(s.e[0].a * sx + s.e[0].b * sy + s.e[0].c) * s.inv_area,
                     double(s.e[1].a * sx + s.e[1].b * sy + s.e[1].c) * s.inv_area,
                     double(s.e[2].a * sx + s.e[2].b * sy + s.e[2].c) * s.inv_area);
  const double inv_s = 1.0 / glm::dot(l, s.q);
  const glm::dvec3 beta = l * s.q * inv_s;
  Interpolant out{glm::vec3(beta), glm::vec3(0.0f), glm::vec3(0.0f)};
  if (derivatives) {
    out.ddx = glm::vec3((s.q * s.ldx - beta * s.sdx) * inv_s);
    out.ddy = glm::vec3((s.q * s.ldy - beta * s.sdy) * inv_s);
  }
  if (!s.identity) out = {s.to_original * out.b, s.to_original * out.ddx, s.to_original * out.ddy};
  return out;
}

// The alpha-MASK test at a covered sample: the base colour's alpha against the material's cutoff.
inline bool alpha_mask_passes(const Scene &scene, const Bins &bins, const TriangleRecord &r, const Chunk &chunk,
                              SamplePosition sample, int px, int py, int anisotropy) {
  const InstanceView &iv = bins.visible[r.instance];
  const Interpolant ip = interpolate(setup_interpolation(r, chunk, sample), px, py, true);
  const TextureContext tc{scene, *iv.prim, iv.prim->indices.data() + 3 * size_t(r.triangle), ip, anisotropy};
  return tc.base_color(*iv.material).a >= iv.material->alpha_cutoff;
}

} // namespace dsr
