// Ambient occlusion (include/dsr/ambient_occlusion.hpp). Ray-traced: the closed forms of a plane,
// a 90-degree wedge, a hemispherical bowl and a closed box, the error's fall with the sample count, determinism, the
// sampling functions and bad settings. GTAO: its slice integral against quadrature, the plane and
// the wedge, its distance from the ray-traced answer on the room and a wrong constant's, determinism
// and bad settings.
#include <array>
#include <cmath>
#include <cstring>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "dsr/ambient_occlusion.hpp"
#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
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

// A width x height view from `eye` toward `target` without lights or shadows, with `ao`.
test::LitSettings unlit(int width, int height, glm::vec3 eye, glm::vec3 target, const AoSettings &ao) {
  test::LitSettings s = test::settings(width, height);
  s.camera.eye = eye;
  s.camera.target = target;
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.ao = ao;
  return s;
}

// The ao layer of `scene` seen from `eye` toward `target`, 64 x 64, with `ao`.
Plane<float> ao_layer(const Scene &scene, glm::vec3 eye, glm::vec3 target, AoSettings ao, RenderStats &stats) {
  return test::render(scene, unlit(64, 64, eye, target, ao), stats).beauty.ao;
}

AoSettings ao_settings(AoMethod method, float radius, int samples = 16) {
  AoSettings a;
  a.method = method;
  a.radius = radius;
  a.samples = samples;
  return a;
}
AoSettings rays(float radius, int samples) { return ao_settings(AoMethod::RayTraced, radius, samples); }
AoSettings xegtao(float radius) { return ao_settings(AoMethod::Gtao, radius); }
AoSettings nvidia_hbao(float radius) { return ao_settings(AoMethod::Hbao, radius); }
AoSettings bavoil_sainz(float angle_bias_degrees = 30.0f) {
  AoSettings a = ao_settings(AoMethod::Hbao2008, 1.0f);
  a.hbao_2008.angle_bias_degrees = angle_bias_degrees;
  return a;
}
AoSettings crytek(int samples = 16) {
  AoSettings a = ao_settings(AoMethod::Ssao, 1.0f);
  a.ssao.samples = samples;
  return a;
}
AoSettings blurred(AoSettings a) {
  a.blur.method = AoBlur::Bilateral;
  return a;
}

// Each setting is refused with an error naming its parameter.
void expect_refused(std::initializer_list<std::pair<AoSettings, const char *>> cases) {
  RenderStats stats;
  for (const auto &[ao, name] : cases) {
    try {
      ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, ao, stats);
      ADD_FAILURE() << name << " accepted";
    } catch (const Error &e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

// The wedge's ao layer, 75 x 41 (not a multiple of GTAO's prefilter groups), on 1 and 3 threads.
std::array<Plane<float>, 2> wedge_on_thread_counts(const AoSettings &ao) {
  std::array<Plane<float>, 2> layers;
  for (int k = 0; k < 2; ++k) {
    test::LitSettings s = test::settings(75, 41);
    s.threads = k == 0 ? 1 : 3;
    s.camera.eye = {3.0f, 2.0f, 3.0f};
    s.camera.target = {0.5f, 0.0f, 0.0f};
    s.lighting.shadows = ShadowMethod::None;
    s.lighting.ao = ao;
    RenderStats stats;
    layers[size_t(k)] = test::render(floor_scene(true), s, stats).beauty.ao;
  }
  return layers;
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
WedgeError wedge(const AoSettings &ao, glm::vec3 eye = {0.5f, 3.0f, 4.0f}) {
  test::LitSettings s = unlit(64, 64, eye, {0.5f, 0.0f, 0.0f}, ao);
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
  const WedgeError few = wedge(rays(1e5f, 16)), many = wedge(rays(1e5f, 256));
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

// The lower half of the unit sphere about the origin, `rings` x `segments` quads, faces inward.
Scene bowl_scene(int rings, int segments) {
  std::vector<glm::vec3> p;
  std::vector<uint32_t> idx;
  const auto at = [](int ring, int segment, int rings_, int segments_) {
    const float theta = 1.5707963f * float(ring) / float(rings_); // from the bottom
    const float phi = 6.2831853f * float(segment) / float(segments_);
    return glm::vec3(std::sin(theta) * std::cos(phi), -std::cos(theta), std::sin(theta) * std::sin(phi));
  };
  for (int r = 0; r < rings; ++r)
    for (int k = 0; k < segments; ++k)
      add_quad(p, idx, at(r, k, rings, segments), at(r + 1, k, rings, segments), at(r + 1, k + 1, rings, segments),
               at(r, k + 1, rings, segments));
  Scene scene = make_scene(p, idx, true);
  scene.materials[0].metallic_factor = 0.0f;
  return scene;
}

TEST(AmbientOcclusion, TheBottomOfAHemisphericalBowlSeesItsOpening) {
  // From the bottom B of a bowl of radius R, the ray at angle t from the vertical meets the sphere
  // after 2R cos t, on the bowl when t >= 45 degrees: the opening is a 45-degree cone, cosine-
  // weighted visibility sin^2(45) = 1/2 (not 0). With a reach r < sqrt(2) R the ray is also open
  // when 2R cos t > r: visibility 1 - r^2 / (4 R^2).
  const Scene bowl = bowl_scene(96, 192);
  for (const auto &[reach, expected] : {std::pair{0.5f, 1.0 - 0.25 / 4.0}, std::pair{1.0f, 0.75},
                                        std::pair{1.3f, 1.0 - 1.69 / 4.0}, std::pair{3.0f, 0.5}}) {
    test::LitSettings s = unlit(17, 17, {0.0f, 0.5f, 0.0f}, {0.0f, -1.0f, 0.0f}, rays(reach, 2048));
    s.camera.up = {0.0f, 0.0f, -1.0f};
    s.camera.yfov_degrees = 1.0f; // the pixels about the bottom only
    RenderStats stats;
    const RenderOutput out = test::render(bowl, s, stats);
    double sum = 0.0;
    for (float v : out.beauty.ao)
      sum += v;
    EXPECT_NEAR(sum / double(out.beauty.ao.size()), expected, 0.005) << "reach " << reach;
  }
}

TEST(AmbientOcclusion, TheAmbientTermIsMultipliedByIt) {
  // No lights: the beauty is the ambient term alone, ambient x occlusion x albedo (x ao).
  RenderOutput out[2];
  for (int k = 0; k < 2; ++k) {
    test::LitSettings s = unlit(48, 48, {0.5f, 3.0f, 4.0f}, {0.5f, 0.0f, 0.0f}, k == 1 ? rays(3.0f, 16) : AoSettings{});
    s.lighting.ambient = glm::vec3(2.0f);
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
  const auto layers = wedge_on_thread_counts(rays(5.0f, 24));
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
  // Its elevation is sqrt(1 - u.x) exactly as defined, its azimuths cover the circle evenly (the
  // tangential part averages to 0).
  double mean_cos = 0.0;
  glm::dvec3 tangential(0.0);
  const uint32_t count = 4096;
  for (uint32_t i = 0; i < count; ++i) {
    const glm::vec2 u = ao_sample_point(i, count, 5);
    const glm::vec3 d = cosine_hemisphere_direction(u, n);
    EXPECT_NEAR(glm::length(d), 1.0f, 1e-5f);
    EXPECT_GE(glm::dot(d, n), -1e-6f);
    EXPECT_NEAR(glm::dot(d, n), std::sqrt(1.0 - u.x), 1e-5);
    mean_cos += glm::dot(d, n);
    tangential += glm::dvec3(d - glm::dot(d, n) * n);
  }
  EXPECT_NEAR(mean_cos / count, 2.0 / 3.0, 2e-3);
  EXPECT_LT(glm::length(tangential / double(count)), 2e-3);
}

TEST(AmbientOcclusion, BadSettingsAreRefusedByName) {
  expect_refused({std::pair{rays(0.0f, 16), "ao.radius"}, std::pair{rays(-1.0f, 16), "ao.radius"},
                  std::pair{rays(1.0f, 0), "ao.samples"}, std::pair{rays(1.0f, 5000), "ao.samples"}});
}

// Every element of the layer is written (a build with DSR_POISON_PLANES shows an unwritten one).
TEST(AmbientOcclusion, TheSkyIsUnoccludedForEveryMethod) {
  AoSettings half_gtao = xegtao(1.0f);
  half_gtao.resolution = AoResolution::Half;
  for (const AoSettings &ao :
       {rays(1.0f, 8), xegtao(1.0f), nvidia_hbao(1.0f), crytek(), blurred(crytek()), half_gtao}) {
    test::LitSettings s = test::settings(32, 32);
    s.camera.eye = {0.0f, 1.0f, 0.0f};
    s.camera.target = {0.0f, 0.8f, -10.0f}; // the horizon across the middle: sky above
    s.lighting.shadows = ShadowMethod::None;
    s.lighting.ao = ao;
    RenderStats stats;
    const RenderOutput out = test::render(floor_scene(false), s, stats);
    size_t sky = 0;
    for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i)
      if (!out.gbuffer.covered(i)) {
        EXPECT_EQ(out.beauty.ao[i], 1.0f) << i;
        ++sky;
      }
    EXPECT_GT(sky, 100u);
  }
}

TEST(Gtao, TheArcIntegralIsTheCosineWeightedVisibleArc) {
  // Jimenez et al. eq. 10 against the integral it solves, from the view vector to h:
  // int cos(t - n) |sin t| dt, by the midpoint rule.
  for (float n : {-1.1f, -0.4f, 0.0f, 0.3f, 1.2f})
    for (float h : {-1.5f, -0.6f, 0.25f, 0.9f, 1.55f}) {
      const int steps = 20000;
      double sum = 0.0;
      for (int k = 0; k < steps; ++k) {
        const double t = double(h) * (k + 0.5) / steps;
        sum += std::cos(t - n) * std::abs(std::sin(t)) * std::abs(double(h)) / steps;
      }
      EXPECT_NEAR(gtao_arc_integral(h, n, std::cos(n)), sum, 2e-5) << "n " << n << " h " << h;
    }
  // A slice facing the view, unoccluded (horizons -/+ pi/2), integrates the whole cosine lobe: 1.
  EXPECT_NEAR(gtao_arc_integral(-1.5707963f, 0.0f, 1.0f) + gtao_arc_integral(1.5707963f, 0.0f, 1.0f), 1.0f, 1e-6f);
}

// The ao layer of the room from its camera, 160 x 90, with `ao`; the ambient light makes the
// pixels' materials irrelevant.
Plane<float> room_ao(const AoSettings &ao) {
  static const Scene room = load_gltf(std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf");
  test::LitSettings s = test::settings(160, 90);
  s.camera.gltf_camera = "0";
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.ao = ao;
  RenderStats stats;
  return test::render(room, s, stats).beauty.ao;
}

double psnr(const Plane<float> &test, const Plane<float> &ref) {
  double sq = 0.0;
  for (size_t i = 0; i < ref.size(); ++i)
    sq += double(test[i] - ref[i]) * double(test[i] - ref[i]);
  return 10.0 * std::log10(1.0 / (sq / double(ref.size())));
}

TEST(Gtao, AnOpenPlaneIsUnoccluded) {
  // Every horizon lies in the plane: each slice's arc is the whole lobe, up to XeGTAO's fast acos
  // (1 % off) and its 8-bit storage.
  RenderStats stats;
  const Plane<float> ao = ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, xegtao(1.0f), stats);
  double sum = 0.0;
  for (float v : ao) {
    EXPECT_GE(v, 0.8f);
    EXPECT_LE(v, 1.0f);
    sum += v;
  }
  EXPECT_GE(sum / double(ao.size()), 0.99);
}

TEST(Gtao, TheFootOfAWallInViewSeesHalfItsHemisphere) {
  // Seen from where both the floor and the wall's face are on screen, with a radius past the
  // screen, the horizon integral gives the wedge's 1/2; with a radius of 1 it is near the rays'.
  const glm::vec3 eye(3.0f, 2.0f, 3.0f);
  const WedgeError far = wedge(xegtao(1e5f), eye);
  ASSERT_GT(far.pixels, 200u);
  EXPECT_NEAR(far.mean, 0.5, 0.05);
  EXPECT_LT(far.rmse, 0.06);
  EXPECT_NEAR(wedge(xegtao(1.0f), eye).mean, wedge(rays(1.0f, 256), eye).mean, 0.08);
}

TEST(Gtao, IsWithinXeGtaosDistanceOfTheRayTracedAnswerAndAWrongConstantIsNot) {
  // XeGTAO reports about 21.4 dB against a 512-ray reference over its scenes; on the room its
  // default (high) preset is 20.9 dB here, the ultra preset no worse, and each wrong constant or
  // preset clearly worse.
  const Plane<float> ref = room_ao(rays(1.0f, 512));
  const AoSettings high = xegtao(1.0f);
  const Plane<float> gtao_high = room_ao(high);
  for (float v : gtao_high)
    ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
  const double db = psnr(gtao_high, ref);
  EXPECT_GT(db, 20.0);
  AoSettings ultra = high, low = high, power1 = high, multiplier1 = high, undenoised = high, radius2 = high;
  ultra.gtao.slices = 9;
  low.gtao.slices = 1;
  low.gtao.steps = 2;
  power1.gtao.final_value_power = 1.0f;
  multiplier1.gtao.radius_multiplier = 1.0f;
  undenoised.gtao.denoise_passes = 0;
  radius2.radius = 2.0f;
  EXPECT_GT(psnr(room_ao(ultra), ref), db - 0.1);
  for (const auto &[wrong, name] :
       {std::pair{low, "low preset"}, std::pair{power1, "final power 1"}, std::pair{multiplier1, "radius multiplier 1"},
        std::pair{undenoised, "no denoise"}, std::pair{radius2, "radius 2"}})
    EXPECT_LT(psnr(room_ao(wrong), ref), db - 1.5) << name;
}

TEST(Gtao, ItsErrorAgainstTheRaysIsInTheStats) {
  // measure_error traces the same rays `--ao raytraced` would: the stats' RMSE is the layers'.
  const glm::vec3 eye(3.0f, 2.0f, 3.0f), target(0.5f, 0.0f, 0.0f);
  AoSettings measured = xegtao(1.0f);
  measured.measure_error = true;
  measured.samples = 64;
  RenderStats stats, ray_stats;
  const Plane<float> gtao_layer = ao_layer(floor_scene(true), eye, target, measured, stats);
  const Plane<float> ray_layer = ao_layer(floor_scene(true), eye, target, rays(1.0f, 64), ray_stats);
  double squared = 0.0;
  for (size_t i = 0; i < ray_layer.size(); ++i)
    squared += double(gtao_layer[i] - ray_layer[i]) * double(gtao_layer[i] - ray_layer[i]);
  const double rmse = std::sqrt(squared / double(ray_layer.size())); // every pixel is covered
  EXPECT_NEAR(stats.measures.at("ao_error.rmse"), rmse, 1e-9);
  EXPECT_NEAR(stats.measures.at("ao_error.psnr_db"), -20.0 * std::log10(rmse), 1e-6);
  EXPECT_EQ(stats.measures.at("ao_error.pixels"), double(ray_layer.size()));
  // The corner is no depth discontinuity: no band. A horizon against the sky is one.
  EXPECT_EQ(stats.measures.at("ao_error.edge_pixels"), 0.0);
  RenderStats horizon;
  test::LitSettings s = test::settings(32, 32);
  s.camera.eye = {0.0f, 1.0f, 0.0f};
  s.camera.target = {0.0f, 0.8f, -10.0f};
  s.lighting.shadows = ShadowMethod::None;
  s.lighting.ao = measured;
  const RenderOutput out = test::render(floor_scene(false), s, horizon);
  const std::vector<uint8_t> band = depth_discontinuity_band(out.gbuffer, out.camera, kAoEdgeBand);
  const std::vector<uint8_t> edges = depth_discontinuity_band(out.gbuffer, out.camera, 0);
  size_t in_band = 0, covered_in_band = 0, edge_pixels = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const size_t i = size_t(y) * 32 + size_t(x);
      // In the band exactly when an edge pixel is within 4 (Chebyshev).
      bool near_edge = false;
      for (int v = std::max(0, y - kAoEdgeBand); v <= std::min(31, y + kAoEdgeBand); ++v)
        for (int u = std::max(0, x - kAoEdgeBand); u <= std::min(31, x + kAoEdgeBand); ++u)
          near_edge = near_edge || edges[size_t(v) * 32 + size_t(u)];
      EXPECT_EQ(bool(band[i]), near_edge) << x << "," << y;
      in_band += band[i];
      edge_pixels += edges[i];
      covered_in_band += band[i] && out.gbuffer.covered(i);
    }
  EXPECT_GT(edge_pixels, 0u);
  EXPECT_GE(in_band, edge_pixels + 32u * 4u); // the band reaches 4 rows past the horizon's
  EXPECT_EQ(horizon.measures.at("ao_error.edge_pixels"), double(covered_in_band));
}

// The floor seen head-on from 5 units above, 64 x 64, with the square x < 0, |z| < 3 raised to
// `step_height` when it is > 0 (its top a plane of view depth 5 - step_height).
RenderOutput head_on(const AoSettings &ao, float step_height = 0.0f, int width = 64, int height = 64) {
  std::vector<glm::vec3> p;
  std::vector<uint32_t> idx;
  const float e = 2000.0f;
  add_quad(p, idx, {-e, 0, -e}, {-e, 0, e}, {e, 0, e}, {e, 0, -e});
  if (step_height > 0.0f)
    add_quad(p, idx, {-e, step_height, -3}, {-e, step_height, 3}, {0, step_height, 3}, {0, step_height, -3});
  Scene scene = make_scene(p, idx, true);
  scene.materials[0].metallic_factor = 0.0f;
  test::LitSettings s = unlit(width, height, {0.0f, 5.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, ao);
  s.camera.up = {0.0f, 0.0f, -1.0f};
  s.aovs = {Layer::P};
  RenderStats stats;
  return test::render(scene, s, stats);
}

TEST(Hbao, AnOpenPlaneIsUnoccluded) {
  // On a plane every sample lies in the tangent plane: N.V is 0 up to rounding, under the 0.1 bias.
  // Seen head-on, so that a sample fetched past the image edge (the edge texel's depth at the
  // unclamped position) stays on the plane too: on a tilted plane it rises above it and the
  // border occludes itself, on a GPU as here.
  const AoSettings ao = nvidia_hbao(1.0f);
  for (float v : head_on(ao).beauty.ao)
    EXPECT_EQ(v, 1.0f);
  // Tilted, the border rows darken.
  RenderStats stats;
  const Plane<float> tilted = ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, ao, stats);
  double top = 0.0;
  for (int x = 0; x < 64; ++x)
    top += tilted[size_t(x)] / 64.0;
  EXPECT_LT(top, 0.9);
}

TEST(Hbao, TheFootOfAWallInViewIsNearTheRays) {
  const glm::vec3 eye(3.0f, 2.0f, 3.0f);
  const WedgeError far = wedge(nvidia_hbao(1e5f), eye);
  ASSERT_GT(far.pixels, 200u);
  EXPECT_NEAR(far.mean, 0.5, 0.1);                                                        // measured 0.42
  EXPECT_NEAR(wedge(nvidia_hbao(1.0f), eye).mean, wedge(rays(1.0f, 256), eye).mean, 0.1); // 0.90 and 0.82
  // On the room against 512 rays: 17.5 dB (GTAO's high preset: 20.9).
  const Plane<float> layer = room_ao(nvidia_hbao(1.0f));
  for (float v : layer)
    ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
  EXPECT_GT(psnr(layer, room_ao(rays(1.0f, 512))), 16.5);
}

TEST(Hbao, TheLayerIsTheSameForAnyThreadCountAndBadSettingsAreRefused) {
  const auto layers = wedge_on_thread_counts(nvidia_hbao(1.0f));
  ASSERT_EQ(layers[0].size(), layers[1].size());
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
  AoSettings bias = nvidia_hbao(1.0f), intensity = nvidia_hbao(1.0f), geometric = nvidia_hbao(1.0f);
  bias.hbao.bias = 1.0f;
  intensity.hbao.intensity = -1.0f;
  geometric.normal = AoNormal::Geometric;
  expect_refused({std::pair{nvidia_hbao(0.0f), "ao.radius"}, std::pair{bias, "ao.hbao.bias"},
                  std::pair{intensity, "ao.hbao.intensity"}, std::pair{geometric, "ao.normal"}});
}

TEST(Gtao, TheLayerIsTheSameForAnyThreadCount) {
  const auto layers = wedge_on_thread_counts(xegtao(1.0f));
  ASSERT_EQ(layers[0].size(), layers[1].size());
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
}

TEST(Gtao, BadSettingsAreRefusedByName) {
  RenderStats stats;
  AoSettings slices = xegtao(1.0f), steps = xegtao(1.0f), passes = xegtao(1.0f);
  slices.gtao.slices = 0;
  steps.gtao.steps = 65;
  passes.gtao.denoise_passes = -1;
  expect_refused({std::pair{xegtao(0.0f), "ao.radius"}, std::pair{slices, "ao.gtao"}, std::pair{steps, "ao.gtao"},
                  std::pair{passes, "ao.gtao.denoise_passes"}});
  // XeGTAO reconstructs positions from a perspective projection only.
  test::LitSettings ortho = test::settings(16, 16);
  ortho.camera.view = glm::lookAt(glm::vec3(0, 5, 3), glm::vec3(0.0f), glm::vec3(0, 1, 0));
  ortho.camera.projection = glm::orthoRH_ZO(-2.0f, 2.0f, -2.0f, 2.0f, 0.1f, 100.0f);
  ortho.lighting.ao = xegtao(1.0f);
  try {
    test::render(floor_scene(false), ortho, stats);
    ADD_FAILURE() << "an orthographic camera accepted";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("perspective"), std::string::npos) << e.what();
  }
  const std::filesystem::path err = test::temp_dir("gtao") / "err.txt";
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --width 8 --height 8 -o " +
                           (test::temp_dir("gtao") / "x.exr").string();
  EXPECT_EQ(test::run_dsr("render " + room + " --gtao-quality ultra", err), 2);
  EXPECT_NE(test::slurp(err).find("--gtao-quality: is a setting of --ao gtao, not of --ao none"), std::string::npos)
      << test::slurp(err);
  EXPECT_EQ(test::run_dsr("render " + room + " --ao gtao --gtao-quality ultra --gtao-denoise 2", err), 0)
      << test::slurp(err);
  EXPECT_EQ(test::run_dsr("render " + room + " --ao raytraced --ao-error", err), 2);
  EXPECT_NE(test::slurp(err).find("--ao-error: "), std::string::npos) << test::slurp(err);
  // An AO option the method does not read is refused, not ignored.
  for (const auto &[options, flag] :
       {std::pair{" --ao gtao --ao-samples 8", "--ao-samples: "}, std::pair{" --ao-radius 2", "--ao-radius: "},
        std::pair{" --ao hbao --ao-normal shading", "--ao-normal: "}}) {
    EXPECT_EQ(test::run_dsr("render " + room + options, err), 2) << options;
    EXPECT_NE(test::slurp(err).find(flag), std::string::npos) << test::slurp(err);
  }
  EXPECT_EQ(test::run_dsr("render " + room + " --ao gtao --ao-samples 8 --ao-error --ao-normal geometric", err), 0)
      << test::slurp(err);
}

TEST(CrytekSsao, AHeadOnPlaneIsThreeQuartersOpen) {
  // At one view depth, of each pair of opposite cube corners exactly one lies behind the plane:
  // accessibility 1/2 for every rotation and ring count, and saturate(a^2 + a) = 3/4.
  for (int samples : {8, 16, 24}) {
    const RenderOutput out = head_on(crytek(samples));
    for (float v : out.beauty.ao)
      ASSERT_EQ(v, 0.75f) << samples;
  }
}

// The mean ao of the floor pixels within 4 pixels of the step's edge (x just above 0).
double floor_next_to_step(const RenderOutput &out) {
  double sum = 0.0;
  size_t n = 0;
  for (int y = 20; y < 44; ++y) // rows clear of the step's ends
    for (int x = 0; x < 64; ++x) {
      const size_t i = size_t(y) * 64 + size_t(x);
      if (out.gbuffer.plane(Layer::P, 1)[i] > 1e-4f) continue; // the step
      bool near_step = false;
      for (int k = 1; k <= 4 && x - k >= 0; ++k)
        near_step = near_step || out.gbuffer.plane(Layer::P, 1)[i - size_t(k)] > 1e-4f;
      if (!near_step) continue;
      sum += out.beauty.ao[i];
      ++n;
    }
  EXPECT_GT(n, 24u * 3u);
  return sum / double(n);
}

TEST(CrytekSsao, TheRangeCheckKeepsAFarForegroundFromOccluding) {
  // A step to view depth 4 (the floor's 5 over it: range check 0.25) darkens the floor beside it;
  // a step to view depth 0.5 (ratio 9: every sample landing on it counts 1/2) leaves the floor's
  // mean at the open plane's 3/4, where a test without the check would count those samples shut.
  const double low = floor_next_to_step(head_on(crytek(), 1.0f));
  const double tall = floor_next_to_step(head_on(crytek(), 4.5f));
  EXPECT_LT(low, 0.7);
  EXPECT_NEAR(tall, 0.75, 0.03);
}

TEST(CrytekSsao, IsDeterministicNearTheRaysOnTheRoomAndRefusesBadSettings) {
  const auto layers = wedge_on_thread_counts(crytek());
  ASSERT_EQ(layers[0].size(), layers[1].size());
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
  const Plane<float> reference = room_ao(rays(1.0f, 512));
  const Plane<float> layer = room_ao(crytek());
  for (float v : layer)
    ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
  const double db = psnr(layer, reference);
  // Measured 14.4 dB (13.1 to 14.6 for offset scales 0.002 to 0.1): what keeps it low is the
  // open planes' 3/4, not the kernel's size.
  EXPECT_GT(db, 14.0);
  AoSettings samples = crytek(12), scale = crytek();
  scale.ssao.offset_scale = 0.0f;
  expect_refused({std::pair{samples, "ao.ssao.samples"}, std::pair{crytek(0), "ao.ssao.samples"},
                  std::pair{scale, "ao.ssao.offset_scale"}});
}

TEST(AoBlur, WeighsNeighboursByDistanceAndNotAcrossADepthStep) {
  // A checkerboard of 0 and 1 on the head-on floor (one view depth): the separable Gaussian of
  // sigma radius / 2 in exp2's form, 7 taps a pass, fp16 between the passes.
  const RenderOutput plane = head_on(AoSettings{});
  const AoBlurSettings blur{AoBlur::Bilateral};
  Plane<float> ao(plane.gbuffer.pixel_count());
  for (size_t i = 0; i < ao.size(); ++i)
    ao[i] = float(((i % 64) + (i / 64)) % 2);
  const Plane<float> checker = ao;
  bilateral_blur_ao(plane.gbuffer, plane.camera, blur, ao);
  const double falloff = 1.0 / (2.0 * 1.5 * 1.5);
  double odd = 0.0, total = 1.0; // a pass's weight on the taps of the other colour
  for (int r = 1; r <= 3; ++r) {
    total += 2.0 * std::exp2(-r * r * falloff);
    if (r % 2) odd += 2.0 * std::exp2(-r * r * falloff);
  }
  const double other = odd / total, same = 1.0 - other;
  for (int y = 3; y < 61; ++y)
    for (int x = 3; x < 61; ++x) {
      const size_t i = size_t(y) * 64 + size_t(x);
      // Each pass maps c to same c + other (1 - c).
      const double once = checker[i] * same + (1.0 - checker[i]) * other;
      const double twice = once * same + (1.0 - once) * other;
      ASSERT_NEAR(ao[i], twice, 2e-3) << x << ", " << y;
    }
  // Across the step to view depth 2.5 the weights vanish: each side keeps its value.
  const RenderOutput step = head_on(AoSettings{}, 2.5f);
  for (float sharpness : {40.0f, 0.0f}) {
    Plane<float> sides(step.gbuffer.pixel_count());
    for (size_t i = 0; i < sides.size(); ++i)
      sides[i] = step.gbuffer.plane(Layer::P, 1)[i] > 1e-4f ? 0.0f : 1.0f;
    bilateral_blur_ao(step.gbuffer, step.camera, AoBlurSettings{AoBlur::Bilateral, 3, sharpness}, sides);
    size_t mixed = 0;
    for (float v : sides)
      mixed += v != 0.0f && v != 1.0f;
    if (sharpness > 0.0f)
      EXPECT_EQ(mixed, 0u);
    else
      EXPECT_GT(mixed, 64u * 4u); // a Gaussian alone blurs the edge
  }
  // Blurred, Crytek's SSAO is nearer the rays on the room, and any thread count gives one layer.
  const Plane<float> reference = room_ao(rays(1.0f, 512));
  EXPECT_GT(psnr(room_ao(blurred(crytek())), reference), psnr(room_ao(crytek()), reference) + 0.3);
  const auto layers = wedge_on_thread_counts(blurred(nvidia_hbao(1.0f)));
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
  AoSettings radius = blurred(crytek()), sharpness = blurred(crytek());
  radius.blur.radius = 0;
  sharpness.blur.sharpness = -1.0f;
  expect_refused({std::pair{radius, "ao.blur.radius"}, std::pair{sharpness, "ao.blur.sharpness"},
                  std::pair{blurred(xegtao(1.0f)), "ao.blur.method"}});
}

TEST(AoMultibounce, IsJimenezsFitAndBrightensTheAmbientTerm) {
  for (float rho : {0.0f, 0.3f, 0.8f, 1.0f})
    for (float v : {0.0f, 0.2f, 0.5f, 0.9f, 1.0f}) {
      const double a = 2.0404 * rho - 0.3324, b = -4.7951 * rho + 0.6417, c = 2.7552 * rho + 0.6903;
      const double fit = std::max(double(v), ((v * a + b) * v + c) * v);
      EXPECT_NEAR(ao_multibounce(v, glm::vec3(rho)).g, fit, 1e-6) << rho << " " << v;
    }
  for (float v : {0.1f, 0.5f, 0.9f}) {
    EXPECT_EQ(ao_multibounce(v, glm::vec3(0.0f)).r, v); // a black surface has no bounce
    EXPECT_GT(ao_multibounce(v, glm::vec3(0.9f)).r, ao_multibounce(v, glm::vec3(0.5f)).r);
  }
  EXPECT_NEAR(ao_multibounce(1.0f, glm::vec3(1.0f)).r, 1.0f, 1e-3f); // open stays open
  // In the image: the white floor's ambient term is ambient x fit(ao, albedo 1) at the wall's foot.
  AoSettings ao = rays(1.0f, 16);
  ao.multibounce = true;
  test::LitSettings s = unlit(48, 48, {0.5f, 3.0f, 4.0f}, {0.5f, 0.0f, 0.0f}, ao);
  s.lighting.ambient = glm::vec3(0.5f);
  RenderStats stats;
  const RenderOutput out = test::render(floor_scene(true), s, stats);
  size_t darkened = 0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (!out.gbuffer.covered(i)) continue;
    const float v = out.beauty.ao[i];
    EXPECT_FLOAT_EQ(out.beauty.rgba[0][i], 0.5f * ao_multibounce(v, glm::vec3(1.0f)).r) << i;
    darkened += v < 0.9f;
  }
  EXPECT_GT(darkened, 50u);
  AoSettings none;
  none.multibounce = true;
  expect_refused({std::pair{none, "ao.multibounce"}});
}

TEST(CrytekSsao, ItsOptionsAreRefusedWithOtherMethods) {
  const std::filesystem::path err = test::temp_dir("ssao") / "err.txt";
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --width 8 --height 8 -o " +
                           (test::temp_dir("ssao") / "x.exr").string();
  for (const auto &[options, message] :
       {std::pair{" --ao hbao --ssao-samples 8", "--ssao-samples: is a setting of --ao ssao, not of --ao hbao"},
        std::pair{" --ao ssao --ssao-samples 12", "--ssao-samples: must be a multiple of 8"},
        std::pair{" --ao ssao --ao-radius 2", "--ao-radius: is not read by --ao ssao"},
        std::pair{" --ao gtao --ao-blur bilateral", "--ao-blur: blurs --ao ssao, hbao or hbao-2008, not --ao gtao"},
        std::pair{" --ao hbao --ao-blur-sharpness 8", "--ao-blur-sharpness: is a setting of --ao-blur bilateral"},
        std::pair{" --ao-multibounce", "--ao-multibounce: needs an --ao method"},
        std::pair{" --ao ssao --ao-normal shading", "--ao-normal: needs --ao raytraced or gtao, not --ao ssao"},
        std::pair{" --ao raytraced --ao-resolution half", "--ao-resolution: half is for the screen-space methods"},
        std::pair{" --ao hbao --hbao-2008-steps 4",
                  "--hbao-2008-steps: is a setting of --ao hbao-2008, not of --ao hbao"}}) {
    EXPECT_EQ(test::run_dsr("render " + room + options, err), 2) << options;
    EXPECT_NE(test::slurp(err).find(message), std::string::npos) << test::slurp(err);
  }
  EXPECT_EQ(test::run_dsr("render " + room +
                              " --ao ssao --ssao-samples 24 --ssao-offset-scale 0.02 --ao-blur bilateral "
                              "--ao-blur-radius 4 --ao-blur-sharpness 20 --ao-multibounce --ao-error --ao-radius 2 "
                              "--ao-resolution half",
                          err),
            0)
      << test::slurp(err);
}

TEST(AoHalfResolution, TakesEach2x2sTopLeftAndUpsamplesByNearestDepth) {
  // An odd size: the last column and row of texels read the full image's last ones.
  const RenderOutput step = head_on(AoSettings{}, 2.5f, 63, 45);
  const GBuffer half = half_resolution_gbuffer(step.gbuffer, crytek());
  ASSERT_EQ(half.width, 32);
  ASSERT_EQ(half.height, 23);
  for (int y = 0; y < half.height; ++y)
    for (int x = 0; x < half.width; ++x) {
      const size_t j = size_t(y) * 32 + size_t(x), i = size_t(2 * y) * 63 + size_t(2 * x);
      ASSERT_EQ(half.depth[j], step.gbuffer.depth[i]);
      ASSERT_EQ(half.covered(j), step.gbuffer.covered(i));
    }
  // Each side of the step keeps its own value to the pixel, whichever side holds which.
  const auto on_step = [](float view_depth) { return view_depth < 4.0f; }; // step 2.5, floor 5
  Plane<float> half_ao(half.pixel_count()), ao;
  for (float step_value : {0.0f, 1.0f}) {
    for (size_t j = 0; j < half_ao.size(); ++j)
      half_ao[j] = on_step(step.camera.view_depth(half.depth[j])) ? step_value : 1.0f - step_value;
    upsample_ao(step.gbuffer, step.camera, half, half_ao, ao);
    for (size_t i = 0; i < ao.size(); ++i)
      ASSERT_EQ(ao[i], on_step(step.camera.view_depth(step.gbuffer.depth[i])) ? step_value : 1.0f - step_value) << i;
  }
  // On one surface, bilinear: a ramp across the texels is a ramp across the pixels.
  const RenderOutput plane = head_on(AoSettings{});
  const GBuffer plane_half = half_resolution_gbuffer(plane.gbuffer, crytek());
  Plane<float> ramp(plane_half.pixel_count());
  for (size_t j = 0; j < ramp.size(); ++j)
    ramp[j] = 0.01f * float(j % 32);
  upsample_ao(plane.gbuffer, plane.camera, plane_half, ramp, ao);
  for (int y = 0; y < 64; ++y)
    for (int x = 1; x < 63; ++x) // the border pixels' outer texels are clamped
      ASSERT_NEAR(ao[size_t(y) * 64 + size_t(x)], 0.01f * ((float(x) + 0.5f) * 0.5f - 0.5f), 1e-6f) << x;
  // Whole renders: as near the rays on the room as at full resolution, one layer for any thread
  // count, and only for the screen-space methods.
  AoSettings half_hbao = nvidia_hbao(1.0f);
  half_hbao.resolution = AoResolution::Half;
  const Plane<float> reference = room_ao(rays(1.0f, 512));
  EXPECT_GT(psnr(room_ao(half_hbao), reference), psnr(room_ao(nvidia_hbao(1.0f)), reference) - 1.0);
  const auto layers = wedge_on_thread_counts(half_hbao);
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
  AoSettings half_rays = rays(1.0f, 4);
  half_rays.resolution = AoResolution::Half;
  expect_refused({std::pair{half_rays, "ao.resolution"}});
}

TEST(Hbao2008, AnOpenPlaneIsUnoccludedAtAnyAngle) {
  // Head-on, every sample on the plane lies on its tangent. Tilted, perspective lifts the farther
  // samples above the tangent's first-order angle — the self-occlusion the bias is for: with 0
  // the plane occludes itself, with 30 and 60 degrees it is open; there the steep directions
  // raise the biased angle past 90 degrees, where the shader's tan(min(phi, pi / 2)) of float
  // pi / 2 is about -2.3e7 and would let everything occlude.
  for (float bias : {0.0f, 30.0f, 60.0f}) {
    for (float v : head_on(bavoil_sainz(bias)).beauty.ao)
      ASSERT_EQ(v, 1.0f) << bias;
    RenderStats stats;
    const Plane<float> tilted = ao_layer(floor_scene(false), {0, 5, 3}, {0, 0, 0}, bavoil_sainz(bias), stats);
    size_t open = 0;
    for (int y = 8; y < 56; ++y) // clear of the borders, whose clamped taps leave the plane
      for (int x = 8; x < 56; ++x)
        open += tilted[size_t(y) * 64 + size_t(x)] > 0.999f;
    if (bias > 0.0f)
      EXPECT_EQ(open, 48u * 48u) << bias;
    else
      EXPECT_LT(open, 48u * 48u * 3u / 4u); // measured 1414 of 2304
  }
}

TEST(Hbao2008, IsNearTheRaysOnTheRoomDeterministicAndRefusesBadSettings) {
  const Plane<float> reference = room_ao(rays(1.0f, 512));
  const double db = psnr(room_ao(bavoil_sainz()), reference);
  EXPECT_GT(db, 17.5); // measured 18.9 at 640 x 360
  for (float v : room_ao(bavoil_sainz()))
    ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
  // The foot of a wall in view is occluded; the bias takes some of it away.
  const glm::vec3 eye(3.0f, 2.0f, 3.0f);
  const WedgeError none = wedge(bavoil_sainz(0.0f), eye), biased = wedge(bavoil_sainz(30.0f), eye);
  EXPECT_LT(none.mean, 0.9);
  EXPECT_GT(biased.mean, none.mean);
  const auto layers = wedge_on_thread_counts(bavoil_sainz());
  EXPECT_EQ(std::memcmp(layers[0].data(), layers[1].data(), layers[0].size() * sizeof(float)), 0);
  AoSettings directions = bavoil_sainz(), steps = bavoil_sainz(), geometric = bavoil_sainz();
  directions.hbao_2008.directions = 33;
  steps.hbao_2008.steps = 0;
  geometric.normal = AoNormal::Geometric;
  expect_refused({std::pair{bavoil_sainz(90.0f), "ao.hbao_2008.angle_bias_degrees"},
                  std::pair{directions, "ao.hbao_2008.directions"}, std::pair{steps, "ao.hbao_2008.steps"},
                  std::pair{geometric, "ao.normal"}});
}

} // namespace
} // namespace dsr
