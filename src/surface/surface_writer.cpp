#include "surface/surface_writer.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "geometry/bins.hpp"

namespace dsr {

namespace {

float finite_or_zero(float v, GeometryCounters &counters) {
  if (std::isfinite(v)) return v;
  ++counters.nonfinite_replaced;
  return 0.0f;
}

void write3(GBuffer &gb, Layer layer, size_t pixel, const glm::vec3 &v, GeometryCounters &counters) {
  for (int c = 0; c < 3; ++c)
    gb.plane(layer, c)[pixel] = finite_or_zero(v[c], counters);
}

// The world position a careful GPU shader rebuilds from a D32 depth buffer, in float: the view
// depth from the window depth through the projection's z row (perspective: z_v = -P32 / (z +
// P22); orthographic: (z - P32) / P22), then the view ray through the pixel's sample position
// scaled to it, then camera to world. (A 4x4 inverse view-projection applied in float instead,
// its w cancelling, was 7 times further off at the worst pixel of DamagedHelmet at 160x120.)
glm::vec3 position_from_depth(const SurfaceWriter &w, int px, int py, float depth) {
  const glm::mat4 &m = w.camera.projection;
  const float x = 2.0f * (float(px) + float(w.sample.x) / float(kSubpixel)) / float(w.width) - 1.0f;
  const float y = 1.0f - 2.0f * (float(py) + float(w.sample.y) / float(kSubpixel)) / float(w.height);
  const bool perspective = w.camera.type == ProjectionType::Perspective;
  const float z_view = perspective ? -m[3][2] / (depth + m[2][2]) : (depth - m[3][2]) / m[2][2];
  const float wh = perspective ? -z_view : 1.0f;
  const glm::vec4 view((x * wh - m[2][0] * z_view - m[3][0]) / m[0][0], (y * wh - m[2][1] * z_view - m[3][1]) / m[1][1],
                       z_view, 1.0f);
  return glm::vec3(w.camera_to_world * view);
}

// The shading normal: the interpolated vertex normal (Ng without NORMAL), normal-mapped, a zero
// one replaced by Ng (counted), encoded as the G-buffer stores it.
glm::vec3 shading_normal(const SurfaceWriter &w, const SurfaceTriangle &t, const TextureContext &tc,
                         GeometryCounters &counters) {
  const Primitive &prim = *t.prim;
  glm::vec3 n = t.ng;
  if (!prim.normals.empty()) {
    n = safe_normalize(t.inst->normal_matrix * blend(prim.normals, t.tri, tc.ip.b));
    if (t.back_face) n = -n;
  }
  if (t.material->normal.present() && !prim.tangents.empty()) n = tc.normal_mapped(*t.material, t.inst->world, n);
  if (n == glm::vec3(0.0f)) { // safe_normalize's answer to no direction
    const glm::vec3 ng = prim.normals.empty() ? t.ng : geometric_normal(prim, *t.inst, t.tri, t.back_face);
    if (ng != glm::vec3(0.0f)) {
      n = ng;
      ++counters.normals_replaced;
    }
  }
  if (w.format.normals == NormalEncoding::Octahedral16) n = oct_decode_snorm16(oct_encode_snorm16(n));
  return n;
}

} // namespace

SurfaceWriter::SurfaceWriter(const Scene &scene_, const Camera &camera_, LayerSet layers_, GBufferFormat format_,
                             int anisotropy_, int width_, int height_, SamplePosition sample_, LayerSet sky_layers)
    : scene(scene_), camera(camera_), layers(layers_), format(format_), anisotropy(anisotropy_), width(width_),
      height(height_), sample(sample_), camera_to_world(glm::inverse(glm::dmat4(camera_.world_to_camera))) {
  for (size_t l = 0; l < kLayerCount; ++l)
    if (sky_layers.contains(Layer(l)) && !layer_info(Layer(l)).is_uint)
      for (int c = 0; c < layer_info(Layer(l)).channel_count; ++c)
        sky_channels.emplace_back(Layer(l), c);
}

glm::vec3 geometric_normal(const Primitive &prim, const Instance &inst, const uint32_t *tri, bool back_face) {
  const glm::vec3 ng = safe_normalize(face_normal(prim, inst, tri));
  return back_face ? -ng : ng;
}

SurfaceTriangle surface_triangle(const SurfaceWriter &writer, uint32_t scene_index, uint32_t triangle, bool back_face) {
  const Scene &scene = writer.scene;
  SurfaceTriangle t;
  t.scene_index = scene_index;
  t.inst = &scene.instances[scene_index];
  t.prim = &scene.primitives[size_t(t.inst->primitive)];
  t.material = &scene.material_of(*t.prim);
  t.material_id = t.prim->material >= 0 ? uint32_t(t.prim->material) : kDefaultMaterialId;
  t.triangle = triangle;
  t.tri = t.prim->indices.data() + 3 * size_t(triangle);
  t.back_face = back_face;
  // Without vertex normals N is Ng; otherwise N needs it only to replace a zero normal (rare).
  if (writer.layers.contains(Layer::Ng) || (writer.layers.contains(Layer::N) && t.prim->normals.empty()))
    t.ng = geometric_normal(*t.prim, *t.inst, t.tri, back_face);
  return t;
}

void write_surface(const SurfaceWriter &w, const SurfaceTriangle &t, const Interpolant &ip, const glm::vec3 *hit,
                   int px, int py, size_t pixel, GBuffer &gb, float *alpha, GeometryCounters &counters) {
  const Primitive &prim = *t.prim;
  const Material &m = *t.material;
  const LayerSet layers = w.layers;
  const TextureContext tc{w.scene, prim, t.tri, ip, w.anisotropy};

  gb.id[0][pixel] = t.triangle;
  gb.id[1][pixel] = t.scene_index;
  gb.id[2][pixel] = t.material_id;

  if (layers.contains(Layer::P) || layers.contains(Layer::Z)) {
    const glm::vec3 p_world =
        hit ? *hit : glm::vec3(t.inst->world * glm::vec4(blend(prim.positions, t.tri, ip.b), 1.0f));
    if (layers.contains(Layer::P))
      write3(gb, Layer::P, pixel,
             !hit && w.format.position == PositionSource::FromDepth ? position_from_depth(w, px, py, gb.depth[pixel])
                                                                    : p_world,
             counters);
    if (layers.contains(Layer::Z)) {
      const float z_view = (w.camera.world_to_camera * glm::vec4(p_world, 1.0f)).z;
      const float z = finite_or_zero(-z_view, counters);
      gb.plane(Layer::Z, 0)[pixel] = z;
      if (gb.depth_block > 0) { // blocks of 4 or 8: shifts, not divisions, for every pixel
        const int shift = std::countr_zero(unsigned(gb.depth_block));
        const size_t blocks_x = size_t((w.width + gb.depth_block - 1) >> shift);
        const size_t b = size_t(py >> shift) * blocks_x + size_t(px >> shift);
        gb.depth_block_min[b] = std::min(gb.depth_block_min[b], z);
        gb.depth_block_max[b] = std::max(gb.depth_block_max[b], z);
      }
    }
  }
  if (layers.contains(Layer::N)) write3(gb, Layer::N, pixel, shading_normal(w, t, tc, counters), counters);
  if (layers.contains(Layer::Ng)) write3(gb, Layer::Ng, pixel, t.ng, counters);
  if (layers.contains(Layer::Albedo) || alpha) {
    const glm::vec4 base = tc.base_color(m);
    if (layers.contains(Layer::Albedo)) write3(gb, Layer::Albedo, pixel, glm::vec3(base), counters);
    if (alpha) alpha[pixel] = finite_or_zero(base.a, counters);
  }
  if (layers.contains(Layer::Roughness) || layers.contains(Layer::Metallic)) {
    const glm::vec2 rm = tc.roughness_metallic(m);
    if (layers.contains(Layer::Roughness)) gb.plane(Layer::Roughness, 0)[pixel] = finite_or_zero(rm.x, counters);
    if (layers.contains(Layer::Metallic)) gb.plane(Layer::Metallic, 0)[pixel] = finite_or_zero(rm.y, counters);
  }
  if (layers.contains(Layer::Occlusion))
    gb.plane(Layer::Occlusion, 0)[pixel] = finite_or_zero(tc.occlusion(m), counters);
  if (layers.contains(Layer::Emission)) write3(gb, Layer::Emission, pixel, tc.emission(m), counters);
  if (layers.contains(Layer::UV)) {
    const glm::vec2 uv = prim.texcoords[0].empty() ? glm::vec2(0.0f) : blend(prim.texcoords[0], t.tri, ip.b);
    gb.plane(Layer::UV, 0)[pixel] = finite_or_zero(uv.x, counters);
    gb.plane(Layer::UV, 1)[pixel] = finite_or_zero(uv.y, counters);
  }
}

void write_sky(const SurfaceWriter &writer, size_t first, size_t count, GBuffer &gb) {
  for (const auto &[layer, channel] : writer.sky_channels)
    std::fill_n(gb.plane(layer, channel) + first, count, clear_value(layer));
  for (auto &plane : gb.id)
    std::fill_n(plane.data() + first, count, kNoHit);
}

} // namespace dsr
