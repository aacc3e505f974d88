// Ray-traced ambient occlusion (include/dsr/ambient_occlusion.hpp): the closed forms of a plane, a
// 90-degree wedge and a closed box, the error's fall with the sample count, determinism, the
// sampling functions and bad settings.
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

using test::make_scene;

// Quads as two triangles each, counter-clockwise seen from where `normal` points.
void add_quad(std::vector<glm::vec3> &p, std::vector<uint32_t> &idx, glm::vec3 a, glm::vec3 b, glm::vec3 c,
              glm::vec3 d) {
  const uint32_t base = uint32_t(p.size());
  p.insert(p.end(), {a, b, c, d});
  idx.insert(idx.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// The floor y = 0 from -2000 to 2000, and with `wall` the wall x = 0 from the floor to y = 2000:
// nearly infinite seen from within a unit of the wall's foot.
Scene floor_scene(bool wall) {
  std::vector<glm::vec3> p;
  std::vector<uint32_t> idx;
  const float e = 2000.0f;
  add_quad(p, idx, {-e, 0, -e}, {-e, 0, e}, {e, 0, e}, {e, 0, -e});
  if (wall) add_quad(p, idx, {0, 0, -e}, {0, e, -e}, {0, e, e}, {0, 0, e});
  Scene scene = make_scene(p, idx, true);
  scene.materials[0].metallic_factor = 0.0f; // a dielectric: the ambient term is diffuse
  return scene;
}

// The ao layer of `scene` seen from `eye` toward `target`, 64 x 64, with `ao`.
Plane<float> ao_layer(const Scene &scene, glm::vec3 eye, glm::vec3 target, AoSettings ao, RenderStats &stats) {
  test::LitSettings s = test::settings(64, 64);
  s.camera.eye = eye;
  s.camera.target = target;
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.ao = ao;
  return test::render(scene, s, stats).beauty.ao;
}

AoSettings rays(float radius, int samples) {
  AoSettings a;
  a.method = AoMethod::RayTraced;
  a.radius = radius;
  a.samples = samples;
  return a;
}

TEST(AmbientOcclusion, APointOnAnOpenPlaneIsUnoccluded) {
  RenderStats stats;
  const Plane<float> ao = ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, rays(10.0f, 32), stats);
  ASSERT_FALSE(ao.empty());
  for (float v : ao)
    EXPECT_EQ(v, 1.0f);
  EXPECT_GT(stats.counters.at("ao_rays_cast"), 64u * 64u * 16u); // most pixels see the floor
  EXPECT_EQ(stats.counters.at("ao_rays_occluded"), 0u);
}

// The mean ao and its RMS deviation from 1/2 over the floor pixels within (0, 1] of the wall.
struct WedgeError {
  double mean = 0, rmse = 0;
  size_t pixels = 0;
};
WedgeError wedge(int samples) {
  test::LitSettings s = test::settings(64, 64);
  s.camera.eye = {0.5f, 3.0f, 4.0f};
  s.camera.target = {0.5f, 0.0f, 0.0f};
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.ao = rays(1e5f, samples);
  s.aovs = {Layer::P};
  RenderStats stats;
  const RenderOutput out = test::render(floor_scene(true), s, stats);
  WedgeError e;
  double sum = 0, sq = 0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (!out.gbuffer.covered(i)) continue;
    const float x = out.gbuffer.plane(Layer::P, 0)[i], y = out.gbuffer.plane(Layer::P, 1)[i];
    if (!(y < 1e-4f && x > 0.0f && x < 1.0f)) continue; // floor pixels next to the wall
    const double v = out.beauty.ao[i];
    sum += v;
    sq += (v - 0.5) * (v - 0.5);
    ++e.pixels;
  }
  e.mean = sum / double(e.pixels);
  e.rmse = std::sqrt(sq / double(e.pixels));
  return e;
}

TEST(AmbientOcclusion, TheFootOfAWallSeesHalfItsCosineWeightedHemisphere) {
  // An infinite wall hides the half of the hemisphere facing it: cosine-weighted visibility 1/2
  // (the wall here is 2000 high and 4000 wide: a point within 1 of it sees past its edges along
  // well under 0.1 % of its hemisphere).
  const WedgeError few = wedge(16), many = wedge(256);
  ASSERT_GT(few.pixels, 200u);
  EXPECT_NEAR(many.mean, 0.5, 0.01);
  EXPECT_NEAR(few.mean, 0.5, 0.03);
  // The error falls at least like 1 / sqrt(N): 16 times the rays, a quarter of the error.
  EXPECT_LT(many.rmse, few.rmse / 4.0) << few.rmse << " " << many.rmse;
  EXPECT_GT(few.rmse, 0.0);
}

TEST(AmbientOcclusion, InsideAClosedBoxEveryRayIsOccluded) {
  std::vector<glm::vec3> p;
  std::vector<uint32_t> idx;
  const float h = 2.0f;
  add_quad(p, idx, {-h, -h, -h}, {h, -h, -h}, {h, -h, h}, {-h, -h, h}); // floor
  add_quad(p, idx, {-h, h, -h}, {-h, h, h}, {h, h, h}, {h, h, -h});     // ceiling
  add_quad(p, idx, {-h, -h, -h}, {-h, -h, h}, {-h, h, h}, {-h, h, -h}); // walls
  add_quad(p, idx, {h, -h, -h}, {h, h, -h}, {h, h, h}, {h, -h, h});
  add_quad(p, idx, {-h, -h, -h}, {-h, h, -h}, {h, h, -h}, {h, -h, -h});
  add_quad(p, idx, {-h, -h, h}, {h, -h, h}, {h, h, h}, {-h, h, h});
  RenderStats stats;
  const Plane<float> ao = ao_layer(make_scene(p, idx, true), {0, 1, 1}, {0, -h, 0}, rays(100.0f, 16), stats);
  for (float v : ao)
    EXPECT_EQ(v, 0.0f);
  EXPECT_EQ(stats.counters.at("ao_rays_occluded"), stats.counters.at("ao_rays_cast"));
}

TEST(AmbientOcclusion, TheAmbientTermIsMultipliedByIt) {
  // No lights: the beauty is the ambient term alone, ambient x occlusion x albedo (x ao).
  RenderOutput out[2];
  for (int k = 0; k < 2; ++k) {
    test::LitSettings s = test::settings(48, 48);
    s.camera.eye = {0.5f, 3.0f, 4.0f};
    s.camera.target = {0.5f, 0.0f, 0.0f};
    s.lights = std::vector<Light>{};
    s.lights_mode = LightsMode::Replace;
    s.lighting.ambient = glm::vec3(2.0f);
    if (k == 1) s.lighting.ao = rays(3.0f, 16);
    RenderStats stats;
    out[k] = test::render(floor_scene(true), s, stats);
  }
  size_t darker = 0;
  for (size_t i = 0; i < out[0].gbuffer.pixel_count(); ++i) {
    if (!out[0].gbuffer.covered(i)) continue;
    EXPECT_NEAR(out[1].beauty.rgba[0][i], out[0].beauty.rgba[0][i] * out[1].beauty.ao[i], 1e-6f) << i;
    darker += out[1].beauty.ao[i] < 1.0f;
  }
  EXPECT_GT(darker, 100u);
}

TEST(AmbientOcclusion, TheLayerIsTheSameForAnyThreadCount) {
  Plane<float> layers[2];
  for (int k = 0; k < 2; ++k) {
    const auto allowed = test::allow_threads(k == 0 ? 1 : 3);
    test::LitSettings s = test::settings(48, 48);
    s.threads = k == 0 ? 1 : 3;
    s.camera.eye = {0.5f, 3.0f, 4.0f};
    s.camera.target = {0.5f, 0.0f, 0.0f};
    s.lighting.shadows = ShadowMethod::None;
    s.lighting.ao = rays(5.0f, 24);
    RenderStats stats;
    layers[k] = test::render(floor_scene(true), s, stats).beauty.ao;
  }
  ASSERT_EQ(layers[0].size(), layers[1].size());
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
}

TEST(AmbientOcclusion, SamplesAreStratifiedAndDirectionsCosineDistributed) {
  // Each 1/n strip of either axis holds one of the n points (the shift moves them all alike).
  for (uint32_t pixel : {0u, 17u, 123456u}) {
    std::vector<int> strip_x(16, 0), strip_y(16, 0);
    for (uint32_t i = 0; i < 16; ++i) {
      const glm::vec2 u = ao_sample_point(i, 16, pixel);
      ASSERT_TRUE(u.x >= 0.0f && u.x < 1.0f && u.y >= 0.0f && u.y < 1.0f);
      ++strip_x[size_t(u.x * 16.0f)];
      ++strip_y[size_t(u.y * 16.0f)];
    }
    for (int k = 0; k < 16; ++k) {
      EXPECT_EQ(strip_x[size_t(k)], 1) << pixel;
      EXPECT_EQ(strip_y[size_t(k)], 1) << pixel;
    }
  }
  // Unit directions in the normal's hemisphere, with E[cos] = 2/3 for the cosine distribution.
  const glm::vec3 n = glm::normalize(glm::vec3(0.3f, -0.8f, 0.52f));
  double mean_cos = 0.0;
  const uint32_t count = 4096;
  for (uint32_t i = 0; i < count; ++i) {
    const glm::vec3 d = cosine_hemisphere_direction(ao_sample_point(i, count, 5), n);
    EXPECT_NEAR(glm::length(d), 1.0f, 1e-5f);
    EXPECT_GE(glm::dot(d, n), -1e-6f);
    mean_cos += glm::dot(d, n);
  }
  EXPECT_NEAR(mean_cos / count, 2.0 / 3.0, 2e-3);
}

TEST(AmbientOcclusion, BadSettingsAreRefusedByName) {
  RenderStats stats;
  for (const auto &[ao, name] : {std::pair{rays(0.0f, 16), "ao.radius"}, std::pair{rays(-1.0f, 16), "ao.radius"},
                                 std::pair{rays(1.0f, 0), "ao.samples"}, std::pair{rays(1.0f, 5000), "ao.samples"}}) {
    try {
      ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, ao, stats);
      ADD_FAILURE() << name << " accepted";
    } catch (const Error &e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

} // namespace
} // namespace dsr
