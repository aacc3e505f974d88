// Shadow maps as a GPU deferred renderer makes and samples them (docs/design.md §6): each light's
// depth maps rendered by dsr's rasterizer from the light, and the filtered depth comparison that
// gives a receiver's visibility. The reference of the technique, not of the true shadow
// (ShadowMethod::RayTraced is that).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/camera.hpp"
#include "dsr/counters.hpp"
#include "dsr/plane.hpp"
#include "dsr/scene.hpp"
#include "dsr/settings.hpp"

namespace dsr {

#define DSR_SHADOW_MAP_COUNTERS(X)                                                                                     \
  X(maps_rendered, "shadow_maps_rendered", Sum)                                                                        \
  X(texels_covered, "shadow_map_texels_covered", Sum) /* texels a surface was drawn in */                              \
  X(triangles_binned, "shadow_map_triangles_binned", Sum)                                                              \
  X(samples_alpha_discarded, "shadow_map_samples_alpha_discarded", Sum) /* alpha MASK cut-outs */                      \
  X(cones_narrowed, "shadow_map_cones_narrowed", Sum) /* spot maps given 170 degrees for a wider outer cone */

struct ShadowMapCounters {
  DSR_COUNTERS(ShadowMapCounters, DSR_SHADOW_MAP_COUNTERS)
};

// One depth map: the scene seen from a light by `camera` (a right-handed view, Direct3D clip space,
// z in [0, 1]), `size` x `size` texels, row 0 at the top, each the depth its format stores (as a
// float: q / (2^n - 1) for the UNORM formats), 1 where nothing is drawn.
struct ShadowMapView {
  Camera camera;
  glm::mat4 world_to_clip{1.0f}; // camera.world_to_clip(), for the lookups
  int size = 0;
  Plane<float> depth;
};

// A light's maps: none (an unshadowed light), one (a spot's perspective map over its outer cone,
// a directional light's orthographic map fitted to the view), or six (a point light's 90-degree
// faces, looking along +X, -X, +Y, -Y, +Z, -Z; the face of a receiver is its direction's major axis).
struct LightShadowMaps {
  glm::vec3 position{0.0f};  // the light's (point and spot lights)
  glm::vec3 direction{0.0f}; // the light's travel direction, normalized (directional lights)
  bool directional = false;
  std::vector<ShadowMapView> views;
};

struct ShadowMaps {
  ShadowMapSettings settings;
  std::vector<LightShadowMaps> lights; // one per light of the render, in its order
};

// How many maps render_shadow_maps() makes for `lights`: 6 per point light, 1 per spot or
// directional light.
size_t shadow_map_view_count(const std::vector<Light> &lights);

// The 16-point Poisson disc of ShadowFilter::Poisson, in the unit disc: the set GPU shadow code
// commonly uses (opengl-tutorial.org, tutorial 16, "Shadow mapping").
constexpr std::array<glm::vec2, 16> kPoissonDisk16 = {{
    {-0.94201624f, -0.39906216f},
    {0.94558609f, -0.76890725f},
    {-0.094184101f, -0.92938870f},
    {0.34495938f, 0.29387760f},
    {-0.91588581f, 0.45771432f},
    {-0.81544232f, -0.87912464f},
    {-0.38277543f, 0.27676845f},
    {0.97484398f, 0.75648379f},
    {0.44323325f, -0.97511554f},
    {0.53742981f, -0.47373420f},
    {-0.26496911f, -0.41893023f},
    {0.79197514f, 0.19090188f},
    {-0.24188840f, 0.99706507f},
    {-0.81409955f, 0.91437590f},
    {0.19984126f, 0.78641367f},
    {0.14383161f, -0.14100790f},
}};

// Interleaved gradient noise (Jimenez, "Next Generation Post Processing in Call of Duty: Advanced
// Warfare", SIGGRAPH 2014) at pixel (x, y), row 0 at the top: fract(52.9829189 fract(0.06711056 x
// + 0.00583715 y)), in [0, 1); in float, as a shader computes it.
float interleaved_gradient_noise(int x, int y);

// Every light's maps for a render seen by `view` (the directional maps are fitted to its frustum
// within the scene's bounds). Throws dsr::Error naming the setting when `settings` is out of range.
ShadowMaps render_shadow_maps(const Scene &scene, const Camera &view, const std::vector<Light> &lights,
                              const ShadowMapSettings &settings, ShadowMapCounters &counters);

// The visibility in [0, 1] of light `light` at world position `position`, whose geometric normal is
// `normal` (for the normal offset), from its maps with the settings' filter: 1 outside every map.
// `pixel` (x, y) turns the Poisson disc when the settings ask for it.
float shadow_map_visibility(const ShadowMaps &maps, size_t light, const glm::vec3 &position, const glm::vec3 &normal,
                            glm::ivec2 pixel = {0, 0});

} // namespace dsr
