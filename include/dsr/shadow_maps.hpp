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
  glm::mat4 clip_to_world{1.0f}; // its inverse (in double, rounded): receiver planes into clip space
  int size = 0;
  Plane<float> depth;
  // The moment filters' map: the channels R, G[, B, A] of the GPU's moment texture
  // (moment_count() planes, depth_moments() of each texel), prefiltered and rounded to the
  // moment format after every pass; empty for the depth filters.
  std::vector<Plane<float>> moments;
};

// A light's maps: none (an unshadowed light), one (a spot's perspective map over its outer cone,
// a directional light's orthographic map fitted to the view), or six (a point light's 90-degree
// faces, looking along +X, -X, +Y, -Y, +Z, -Z; the face of a receiver is its direction's major axis).
struct LightShadowMaps {
  glm::vec3 position{0.0f};  // the light's (point and spot lights)
  glm::vec3 direction{0.0f}; // the light's travel direction, normalized (directional lights)
  bool directional = false;
  std::vector<ShadowMapView> views;
  // A directional light's cascades: views[i] holds the receivers of view depth (the render
  // camera's) from cascade_depths[i] to cascade_depths[i + 1]; empty for other lights.
  std::vector<float> cascade_depths;
};

struct ShadowMaps {
  ShadowMapSettings settings;
  std::vector<LightShadowMaps> lights; // one per light of the render, in its order
  glm::vec4 view_depth{0.0f};          // dot(view_depth, (p, 1)): the render camera's view depth of p
};

// How many maps render_shadow_maps() makes for `lights`: 6 per point light, 1 per spot light,
// settings.cascades per directional light.
size_t shadow_map_view_count(const std::vector<Light> &lights, const ShadowMapSettings &settings);

// The count + 1 view depths that split [near, far] into `count` cascades: lambda near (far /
// near)^(i / count) + (1 - lambda) (near + (far - near) i / count), i = 0..count, the first exactly
// `near` and the last exactly `far` (the uniform split alone when near <= 0).
std::vector<float> cascade_splits(float near, float far, int count, float lambda);

// The view of light `light` that a receiver at `position` is looked up in: the cascade by its view
// depth, a point light's face by its direction's major axis, else 0.
size_t shadow_map_view_index(const ShadowMaps &maps, size_t light, const glm::vec3 &position);

// A cascade seam's two sides: a receiver of a directional light within kCascadeSeamBand of its
// cascade's depth range from its far end, looked up in the next cascade too (when that covers it),
// with the same normal offset and filter.
constexpr float kCascadeSeamBand = 0.05f;
struct CascadeSeamLookup {
  bool near_seam = false; // in the band, and covered by the next cascade
  float next = 1.0f;      // the next cascade's visibility
};
CascadeSeamLookup next_cascade_visibility(const ShadowMaps &maps, size_t light, const glm::vec3 &position,
                                          const glm::vec3 &normal, glm::ivec2 pixel = {0, 0});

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

// The 64-point Poisson disc of ShadowFilter::Poisson with 64 taps, in the unit disc: the set GPU
// shadow code commonly uses (Geeks3D, "Ready to use 64-sample Poisson disc", 2010).
constexpr std::array<glm::vec2, 64> kPoissonDisk64 = {{
    {-0.613392f, 0.617481f},  {0.170019f, -0.040254f},  {-0.299417f, 0.791925f},  {0.645680f, 0.493210f},
    {-0.651784f, 0.717887f},  {0.421003f, 0.027070f},   {-0.817194f, -0.271096f}, {-0.705374f, -0.668203f},
    {0.977050f, -0.108615f},  {0.063326f, 0.142369f},   {0.203528f, 0.214331f},   {-0.667531f, 0.326090f},
    {-0.098422f, -0.295755f}, {-0.885922f, 0.215369f},  {0.566637f, 0.605213f},   {0.039766f, -0.396100f},
    {0.751946f, 0.453352f},   {0.078707f, -0.715323f},  {-0.075838f, -0.529344f}, {0.724479f, -0.580798f},
    {0.222999f, -0.215125f},  {-0.467574f, -0.405438f}, {-0.248268f, -0.814753f}, {0.354411f, -0.887570f},
    {0.175817f, 0.382366f},   {0.487472f, -0.063082f},  {-0.084078f, 0.898312f},  {0.488876f, -0.783441f},
    {0.470016f, 0.217933f},   {-0.696890f, -0.549791f}, {-0.149693f, 0.605762f},  {0.034211f, 0.979980f},
    {0.503098f, -0.308878f},  {-0.016205f, -0.872921f}, {0.385784f, -0.393902f},  {-0.146886f, -0.859249f},
    {0.643361f, 0.164098f},   {0.634388f, -0.049471f},  {-0.688894f, 0.007843f},  {0.464034f, -0.188818f},
    {-0.440840f, 0.137486f},  {0.364483f, 0.511704f},   {0.034028f, 0.325968f},   {0.099094f, -0.308023f},
    {0.693960f, -0.366253f},  {0.678884f, -0.204688f},  {0.001801f, 0.780328f},   {0.145177f, -0.898984f},
    {0.062655f, -0.611866f},  {0.315226f, -0.604297f},  {-0.780145f, 0.486251f},  {-0.371868f, 0.882138f},
    {0.200476f, 0.494430f},   {-0.494552f, -0.711051f}, {0.612476f, 0.705252f},   {-0.578845f, -0.768792f},
    {-0.772454f, -0.090976f}, {0.504440f, 0.372295f},   {0.155736f, 0.065157f},   {0.391522f, 0.849605f},
    {-0.620106f, -0.328104f}, {0.789239f, -0.419965f},  {-0.545396f, 0.538133f},  {-0.178564f, -0.596057f},
}};

// Interleaved gradient noise (Jimenez, "Next Generation Post Processing in Call of Duty: Advanced
// Warfare", SIGGRAPH 2014) at pixel (x, y), row 0 at the top: fract(52.9829189 fract(0.06711056 x
// + 0.00583715 y)), in [0, 1); in float, as a shader computes it.
float interleaved_gradient_noise(int x, int y);

// The moment filters' math, as their shaders evaluate it in float (docs/design.md §6).

// How many values a moment-map texel holds for `filter`: 2 (VSM, EVSM2), 4 (EVSM4, MSM), else 0.
int moment_count(ShadowFilter filter);

// The largest EVSM exponent whose squared warp `format` holds: 42 (float32), 5.54 (float16)
// (Lauritzen & McCool 2008; MJP's Shadows sample).
float evsm_exponent_limit(MomentFormat format);

// The positive and negative EVSM exponents `settings` give: theirs, or the format's defaults.
glm::vec2 evsm_exponents(const MomentSettings &settings);

// EVSM's warp of window depth z: z' = 2z - 1, (e^(c.x z'), -e^(-c.y z')) (Lauritzen & McCool 2008).
glm::vec2 evsm_warp(float z, glm::vec2 exponents);

// What a moment-map texel of window depth z holds for `filter`, channels R, G, B, A: VSM (z, z^2);
// EVSM2 (w, w^2) for w = evsm_warp(z).x; EVSM4 (w.x, w.y, w.x^2, w.y^2); MSM (z, z^2, z^3, z^4),
// through Peters & Klein's optimized quantization (their §4.3) when `format` is float16.
glm::vec4 depth_moments(ShadowFilter filter, float z, glm::vec2 exponents, MomentFormat format);

// Chebyshev's one-tailed bound on the lit fraction at depth t of a texel whose values have mean
// m.x and mean square m.y (Donnelly & Lauritzen 2006): 1 when t <= m.x, else
// linstep(light_bleeding_reduction, 1, v / (v + (t - m.x)^2)), v = max(m.y - m.x^2, min_variance).
float chebyshev_upper_bound(glm::vec2 m, float t, float min_variance, float light_bleeding_reduction);

// The Hamburger 4-moment bound (Peters & Klein, "Moment Shadow Mapping", 2015, algorithm 3) on the
// lit fraction at depth z of a texel with moments b = (z, z^2, z^3, z^4) averaged: b pulled
// toward 0.5 by moment_bias, z lowered by depth_bias; saturate() as Direct3D's (NaN to 0).
float msm_hamburger_visibility(glm::vec4 b, float z, float depth_bias, float moment_bias);

// The receiver-plane depth gradient (dz/du, dz/dv) in `map`, window depth per texel (u along +x,
// v down the rows): of the plane through `position` with normal `normal`, exact for any light
// (a plane stays a plane through the perspective divide). A GPU shader takes it from the
// screen-space derivatives of the lookup position (ddx, ddy), the same on a planar triangle up to
// their finite differences; infinite where the plane holds the light's ray.
glm::vec2 receiver_plane_depth_gradient(const ShadowMapView &map, const glm::vec3 &position, const glm::vec3 &normal);

// Every light's maps for a render seen by `view` (the directional maps are fitted to its frustum
// within the scene's bounds). Throws dsr::Error naming the setting when `settings` is out of range.
ShadowMaps render_shadow_maps(const Scene &scene, const Camera &view, const std::vector<Light> &lights,
                              const ShadowMapSettings &settings, ShadowMapCounters &counters);

// The visibility in [0, 1] of light `light` at world position `position`, whose geometric normal is
// `normal` (for the normal offset), from its maps with the settings' filter: 1 outside them.
// `pixel` (x, y) turns the Poisson disc when the settings ask for it.
float shadow_map_visibility(const ShadowMaps &maps, size_t light, const glm::vec3 &position, const glm::vec3 &normal,
                            glm::ivec2 pixel = {0, 0});

} // namespace dsr
