// Numerical stress: scenes built here that push every stage to its limits (roughness 0 and 1,
// grazing normals, lights at distance 0 and 1e6, intensity 0 and 1e30, 10,000 lights, geometry
// far from the origin or a micrometre across, extreme near/far, sliver triangles, zero-length and
// non-finite attributes). Invariants: no NaN or infinity in any output for finite input; every
// replaced or dropped value is counted; the float path stays within its documented tolerance of
// the double-precision one (docs/design.md §5: 1e-4 relative per light, see ShadeKernel tests).
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "dsr/error.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "dsr/texture.hpp"
#include "scene/gltf_fixture.hpp"
#include "scene_gen/lcg.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

// A square of side `size` centred at `centre` in the plane z = centre.z, facing +Z, with normals,
// uv and tangents; material `material`.
Primitive square(glm::vec3 centre, float size, int material) {
  Primitive p;
  const float h = 0.5f * size;
  p.positions = {centre + glm::vec3(-h, -h, 0), centre + glm::vec3(h, -h, 0), centre + glm::vec3(h, h, 0),
                 centre + glm::vec3(-h, h, 0)};
  p.normals.assign(4, glm::vec3(0, 0, 1));
  p.tangents.assign(4, glm::vec4(1, 0, 0, 1));
  p.texcoords[0] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  p.indices = {0, 1, 2, 0, 2, 3};
  p.material = material;
  for (const glm::vec3 &v : p.positions)
    p.bounds.extend(v);
  return p;
}

void add(Scene &s, Primitive p, const glm::mat4 &world = glm::mat4(1.0f)) {
  s.primitives.push_back(std::move(p));
  const int index = int(s.primitives.size()) - 1;
  s.instances.push_back(make_instance(world, index, -1, s.primitives.back().bounds));
  s.bounds.extend(s.instances.back().world_bounds.min);
  s.bounds.extend(s.instances.back().world_bounds.max);
}

Light point_light(glm::vec3 position, float intensity) {
  Light l;
  l.type = LightType::Point;
  l.position = position;
  l.intensity = intensity;
  return l;
}

test::LitSettings view(int w, int h, glm::vec3 eye, glm::vec3 target, std::vector<Light> lights) {
  test::LitSettings s;
  s.width = w;
  s.height = h;
  s.threads = 2;
  s.camera.eye = eye;
  s.camera.target = target;
  s.lights = std::move(lights);
  s.lights_mode = LightsMode::Replace;
  s.aovs = LayerSet::all();
  return s;
}

struct Rendered {
  RenderOutput out;
  RenderStats stats;
};

Rendered render_scene(const Scene &scene, const test::LitSettings &settings) {
  Rendered r;
  r.out = render(scene, settings, r.stats);
  return r;
}

// No NaN or infinity in the beauty or in any G-buffer plane (Z is +infinity at sky pixels by
// docs/design.md §8, and only there; a layer outside sky_cleared holds unspecified values there).
void expect_all_finite(const RenderOutput &out) {
  for (int c = 0; c < 4; ++c)
    for (size_t i = 0; i < out.beauty.rgba[size_t(c)].size(); ++i)
      ASSERT_TRUE(std::isfinite(out.beauty.rgba[size_t(c)][i])) << "beauty channel " << c << " pixel " << i;
  const GBuffer &gb = out.gbuffer;
  for (size_t l = 0; l < kLayerCount; ++l) {
    if (!gb.layers.contains(Layer(l)) || layer_info(Layer(l)).is_uint) continue;
    for (int c = 0; c < layer_info(Layer(l)).channel_count; ++c) {
      const float *plane = gb.plane(Layer(l), c);
      for (size_t i = 0; i < gb.pixel_count(); ++i) {
        if ((Layer(l) == Layer::Z || !gb.sky_cleared.contains(Layer(l))) && !gb.covered(i)) continue;
        ASSERT_TRUE(std::isfinite(plane[i])) << layer_info(Layer(l)).name << " channel " << c << " pixel " << i;
      }
    }
  }
  for (size_t i = 0; i < gb.pixel_count(); ++i)
    ASSERT_TRUE(std::isfinite(gb.depth[i])) << "depth pixel " << i;
}

// The float render is within 1e-4 relative (plus 1e-6 of the image's peak, for pixels where
// lights cancel to near zero) of the double-precision render at every pixel.
void expect_matches_double(const Scene &scene, test::LitSettings settings) {
  settings.lighting.precision = ShadingPrecision::Float;
  const Rendered f = render_scene(scene, settings);
  settings.lighting.precision = ShadingPrecision::Double;
  const Rendered d = render_scene(scene, settings);
  expect_all_finite(f.out);
  expect_all_finite(d.out);
  float peak = 0.0f;
  for (int c = 0; c < 3; ++c)
    for (float v : d.out.beauty.rgba[size_t(c)])
      peak = std::max(peak, std::abs(v));
  size_t checked = 0;
  for (int c = 0; c < 3; ++c)
    for (size_t i = 0; i < d.out.beauty.rgba[size_t(c)].size(); ++i) {
      const float a = f.out.beauty.rgba[size_t(c)][i], b = d.out.beauty.rgba[size_t(c)][i];
      ASSERT_LE(std::abs(a - b), 1e-4f * std::abs(b) + 1e-6f * peak) << "channel " << c << " pixel " << i;
      checked += b != 0.0f;
    }
  EXPECT_GT(checked, 0u) << "nothing was lit";
}

TEST(Stress, RoughnessExtremesAndGrazingNormalMapsStayFiniteAndMatchDouble) {
  Scene s;
  // A normal map texel that tilts the normal 89 degrees towards the tangent, away from a viewer
  // who sees the square almost edge-on: N.V < 0 at most pixels, and near 0 at the rest.
  const glm::vec3 tilted = glm::normalize(glm::vec3(1.0f, 0.0f, 0.0175f));
  s.mip_chains.push_back(build_mip_chain(1, 1, {glm::vec4(tilted * 0.5f + 0.5f, 1.0f)}, false));
  for (float roughness : {0.0f, 1.0f})
    for (float metallic : {0.0f, 1.0f}) {
      Material m;
      m.roughness_factor = roughness;
      m.metallic_factor = metallic;
      s.materials.push_back(m);
      m.normal.mip_chain = 0;
      s.materials.push_back(m);
    }
  for (int k = 0; k < int(s.materials.size()); ++k)
    add(s, square(glm::vec3(float(k % 4) * 1.1f, float(k / 4) * 1.1f, 0.0f), 1.0f, k));
  const glm::vec3 centre(1.65f, 0.55f, 0.0f);
  // 15 degrees above the plane (the mapped normals are what grazes), and a light at a low angle.
  test::LitSettings r = view(128, 64, centre + glm::vec3(0.0f, -3.0f, 0.8f), centre,
                             {point_light(centre + glm::vec3(-3.0f, -4.0f, 0.5f), 50.0f)});
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f));
  r.lights->push_back(sun);
  r.lighting.shadows = ShadowMethod::None;
  expect_matches_double(s, r);
  const Rendered out = render_scene(s, r);
  EXPECT_GT(out.stats.counters.at("pixels_covered"), 500u);
}

Material dielectric(float roughness = 0.5f) {
  Material m;
  m.metallic_factor = 0.0f;
  m.roughness_factor = roughness;
  return m;
}

TEST(Stress, LightsAtDistanceZeroTinyAndHuge) {
  Scene s;
  s.materials.push_back(dielectric());
  add(s, square(glm::vec3(0.0f), 2.0f, 0));
  // 33x33 pixels looking straight down at the square's centre: the middle pixel's centre ray hits (0, 0, 0).
  const glm::vec3 eye(0.0f, 0.0f, 3.0f);
  // In the plane: NoL = 0 everywhere, nothing lit. 1e-6 above: d^2 = 1e-12 is clamped to 1e-8
  // at the middle pixel, finite, and the float path still matches the double one.
  test::LitSettings in_plane = view(33, 33, eye, glm::vec3(0.0f), {point_light(glm::vec3(0.0f), 1.0f)});
  const Rendered zero = render_scene(s, in_plane);
  expect_all_finite(zero.out);
  for (float v : zero.out.beauty.rgba[0])
    ASSERT_EQ(v, 0.0f);
  expect_matches_double(s, view(33, 33, eye, glm::vec3(0.0f), {point_light(glm::vec3(0.0f, 0.0f, 1e-6f), 1.0f)}));
  // A light 1e6 m away with 1e12 cd gives 1 lux: the same image as a directional light of 1 lux
  // from that direction, to float precision (the light's direction differs across the square by
  // 2e-6 rad).
  const glm::vec3 towards = glm::normalize(glm::vec3(0.3f, 0.4f, 1.0f));
  test::LitSettings far = view(33, 33, eye, glm::vec3(0.0f), {point_light(towards * 1e6f, 1e12f)});
  far.lighting.light_threshold = 0.0f;
  const Rendered a = render_scene(s, far);
  Light sun;
  sun.type = LightType::Directional;
  sun.direction = -towards;
  far.lights = std::vector<Light>{sun};
  const Rendered b = render_scene(s, far);
  expect_all_finite(a.out);
  size_t lit = 0;
  for (size_t i = 0; i < a.out.beauty.rgba[0].size(); ++i) {
    EXPECT_NEAR(a.out.beauty.rgba[0][i], b.out.beauty.rgba[0][i], 1e-4f * b.out.beauty.rgba[0][i]) << i;
    lit += b.out.beauty.rgba[0][i] > 0.1f;
  }
  EXPECT_GT(lit, 500u);
}

TEST(Stress, IntensityZeroGivesEmissionOnlyAndHugeIntensityScalesLinearly) {
  Scene s;
  Material m;
  m.emissive_factor = glm::vec3(0.25f, 0.5f, 0.75f);
  m.roughness_factor = 0.3f;
  s.materials.push_back(m);
  add(s, square(glm::vec3(0.0f), 2.0f, 0));
  const glm::vec3 eye(0.5f, -1.0f, 3.0f), light(0.2f, 0.3f, 1.0f);
  test::LitSettings none = view(32, 32, eye, glm::vec3(0.0f), {});
  const Rendered emission = render_scene(s, none);
  test::LitSettings zero = view(32, 32, eye, glm::vec3(0.0f), {point_light(light, 0.0f)});
  const Rendered dark = render_scene(s, zero);
  EXPECT_EQ(dark.out.beauty.rgba, emission.out.beauty.rgba); // bit for bit
  m.emissive_factor = glm::vec3(0.0f);
  s.materials[0] = m;
  const Rendered one = render_scene(s, view(32, 32, eye, glm::vec3(0.0f), {point_light(light, 1.0f)}));
  const Rendered huge = render_scene(s, view(32, 32, eye, glm::vec3(0.0f), {point_light(light, 1e30f)}));
  expect_all_finite(huge.out);
  size_t lit = 0;
  for (int c = 0; c < 3; ++c)
    for (size_t i = 0; i < one.out.beauty.rgba[size_t(c)].size(); ++i) {
      const double expected = double(one.out.beauty.rgba[size_t(c)][i]) * 1e30;
      EXPECT_NEAR(double(huge.out.beauty.rgba[size_t(c)][i]), expected, 1e-5 * expected) << i;
      lit += expected > 0.0;
    }
  EXPECT_GT(lit, 1000u);
  EXPECT_EQ(huge.stats.counters.at("nonfinite_replaced"), 0u);
}

TEST(Stress, TenThousandLightsCullWithinTheThresholdBoundAndMatchDouble) {
  Scene s;
  s.materials.push_back(dielectric());
  add(s, square(glm::vec3(0.0f), 4.0f, 0));
  std::vector<Light> lights;
  gen::Lcg lcg{7};
  auto rnd = [&] { return lcg.uniform(); };
  for (int i = 0; i < 10000; ++i)
    lights.push_back(point_light(glm::vec3(rnd() * 20.0f - 10.0f, rnd() * 20.0f - 10.0f, 0.1f + rnd() * 3.0f), 0.01f));
  test::LitSettings r = view(48, 48, glm::vec3(0.0f, 0.0f, 5.0f), glm::vec3(0.0f), lights);
  r.lighting.shadows = ShadowMethod::None;
  r.lighting.light_threshold = 1e-3f;
  r.aovs = {Layer::P};
  const Rendered tiled = render_scene(s, r);
  r.lighting.tiled_culling = false;
  const Rendered all = render_scene(s, r);
  expect_all_finite(tiled.out);
  EXPECT_EQ(tiled.stats.counters.at("lights_total"), 10000u);
  // Each culled light drops at most f * threshold = (albedo / pi + specular) * threshold; the
  // specular half of a roughness-0.5 dielectric is below 1 / pi here, so 2 / pi bounds f. A light
  // is culled at a pixel beyond its reach sqrt(intensity / threshold), computed here: the bound
  // is per pixel, over the lights actually beyond reach of it.
  const double reach = std::sqrt(0.01 / double(r.lighting.light_threshold));
  float largest = 0.0f;
  size_t with_dropped = 0;
  for (size_t i = 0; i < all.out.beauty.rgba[0].size(); ++i) {
    if (!tiled.out.gbuffer.covered(i)) continue;
    const glm::dvec3 p(tiled.out.gbuffer.plane(Layer::P, 0)[i], tiled.out.gbuffer.plane(Layer::P, 1)[i],
                       tiled.out.gbuffer.plane(Layer::P, 2)[i]);
    const auto beyond = std::count_if(lights.begin(), lights.end(),
                                      [&](const Light &l) { return glm::distance(glm::dvec3(l.position), p) > reach; });
    const double bound = double(beyond) * (2.0 / kPi<double>)*r.lighting.light_threshold;
    const float dropped = all.out.beauty.rgba[0][i] - tiled.out.beauty.rgba[0][i];
    EXPECT_GE(dropped, -1e-5f * all.out.beauty.rgba[0][i]) << i;
    EXPECT_LE(dropped, bound * 1.0001 + 1e-7) << i;
    largest = std::max(largest, dropped);
    with_dropped += dropped > 0.0f;
  }
  EXPECT_GT(with_dropped, 100u);
  EXPECT_GT(largest, 0.0f) << "the cut-off culled nothing: the test does not test it";
  r.lighting.tiled_culling = true;
  expect_matches_double(s, r);
}

TEST(Stress, GeometryFarFromTheOriginAndAMicrometreAcrossIsDrawn) {
  for (const auto &[centre, size] :
       {std::pair{glm::vec3(1e7f, -1e7f, 1e7f), 100.0f}, std::pair{glm::vec3(0.0f), 1e-6f}}) {
    SCOPED_TRACE(size);
    Scene s;
    s.materials.push_back(dielectric());
    add(s, square(centre, size, 0));
    test::LitSettings r;
    r.width = r.height = 32;
    r.aovs = LayerSet::all();
    r.lights = std::vector<Light>{point_light(centre + glm::vec3(0.2f, 0.1f, 1.0f) * size, size * size)};
    r.lights_mode = LightsMode::Replace;
    r.lighting.shadows = ShadowMethod::RayTraced;
    const Rendered out = render_scene(s, r); // auto-framed: the square fills the middle of the image
    expect_all_finite(out.out);
    const uint64_t covered = out.stats.counters.at("pixels_covered");
    EXPECT_GT(covered, 100u);
    size_t lit = 0;
    for (float v : out.out.beauty.rgba[0])
      lit += v > 0.0f;
    EXPECT_EQ(lit, covered) << "the shadow ray offset must not make the square shadow itself";
    r.lighting.shadows = ShadowMethod::None;
    expect_matches_double(s, r);
  }
}

// Near 1e-4, far 1e7, squares at 100 m, the far one drawn first (the depth test keeps the first of
// equal depths). Reversed-Z resolves 1 mm there at every pixel: window depth n / d moves by 1e-11
// per mm against a float spacing of 6e-14 near 1e-6. Standard Z cannot: its depth 1 - n / d moves
// by the same 1e-11 against a spacing of 6e-8 near 1, so rounding can order 1 mm either way;
// what it resolves is a separation of about 2 ulp(1) d^2 / n, 12 m at 100 m (20 m tested).
TEST(Stress, ExtremeNearFarKeepsDepthOrderAndReversedZResolvesOneMillimetre) {
  for (const auto &[reversed, separation] : {std::pair{true, 0.001f}, std::pair{false, 20.0f}}) {
    SCOPED_TRACE(reversed);
    Scene s;
    Material far_m, near_m;
    far_m.emissive_factor = glm::vec3(1, 0, 0);
    near_m.emissive_factor = glm::vec3(0, 1, 0);
    s.materials = {far_m, near_m};
    add(s, square(glm::vec3(0.0f, 0.0f, -100.0f - separation), 300.0f, 0));
    add(s, square(glm::vec3(0.0f, 0.0f, -100.0f), 300.0f, 1));
    test::LitSettings r = view(32, 32, glm::vec3(0.0f), glm::vec3(0.0f, 0.0f, -1.0f), {});
    r.camera.znear = 1e-4f;
    r.camera.zfar = 1e7f;
    r.camera.reversed_z = reversed;
    const Rendered out = render_scene(s, r);
    expect_all_finite(out.out);
    ASSERT_EQ(out.stats.counters.at("pixels_covered"), 32u * 32u);
    for (size_t i = 0; i < out.out.gbuffer.pixel_count(); ++i) {
      ASSERT_EQ(out.out.gbuffer.id[1][i], 1u) << "the far square shows through at pixel " << i;
      ASSERT_EQ(out.out.beauty.rgba[1][i], 1.0f) << i;
    }
  }
}

// 32,000 slivers fanned from one corner over a 16x16-pixel square: the short edges are 1/1000
// pixel. Every pixel centre inside is covered by exactly one triangle (the top-left rule holds
// through snapping), none outside.
TEST(Stress, SliverFanIsWatertight) {
  const int n = 16000, size = 16;
  std::vector<glm::vec3> positions{{0.0f, 0.0f, 0.5f}};
  for (int i = 0; i <= n; ++i) // down the right edge, then back along the bottom
    positions.emplace_back(float(size), float(size) * float(i) / float(n), 0.5f);
  for (int i = 1; i <= n; ++i)
    positions.emplace_back(float(size) * (1.0f - float(i) / float(n)), float(size), 0.5f);
  std::vector<uint32_t> indices;
  for (uint32_t i = 1; i + 1 < positions.size(); ++i)
    indices.insert(indices.end(), {0u, i, i + 1});
  const Scene scene = test::make_scene(positions, indices, true);
  const test::LitSettings s = test::settings(24, 24);
  GeometryCounters counters;
  const GBuffer gb = test::rasterize(scene, test::window_camera(24, 24), s, {Layer::Coverage}, &counters);
  for (int y = 0; y < 24; ++y)
    for (int x = 0; x < 24; ++x)
      ASSERT_EQ(gb.coverage[size_t(y) * 24 + size_t(x)], x < size && y < size ? 1u : 0u) << x << "," << y;
  EXPECT_GT(counters.triangles_degenerate + counters.triangles_no_sample, uint64_t(n)) << "most slivers cover nothing";
}

TEST(Stress, ZeroLengthNormalsAndTangentsAreReplacedAndCounted) {
  Scene s;
  s.mip_chains.push_back(build_mip_chain(1, 1, {glm::vec4(0.5f, 0.5f, 1.0f, 1.0f)}, false));
  Material m;
  m.normal.mip_chain = 0;
  s.materials.push_back(m);
  Primitive p = square(glm::vec3(0.0f), 2.0f, 0);
  p.normals.assign(4, glm::vec3(0.0f));
  p.tangents.assign(4, glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
  add(s, p);
  test::LitSettings r = view(16, 16, glm::vec3(0.0f, 0.0f, 3.0f), glm::vec3(0.0f), {point_light({0, 0, 1}, 1.0f)});
  const Rendered out = render_scene(s, r);
  expect_all_finite(out.out);
  const uint64_t covered = out.stats.counters.at("pixels_covered");
  EXPECT_GT(covered, 100u);
  EXPECT_EQ(out.stats.counters.at("normals_replaced"), covered);
  for (size_t i = 0; i < out.out.gbuffer.pixel_count(); ++i)
    if (out.out.gbuffer.covered(i)) {
      ASSERT_FLOAT_EQ(out.out.gbuffer.plane(Layer::N, 2)[i], 1.0f) << i; // = Ng
    }
}

// NaN and infinity in a file's positions, normals, uv and material factors: loaded, rendered,
// every output finite, and each replaced or dropped value counted.
TEST(Stress, NonFiniteAttributesAndFactorsAreReplacedAndCounted) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  auto f = test::GltfFixture::triangle();
  // A second triangle whose vertex 4 is NaN; normals NaN and infinite; uv NaN.
  f.bin.clear();
  const float positions[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0.1f, nan, 0, 0.1f, 0, 1, 0.1f};
  const float normals[18] = {nan, 0, 1, 0, inf, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  const float uv[12] = {nan, 0, 1, inf, 0, 1, 0, 0, 1, 0, 0, 1};
  const uint16_t indices[6] = {0, 1, 2, 3, 4, 5};
  f.append(positions, sizeof positions);
  f.append(normals, sizeof normals);
  f.append(indices, sizeof indices);
  f.append(uv, sizeof uv);
  f.json["accessors"] = nlohmann::json::parse(R"([
    {"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3"},
    {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"},
    {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
    {"bufferView": 3, "componentType": 5126, "count": 6, "type": "VEC2"}])");
  f.json["bufferViews"] = nlohmann::json::parse(R"([
    {"buffer": 0, "byteOffset": 0, "byteLength": 72}, {"buffer": 0, "byteOffset": 72, "byteLength": 72},
    {"buffer": 0, "byteOffset": 144, "byteLength": 12}, {"buffer": 0, "byteOffset": 156, "byteLength": 48}])");
  f.json["buffers"][0]["byteLength"] = f.bin.size();
  f.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 3;
  f.json["materials"] = nlohmann::json::array({{{"pbrMetallicRoughness", {{"roughnessFactor", 1e300}}}}});
  f.json["meshes"][0]["primitives"][0]["material"] = 0;
  const auto file = f.write_gltf(test::temp_dir("nonfinite_attributes"), "nonfinite");
  Scene scene = load_gltf(file);
  EXPECT_EQ(scene.counters.nonfinite_triangles_dropped, 1u);
  // Factors a library user sets directly, beyond what JSON can carry.
  scene.materials[0].base_color_factor = glm::vec4(nan, 0.5f, inf, 1.0f);
  scene.materials[0].metallic_factor = nan;
  test::LitSettings r =
      view(32, 32, glm::vec3(0.3f, 0.3f, 2.0f), glm::vec3(0.3f, 0.3f, 0.0f), {point_light({0.3f, 0.3f, 1.0f}, 1.0f)});
  const Rendered out = render_scene(scene, r);
  expect_all_finite(out.out);
  EXPECT_GT(out.stats.counters.at("pixels_covered"), 50u);
  EXPECT_GT(out.stats.counters.at("nonfinite_replaced"), 0u);
  EXPECT_GT(out.stats.counters.at("normals_replaced"), 0u);
}

} // namespace
} // namespace dsr
