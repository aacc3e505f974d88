// Shadow maps (include/dsr/shadow_maps.hpp): Direct3D's depth bias in the depth-only pass, the
// light cameras of spot, point and directional lights, the filters, and their shadows against the
// closed form of a square's shadow on a floor and against ray-traced shadows.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>

#include <sys/wait.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/output.hpp"
#include "dsr/render.hpp"
#include "dsr/shadow_maps.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using test::make_scene;
using test::window_camera;

// A triangle over the whole 16 x 16 window whose window depth is z0 + 0.001 x + 0.0005 y (x, y in
// pixels): max slope 0.001.
Scene sloped_triangle(float z0) {
  const auto z = [z0](float x, float y) { return z0 + 0.001f * x + 0.0005f * y; };
  return make_scene({{-10, -10, z(-10, -10)}, {-10, 50, z(-10, 50)}, {50, -10, z(50, -10)}}, {0, 1, 2}, true);
}

Plane<float> depth_of(const Scene &scene, DepthFormat format, DepthBias bias, int size = 16) {
  RasterParams params = raster_params(test::settings(size, size, 8));
  params.depth_bias = bias;
  Plane<float> depth;
  GeometryCounters counters;
  render_depth(scene, window_camera(size, size), params, format, depth, counters);
  return depth;
}

// A map's planes are charged as the whole huge pages they take (allocation_bytes): 100 maps of
// 512^2 floats are 200 MB, not 100 MB.
TEST(ShadowMap, MapsAreChargedAsTheHugePagesTheirPlanesTake) {
  const Scene scene = make_scene({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {0, 1, 2}, true);
  RenderSettings s = test::settings(1, 1);
  s.lighting.shadows = ShadowMethod::ShadowMap;
  s.lighting.shadow_map.size = 512;
  s.lighting.shadow_map.filter = ShadowFilter::Hard;
  const uint64_t mb = uint64_t(1) << 20;
  s.max_memory = 150 * mb;
  EXPECT_THROW(check_render_memory(scene, s, LayerSet{}, 0, 100), Error);
  s.max_memory = 210 * mb;
  EXPECT_NO_THROW(check_render_memory(scene, s, LayerSet{}, 0, 100));
}

TEST(ShadowMap, UnormDepthBiasAddsWholeStepsOfTheFormat) {
  const Scene scene = sloped_triangle(0.25f);
  for (auto [format, steps] : {std::pair{DepthFormat::Unorm16, 65535.0}, std::pair{DepthFormat::Unorm24, 16777215.0}}) {
    const Plane<float> plain = depth_of(scene, format, {});
    const Plane<float> biased = depth_of(scene, format, {3.0f, 0.0f, 0.0f});
    for (size_t i = 0; i < plain.size(); ++i) {
      const double q = std::nearbyint(double(plain[i]) * steps);
      EXPECT_EQ(biased[i], float((q + 3.0) / steps)) << i; // r = 1 / (2^n - 1): three steps up
    }
  }
}

TEST(ShadowMap, FloatDepthBiasFollowsTheTrianglesExponentAndSlope) {
  const Scene scene = sloped_triangle(0.25f);
  // The greatest vertex depth is 0.25 + 0.05 - 0.005 = 0.295: exponent -2, r = 2^(-2 - 23).
  const double r = std::ldexp(1.0, -25);
  const Plane<float> plain = depth_of(scene, DepthFormat::Float32, {});
  const Plane<float> constant = depth_of(scene, DepthFormat::Float32, {1024.0f, 0.0f, 0.0f});
  const Plane<float> slope = depth_of(scene, DepthFormat::Float32, {0.0f, 2.0f, 0.0f});
  const Plane<float> clamped = depth_of(scene, DepthFormat::Float32, {0.0f, 2.0f, 5e-4f});
  for (size_t i = 0; i < plain.size(); ++i) {
    const double ulp = std::ldexp(1.0, std::ilogb(plain[i]) - 23);
    EXPECT_NEAR(double(constant[i]) - plain[i], 1024.0 * r, ulp) << i;
    EXPECT_NEAR(double(slope[i]) - plain[i], 2.0 * 0.001, 2.0 * ulp) << i; // snapping moves the slope by < 1e-6
    EXPECT_NEAR(double(clamped[i]) - plain[i], 5e-4, ulp) << i;
  }
}

TEST(ShadowMap, BiasedDepthIsClampedToTheDepthRange) {
  const Plane<float> depth = depth_of(sloped_triangle(0.9f), DepthFormat::Float32, {0.0f, 200.0f, 0.0f});
  for (float d : depth)
    EXPECT_EQ(d, 1.0f);
}

TEST(ShadowMap, TheMapsDrawBackFacesThatTheViewCulls) {
  // Clockwise in NDC (the window camera flips y): a back face; single-sided.
  const Scene scene = make_scene({{-10, -10, 0.5f}, {30, -10, 0.5f}, {-10, 30, 0.5f}}, {0, 1, 2}, false);
  RasterParams params = raster_params(test::settings(8, 8, 8));
  Plane<float> depth;
  GeometryCounters culled, drawn;
  render_depth(scene, window_camera(8, 8), params, DepthFormat::Float32, depth, culled);
  params.cull_back_faces = false;
  render_depth(scene, window_camera(8, 8), params, DepthFormat::Float32, depth, drawn);
  EXPECT_EQ(culled.pixels_covered, 0u);
  EXPECT_EQ(culled.triangles_backface, 1u);
  EXPECT_EQ(drawn.pixels_covered, 64u);
  EXPECT_EQ(depth[0], 0.5f);
}

// A 16 x 16 map seen by an orthographic camera at the origin looking down -Z (x, y in [-1, 1],
// window depth -z): texel columns below 8 hold depth 0 (an occluder at the near plane), the others 1.
ShadowMaps step_map(ShadowFilter filter, int pcf_size = 3, bool rotated = false) {
  ShadowMaps maps;
  maps.settings.filter = filter;
  maps.settings.pcf_size = pcf_size;
  maps.settings.rotate_per_pixel = rotated;
  ShadowMapView view;
  view.camera.type = ProjectionType::Orthographic;
  view.camera.projection = orthographic_d3d(1.0f, 1.0f, 0.0f, 1.0f, false);
  view.world_to_clip = view.camera.world_to_clip();
  view.size = 16;
  view.depth.resize(256);
  for (size_t i = 0; i < 256; ++i)
    view.depth[i] = i % 16 < 8 ? 0.0f : 1.0f;
  LightShadowMaps light;
  light.directional = true;
  light.direction = {0.0f, 0.0f, -1.0f};
  light.views.push_back(std::move(view));
  maps.lights.push_back(std::move(light));
  return maps;
}

// The receiver at texel coordinate u (texel centres at half-integers), row 4.5, depth `z`.
float visibility_at(const ShadowMaps &maps, float u, float z = 0.5f, glm::ivec2 pixel = {0, 0}) {
  return shadow_map_visibility(maps, 0, {u / 8.0f - 1.0f, 1.0f - 4.5f / 8.0f, -z}, {0.0f, 0.0f, 1.0f}, pixel);
}

TEST(ShadowMap, FiltersWeighTheirComparisonsAsTheShaderDoes) {
  const ShadowMaps hard = step_map(ShadowFilter::Hard);
  EXPECT_EQ(visibility_at(hard, 7.9f), 0.0f);
  EXPECT_EQ(visibility_at(hard, 8.1f), 1.0f);
  EXPECT_EQ(visibility_at(hard, 12.0f, 1.0f), 1.0f); // LESS_EQUAL: at the stored depth, lit
  const ShadowMaps bilinear = step_map(ShadowFilter::Bilinear);
  EXPECT_EQ(visibility_at(bilinear, 7.5f), 0.0f);   // texel 7's centre
  EXPECT_EQ(visibility_at(bilinear, 7.75f), 0.25f); // a quarter of the way to texel 8's
  EXPECT_EQ(visibility_at(bilinear, 8.0f), 0.5f);
  EXPECT_EQ(visibility_at(bilinear, 8.5f), 1.0f);
  EXPECT_EQ(visibility_at(bilinear, 0.2f), 0.0f); // the edge clamps
  const ShadowMaps pcf3 = step_map(ShadowFilter::Pcf, 3), pcf5 = step_map(ShadowFilter::Pcf, 5);
  EXPECT_FLOAT_EQ(visibility_at(pcf3, 7.5f), 1.0f / 3.0f); // columns 6, 7, 8
  EXPECT_FLOAT_EQ(visibility_at(pcf3, 8.5f), 2.0f / 3.0f); // columns 7, 8, 9
  EXPECT_FLOAT_EQ(visibility_at(pcf5, 8.5f), 3.0f / 5.0f); // columns 6..10
  EXPECT_EQ(visibility_at(pcf3, 2.5f), 0.0f);
  // The Witness's optimized PCF, worked by hand from its published weights at u = 7 (s = 0.5):
  // 3: taps at 6.25 and 7.75, weights 2 and 2 -> (2 * 0 + 2 * 0.25) / 4; 5: taps at 5.3, 7.0 and
  // 8.7 -> 2.5 / 12; 7: taps 3.86, 5.62, 7.88, 9.64, weights -3.5, -22.5, -22.5, -3.5 -> 12 / 52.
  const float expected[3] = {0.125f, 2.5f / 12.0f, 12.0f / 52.0f};
  for (int k = 0; k < 3; ++k) {
    const int n = 3 + 2 * k;
    const ShadowMaps optimized = step_map(ShadowFilter::Optimized, n);
    EXPECT_NEAR(visibility_at(optimized, 7.0f), expected[k], 1e-6f) << n;
    EXPECT_NEAR(visibility_at(optimized, 8.0f), 0.5f, 1e-6f) << n;  // the step's middle
    EXPECT_NEAR(visibility_at(optimized, 12.5f), 1.0f, 1e-6f) << n; // the weights sum to 16, 144, 2704
    EXPECT_NEAR(visibility_at(optimized, 3.5f), 0.0f, 1e-6f) << n;
    float last = -1.0f; // rising across the step
    for (float u = 4.0f; u <= 12.0f; u += 0.125f) {
      const float v = visibility_at(optimized, u);
      EXPECT_GE(v, last - 1e-6f) << n << " at " << u;
      last = v;
    }
  }
  // Outside the map, or beyond its depth range: lit.
  EXPECT_EQ(visibility_at(hard, -1.0f), 1.0f);
  EXPECT_EQ(visibility_at(hard, 4.0f, 1.5f), 1.0f);
}

// A 4 x 4 floor at y = 0 and a 1 x 1 square at y = 0.5 over its middle, both double-sided.
Scene floor_and_square() {
  Scene s = make_scene({{-2, 0, -2},
                        {2, 0, -2},
                        {2, 0, 2},
                        {-2, 0, 2},
                        {-0.5f, 0.5f, -0.5f},
                        {0.5f, 0.5f, -0.5f},
                        {0.5f, 0.5f, 0.5f},
                        {-0.5f, 0.5f, 0.5f}},
                       {0, 2, 1, 0, 3, 2, 4, 6, 5, 4, 7, 6}, true);
  return s;
}

constexpr int kSize = 160;

RenderOutput render_lit(const Scene &scene, const Light &light, ShadowMethod method, ShadowMapSettings maps = {},
                        int threads = 2, RenderStats *stats_out = nullptr) {
  test::LitSettings s = test::settings(kSize, kSize);
  s.threads = threads;
  s.camera.eye = glm::vec3(0.0f, 4.0f, 1.5f);
  s.camera.target = glm::vec3(0.0f);
  s.lights = std::vector<Light>{light};
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = method;
  s.lighting.shadow_map = maps;
  s.aovs = {Layer::P};
  RenderStats stats;
  RenderOutput out = test::render(scene, s, stats);
  if (stats_out) *stats_out = stats;
  return out;
}

// A light over the floor beside the square, so that the camera sees the shadow: a point or spot
// light at (1, 2, 0) looking down, or a directional light along (-0.8, -1, 0).
Light light_beside(LightType type) {
  Light l;
  l.type = type;
  l.position = {1.0f, 2.0f, 0.0f};
  l.direction = type == LightType::Directional ? glm::normalize(glm::vec3(-0.8f, -1.0f, 0.0f)) : glm::vec3(0, -1, 0);
  l.outer_cone_angle = 1.1f; // 63 degrees: the cone holds the floor
  l.intensity = 10.0f;
  return l;
}

// The square's shadow on the floor, in closed form: a square of `half` side / 2 around `centre` (x, z).
struct Footprint {
  glm::vec2 centre;
  float half;
};
Footprint shadow_of_square(const Light &light) {
  if (light.type == LightType::Directional) { // each point moves along the light by 0.5 / -direction.y
    const glm::vec3 d = light.direction;
    return {glm::vec2(d.x, d.z) * (0.5f / -d.y), 0.5f};
  }
  const float k = light.position.y / (light.position.y - 0.5f); // from the light's height to the floor
  return {glm::vec2(light.position.x, light.position.z) * (1.0f - k), 0.5f * k};
}

// For a floor pixel, how far outside (> 0) or inside (< 0) the closed-form shadow it lies
// (Chebyshev distance in the floor, world units); nothing for other pixels.
std::optional<float> floor_edge_distance(const RenderOutput &out, size_t i, const Footprint &shadow) {
  if (!out.gbuffer.covered(i)) return std::nullopt;
  const glm::vec3 p(out.gbuffer.plane(Layer::P, 0)[i], out.gbuffer.plane(Layer::P, 1)[i],
                    out.gbuffer.plane(Layer::P, 2)[i]);
  if (std::abs(p.y) > 1e-4f) return std::nullopt; // the square itself
  return std::max(std::abs(p.x - shadow.centre.x), std::abs(p.z - shadow.centre.y)) - shadow.half;
}

// Floor pixels by where the closed-form shadow puts them, `margin` (world units) from its edge.
struct ShadowCount {
  size_t inside = 0, inside_lit = 0, outside = 0, outside_dark = 0;
};
ShadowCount count_against_closed_form(const RenderOutput &out, const Footprint &shadow, float margin) {
  ShadowCount c;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    const std::optional<float> distance = floor_edge_distance(out, i, shadow);
    if (!distance) continue;
    const float edge = *distance;
    const bool lit = out.beauty.rgba[0][i] > 0.0f;
    if (edge < -margin) {
      ++c.inside;
      c.inside_lit += lit;
    } else if (edge > margin) {
      ++c.outside;
      c.outside_dark += !lit;
    }
  }
  return c;
}

TEST(ShadowMap, EachLightTypeCastsTheSquaresClosedFormShadow) {
  const Scene scene = floor_and_square();
  ShadowMapSettings maps;
  maps.size = 512;
  for (LightType type : {LightType::Directional, LightType::Spot, LightType::Point})
    for (ShadowFilter filter : {ShadowFilter::Hard, ShadowFilter::Bilinear, ShadowFilter::Pcf, ShadowFilter::Optimized,
                                ShadowFilter::Poisson}) {
      maps.filter = filter;
      // The directional light's maps as cascades too, fitted and stabilized.
      maps.cascades = filter == ShadowFilter::Hard ? 1 : 3;
      maps.stabilize_cascades = filter == ShadowFilter::Pcf;
      maps.pcf_size = filter == ShadowFilter::Optimized ? 5 : 3;
      maps.rotate_per_pixel = filter == ShadowFilter::Poisson;
      maps.poisson_taps = type == LightType::Spot ? 64 : 16;
      RenderStats stats;
      const Light light = light_beside(type);
      const RenderOutput out = render_lit(scene, light, ShadowMethod::ShadowMap, maps, 2, &stats);
      // A pixel is 4 / 160 wide at most; a texel under 8 / 512 (a map spans at most twice the floor).
      const ShadowCount c = count_against_closed_form(out, shadow_of_square(light), 0.06f);
      EXPECT_GT(c.inside, 500u) << int(type);
      EXPECT_GT(c.outside, 5000u) << int(type);
      EXPECT_EQ(c.inside_lit, 0u) << int(type) << " filter " << int(filter);
      EXPECT_EQ(c.outside_dark, 0u) << int(type) << " filter " << int(filter);
      EXPECT_EQ(stats.counters.at("shadow_maps_rendered"), type == LightType::Point         ? 6u
                                                           : type == LightType::Directional ? uint64_t(maps.cascades)
                                                                                            : 1u);
      EXPECT_EQ(stats.counters.at("shadow_rays_cast"), 0u);
      EXPECT_GT(stats.counters.at("shadow_map_lookups"), 0u);
    }
}

TEST(ShadowMap, ThePoissonFilterAveragesBilinearComparisonsOnTheDisc) {
  // On the step map a bilinear comparison at texel coordinate u is clamp(u - 7.5, 0, 1) (the ramp
  // between texel centres 7.5 and 8.5; rows are all alike): the filter is its mean over the disc.
  const ShadowMaps poisson = step_map(ShadowFilter::Poisson);
  ShadowMaps poisson64 = step_map(ShadowFilter::Poisson);
  poisson64.settings.poisson_taps = 64;
  for (float u : {6.0f, 7.3f, 8.0f, 8.9f, 10.0f}) {
    float expected = 0.0f, expected64 = 0.0f;
    for (const glm::vec2 &d : kPoissonDisk16)
      expected += std::clamp(u + 1.5f * d.x - 7.5f, 0.0f, 1.0f);
    for (const glm::vec2 &d : kPoissonDisk64)
      expected64 += std::clamp(u + 1.5f * d.x - 7.5f, 0.0f, 1.0f);
    EXPECT_NEAR(visibility_at(poisson, u), expected / 16.0f, 1e-6f) << u;
    EXPECT_NEAR(visibility_at(poisson64, u), expected64 / 64.0f, 1e-6f) << u;
  }
  for (const glm::vec2 &d : kPoissonDisk64) // the disc's points lie in the unit disc
    EXPECT_LE(glm::length(d), 1.0f);
  EXPECT_EQ(visibility_at(poisson, 3.0f), 0.0f);
  EXPECT_EQ(visibility_at(poisson, 13.0f), 1.0f);
  // Turned per pixel by interleaved gradient noise: no turn where the noise is 0 (pixel 0, 0),
  // a different value at the step elsewhere, the flat regions unchanged.
  const ShadowMaps rotated = step_map(ShadowFilter::Poisson, 3, true);
  EXPECT_EQ(interleaved_gradient_noise(0, 0), 0.0f);
  EXPECT_NEAR(interleaved_gradient_noise(1, 0), 0.5557f, 1e-3f); // fract(52.9829189 * 0.06711056)
  EXPECT_EQ(visibility_at(rotated, 7.3f), visibility_at(poisson, 7.3f));
  size_t turned = 0;
  for (int x = 1; x < 17; ++x) {
    const float v = visibility_at(rotated, 7.3f, 0.5f, {x, 3});
    turned += std::abs(v - visibility_at(poisson, 7.3f)) > 1e-3f;
    EXPECT_EQ(visibility_at(rotated, 3.0f, 0.5f, {x, 3}), 0.0f);
  }
  EXPECT_GT(turned, 8u);
  // At pixel (5, 3) the disc is turned by 2 pi noise(5, 3): the mean over the turned points.
  const float angle = 2.0f * std::numbers::pi_v<float> * interleaved_gradient_noise(5, 3);
  float expected = 0.0f;
  for (const glm::vec2 &d : kPoissonDisk16)
    expected += std::clamp(7.3f + 1.5f * (std::cos(angle) * d.x - std::sin(angle) * d.y) - 7.5f, 0.0f, 1.0f);
  EXPECT_NEAR(visibility_at(rotated, 7.3f, 0.5f, {5, 3}), expected / 16.0f, 1e-5f);
}

TEST(ShadowMap, TheDirectionalMapHoldsEveryCasterAndTheViewsPartOfTheScene) {
  const Scene scene = floor_and_square();
  Light light = light_beside(LightType::Directional);
  CameraRequest request;
  request.eye = glm::vec3(0.0f, 4.0f, 1.5f);
  request.target = glm::vec3(0.0f);
  const Camera view = make_camera(scene, request, 160, 160);
  ShadowMapCounters counters;
  const ShadowMaps maps = render_shadow_maps(scene, view, {light}, {}, counters);
  const ShadowMapView &map = maps.lights[0].views.at(0);
  const Bounds &b = scene.bounds;
  for (int i = 0; i < 8; ++i) { // the scene's corners lie strictly inside the depth range
    const glm::vec4 c = map.world_to_clip * glm::vec4(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y,
                                                      i & 4 ? b.max.z : b.min.z, 1.0f);
    EXPECT_GT(c.z / c.w, 0.0f) << i;
    EXPECT_LT(c.z / c.w, 1.0f) << i;
  }
  // What the camera sees is inside the map, and spreads over it (the map is not wider than needed).
  const RenderOutput seen = render_lit(scene, light, ShadowMethod::None);
  float reach = 0.0f;
  for (size_t i = 0; i < seen.gbuffer.pixel_count(); ++i) {
    if (!seen.gbuffer.covered(i)) continue;
    const glm::vec3 p(seen.gbuffer.plane(Layer::P, 0)[i], seen.gbuffer.plane(Layer::P, 1)[i],
                      seen.gbuffer.plane(Layer::P, 2)[i]);
    const glm::vec4 c = map.world_to_clip * glm::vec4(p, 1.0f);
    ASSERT_LE(std::abs(c.x / c.w), 1.0f) << i;
    ASSERT_LE(std::abs(c.y / c.w), 1.0f) << i;
    reach = std::max({reach, std::abs(c.x / c.w), std::abs(c.y / c.w)});
  }
  EXPECT_GT(reach, 0.9f);
}

// The setting a GPU developer gets wrong: 16-bit maps, hard comparisons, no depth bias.
ShadowMapSettings unbiased_16_bit_hard(int size) {
  ShadowMapSettings maps;
  maps.size = size;
  maps.format = DepthFormat::Unorm16;
  maps.filter = ShadowFilter::Hard;
  maps.bias = {};
  return maps;
}

TEST(ShadowMap, WithoutBiasTheMapsShadowTheirOwnSurfaces) {
  // No depth bias on a 16-bit map with hard comparisons gives acne on the lit floor; the
  // defaults give none (above).
  const ShadowMapSettings maps = unbiased_16_bit_hard(512);
  const Light light = light_beside(LightType::Directional);
  const RenderOutput out = render_lit(floor_and_square(), light, ShadowMethod::ShadowMap, maps);
  const ShadowCount c = count_against_closed_form(out, shadow_of_square(light), 0.5f); // far from the shadow
  EXPECT_GT(c.outside, 5000u);
  EXPECT_GT(c.outside_dark, c.outside / 20) << "no acne without bias: is the bias applied twice or the test lax?";
}

TEST(ShadowMap, MapsAgreeWithRaysAwayFromShadowEdgesOnARealScene) {
  // The repository's room: a point light (six faces) over boxes, a sphere and a wall.
  const Scene scene = load_gltf(std::filesystem::path(DSR_SOURCE_DIR) / "scenes/default/room.gltf");
  RenderSettings s = test::settings(192, 108);
  s.camera.gltf_camera = "0";
  s.lighting.shadows = ShadowMethod::RayTraced;
  RenderStats stats;
  const RenderOutput rays = render(scene, s, stats);
  s.lighting.shadows = ShadowMethod::ShadowMap;
  const RenderOutput maps = render(scene, s, stats);
  size_t differ = 0, covered = 0;
  for (size_t i = 0; i < rays.gbuffer.pixel_count(); ++i) {
    if (!rays.gbuffer.covered(i)) continue;
    ++covered;
    const float a = rays.beauty.rgba[1][i], b = maps.beauty.rgba[1][i];
    differ += std::abs(a - b) > 0.01f * std::max(a, 1e-3f);
  }
  EXPECT_GT(covered, 10000u);
  EXPECT_LT(differ, covered / 100) << differ << " of " << covered << " pixels differ by over 1 %";
}

RenderOutput render_with_visibility(const Scene &scene, const std::vector<Light> &lights, ShadowMethod method,
                                    ShadowMapSettings maps, bool error, RenderStats &stats) {
  test::LitSettings s = test::settings(kSize, kSize);
  s.camera.eye = glm::vec3(0.0f, 4.0f, 1.5f);
  s.camera.target = glm::vec3(0.0f);
  s.lights = lights;
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = method;
  s.lighting.shadow_map = maps;
  s.lighting.shadow_map_error = error;
  s.lighting.visibility_layer = true;
  s.aovs = {Layer::P};
  return test::render(scene, s, stats);
}

// Whether a spot light reaches a floor or square pixel (both face it): inside its outer cone, by
// `margin` radians.
int inside_cone(const Light &spot, const glm::vec3 &p, float margin) {
  const float angle = std::acos(std::clamp(glm::dot(glm::normalize(p - spot.position), spot.direction), -1.0f, 1.0f));
  return angle < spot.outer_cone_angle - margin ? 1 : angle > spot.outer_cone_angle + margin ? -1 : 0;
}

glm::vec3 position_at(const RenderOutput &out, size_t i) {
  return {out.gbuffer.plane(Layer::P, 0)[i], out.gbuffer.plane(Layer::P, 1)[i], out.gbuffer.plane(Layer::P, 2)[i]};
}

TEST(ShadowMap, TheVisibilityLayerIsWhatShadingMultipliesTheLightBy) {
  const Scene scene = floor_and_square();
  Light light = light_beside(LightType::Spot);
  light.outer_cone_angle = 0.7f; // 40 degrees: part of the floor is outside the cone
  ShadowMapSettings maps;
  maps.size = 256;
  maps.filter = ShadowFilter::Pcf; // fractional visibility at the edges
  RenderStats stats;
  const RenderOutput unshadowed = render_lit(scene, light, ShadowMethod::None);
  for (ShadowMethod method : {ShadowMethod::RayTraced, ShadowMethod::ShadowMap}) {
    const RenderOutput out = render_with_visibility(scene, {light}, method, maps, false, stats);
    ASSERT_EQ(out.beauty.visibility.size(), 1u);
    size_t fractional = 0;
    for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
      const float v = out.beauty.visibility[0][i];
      if (!out.gbuffer.covered(i)) {
        EXPECT_EQ(v, 0.0f);
        continue;
      }
      ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
      fractional += v > 0.0f && v < 1.0f;
      if (inside_cone(light, position_at(out, i), 0.01f) < 0) {
        EXPECT_EQ(v, 0.0f) << "unreached, yet visible";
      }
      // One light, no ambient or emission: the shaded radiance is the unshadowed one times v.
      EXPECT_NEAR(out.beauty.rgba[1][i], unshadowed.beauty.rgba[1][i] * v, 1e-6f * unshadowed.beauty.rgba[1][i]) << i;
    }
    if (method == ShadowMethod::ShadowMap)
      EXPECT_GT(fractional, 50u);
    else
      EXPECT_EQ(fractional, 0u);
  }
}

TEST(ShadowMap, TheErrorAgainstRaysIsTheDifferenceOfTheVisibilityLayers) {
  const Scene scene = floor_and_square();
  Light spot = light_beside(LightType::Spot);
  spot.outer_cone_angle = 0.7f; // reaches part of the floor only
  const std::vector<Light> lights{light_beside(LightType::Point), light_beside(LightType::Directional), spot};
  for (bool biased : {true, false}) {
    ShadowMapSettings maps;
    maps.size = 256;
    maps.filter = ShadowFilter::Pcf; // fractional visibility: the thresholds matter
    maps.format = DepthFormat::Unorm16;
    if (!biased) maps.bias = {};
    RenderStats map_stats, ray_stats;
    const RenderOutput mapped = render_with_visibility(scene, lights, ShadowMethod::ShadowMap, maps, true, map_stats);
    const RenderOutput traced = render_with_visibility(scene, lights, ShadowMethod::RayTraced, maps, false, ray_stats);
    for (size_t l = 0; l < lights.size(); ++l) {
      // Recounted from the two renders' layers: visibility 0 marks unreached pairs in both, and
      // every floor and square pixel is reached by these lights, so the pairs are the covered
      // pixels where either layer is non-zero or the rays see shadow.
      double squared = 0.0;
      uint64_t ray_lit = 0, acne = 0, reached = 0, undecided = 0;
      for (size_t i = 0; i < traced.gbuffer.pixel_count(); ++i) {
        if (!traced.gbuffer.covered(i)) continue;
        const int cone = l == 2 ? inside_cone(spot, position_at(traced, i), 1e-3f) : 1;
        reached += cone > 0;
        undecided += cone == 0;
        const float map = mapped.beauty.visibility[l][i], ray = traced.beauty.visibility[l][i];
        squared += double(map - ray) * double(map - ray);
        ray_lit += ray == 1.0f;
        acne += ray == 1.0f && map < 0.5f;
      }
      const std::string key = "shadow_map_error." + std::to_string(l) + ".";
      const double pairs = map_stats.measures.at(key + "pairs");
      EXPECT_GT(pairs, 5000.0);
      EXPECT_GE(pairs, double(reached)) << l; // the pixels the light reaches, and no others
      EXPECT_LE(pairs, double(reached + undecided)) << l;
      EXPECT_NEAR(map_stats.measures.at(key + "visibility_rmse"), std::sqrt(squared / pairs), 1e-9);
      EXPECT_NEAR(map_stats.measures.at(key + "acne_percent"), 100.0 * double(acne) / double(ray_lit), 1e-9);
      // Biased, the only lit pixels the map darkens are along the shadow's edge (a texel is wider
      // than a pixel): well under 1 %.
      if (biased)
        EXPECT_LT(map_stats.measures.at(key + "acne_percent"), 0.5) << l;
      else
        EXPECT_GT(map_stats.measures.at(key + "acne_percent"), 5.0) << l;
    }
    EXPECT_EQ(map_stats.counters.at("shadow_rays_cast"), 0u); // the measuring rays are not the shading's
  }
}

TEST(ShadowMap, MomentFiltersCastTheSquaresClosedFormShadow) {
  const Scene scene = floor_and_square();
  ShadowMapSettings maps;
  maps.size = 512;
  for (LightType type : {LightType::Directional, LightType::Spot, LightType::Point})
    for (ShadowFilter filter : {ShadowFilter::Vsm, ShadowFilter::Evsm2, ShadowFilter::Evsm4, ShadowFilter::Msm}) {
      maps.filter = filter;
      RenderStats stats;
      const Light light = light_beside(type);
      const RenderOutput out = render_with_visibility(scene, {light}, ShadowMethod::ShadowMap, maps, false, stats);
      // The prefilter spreads the edge over 3 sigma = 3 texels (under 0.05 world units).
      const Footprint shadow = shadow_of_square(light);
      size_t inside = 0, outside = 0;
      for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
        const std::optional<float> distance = floor_edge_distance(out, i, shadow);
        if (!distance) continue;
        const float edge = *distance, v = out.beauty.visibility[0][i];
        if (edge < -0.08f) {
          ++inside;
          EXPECT_LT(v, 0.02f) << int(type) << " filter " << int(filter) << " pixel " << i;
        } else if (edge > 0.08f) {
          ++outside;
          EXPECT_GT(v, 0.98f) << int(type) << " filter " << int(filter) << " pixel " << i;
        }
      }
      EXPECT_GT(inside, 300u);
      EXPECT_GT(outside, 5000u);
    }
}

// Light bleeding's scene (Lauritzen, GPU Gems 3 ch. 8): a floor; B, a square [0.4, 1.2] x
// [-0.4, 0.4] at height 0.3; A, a square [3.2, 3.8] x [-0.3, 0.3] at height 1.5. Under a sun along
// (-2, -1, 0) (x moves by -2 per unit of height) B's shadow covers [-0.2, 0.6] x [-0.4, 0.4] of the
// floor and A's [0.2, 0.8] x [-0.3, 0.3]: A's shadow edge lies inside B's.
Scene bleeding_scene() {
  return make_scene({{-2, 0, -2},
                     {2, 0, -2},
                     {2, 0, 2},
                     {-2, 0, 2},
                     {0.4f, 0.3f, -0.4f},
                     {1.2f, 0.3f, -0.4f},
                     {1.2f, 0.3f, 0.4f},
                     {0.4f, 0.3f, 0.4f},
                     {3.2f, 1.5f, -0.3f},
                     {3.8f, 1.5f, -0.3f},
                     {3.8f, 1.5f, 0.3f},
                     {3.2f, 1.5f, 0.3f}},
                    {0, 2, 1, 0, 3, 2, 4, 6, 5, 4, 7, 6, 8, 10, 9, 8, 11, 10}, true);
}

TEST(ShadowMap, VsmBleedsLightWhereOccludersOverlap) {
  // On the floor in B's shadow near A's shadow edge, the prefilter mixes A's and B's depths and
  // Chebyshev's bound lights the floor B shadows (light bleeding). EVSM4's warps and the
  // light-bleeding reduction each cut it.
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(-2.0f, -1.0f, 0.0f));
  sun.intensity = 3.0f;
  ShadowMapSettings maps;
  maps.size = 512;
  maps.moments.prefilter_sigma = 1.0f;
  const auto bleeding = [&](ShadowFilter filter, float reduction) {
    maps.filter = filter;
    maps.moments.light_bleeding_reduction = reduction;
    RenderStats stats;
    const RenderOutput out =
        render_with_visibility(bleeding_scene(), {sun}, ShadowMethod::ShadowMap, maps, true, stats);
    size_t floor = 0, lit = 0;
    for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
      const glm::vec3 p = position_at(out, i);
      if (!out.gbuffer.covered(i) || std::abs(p.y) > 1e-4f) continue;
      if (std::abs(p.x - 0.2f) > 0.25f || std::abs(p.z) > 0.25f) continue; // 0.15 inside B's shadow
      ++floor;
      lit += out.beauty.visibility[0][i] > 0.1f;
    }
    EXPECT_GT(floor, 400u);
    return std::pair{lit, stats.measures.at("shadow_map_error.0.light_bleeding_percent")};
  };
  const auto [vsm, vsm_percent] = bleeding(ShadowFilter::Vsm, 0.0f);
  const auto [evsm, evsm_percent] = bleeding(ShadowFilter::Evsm4, 0.0f);
  const auto [reduced, reduced_percent] = bleeding(ShadowFilter::Vsm, 0.6f);
  EXPECT_GT(vsm, 30u) << vsm << " " << evsm << " " << reduced;
  EXPECT_LT(evsm, vsm / 4);
  EXPECT_LT(reduced, vsm / 2);
  EXPECT_GT(vsm_percent, evsm_percent); // the stats' measure sees it too
  EXPECT_GT(vsm_percent, reduced_percent);
}

TEST(ShadowMap, CascadeSplitsMixTheLogarithmicAndUniformSplits) {
  // near 1, far 16, 4 cascades: logarithmic 1, 2, 4, 8, 16; uniform 1, 4.75, 8.5, 12.25, 16.
  const std::vector<float> log = cascade_splits(1.0f, 16.0f, 4, 1.0f), uniform = cascade_splits(1.0f, 16.0f, 4, 0.0f);
  const std::vector<float> half = cascade_splits(1.0f, 16.0f, 4, 0.5f);
  const float expected_log[] = {1, 2, 4, 8, 16}, expected_uniform[] = {1, 4.75f, 8.5f, 12.25f, 16};
  ASSERT_EQ(log.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(log[i], expected_log[i], 1e-5f) << i;
    EXPECT_NEAR(uniform[i], expected_uniform[i], 1e-5f) << i;
    EXPECT_NEAR(half[i], 0.5f * (expected_log[i] + expected_uniform[i]), 1e-5f) << i;
  }
  EXPECT_EQ(half.front(), 1.0f);
  EXPECT_EQ(half.back(), 16.0f);
  EXPECT_NEAR(cascade_splits(0.0f, 9.0f, 3, 1.0f)[1], 3.0f, 1e-6f); // no logarithm from depth 0
}

// The floor scene's view (render_lit's camera) and its directional maps with these settings.
struct CascadedMaps {
  Camera view;
  ShadowMaps maps;
};
CascadedMaps cascaded_maps(int cascades, bool stabilize, glm::vec3 eye = {0.0f, 4.0f, 1.5f}) {
  CameraRequest request;
  request.eye = eye;
  request.target = glm::vec3(0.0f);
  CascadedMaps out;
  out.view = make_camera(floor_and_square(), request, kSize, kSize);
  ShadowMapSettings s;
  s.size = 256;
  s.cascades = cascades;
  s.stabilize_cascades = stabilize;
  ShadowMapCounters counters;
  out.maps = render_shadow_maps(floor_and_square(), out.view, {light_beside(LightType::Directional)}, s, counters);
  return out;
}

TEST(ShadowMap, ReceiversUseTheCascadeOfTheirViewDepthAndItHoldsThem) {
  for (bool stabilize : {false, true}) {
    const auto [view, maps] = cascaded_maps(3, stabilize);
    const LightShadowMaps &light = maps.lights[0];
    ASSERT_EQ(light.views.size(), 3u);
    ASSERT_EQ(light.cascade_depths.size(), 4u);
    EXPECT_GT(light.cascade_depths.front(), view.znear); // from the scene's nearest depth
    // Nearer cascades are finer: a texel's world size grows with the cascade.
    for (size_t c = 0; c + 1 < 3; ++c)
      EXPECT_GT(light.views[c].camera.projection[0][0], light.views[c + 1].camera.projection[0][0]) << c;
    // Points on the view axis just before and after each split go to the cascades on either side.
    const glm::vec3 eye = view.eye(), forward = -glm::vec3(glm::inverse(view.world_to_camera)[2]);
    for (size_t c = 1; c < 3; ++c) {
      const float split = light.cascade_depths[c];
      EXPECT_EQ(shadow_map_view_index(maps, 0, eye + forward * (split * 0.999f)), c - 1);
      EXPECT_EQ(shadow_map_view_index(maps, 0, eye + forward * (split * 1.001f)), c);
    }
    // Every visible point lies inside the map of its cascade.
    const RenderOutput seen = render_lit(floor_and_square(), light_beside(LightType::Directional), ShadowMethod::None);
    std::array<size_t, 3> used{};
    for (size_t i = 0; i < seen.gbuffer.pixel_count(); ++i) {
      if (!seen.gbuffer.covered(i)) continue;
      const glm::vec3 p = position_at(seen, i);
      const size_t c = shadow_map_view_index(maps, 0, p);
      ++used[c];
      const glm::vec4 clip = light.views[c].world_to_clip * glm::vec4(p, 1.0f);
      ASSERT_LE(std::abs(clip.x / clip.w), 1.0f) << i << " cascade " << c;
      ASSERT_LE(std::abs(clip.y / clip.w), 1.0f) << i << " cascade " << c;
    }
    for (size_t c = 0; c < 3; ++c)
      EXPECT_GT(used[c], 100u) << c;
  }
}

TEST(ShadowMap, StabilizedCascadesMoveByWholeTexels) {
  // The view moves sideways by a fraction of a texel: a stabilized map keeps its size and moves by
  // a whole number of texels; one fitted to the slice moves by a fraction.
  // Across the view axis (the eye looks at the origin), so that the cascades' depths stay.
  const glm::vec3 eye(0.0f, 4.0f, 1.5f), across = glm::normalize(glm::vec3(0.0f, 1.5f, -4.0f));
  const glm::vec3 moved = eye + glm::vec3(0.0123f, 0.0f, 0.0f) + 0.0071f * across;
  for (bool stabilize : {true, false}) {
    const CascadedMaps a = cascaded_maps(2, stabilize, eye), b = cascaded_maps(2, stabilize, moved);
    bool fractional = false;
    for (size_t c = 0; c < 2; ++c) {
      const ShadowMapView &ma = a.maps.lights[0].views[c], &mb = b.maps.lights[0].views[c];
      const glm::vec4 origin_a = ma.world_to_clip * glm::vec4(0, 0, 0, 1),
                      origin_b = mb.world_to_clip * glm::vec4(0, 0, 0, 1);
      const glm::vec2 texels = (glm::vec2(origin_b) - glm::vec2(origin_a)) * (0.5f * float(ma.size));
      if (stabilize) {
        EXPECT_EQ(ma.camera.projection[0][0], mb.camera.projection[0][0]) << c;
        EXPECT_NEAR(texels.x, std::round(texels.x), 2e-3f) << c;
        EXPECT_NEAR(texels.y, std::round(texels.y), 2e-3f) << c;
      }
      fractional = fractional || std::abs(texels.x - std::round(texels.x)) > 0.01f ||
                   std::abs(texels.y - std::round(texels.y)) > 0.01f ||
                   ma.camera.projection[0][0] != mb.camera.projection[0][0];
    }
    EXPECT_EQ(fractional, !stabilize);
  }
}

TEST(ShadowMap, TheCascadeSeamErrorIsTheJumpBetweenCascades) {
  ShadowMapSettings maps;
  maps.size = 256;
  maps.cascades = 3;
  maps.filter = ShadowFilter::Pcf;
  RenderStats stats;
  const RenderOutput out = render_with_visibility(floor_and_square(), {light_beside(LightType::Directional)},
                                                  ShadowMethod::ShadowMap, maps, true, stats);
  ASSERT_TRUE(out.shadow_maps);
  uint64_t pairs = 0;
  double squared = 0.0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (!out.gbuffer.covered(i)) continue;
    const glm::vec3 p = position_at(out, i);
    const glm::vec3 ng(out.gbuffer.plane(Layer::Ng, 0)[i], out.gbuffer.plane(Layer::Ng, 1)[i],
                       out.gbuffer.plane(Layer::Ng, 2)[i]);
    if (glm::dot(ng, -light_beside(LightType::Directional).direction) <= 0.0f) continue; // not reached
    const CascadeSeamLookup seam = next_cascade_visibility(*out.shadow_maps, 0, p, ng);
    if (!seam.near_seam) continue;
    ++pairs;
    const double jump = double(out.beauty.visibility[0][i]) - double(seam.next);
    squared += jump * jump;
  }
  EXPECT_GT(pairs, 200u);
  // The band: 5 % of a cascade's depth range before its far split (points on the view axis).
  const std::vector<float> &d = out.shadow_maps->lights[0].cascade_depths;
  const glm::vec3 eye(0.0f, 4.0f, 1.5f), forward = glm::normalize(-eye);
  for (size_t c = 1; c + 1 < d.size(); ++c) {
    const float range = d[c] - d[c - 1];
    EXPECT_TRUE(
        next_cascade_visibility(*out.shadow_maps, 0, eye + forward * (d[c] - 0.04f * range), {0, 1, 0}).near_seam);
    EXPECT_FALSE(
        next_cascade_visibility(*out.shadow_maps, 0, eye + forward * (d[c] - 0.06f * range), {0, 1, 0}).near_seam);
  }
  EXPECT_EQ(stats.measures.at("shadow_map_error.0.cascade_seam_pairs"), double(pairs));
  EXPECT_NEAR(stats.measures.at("shadow_map_error.0.cascade_seam_rmse"), std::sqrt(squared / double(pairs)), 1e-9);
  // The floor's shadow edge crosses the seams: the cascades' texels differ, so do their answers.
  EXPECT_GT(squared, 0.0);
  // One map: no seam to measure.
  maps.cascades = 1;
  RenderStats one_map;
  render_with_visibility(floor_and_square(), {light_beside(LightType::Directional)}, ShadowMethod::ShadowMap, maps,
                         true, one_map);
  EXPECT_EQ(one_map.measures.count("shadow_map_error.0.cascade_seam_pairs"), 0u);
}

// The inside of the box [-1, 1]^3 (its walls double-sided) with a point light at its centre, and
// an occluding square of half-size 0.12 facing the light at distance 0.5 along (1, 1, 1): its
// shadow covers the box's corner, where three cube faces meet.
struct BoxCorner {
  Scene scene;
  glm::vec3 axis, t1, t2; // the square's normal and its edges' directions
  static constexpr float kHalf = 0.12f, kDistance = 0.5f;
};
BoxCorner box_corner() {
  BoxCorner b;
  b.axis = glm::normalize(glm::vec3(1.0f));
  b.t1 = glm::normalize(glm::cross(b.axis, glm::vec3(0, 0, 1)));
  b.t2 = glm::cross(b.axis, b.t1);
  std::vector<glm::vec3> p;
  for (int i = 0; i < 8; ++i)
    p.push_back({i & 1 ? 1.0f : -1.0f, i & 2 ? 1.0f : -1.0f, i & 4 ? 1.0f : -1.0f});
  std::vector<uint32_t> idx = {0, 1, 3, 0, 3, 2, 4, 7, 5, 4, 6, 7, 0, 4, 5, 0, 5, 1,
                               2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
  const glm::vec3 c = BoxCorner::kDistance * b.axis;
  const float h = BoxCorner::kHalf;
  for (const glm::vec2 &corner : {glm::vec2(-h, -h), glm::vec2(h, -h), glm::vec2(h, h), glm::vec2(-h, h)})
    p.push_back(c + corner.x * b.t1 + corner.y * b.t2);
  for (uint32_t i : {8u, 9u, 10u, 8u, 10u, 11u})
    idx.push_back(i);
  b.scene = make_scene(p, idx, true);
  return b;
}

// How far inside (> 0) or outside (< 0) the square's shadow the wall point p lies, measured in the
// square's plane.
float inside_square_shadow(const BoxCorner &b, const glm::vec3 &p) {
  const float along = glm::dot(p, b.axis);
  if (along <= BoxCorner::kDistance) return -1.0f;
  const glm::vec3 x = p * (BoxCorner::kDistance / along) - BoxCorner::kDistance * b.axis;
  return BoxCorner::kHalf - std::max(std::abs(glm::dot(x, b.t1)), std::abs(glm::dot(x, b.t2)));
}

ShadowMaps box_corner_maps(const BoxCorner &b, ShadowFilter filter, PointShadowLayout layout) {
  Light light;
  light.type = LightType::Point;
  light.position = glm::vec3(0.0f);
  ShadowMapSettings s;
  s.size = 256;
  s.filter = filter;
  s.pcf_size = 5;
  s.point_layout = layout;
  ShadowMapCounters counters;
  return render_shadow_maps(b.scene, window_camera(8, 8), {light}, s, counters);
}

TEST(ShadowMap, PointLightFacesAreLaidOutAsADirect3DCubeMap) {
  // Each face's texel (s, t) of a direction r is Direct3D's (and Vulkan's) cube addressing: face by
  // the major axis, s = (sc / |ma| + 1) / 2, t = (tc / |ma| + 1) / 2 (t down the rows), with
  // (sc, tc) = (-rz, -ry), (rz, -ry), (rx, rz), (rx, -rz), (rx, -ry), (-rx, -ry) on +X .. -Z.
  const BoxCorner b = box_corner();
  const ShadowMaps maps = box_corner_maps(b, ShadowFilter::Hard, PointShadowLayout::Cube);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> coordinate(-1.0f, 1.0f);
  for (int k = 0; k < 600; ++k) {
    const glm::vec3 r(coordinate(rng), coordinate(rng), coordinate(rng));
    const size_t face = shadow_map_view_index(maps, 0, r);
    const glm::vec2 sc_tc[6] = {{-r.z, -r.y}, {r.z, -r.y}, {r.x, r.z}, {r.x, -r.z}, {r.x, -r.y}, {-r.x, -r.y}};
    const float major = std::abs(r[int(face / 2)]);
    const glm::vec2 st = 0.5f * (sc_tc[face] / major + 1.0f);
    const glm::vec4 clip = maps.lights[0].views[face].world_to_clip * glm::vec4(r, 1.0f);
    EXPECT_NEAR(0.5f + 0.5f * clip.x / clip.w, st.x, 1e-5f) << k << " face " << face;
    EXPECT_NEAR(0.5f - 0.5f * clip.y / clip.w, st.y, 1e-5f) << k << " face " << face;
  }
}

TEST(ShadowMap, CubeFaceBordersNeitherCrackNorDoubleTheShadow) {
  // Wall points whose direction from the light lies exactly on a face edge ((1, 1, s) and its
  // permutations) or corner ((1, 1, 1)): away from the shadow's edge each is shadowed exactly when
  // the square blocks it, in both layouts and for every filter.
  const BoxCorner b = box_corner();
  for (PointShadowLayout layout : {PointShadowLayout::Cube, PointShadowLayout::SixSpots})
    for (ShadowFilter filter : {ShadowFilter::Hard, ShadowFilter::Bilinear, ShadowFilter::Pcf}) {
      const ShadowMaps maps = box_corner_maps(b, filter, layout);
      size_t shadowed = 0, lit = 0;
      for (int k = 0; k <= 400; ++k) {
        const float s = -1.0f + float(k) / 200.0f;
        for (const glm::vec3 &p : {glm::vec3(1, 1, s), glm::vec3(1, s, 1), glm::vec3(s, 1, 1)}) {
          const float inside = inside_square_shadow(b, p);
          if (std::abs(inside) < 0.02f) continue; // the penumbra of the filters: a few texels
          const float v = shadow_map_visibility(maps, 0, p, -glm::normalize(p));
          EXPECT_EQ(v, inside > 0.0f ? 0.0f : 1.0f)
              << "layout " << int(layout) << " filter " << int(filter) << " at " << p.x << "," << p.y << "," << p.z;
          (inside > 0.0f ? shadowed : lit)++;
        }
      }
      EXPECT_EQ(shadow_map_visibility(maps, 0, glm::vec3(1.0f), glm::vec3(-1.0f)), 0.0f); // the corner
      EXPECT_GT(shadowed, 30u);
      EXPECT_GT(lit, 300u);
    }
}

TEST(ShadowMap, ACubeMapFiltersAcrossFaceBordersAndSixSpotMapsDoNot) {
  // In the box, a plate at height 0.6 whose edge, seen from the light, runs along the border of
  // faces +X and +Y 1.25 texels inside +Y (x / y = 1 - 1.25 texels of 2 / 256: off texel centres). Just either side of
  // the border, a cube map's PCF reads across it into the neighbouring face; six spot maps clamp
  // the +X kernel at its face's edge, where it cannot see the plate.
  BoxCorner b = box_corner();
  const float edge = 0.6f * (1.0f - 1.25f * 2.0f / 256.0f);
  Primitive &box = b.scene.primitives[0];
  const uint32_t first = uint32_t(box.positions.size());
  for (const glm::vec3 &p : {glm::vec3(-0.5f, 0.6f, -0.5f), glm::vec3(edge, 0.6f, -0.5f), glm::vec3(edge, 0.6f, 0.5f),
                             glm::vec3(-0.5f, 0.6f, 0.5f)})
    box.positions.push_back(p);
  for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u})
    box.indices.push_back(first + i);
  float largest_jump[2] = {};
  for (PointShadowLayout layout : {PointShadowLayout::Cube, PointShadowLayout::SixSpots}) {
    const ShadowMaps maps = box_corner_maps(b, ShadowFilter::Pcf, layout);
    for (int k = 0; k <= 100; ++k) {
      const float s = -0.5f + float(k) / 100.0f, e = 1e-4f;
      const glm::vec3 on_x(1.0f, 1.0f - e, s), on_y(1.0f - e, 1.0f, s); // faces +X and +Y
      ASSERT_EQ(shadow_map_view_index(maps, 0, on_x), 0u);
      ASSERT_EQ(shadow_map_view_index(maps, 0, on_y), 2u);
      const float jump = std::abs(shadow_map_visibility(maps, 0, on_x, -glm::normalize(on_x)) -
                                  shadow_map_visibility(maps, 0, on_y, -glm::normalize(on_y)));
      largest_jump[int(layout)] = std::max(largest_jump[int(layout)], jump);
    }
  }
  // PCF centred on the nearest texel jumps by one row of its 5 x 5 kernel wherever a receiver
  // crosses a texel boundary, inside a face too: a cube map's border is one more such boundary;
  // six spot maps jump by more.
  EXPECT_LE(largest_jump[int(PointShadowLayout::Cube)], 0.2f + 1e-6f) << largest_jump[1];
  EXPECT_GT(largest_jump[int(PointShadowLayout::SixSpots)], 0.2f + 1e-3f) << largest_jump[0];
}

TEST(ShadowMap, TheHardShadowEdgeIsWithinATexelOfTheAnalyticEdge) {
  // The rasterizer puts the square's edge within half a texel (texel centres inside it are
  // covered) and the nearest-texel lookup moves the receiver by at most half a texel: every floor
  // pixel the map gets wrong lies within one texel's footprint on the floor of the analytic edge.
  // Directional light: a texel's size over the cosine of the light's angle to the floor's normal.
  // Spot light looking straight down: the map's plane is the floor's, so half a texel at the
  // square, projected to the floor, and half a texel at the floor make one texel at the floor's
  // depth.
  for (LightType type : {LightType::Directional, LightType::Spot})
    for (int size : {128, 512}) {
      const Light light = light_beside(type);
      ShadowMapSettings maps;
      maps.size = size;
      maps.filter = ShadowFilter::Hard;
      RenderStats stats;
      const RenderOutput out =
          render_with_visibility(floor_and_square(), {light}, ShadowMethod::ShadowMap, maps, false, stats);
      const glm::mat4 &projection = out.shadow_maps->lights[0].views[0].camera.projection;
      const float footprint =
          type == LightType::Directional
              ? 2.0f / (std::min(projection[0][0], projection[1][1]) * float(size)) / std::abs(light.direction.y)
              : 2.0f * light.position.y / (projection[1][1] * float(size));
      const Footprint shadow = shadow_of_square(light);
      size_t wrong = 0, far_wrong = 0;
      for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
        const std::optional<float> distance = floor_edge_distance(out, i, shadow);
        if (!distance) continue;
        const float edge = *distance;
        if ((out.beauty.visibility[0][i] == 0.0f) == (edge < 0.0f)) continue;
        ++wrong;
        far_wrong += std::abs(edge) > footprint;
      }
      EXPECT_EQ(far_wrong, 0u) << int(type) << " " << size << ": " << wrong << " wrong, footprint " << footprint;
      if (size == 128) {
        EXPECT_GT(wrong, 0u) << int(type); // a coarse map misplaces the edge, within the bound
      }
    }
}

// The floor alone under a directional or spot light at `degrees` of elevation.
Light light_at_elevation(LightType type, int degrees) {
  const float elevation = float(degrees) * std::numbers::pi_v<float> / 180.0f;
  Light light;
  light.type = type;
  light.direction = glm::normalize(glm::vec3(std::cos(elevation), -std::sin(elevation), 0.3f * std::cos(elevation)));
  light.position = -3.0f * light.direction; // the spot looks at the floor's centre
  light.outer_cone_angle = 1.2f;
  light.intensity = 5.0f;
  return light;
}

Scene lone_floor() { return make_scene({{-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}}, {0, 2, 1, 0, 3, 2}, true); }

TEST(ShadowMap, TheDefaultBiasLeavesNoAcneFromGrazingToSteepLight) {
  // The floor alone under a directional or spot light from 5 to 85 degrees of elevation: the rays
  // see every floor pixel lit; with the default bias and filter, so must the maps, in every depth
  // format.
  const Scene floor = lone_floor();
  for (DepthFormat format : {DepthFormat::Float32, DepthFormat::Unorm24, DepthFormat::Unorm16})
    for (LightType type : {LightType::Directional, LightType::Spot})
      for (int degrees = 5; degrees <= 85; degrees += 10) {
        const Light light = light_at_elevation(type, degrees);
        ShadowMapSettings maps;
        maps.size = 512;
        maps.format = format;
        RenderStats stats;
        render_with_visibility(floor, {light}, ShadowMethod::ShadowMap, maps, true, stats);
        EXPECT_GT(stats.measures.at("shadow_map_error.0.pairs"), 1000.0);
        EXPECT_EQ(stats.measures.at("shadow_map_error.0.acne_percent"), 0.0)
            << "format " << int(format) << " light " << int(type) << " at " << degrees << " degrees";
      }
}

TEST(ShadowMap, TheNormalOffsetMovesReceiversOutOfTheirOwnShadow) {
  // No depth bias: acne, until the receivers move toward the light by two texels.
  ShadowMapSettings maps = unbiased_16_bit_hard(256);
  double acne[2] = {};
  for (int k = 0; k < 2; ++k) {
    maps.normal_offset = k == 0 ? 0.0f : 2.0f;
    RenderStats stats;
    render_with_visibility(floor_and_square(), {light_beside(LightType::Directional)}, ShadowMethod::ShadowMap, maps,
                           true, stats);
    acne[k] = stats.measures.at("shadow_map_error.0.acne_percent");
  }
  EXPECT_GT(acne[0], 5.0);
  EXPECT_LT(acne[1], 0.5);
}

TEST(ShadowMap, TheReceiverPlaneGradientIsThePlanesDepthPerTexel) {
  // Points on the plane a few texels apart, projected (in double): their depth changes by the gradient
  // along u and v, for a perspective (spot) and an orthographic (directional) map.
  for (LightType type : {LightType::Spot, LightType::Directional}) {
    ShadowMapSettings settings;
    settings.size = 256;
    ShadowMapCounters counters;
    const ShadowMaps maps =
        render_shadow_maps(lone_floor(), window_camera(8, 8), {light_at_elevation(type, 40)}, settings, counters);
    const ShadowMapView &m = maps.lights[0].views[0];
    const auto texel_space = [&](const glm::vec3 &p) {
      const glm::dvec4 c = glm::dmat4(m.world_to_clip) * glm::dvec4(p, 1.0);
      return glm::dvec3((c.x / c.w * 0.5 + 0.5) * m.size, (0.5 - c.y / c.w * 0.5) * m.size, c.z / c.w);
    };
    const glm::vec3 normal = glm::normalize(glm::vec3(0.2f, 1.0f, -0.4f));
    const glm::vec3 p(0.3f, 0.1f, -0.2f), t1 = glm::normalize(glm::cross(normal, glm::vec3(1, 0, 0))),
                                          t2 = glm::cross(normal, t1);
    const glm::vec2 g = receiver_plane_depth_gradient(m, p, normal);
    // Solve d = (du, dv, dz) of the two tangents for dz = a du + b dv.
    const glm::dvec3 d1 = texel_space(p + 0.1f * t1) - texel_space(p - 0.1f * t1),
                     d2 = texel_space(p + 0.1f * t2) - texel_space(p - 0.1f * t2);
    const double det = d1.x * d2.y - d2.x * d1.y;
    const double a = (d1.z * d2.y - d2.z * d1.y) / det, b = (d1.x * d2.z - d2.x * d1.z) / det;
    EXPECT_NEAR(g.x, a, 1e-3 * std::abs(a) + 1e-9) << int(type);
    EXPECT_NEAR(g.y, b, 1e-3 * std::abs(b) + 1e-9) << int(type);
    EXPECT_GT(std::abs(a) + std::abs(b), 1e-6) << int(type); // the plane is tilted in the map
  }
}

TEST(ShadowMap, ReceiverPlaneBiasTakesTheAcneOfWideKernelsWithoutBias) {
  // Unbiased maps under light at 30 degrees: the taps of a wide kernel away from the receiver
  // compare its own depth against the floor's texels nearer the light, which are darker by half
  // the kernel; taking each tap's depth from the receiver's plane removes that acne.
  struct Kernel {
    ShadowFilter filter;
    int size;
  };
  for (Kernel k : {Kernel{ShadowFilter::Pcf, 7}, Kernel{ShadowFilter::Optimized, 7}, Kernel{ShadowFilter::Poisson, 0},
                   Kernel{ShadowFilter::Hard, 0}})
    for (LightType type : {LightType::Directional, LightType::Spot}) {
      double acne[2] = {}, rmse[2] = {};
      for (int plane = 0; plane < 2; ++plane) {
        ShadowMapSettings maps;
        maps.size = 512;
        maps.bias = {0.0f, 0.0f, 0.0f};
        maps.filter = k.filter;
        maps.pcf_size = k.size == 0 ? 3 : k.size;
        maps.filter_radius = 3.0f;
        maps.receiver_plane_bias = plane == 1;
        RenderStats stats;
        render_with_visibility(lone_floor(), {light_at_elevation(type, 30)}, ShadowMethod::ShadowMap, maps, true,
                               stats);
        acne[plane] = stats.measures.at("shadow_map_error.0.acne_percent");
        rmse[plane] = stats.measures.at("shadow_map_error.0.visibility_rmse");
      }
      EXPECT_GT(acne[0], 5.0) << int(k.filter) << " light " << int(type);
      EXPECT_LT(acne[1], 0.1) << int(k.filter) << " light " << int(type);
      // Every floor pixel is lit by the rays: no tap may darken it, not even partly.
      EXPECT_LT(rmse[1], 1e-3) << int(k.filter) << " light " << int(type) << " without: " << rmse[0];
    }
}

TEST(ShadowMap, VisibilityLayersStopAtEightLightsAndSaySo) {
  std::vector<Light> lights(10, light_beside(LightType::Spot));
  RenderStats stats;
  const RenderOutput out =
      render_with_visibility(floor_and_square(), lights, ShadowMethod::RayTraced, {}, false, stats);
  EXPECT_EQ(out.beauty.visibility.size(), kMaxVisibilityLights);
  EXPECT_EQ(stats.counters.at("visibility_lights_omitted"), 2u);
}

TEST(ShadowMap, EachMapIsWrittenWithItsLightCamera) {
  RenderStats stats;
  const RenderOutput out = render_with_visibility(floor_and_square(), {light_beside(LightType::Point)},
                                                  ShadowMethod::ShadowMap, {}, false, stats);
  ASSERT_TRUE(out.shadow_maps.has_value());
  const auto dir = test::temp_dir("shadow_map_files") / "maps";
  const std::vector<std::filesystem::path> files = write_shadow_maps(dir, *out.shadow_maps, out.lights.lights);
  const std::vector<ShadowMapView> &views = out.shadow_maps->lights[0].views;
  ASSERT_EQ(files.size(), 6u);
  const char *faces[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};
  for (size_t f = 0; f < 6; ++f) {
    EXPECT_EQ(files[f].filename().string(), std::string("light0_") + faces[f] + ".exr");
    Imf::InputFile in(files[f].c_str());
    const int size = views[f].size;
    Plane<float> depth(size_t(size) * size_t(size));
    Imf::FrameBuffer fb;
    fb.insert("Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char *>(depth.data()), 4, 4 * size_t(size)));
    in.setFrameBuffer(fb);
    in.readPixels(0, size - 1);
    EXPECT_EQ(0, std::memcmp(depth.data(), views[f].depth.data(), depth.size() * 4)) << faces[f];
    const auto &ndc = in.header().typedAttribute<Imf::M44fAttribute>("worldToNDC").value();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        EXPECT_EQ(ndc[c][r], views[f].world_to_clip[c][r]) << faces[f];
    const std::string note = in.header().typedAttribute<Imf::StringAttribute>("dsr:shadowMap").value();
    EXPECT_NE(note.find(std::string("\"face\":\"") + faces[f] + "\""), std::string::npos) << note;
    EXPECT_NE(note.find("\"type\":\"point\""), std::string::npos) << note;
  }
}

TEST(ShadowMap, TheImageIsTheSameForAnyThreadCount) {
  const Scene scene = floor_and_square();
  ShadowMapSettings maps;
  maps.size = 300;
  maps.normal_offset = 1.5f;
  maps.moments.format = MomentFormat::Float16;
  maps.moments.prefilter_sigma = 1.5f;
  for (ShadowFilter filter : {ShadowFilter::Pcf, ShadowFilter::Msm}) { // the moment maps' passes run in parallel
    maps.filter = filter;
    const RenderOutput one = render_lit(scene, light_beside(LightType::Point), ShadowMethod::ShadowMap, maps, 1);
    const RenderOutput three = render_lit(scene, light_beside(LightType::Point), ShadowMethod::ShadowMap, maps, 3);
    for (size_t c = 0; c < 4; ++c)
      EXPECT_EQ(0, std::memcmp(one.beauty.rgba[c].data(), three.beauty.rgba[c].data(), one.beauty.rgba[c].size() * 4))
          << int(filter);
  }
}

TEST(ShadowMap, SettingsOutOfRangeAreRefusedByName) {
  const Scene scene = floor_and_square();
  const Camera camera = window_camera(8, 8);
  const std::vector<Light> lights{light_beside(LightType::Spot)};
  ShadowMapCounters counters;
  const auto refused = [&](ShadowMapSettings s, const std::string &name) {
    try {
      render_shadow_maps(scene, camera, lights, s, counters);
    } catch (const Error &e) {
      return std::string(e.what()).find(name) != std::string::npos;
    }
    return false;
  };
  ShadowMapSettings s;
  s.size = 8;
  EXPECT_TRUE(refused(s, "shadow_map.size"));
  s = {};
  s.filter = ShadowFilter::Pcf;
  s.pcf_size = 4;
  EXPECT_TRUE(refused(s, "shadow_map.pcf_size"));
  s.filter = ShadowFilter::Optimized;
  s.pcf_size = 9;
  EXPECT_TRUE(refused(s, "shadow_map.pcf_size"));
  s = {};
  s.filter = ShadowFilter::Poisson;
  s.filter_radius = 0.0f;
  EXPECT_TRUE(refused(s, "shadow_map.filter_radius"));
  s.filter_radius = 1.0f;
  s.poisson_taps = 32;
  EXPECT_TRUE(refused(s, "shadow_map.poisson_taps"));
  s = {};
  s.normal_offset = -1.0f;
  EXPECT_TRUE(refused(s, "shadow_map.normal_offset"));
  s = {};
  s.filter = ShadowFilter::Vsm;
  s.receiver_plane_bias = true;
  EXPECT_TRUE(refused(s, "shadow_map.receiver_plane_bias"));
  s = {};
  s.bias.slope_scaled = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(refused(s, "shadow_map.bias"));
  s = {};
  s.cascades = 0;
  EXPECT_TRUE(refused(s, "shadow_map.cascades"));
  s.cascades = 9;
  EXPECT_TRUE(refused(s, "shadow_map.cascades"));
  s.cascades = 2;
  s.cascade_lambda = 1.5f;
  EXPECT_TRUE(refused(s, "shadow_map.cascade_lambda"));
  s = {};
  s.filter = ShadowFilter::Evsm2;
  s.moments.evsm_exponents = glm::vec2(43.0f, 5.0f);
  EXPECT_TRUE(refused(s, "shadow_map.moments.evsm_exponents"));
  s.moments.format = MomentFormat::Float16;
  s.moments.evsm_exponents.reset(); // float16's defaults fit
  EXPECT_FALSE(refused(s, "shadow_map.moments"));
  s.moments.evsm_exponents = glm::vec2(5.0f, 5.6f);
  EXPECT_TRUE(refused(s, "shadow_map.moments.evsm_exponents"));
  s = {};
  s.filter = ShadowFilter::Vsm;
  s.moments.prefilter_sigma = 17.0f;
  EXPECT_TRUE(refused(s, "shadow_map.moments.prefilter_sigma"));
  s.moments.prefilter_sigma = 1.0f;
  s.moments.light_bleeding_reduction = 1.0f;
  EXPECT_TRUE(refused(s, "shadow_map.moments.light_bleeding_reduction"));
  s = {};
  s.filter = ShadowFilter::Msm;
  s.moments.msm_moment_bias = -1e-5f;
  EXPECT_TRUE(refused(s, "shadow_map.moments.msm_moment_bias"));
}

using test::slurp;
int run(const std::string &args, const std::filesystem::path &err) { return test::run_dsr(args, err); }

TEST(ShadowMap, TheCommandLineRefusesMisusedOptions) {
  const auto dir = test::temp_dir("shadow_map_cli");
  const std::string render = "render " + std::string(DSR_SOURCE_DIR) +
                             "/scenes/default/room.gltf --camera 0 --width 32 --height 18 --quiet -o " +
                             (dir / "out.exr").string() + " ";
  const std::filesystem::path err = dir / "err.txt";
  const std::pair<const char *, const char *> refused[] = {
      {"--shadow-map-size 512", "--shadow-map-size: sets up shadow maps: it needs --shadows shadowmap"},
      {"--shadows shadowmap --shadow-filter pcf4", "--shadow-filter: 'pcf4' is not hard, bilinear, pcfN"},
      {"--shadows shadowmap --shadow-filter optimized9", "--shadow-filter: 'optimized9' is not hard, bilinear, pcfN"},
      {"--shadows shadowmap --shadow-filter poisson32", "--shadow-filter: 'poisson32' is not hard"},
      {"--shadow-filter-radius 2", "--shadow-filter-radius: sets up shadow maps"},
      {"--shadows shadowmap --shadow-bias 1", "--shadow-bias: '1' is not CONSTANT,SLOPE"},
      {"--shadows shadowmap --shadow-bias 1,x", "--shadow-bias: '1,x' is not CONSTANT,SLOPE"},
      {"--shadows shadowmap --shadow-depth-format d8", "--shadow-depth-format"},
      {"--shadows shadowmap --shadow-map-size 8", "--shadow-map-size"},
      {"--shadow-error", "--shadow-error: measures shadow maps: it needs --shadows shadowmap"},
      {"--shadow-maps maps", "--shadow-maps: sets up shadow maps: it needs --shadows shadowmap"},
      {"--shadows none --aov visibility", "--aov: visibility needs shadowed lights"},
      {"--shadows shadowmap --shadow-cascades 0", "--shadow-cascades"},
      {"--shadows shadowmap --cascade-lambda 2", "--cascade-lambda"},
      {"--stabilize-cascades", "--stabilize-cascades: sets up shadow maps: it needs --shadows shadowmap"},
      {"--shadows shadowmap --shadow-prefilter 2",
       "--shadow-prefilter: sets up a moment map: it needs --shadow-filter vsm"},
      {"--shadows shadowmap --shadow-filter vsm --shadow-evsm-exponents 10,5",
       "--shadow-evsm-exponents: needs --shadow-filter evsm2 or evsm4, not with --shadow-filter vsm"},
      {"--shadows shadowmap --shadow-filter evsm4 --shadow-evsm-exponents 43,5",
       "--shadow-evsm-exponents: must be at most 42 with --shadow-moment-format fp32"},
      {"--shadows shadowmap --shadow-filter evsm2 --shadow-moment-format fp16 --shadow-evsm-exponents 6,5",
       "--shadow-evsm-exponents: must be at most 5.54 with --shadow-moment-format fp16"},
      {"--shadows shadowmap --shadow-filter evsm2 --shadow-msm-bias 1e-4",
       "--shadow-msm-bias: needs --shadow-filter msm"},
      {"--shadows shadowmap --shadow-filter msm --shadow-msm-bias 2", "--shadow-msm-bias: the moment bias must be"},
      {"--shadows shadowmap --shadow-filter vsm --shadow-light-bleeding 1", "--shadow-light-bleeding: must be within"},
      {"--shadows shadowmap --shadow-filter vsm --shadow-prefilter -1", "--shadow-prefilter: must be within"},
      {"--shadows shadowmap --shadow-filter msm --shadow-receiver-plane",
       "--shadow-receiver-plane: applies to the comparison filters"},
      {"--shadow-receiver-plane", "--shadow-receiver-plane"},
  };
  for (const auto &[options, message] : refused) {
    EXPECT_EQ(run(render + options, err), 2) << options;
    EXPECT_NE(slurp(err).find(message), std::string::npos) << options << ": " << slurp(err);
  }
  EXPECT_EQ(run(render +
                    "--shadows shadowmap --shadow-map-size 64 --shadow-depth-format d24 --shadow-bias 2,1.5,0.01 "
                    "--shadow-normal-offset 1 --shadow-receiver-plane --shadow-filter optimized5 --shadow-error --aov "
                    "visibility "
                    "--shadow-maps " +
                    (dir / "maps").string(),
                err),
            0)
      << slurp(err);
  EXPECT_TRUE(std::filesystem::exists(dir / "maps" / "light0_-y.exr"));
  // A moment map is written with its texture's channels beside the depth.
  EXPECT_EQ(run(render +
                    "--shadows shadowmap --shadow-map-size 64 --shadow-filter evsm4 --shadow-moment-format fp16 "
                    "--shadow-prefilter 2 --shadow-light-bleeding 0.2 --shadow-min-deviation 1e-3 --shadow-maps " +
                    (dir / "moments").string(),
                err),
            0)
      << slurp(err);
  const Imf::InputFile moments((dir / "moments" / "light0_-y.exr").string().c_str());
  for (const char *channel : {"Z", "R", "G", "B", "A"})
    EXPECT_NE(moments.header().channels().findChannel(channel), nullptr) << channel;
}

} // namespace
} // namespace dsr
