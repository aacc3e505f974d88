// The lighting stage: tiled light culling over the G-buffer, then Cook-Torrance shading
// (include/dsr/shading.hpp) of every visible pixel by the lights of its tile (docs/design.md §5).
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <vector>

#include "dsr/camera.hpp"
#include "dsr/counters.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/ray_scene.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"
#include "dsr/shading.hpp"

namespace dsr {

// A scene light as shading.hpp's evaluate_light() takes it, in float or double.
template <typename T> PunctualLight<T> to_punctual(const Light &l) {
  PunctualLight<T> p;
  p.type = l.type == LightType::Directional ? PunctualType::Directional
           : l.type == LightType::Spot      ? PunctualType::Spot
                                            : PunctualType::Point;
  p.color = l.color;
  p.intensity = l.intensity;
  p.range = l.range.value_or(0.0f);
  p.position = l.position;
  p.direction = l.direction;
  p.cos_inner = std::cos(T(l.inner_cone_angle));
  p.cos_outer = std::cos(T(l.outer_cone_angle));
  return p;
}

// The culling radius of a light: its range, the threshold distance when it has none, or
// infinity for a directional light.
float light_cull_radius(const Light &light, float threshold);

// Per-tile light lists (CSR), in light order.
struct LightGrid {
  int tile = 16, tiles_x = 0, tiles_y = 0;
  std::vector<uint32_t> offsets; // tiles + 1
  std::vector<uint32_t> lights;
  std::vector<uint8_t> visible; // per tile: 1 when a pixel of it is covered (empty: not known)
};

// Tests each light's bounds (sphere of its culling radius; for spots also the cone) against each
// tile's view-space box between the nearest and farthest visible depth. Needs the G-buffer's Z.
LightGrid cull_lights(const GBuffer &gbuffer, const Camera &camera, const std::vector<Light> &lights,
                      const LightingSettings &settings);

// The lighting stage's counters (docs/formats.md). Shadows: one ray per light-pixel pair that
// contributes; the other pairs of the lit pixels are skipped, counted by reason (NoL <= 0 or out
// of range or cone; light not in the pixel's tile list).
#define DSR_LIGHTING_COUNTERS(X)                                                                                       \
  X(lights_total, "lights_total", Last)                                                                                \
  X(lights_per_tile_max, "lights_per_tile_max", Max)                                                                   \
  X(pixels_shaded, "pixels_shaded", Sum)                                                                               \
  X(pixel_light_evaluations, "pixel_light_evaluations", Sum)                                                           \
  X(nonfinite_replaced, "nonfinite_replaced", Sum)                                                                     \
  X(shadow_rays_cast, "shadow_rays_cast", Sum)                                                                         \
  X(shadow_rays_occluded, "shadow_rays_occluded", Sum)                                                                 \
  X(shadow_rays_skipped, "shadow_rays_skipped", Sum) /* = unreached + culled */                                        \
  X(shadow_rays_skipped_unreached, "shadow_rays_skipped_unreached", Sum)                                               \
  X(shadow_rays_skipped_culled, "shadow_rays_skipped_culled", Sum)                                                     \
  X(shadow_map_lookups, "shadow_map_lookups", Sum)                                                                     \
  X(visibility_lights_omitted, "visibility_lights_omitted", Last) /* lights past kMaxVisibilityLights */

// How far one light's shadow-map visibility is from its ray-traced visibility, over the covered
// pixels it reaches (N.L > 0, inside range and cone): the sums shade() gathers when given both.
struct ShadowMapError {
  uint64_t pairs = 0;          // pixels the light reaches
  double squared_error = 0.0;  // sum of (map - ray)^2
  uint64_t ray_lit = 0;        // pixels the rays see the light from (visibility 1)
  uint64_t acne = 0;           // of those, darkened by the map (map < 0.5)
  uint64_t ray_shadowed = 0;   // pixels the rays see in shadow (visibility 0)
  uint64_t peter_panning = 0;  // of those, lit by the map (map > 0.5)
  uint64_t light_bleeding = 0; // of those, given more than 0.1 by the map
  // A directional light's cascade seams: the pixels within kCascadeSeamBand of a seam that the
  // next cascade covers too, and the sum of (this cascade's visibility - the next's)^2 over them.
  uint64_t seam_pairs = 0;
  double seam_squared_difference = 0.0;
};

// The lights whose visibility the visibility layer keeps and whose shadow-map error is measured:
// the first this many of a render.
constexpr size_t kMaxVisibilityLights = 8;

struct LightingCounters {
  DSR_COUNTERS(LightingCounters, DSR_LIGHTING_COUNTERS)
  double lights_per_tile_avg = 0.0; // over tiles with a visible pixel
  // Thread time inside Embree's occlusion calls, summed over threads: the "shadows" stage time.
  uint64_t shadow_trace_ns = 0;
  // Per light of the first kMaxVisibilityLights, when the occluders hold maps checked by rays.
  std::vector<ShadowMapError> shadow_map_error;
};

struct ShadedImage {
  int width = 0, height = 0;
  std::array<Plane<float>, 4> rgba;     // linear radiance; A = coverage
  std::array<Plane<float>, 3> diffuse;  // when split_layers
  std::array<Plane<float>, 3> specular; // when split_layers
  Plane<uint32_t> lights;               // when lights_layer
  // When visibility_layer: per light of the first kMaxVisibilityLights, its visibility where it
  // reaches the pixel (the factor shading multiplies it by), 0 where it does not, at sky and at
  // unlit pixels.
  std::vector<Plane<float>> visibility;
  // With an AoMethod other than None: the ambient occlusion of each pixel's sample, by rays, GTAO
  // or HBAO (include/dsr/ambient_occlusion.hpp), 1 at the sky.
  Plane<float> ao;
};

struct ShadowMaps;

// What occludes the lights at shading: nothing, Embree rays (the exact answer), or shadow maps
// (include/dsr/shadow_maps.hpp); with both, the maps shade and the rays measure their error
// (LightingCounters::shadow_map_error). A RayScene pointer converts: `nullptr` is unshadowed.
struct Occluders {
  const RayScene *rays = nullptr;
  const ShadowMaps *maps = nullptr;
  const Plane<float> *ambient = nullptr; // per pixel, the ambient light's visibility (ambient occlusion)
  Occluders(const RayScene *traced = nullptr) : rays(traced) {} // NOLINT(google-explicit-constructor)
  static Occluders shadow_maps(const ShadowMaps &m, const RayScene *checked_by = nullptr) {
    Occluders o(checked_by);
    o.maps = &m;
    return o;
  }
  bool any() const { return rays || maps; }
};

// The Highway target shade() runs on this CPU ("AVX2", "AVX3" for AVX-512); the output is the
// same on every target.
const char *shading_simd_target();

// The G-buffer layers shading reads.
LayerSet lighting_inputs(const LightingSettings &settings);

// Shades every visible pixel into `out` (resized; its storage is reused across frames):
// emission + ambient + the sum over the tile's lights, each times its visibility by `occluders`
// (a shadow ray, or a shadow-map lookup; none: unshadowed; either needs the G-buffer's Ng); unlit materials
// (KHR_materials_unlit) give their base color. Sky pixels are 0 with A = 0.
// `tiles_done`, when given, counts the tiles finished (for a progress display).
void shade(const Scene &scene, const GBuffer &gbuffer, const Camera &camera, const std::vector<Light> &lights,
           const LightGrid &grid, Occluders occluders, const LightingSettings &settings, ShadedImage &out,
           LightingCounters &counters, std::atomic<uint64_t> *tiles_done = nullptr);

} // namespace dsr
