// The lighting stage: a closed-form scene, radiance recomputed from the written layers, tiled
// culling against brute force, the light threshold's error bound, lights files and the default light.
#include <cmath>
#include <fstream>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>
#include <hwy/targets.h>

#include "dsr/camera.hpp"
#include "dsr/error.hpp"
#include "dsr/scene_info.hpp"

#include "dsr/geometry_pass.hpp"
#include "dsr/lighting_pass.hpp"
#include "dsr/lights.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "dsr/texture.hpp"
#include "scene_gen/lcg.hpp"
#include "scene_gen/scene_gen.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using LD = long double;
constexpr LD kPiL = std::numbers::pi_v<LD>;

// The glTF specification's BRDF written out in long double, independent of shading.hpp.
LD reference_brdf(glm::dvec3 n, glm::dvec3 v, glm::dvec3 l, LD base, LD metallic, LD roughness) {
  const LD r = roughness, alpha = r * r, a2 = alpha * alpha; // no roughness floor (the default)
  const glm::dvec3 h = glm::normalize(l + v);
  const LD NoH = glm::dot(n, h), NoV = std::max<LD>(glm::dot(n, v), 1e-4L), NoL = glm::dot(n, l);
  const LD VoH = glm::dot(v, h);
  const LD t = NoH * NoH * (a2 - 1) + 1, D = alpha == 0 ? 0 : a2 / (kPiL * t * t); // D = 0 at alpha 0
  const LD Vis = 0.5L / (NoL * std::sqrt(NoV * NoV * (1 - a2) + a2) + NoV * std::sqrt(NoL * NoL * (1 - a2) + a2));
  const LD x = std::pow(1 - VoH, 5.0L), fd = 0.04L + 0.96L * x, fm = base + (1 - base) * x;
  return (1 - metallic) * ((1 - fd) * base / kPiL + fd * D * Vis) + metallic * fm * D * Vis;
}

TEST(Lighting, PlaneUnderAPointLightMatchesTheClosedForm) {
  // An orthographic camera looks straight down at the plane y = 0; 8 pixels per metre put every
  // vertex on the 1/256-pixel grid, so positions are exact and the test isolates shading.
  constexpr int W = 64, H = 48;
  Scene scene = test::make_scene({{-4, 0, 3}, {4, 0, 3}, {-4, 0, -3}, {4, 0, -3}}, {0, 1, 2, 1, 3, 2});
  scene.primitives[0].normals.assign(4, glm::vec3(0, 1, 0));
  scene.materials[0].base_color_factor = glm::vec4(0.5f, 0.5f, 0.5f, 1.0f);
  scene.materials[0].roughness_factor = 0.7f;
  scene.materials[0].metallic_factor = 0.0f;
  Camera cam;
  cam.type = ProjectionType::Orthographic;
  cam.world_to_camera = glm::lookAtRH(glm::vec3(0, 10, 0), glm::vec3(0, 0, 0), glm::vec3(0, 0, -1));
  cam.projection = orthographic_d3d(4.0f, 3.0f, 1.0f, 20.0f, false);
  cam.znear = 1.0f;
  cam.zfar = 20.0f;
  Light light;
  light.type = LightType::Point;
  light.position = glm::vec3(0.7f, 2.0f, -0.4f);
  light.intensity = 25.0f;
  GBuffer gb;
  GeometryCounters gc;
  LightingSettings ls;
  render_gbuffer(scene, cam, raster_params(test::settings(W, H)), lighting_inputs(ls), gb, gc);
  const std::vector<Light> lights = {light};
  LightingCounters lc;
  ShadedImage img;
  shade(scene, gb, cam, lights, cull_lights(gb, cam, lights, ls), nullptr, ls, img, lc);
  EXPECT_EQ(lc.pixels_shaded, uint64_t(W * H));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = size_t(y * W + x);
      const glm::dvec3 p((x + 0.5) / 8.0 - 4.0, 0.0, (y + 0.5) / 8.0 - 3.0); // world point of the pixel
      ASSERT_NEAR(gb.plane(Layer::P, 0)[i], p.x, 1e-6);
      const glm::dvec3 to_light = glm::dvec3(light.position) - p;
      const LD d2 = glm::dot(to_light, to_light);
      const glm::dvec3 l = to_light / std::sqrt(double(d2)), n(0, 1, 0), v(0, 1, 0);
      const LD expected = reference_brdf(n, v, l, 0.5L, 0.0L, 0.7L) * glm::dot(n, l) * 25.0L / d2;
      ASSERT_NEAR(img.rgba[0][i], double(expected), 1e-5 * double(expected)) << x << "," << y;
    }
}

Scene helmet() { return load_gltf(test::scene_file("DamagedHelmet")); }

// `count` point lights with finite ranges spread over the scene's bounds (deterministic).
std::vector<Light> light_field(const Scene &scene, int count, bool with_range) {
  std::vector<Light> out;
  const glm::vec3 lo = scene.bounds.min, hi = scene.bounds.max;
  const float diagonal = glm::length(hi - lo);
  gen::Lcg lcg{99};
  auto rnd = [&] { return lcg.uniform(); };
  for (int i = 0; i < count; ++i) {
    Light l;
    l.type = (i % 4 == 3) ? LightType::Spot : LightType::Point;
    l.position = lo + glm::vec3(rnd(), rnd(), rnd()) * (hi - lo) * 1.4f - 0.2f * (hi - lo);
    l.direction = glm::normalize(glm::vec3(rnd() - 0.5f, rnd() - 0.5f, rnd() - 0.5f) + glm::vec3(0, 0, 1e-3f));
    l.color = glm::vec3(0.5f + rnd(), 0.5f + rnd(), 0.5f + rnd());
    l.intensity = 0.2f + rnd();
    if (with_range) l.range = diagonal * (0.05f + 0.15f * rnd());
    out.push_back(l);
  }
  return out;
}

RenderOutput render_with(const Scene &scene, const std::vector<Light> &lights, bool tiled, int threads = 2,
                         RenderStats *stats_out = nullptr, bool shadows = true) {
  test::LitSettings s = test::settings(256, 192);
  s.threads = threads;
  s.lighting.shadows = shadows ? ShadowMethod::RayTraced : ShadowMethod::None;
  s.lights = lights;
  s.lights_mode = LightsMode::Replace;
  s.lighting.tiled_culling = tiled;
  RenderStats stats;
  RenderOutput out = render(scene, s, stats);
  if (stats_out) *stats_out = stats;
  return out;
}

TEST(Lighting, TiledCullingEqualsBruteForceWithFiniteRanges) {
  const Scene scene = helmet();
  const std::vector<Light> lights = light_field(scene, 256, true);
  RenderStats tiled_stats, none_stats;
  const RenderOutput tiled = render_with(scene, lights, true, 2, &tiled_stats);
  const RenderOutput none = render_with(scene, lights, false, 2, &none_stats);
  for (int c = 0; c < 4; ++c)
    EXPECT_EQ(tiled.beauty.rgba[size_t(c)], none.beauty.rgba[size_t(c)]) << "channel " << c;
  // The culling does cull, and the lights do light the image.
  const uint64_t pixels = none_stats.counters["pixels_shaded"];
  EXPECT_EQ(none_stats.counters["pixel_light_evaluations"], pixels * 256);
  EXPECT_LT(tiled_stats.counters["pixel_light_evaluations"] * 4, pixels * 256);
  EXPECT_GT(std::count_if(tiled.beauty.rgba[0].begin(), tiled.beauty.rgba[0].end(), [](float v) { return v > 0; }),
            1000);
}

TEST(Lighting, TiledCullingEqualsBruteForceInTheAtrium) {
  // Deep interiors, lights in front of, behind and crossing the near plane, seen by the scene's camera.
  const auto file = test::temp_dir("atrium") / "atrium.gltf";
  gen::write_atrium(file, 3, 0.2);
  const Scene scene = load_gltf(file);
  const std::vector<Light> lights = light_field(scene, 256, true);
  test::LitSettings s = test::settings(192, 108);
  s.camera.gltf_camera = "0";
  s.lights = lights;
  s.lights_mode = LightsMode::Replace;
  RenderStats tiled_stats, none_stats;
  const RenderOutput tiled = render(scene, s, tiled_stats);
  s.lighting.tiled_culling = false;
  const RenderOutput none = render(scene, s, none_stats);
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(tiled.beauty.rgba[size_t(c)], none.beauty.rgba[size_t(c)]) << "channel " << c;
  EXPECT_LT(tiled_stats.counters["pixel_light_evaluations"] * 4, none_stats.counters["pixel_light_evaluations"]);
  EXPECT_GT(std::count_if(tiled.beauty.rgba[0].begin(), tiled.beauty.rgba[0].end(), [](float v) { return v > 0; }),
            500);
}

// A 2 m square wall at z = 0 facing +z, seen from z = 3, lit by `light` alone, unshadowed, with
// tiled culling or without.
RenderOutput lit_wall(const Light &light, bool tiled) {
  Scene scene = test::make_scene({{-1, -1, 0}, {1, -1, 0}, {-1, 1, 0}, {1, 1, 0}}, {0, 1, 2, 1, 3, 2});
  scene.primitives[0].normals.assign(4, glm::vec3(0, 0, 1));
  test::LitSettings s = test::settings(64, 64);
  s.camera.eye = glm::vec3(0, 0, 3);
  s.camera.target = glm::vec3(0, 0, 0);
  s.lights = std::vector<Light>{light};
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.tiled_culling = tiled;
  RenderStats stats;
  return render(scene, s, stats);
}

long lit_pixels(const RenderOutput &out) {
  return std::count_if(out.beauty.rgba[0].begin(), out.beauty.rgba[0].end(), [](float v) { return v > 0; });
}

// A wall whose nearest point is 0.995 of a light's range from it: the range window leaves it lit
// (1 - 0.995^4 = 0.0199), so tiled culling must keep the light for the wall's tiles. A sphere a
// percent short would drop every one of them.
TEST(Lighting, AWallJustInsideALightsRangeStaysLitUnderTiledCulling) {
  Light light;
  light.position = glm::vec3(0.0f, 0.0f, 2.0f);
  light.range = 2.0f / 0.995f;
  light.intensity = 100.0f;
  const RenderOutput tiled = lit_wall(light, true), none = lit_wall(light, false);
  EXPECT_GT(lit_pixels(none), 4);
  EXPECT_EQ(tiled.beauty.rgba[0], none.beauty.rgba[0]);
}

// A light without range reaches as far as its illuminance intensity * max(colour) / d^2 stays at
// or above the threshold: sqrt(4 * 1 / 0.01) = 20 m. A wall at 0.995 of such a reach stays lit
// under tiled culling.
TEST(Lighting, ARangelessLightReachesWhereItsIlluminanceIsTheThreshold) {
  Light light;
  light.intensity = 4.0f;
  light.color = glm::vec3(0.25f, 1.0f, 0.5f);
  EXPECT_FLOAT_EQ(light_cull_radius(light, 0.01f), 20.0f);
  EXPECT_TRUE(std::isinf(light_cull_radius(light, 0.0f)));
  light.range = 3.0f;
  EXPECT_EQ(light_cull_radius(light, 0.01f), 3.0f);
  light.type = LightType::Directional;
  EXPECT_TRUE(std::isinf(light_cull_radius(light, 0.01f)));
  Light far;
  far.intensity = 4.0f; // 1e-4 lux (the default threshold) at 200 m
  far.position = glm::vec3(0.0f, 0.0f, 0.995f * 200.0f);
  EXPECT_GT(lit_pixels(lit_wall(far, true)), 100);
}

TEST(Lighting, LightThresholdErrorStaysInsideItsBound) {
  const Scene scene = helmet();
  const std::vector<Light> lights = light_field(scene, 64, false); // no ranges: threshold cut-off
  test::LitSettings s = test::settings(160, 120);
  s.lights = lights;
  s.lights_mode = LightsMode::Replace;
  s.lighting.light_threshold = 0.05f;      // coarse, so that something is dropped
  s.lighting.shadows = ShadowMethod::None; // the bound is on unshadowed radiance
  s.lighting.split_layers = true;
  RenderStats st;
  const RenderOutput tiled = render(scene, s, st);
  s.lighting.tiled_culling = false;
  const RenderOutput none = render(scene, s, st);
  // Each dropped light contributes at most f * threshold * NoL <= f * threshold at a pixel; f is
  // bounded here by the largest BRDF value over the pixel's possible light directions, which we
  // bound by brute force over the G-buffer's material values.
  double max_error = 0.0, max_ratio = 0.0;
  for (size_t i = 0; i < none.beauty.rgba[0].size(); ++i) {
    if (none.beauty.rgba[3][i] == 0.0f) continue;
    const glm::dvec3 n(none.gbuffer.plane(Layer::N, 0)[i], none.gbuffer.plane(Layer::N, 1)[i],
                       none.gbuffer.plane(Layer::N, 2)[i]);
    const glm::dvec3 p(none.gbuffer.plane(Layer::P, 0)[i], none.gbuffer.plane(Layer::P, 1)[i],
                       none.gbuffer.plane(Layer::P, 2)[i]);
    const glm::dvec3 v = glm::normalize(glm::dvec3(none.camera.eye()) - p);
    const double base = none.gbuffer.plane(Layer::Albedo, 1)[i];
    const double metallic = none.gbuffer.plane(Layer::Metallic, 0)[i],
                 roughness = none.gbuffer.plane(Layer::Roughness, 0)[i];
    double bound = 0.0;
    for (const Light &l : lights) {
      const glm::dvec3 to = glm::dvec3(l.position) - p;
      const double d = glm::length(to);
      // Dropped beyond where its illuminance falls to the threshold: computed here, not by dsr.
      const double reach =
          std::sqrt(l.intensity * std::max({l.color.r, l.color.g, l.color.b}) / double(s.lighting.light_threshold));
      if (d <= reach) continue; // not dropped
      const glm::dvec3 ld = to / d;
      if (glm::dot(n, ld) <= 0) continue;
      bound += double(reference_brdf(n, v, ld, base, metallic, roughness)) * glm::dot(n, ld) * l.intensity *
               std::max({l.color.r, l.color.g, l.color.b}) / (d * d);
      // (the bound's premise: that illuminance is below the threshold)
      EXPECT_LE(l.intensity * std::max({l.color.r, l.color.g, l.color.b}) / (d * d),
                s.lighting.light_threshold * 1.0001);
    }
    const double error = std::abs(double(none.beauty.rgba[1][i]) - double(tiled.beauty.rgba[1][i]));
    max_error = std::max(max_error, error);
    EXPECT_LE(error, bound * 1.001 + 1e-6) << "pixel " << i;
    if (bound > 0) max_ratio = std::max(max_ratio, error / bound);
  }
  EXPECT_GT(max_error, 0.0); // the threshold did drop something
  EXPECT_GT(max_ratio, 0.0);
  EXPECT_LE(max_ratio, 1.001);
  RecordProperty("max_error", std::to_string(max_error));
}

TEST(Lighting, RadianceRecomputedFromTheWrittenLayers) {
  const Scene scene = helmet();
  const std::vector<Light> lights = light_field(scene, 16, true);
  const RenderOutput out = render_with(scene, lights, true, 2, nullptr, false); // the BRDF alone, unshadowed
  const GBuffer &gb = out.gbuffer;
  int checked = 0;
  for (size_t i = 0; i < gb.pixel_count(); i += 97) {
    if (!gb.covered(i)) continue;
    const glm::dvec3 p(gb.plane(Layer::P, 0)[i], gb.plane(Layer::P, 1)[i], gb.plane(Layer::P, 2)[i]);
    const glm::dvec3 n(gb.plane(Layer::N, 0)[i], gb.plane(Layer::N, 1)[i], gb.plane(Layer::N, 2)[i]);
    const glm::dvec3 v = glm::normalize(glm::dvec3(out.camera.eye()) - p);
    const double metallic = gb.plane(Layer::Metallic, 0)[i], roughness = gb.plane(Layer::Roughness, 0)[i];
    for (int c = 0; c < 3; ++c) {
      const double base = gb.plane(Layer::Albedo, c)[i];
      LD sum = gb.layers.contains(Layer::Emission) ? gb.plane(Layer::Emission, c)[i] : 0.0f;
      for (const Light &l : lights) {
        const glm::dvec3 to = glm::dvec3(l.position) - p;
        const double d = glm::length(to);
        const glm::dvec3 ld = to / d;
        const double nol = glm::dot(n, ld);
        if (nol <= 0) continue;
        double att = std::clamp(1 - std::pow(d / *l.range, 4.0), 0.0, 1.0) / std::max(d * d, 1e-8);
        if (l.type == LightType::Spot) {
          const double ci = std::cos(double(l.inner_cone_angle)), co = std::cos(double(l.outer_cone_angle));
          const double t =
              std::clamp((glm::dot(glm::dvec3(l.direction), -ld) - co) / std::max(0.001, ci - co), 0.0, 1.0);
          att *= t * t;
        }
        sum += reference_brdf(n, v, ld, base, metallic, roughness) * nol * l.color[c] * l.intensity * att;
      }
      const double got = out.beauty.rgba[size_t(c)][i];
      if (sum > 1e-3) {
        EXPECT_NEAR(got, double(sum), 1e-4 * double(sum)) << "pixel " << i << " channel " << c;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 50);
}

TEST(Lighting, AmbientIsRadianceTimesOcclusionTimesDiffuseAlbedo) {
  // No lights, no emission: the beauty is ambient x occlusion x baseColor x (1 - metallic).
  Scene scene = test::make_scene({{-1, -1, -5}, {1, -1, -5}, {0, 1, -5}}, {0, 1, 2});
  scene.materials[0].base_color_factor = glm::vec4(0.5f, 0.25f, 1.0f, 1.0f);
  scene.materials[0].metallic_factor = 0.5f;
  scene.materials[0].occlusion_strength = 1.0f; // no occlusion texture: occlusion 1
  test::LitSettings s = test::settings(32, 32);
  s.camera.eye = glm::vec3(0, 0, 0);
  s.camera.target = glm::vec3(0, 0, -1);
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.lighting.ambient = glm::vec3(2.0f, 4.0f, 1.0f);
  RenderStats stats;
  const RenderOutput out = render(scene, s, stats);
  const size_t centre = 16 * 32 + 16;
  EXPECT_FLOAT_EQ(out.beauty.rgba[0][centre], 2.0f * 0.5f * 0.5f);
  EXPECT_FLOAT_EQ(out.beauty.rgba[1][centre], 4.0f * 0.25f * 0.5f);
  EXPECT_FLOAT_EQ(out.beauty.rgba[2][centre], 1.0f * 1.0f * 0.5f);
  EXPECT_EQ(out.beauty.rgba[0][0], 0.0f); // sky
  // An occlusion texture of R = 0.2 at strength 0.5: occlusion = 1 + 0.5 (0.2 - 1) = 0.6 (glTF);
  // a strength without a texture changes nothing.
  scene.materials[0].occlusion_strength = 0.5f;
  const RenderOutput no_texture = render(scene, s, stats);
  EXPECT_FLOAT_EQ(no_texture.beauty.rgba[0][centre], 2.0f * 0.5f * 0.5f);
  scene.mip_chains.push_back(build_mip_chain(1, 1, {glm::vec4(0.2f, 0.0f, 0.0f, 1.0f)}, false));
  scene.materials[0].occlusion.mip_chain = 0;
  scene.primitives[0].texcoords[0].assign(3, glm::vec2(0.5f));
  const RenderOutput textured = render(scene, s, stats);
  EXPECT_FLOAT_EQ(textured.beauty.rgba[0][centre], 2.0f * 0.5f * 0.5f * 0.6f);
}

TEST(Lighting, DefaultLightAndLightsFiles) {
  Scene scene = test::make_scene({{-1, -1, -5}, {1, -1, -5}, {0, 1, -5}}, {0, 1, 2});
  scene.materials[0].emissive_factor = glm::vec3(0.25f, 0.0f, 0.0f);
  test::LitSettings s = test::settings(32, 32);
  s.camera.eye = glm::vec3(0, 0, 0);
  s.camera.target = glm::vec3(0, 0, -1);
  RenderStats stats;
  const RenderOutput with_default = render(scene, s, stats);
  EXPECT_TRUE(with_default.lights.default_added);
  ASSERT_EQ(with_default.lights.lights.size(), 1u);
  const size_t centre = 16 * 32 + 16;
  // The documented default: pi lux along normalize(forward - 0.8 up - 0.4 right) of the camera
  // (here forward -z, up +y, right +x), shading the white triangle facing +z. Its green comes from
  // the light only: f(l, v) NoL pi, with the specification's BRDF in long double.
  const glm::dvec3 l = -glm::normalize(glm::dvec3(0, 0, -1) - 0.8 * glm::dvec3(0, 1, 0) - 0.4 * glm::dvec3(1, 0, 0));
  const glm::dvec3 p(with_default.gbuffer.plane(Layer::P, 0)[centre], with_default.gbuffer.plane(Layer::P, 1)[centre],
                     with_default.gbuffer.plane(Layer::P, 2)[centre]);
  const glm::dvec3 n(0, 0, 1), v = glm::normalize(-p);
  const LD expected = reference_brdf(n, v, l, 1.0L, 1.0L, 1.0L) * glm::dot(n, l) * kPiL;
  EXPECT_NEAR(with_default.beauty.rgba[1][centre], double(expected), 1e-5 * double(expected));
  // An empty lights file that replaces: emission only.
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  const RenderOutput emission_only = render(scene, s, stats);
  EXPECT_FALSE(emission_only.lights.default_added);
  EXPECT_FLOAT_EQ(emission_only.beauty.rgba[0][centre], 0.25f);
  EXPECT_FLOAT_EQ(emission_only.beauty.rgba[1][centre], 0.0f);
  // A lights file read from disk, and its errors.
  const auto dir = test::temp_dir("lights");
  std::ofstream(dir / "ok.json") << R"({"lights": [{"type": "spot", "color": [1, 0.5, 0.25], "intensity": 3,
      "range": 10, "position": [0, 0, 0], "direction": [0, 0, -1], "innerConeAngle": 0.1, "outerConeAngle": 0.5}]})";
  const std::vector<Light> read = read_lights_file(dir / "ok.json");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].type, LightType::Spot);
  EXPECT_EQ(*read[0].range, 10.0f);
  std::ofstream(dir / "bad.json") << R"({"lights": [{"type": "spot", "outerConeAngle": 3}]})";
  try {
    read_lights_file(dir / "bad.json");
    ADD_FAILURE() << "bad lights file accepted";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("lights[0]"), std::string::npos) << e.what();
  }
}

TEST(Lighting, CullingWorksForReversedAndInfiniteProjections) {
  const Scene scene = helmet();
  const std::vector<Light> lights = light_field(scene, 64, true);
  for (bool reversed : {false, true})
    for (bool infinite : {false, true}) {
      test::LitSettings s = test::settings(128, 96);
      s.lights = lights;
      s.lights_mode = LightsMode::Replace;
      s.camera.reversed_z = reversed;
      if (infinite) s.camera.zfar = std::numeric_limits<float>::infinity();
      RenderStats tiled_stats, none_stats;
      const RenderOutput tiled = render(scene, s, tiled_stats);
      s.lighting.tiled_culling = false;
      const RenderOutput none = render(scene, s, none_stats);
      EXPECT_EQ(tiled.beauty.rgba[0], none.beauty.rgba[0]) << "reversed " << reversed << " infinite " << infinite;
      // ... and the tiles did cull (a broken tile box culls nothing, or everything).
      EXPECT_LT(tiled_stats.counters["pixel_light_evaluations"] * 2, none_stats.counters["pixel_light_evaluations"])
          << "reversed " << reversed << " infinite " << infinite;
      EXPECT_GT(tiled_stats.counters["pixel_light_evaluations"], 0u);
    }
}

TEST(Lighting, IdenticalForOneThreeAndEightThreads) {
  const Scene scene = helmet();
  const std::vector<Light> lights = light_field(scene, 32, true);
  const RenderOutput a = render_with(scene, lights, true, 1);
  for (int threads : {3, 8}) {
    const RenderOutput b = render_with(scene, lights, true, threads);
    for (int c = 0; c < 4; ++c)
      EXPECT_EQ(a.beauty.rgba[size_t(c)], b.beauty.rgba[size_t(c)]) << threads << " threads";
  }
}

// The camera and the G-buffer of the layers lighting reads, as render() makes them.
struct LitGBuffer {
  Camera camera;
  GBuffer gbuffer;
};

LitGBuffer lit_gbuffer(const Scene &scene, const test::LitSettings &s) {
  LitGBuffer lit{make_camera(scene, s.camera, s.width, s.height), {}};
  lit.gbuffer = test::rasterize(scene, lit.camera, s, gbuffer_layers_needed(scene, lighting_inputs(s.lighting)));
  return lit;
}

void expect_same_grid(const LightGrid &a, const LightGrid &b, const std::string &what) {
  EXPECT_EQ(a.visible, b.visible) << what;
  EXPECT_EQ(a.offsets, b.offsets) << what;
  EXPECT_EQ(a.lights, b.lights) << what;
}

// The geometry pass records the least and greatest Z of the covered pixels of each block of
// pixels, and culling reads those instead of Z: the bounds are exact, and culling makes the same
// lists with them as without them (it then reads every pixel of Z). The image's size leaves partial
// tiles and blocks at its edges, which the atrium's walls cover.
TEST(LightCulling, GeometryPassRecordsTheDepthBoundsOfEachBlock) {
  const auto atrium_file = test::temp_dir("atrium_bounds") / "atrium.gltf";
  gen::write_atrium(atrium_file, 3, 0.2);
  test::LitSettings s = test::settings(250, 190);
  test::LitSettings atrium_settings = s;
  atrium_settings.camera.gltf_camera = "0";
  int sky = 0, blocks_in_all = 0;
  for (const auto &[scene, settings] : {std::pair(helmet(), s), std::pair(load_gltf(atrium_file), atrium_settings)}) {
    const LitGBuffer lit = lit_gbuffer(scene, settings);
    const GBuffer &gb = lit.gbuffer;
    const int block = gb.depth_block;
    ASSERT_EQ(block, 8); // raster tiles of 32
    const int blocks_x = (gb.width + block - 1) / block, blocks_y = (gb.height + block - 1) / block;
    ASSERT_EQ(gb.depth_block_min.size(), size_t(blocks_x * blocks_y));
    ASSERT_EQ(gb.depth_block_max.size(), size_t(blocks_x * blocks_y));
    for (int by = 0; by < blocks_y; ++by)
      for (int bx = 0; bx < blocks_x; ++bx) {
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        for (int y = by * block; y < std::min((by + 1) * block, gb.height); ++y)
          for (int x = bx * block; x < std::min((bx + 1) * block, gb.width); ++x) {
            const size_t i = size_t(y) * size_t(gb.width) + size_t(x);
            if (!gb.covered(i)) continue;
            lo = std::min(lo, gb.plane(Layer::Z, 0)[i]);
            hi = std::max(hi, gb.plane(Layer::Z, 0)[i]);
          }
        const size_t b = size_t(by * blocks_x + bx);
        EXPECT_EQ(gb.depth_block_min[b], lo) << scene.file << ", block " << bx << ", " << by;
        EXPECT_EQ(gb.depth_block_max[b], hi) << scene.file << ", block " << bx << ", " << by;
        sky += lo > hi ? 1 : 0;
      }
    blocks_in_all += blocks_x * blocks_y;
    const std::vector<Light> lights = light_field(scene, 256, true);
    GBuffer without = gb;
    without.depth_block = 0;
    without.depth_block_min.clear();
    without.depth_block_max.clear();
    const LightGrid with_bounds = cull_lights(gb, lit.camera, lights, settings.lighting);
    expect_same_grid(with_bounds, cull_lights(without, lit.camera, lights, settings.lighting),
                     scene.file + ": with and without bounds");
    EXPECT_GT(with_bounds.lights.size(), 100u) << scene.file;
  }
  // Both kinds of block occur, so that the comparisons mean something.
  EXPECT_GT(sky, 0);
  EXPECT_LT(sky, blocks_in_all);
}

// The light-tile tests run in the SIMD culling kernel: the same lists on AVX2 and AVX-512 (each
// target this CPU supports), every list in light order.
TEST(LightCulling, SameListsInLightOrderOnEverySimdTarget) {
  std::vector<int64_t> targets;
  for (int64_t target : hwy::SupportedAndGeneratedTargets())
    if (target <= HWY_AVX2) targets.push_back(target);
  const auto file = test::temp_dir("atrium_simd") / "atrium.gltf";
  gen::write_atrium(file, 3, 0.2);
  const Scene scene = load_gltf(file);
  std::vector<Light> lights = light_field(scene, 256, true); // points and spots
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  lights.insert(lights.begin() + 7, sun); // reaches every tile
  test::LitSettings s = test::settings(192, 108);
  s.camera.gltf_camera = "0";
  const LitGBuffer lit = lit_gbuffer(scene, s);
  std::vector<LightGrid> grids;
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    grids.push_back(cull_lights(lit.gbuffer, lit.camera, lights, s.lighting));
  }
  hwy::SetSupportedTargetsForTest(0);
  for (size_t k = 1; k < grids.size(); ++k)
    expect_same_grid(grids[k], grids[0],
                     std::string(hwy::TargetName(targets[k])) + " and " + hwy::TargetName(targets[0]));
  const LightGrid &grid = grids[0];
  size_t with_sun = 0;
  for (size_t t = 0; t + 1 < grid.offsets.size(); ++t) {
    const auto first = grid.lights.begin() + grid.offsets[t], last = grid.lights.begin() + grid.offsets[t + 1];
    EXPECT_TRUE(std::adjacent_find(first, last, std::greater_equal<>()) == last)
        << "tile " << t << " out of light order";
    with_sun += std::find(first, last, 7u) != last ? 1 : 0;
  }
  EXPECT_EQ(with_sun, size_t(std::count(grid.visible.begin(), grid.visible.end(), 1)));
  EXPECT_GT(grid.lights.size(), 2 * with_sun); // the point and spot lights are culled, not listed everywhere
  DSR_NEED_TWO_SIMD_TARGETS(targets.size(), shading_simd_target());
}

} // namespace
} // namespace dsr
