// The forward pass: exact order-independent compositing of alpha-BLEND fragments against closed
// forms, its GPU approximations, determinism, the memory bound, and AlphaBlendModeTest.
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "dsr/error.hpp"
#include "dsr/forward_pass.hpp"
#include "dsr/load_gltf.hpp"
#include "dsr/render.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int W = 24, H = 16;
constexpr float kAlpha = 0.5f;
const std::array<glm::vec3, 3> kEmission = {glm::vec3(0.3f, 0.7f, 0.9f), glm::vec3(0.8f, 0.1f, 0.45f),
                                            glm::vec3(0.25f, 0.6f, 0.05f)};

// Three large quads facing the camera at z = 0, -1, -2 (quad 0 nearest), each an unlit-by-lights
// emitter with alpha 0.5 in BLEND mode, placed in the file in the order `order` gives; with
// `coplanar`, all three at z = 0.
Scene stacked_quads(const std::array<int, 3> &order, bool coplanar = false) {
  Scene s;
  for (int slot = 0; slot < 3; ++slot) {
    const int q = order[size_t(slot)];
    Primitive p;
    const float z = coplanar ? 0.0f : -float(q);
    p.positions = {{-50, -50, z}, {50, -50, z}, {50, 50, z}, {-50, 50, z}};
    p.indices = {0, 1, 2, 0, 2, 3};
    p.normals.assign(4, glm::vec3(0, 0, 1));
    p.material = slot;
    for (const auto &v : p.positions)
      p.bounds.extend(v);
    Material m;
    m.alpha_mode = AlphaMode::Blend;
    m.base_color_factor = glm::vec4(0.0f, 0.0f, 0.0f, kAlpha);
    m.emissive_factor = kEmission[size_t(q)];
    s.materials.push_back(m);
    s.primitives.push_back(std::move(p));
    s.instances.push_back(make_instance(glm::mat4(1.0f), slot, -1, s.primitives.back().bounds));
    s.bounds.extend(s.instances.back().world_bounds);
  }
  return s;
}

test::LitSettings emission_only(int threads = 1) {
  test::LitSettings s = test::settings(W, H);
  s.threads = threads;
  s.camera.eye = glm::vec3(0.0f, 0.0f, 5.0f);
  s.camera.target = glm::vec3(0.0f);
  s.camera.znear = 0.5f;
  s.camera.zfar = 20.0f;
  s.lights = std::vector<Light>{};
  s.lights_mode = LightsMode::Replace;
  s.transparency.layers_layer = true;
  return s;
}

// back-to-front "over" of the quads, nearest `kept` only, in double.
glm::dvec4 closed_form(int kept) {
  glm::dvec3 c(0.0);
  double a = 0.0;
  for (int q = kept - 1; q >= 0; --q) {
    c = glm::dvec3(kEmission[size_t(q)]) * double(kAlpha) + c * (1.0 - kAlpha);
    a = kAlpha + a * (1.0 - kAlpha);
  }
  return {c, a};
}

void expect_everywhere(const RenderOutput &out, glm::dvec4 expected, uint32_t layers) {
  for (size_t i = 0; i < size_t(W * H); ++i) {
    for (int c = 0; c < 4; ++c)
      ASSERT_NEAR(out.beauty.rgba[size_t(c)][i], expected[c], 1e-6 * std::max(1.0, expected[c])) << "pixel " << i;
    ASSERT_EQ(out.transparent_layers[i], layers) << "pixel " << i;
  }
}

// Two coplanar BLEND quads (equal depth at every sample): the documented tie rule composites them
// in submission order, the later one over the earlier, whichever of the two comes first in the file.
TEST(Transparency, CoplanarFragmentsCompositeInSubmissionOrder) {
  for (const std::array<int, 3> order : {std::array<int, 3>{0, 1, 2}, std::array<int, 3>{1, 0, 2}}) {
    const Scene scene = stacked_quads(order, true);
    RenderStats stats;
    const RenderOutput out = render(scene, emission_only(), stats);
    // Back to front in submission order: slot 0 first, slot 2 last (on top).
    glm::dvec3 c(0.0);
    double a = 0.0;
    for (int slot = 0; slot < 3; ++slot) {
      c = glm::dvec3(kEmission[size_t(order[size_t(slot)])]) * double(kAlpha) + c * (1.0 - kAlpha);
      a = kAlpha + a * (1.0 - kAlpha);
    }
    expect_everywhere(out, {c, a}, 3);
  }
}

TEST(Transparency, StackedQuadsGiveTheClosedFormInEveryFileOrder) {
  std::array<int, 3> order = {0, 1, 2};
  Plane<float> first;
  do {
    const Scene scene = stacked_quads(order);
    RenderStats stats;
    const RenderOutput out = render(scene, emission_only(), stats);
    expect_everywhere(out, closed_form(3), 3);
    EXPECT_EQ(stats.counters.at("transparent_fragments"), uint64_t(3 * W * H));
    EXPECT_EQ(stats.counters.at("transparent_layers_max"), 3u);
    // Not just close: the same bytes whatever order the file lists the quads in.
    if (first.empty())
      first = out.beauty.rgba[0];
    else
      EXPECT_EQ(out.beauty.rgba[0], first);
  } while (std::next_permutation(order.begin(), order.end()));
}

TEST(Transparency, OpaqueSurfacesHideAndShowThroughTransparentOnes) {
  // Quad 1 (the middle one) made opaque: quad 2 behind it is hidden, quad 0 composites over it.
  Scene scene = stacked_quads({2, 0, 1});
  for (size_t i = 0; i < scene.instances.size(); ++i)
    if (scene.primitives[i].positions[0].z == -1.0f) scene.materials[i].alpha_mode = AlphaMode::Opaque;
  RenderStats stats;
  const RenderOutput out = render(scene, emission_only(), stats);
  const glm::dvec3 behind(kEmission[1]);
  const glm::dvec3 expected = glm::dvec3(kEmission[0]) * double(kAlpha) + behind * (1.0 - kAlpha);
  for (size_t i = 0; i < size_t(W * H); ++i) {
    for (int c = 0; c < 3; ++c)
      ASSERT_NEAR(out.beauty.rgba[size_t(c)][i], expected[c], 1e-6);
    ASSERT_EQ(out.beauty.rgba[3][i], 1.0f);
    ASSERT_EQ(out.transparent_layers[i], 1u);
  }
}

TEST(Transparency, KLayersKeepsTheNearestAndCountsTheDropped) {
  test::LitSettings settings = emission_only();
  settings.transparency.mode = TransparencyMode::KLayers;
  settings.transparency.k_layers = 2;
  RenderStats stats;
  const RenderOutput out = render(stacked_quads({1, 2, 0}), settings, stats);
  expect_everywhere(out, closed_form(2), 2);
  EXPECT_EQ(stats.counters.at("transparent_fragments_dropped"), uint64_t(W * H));
}

// Objects at distinct depths: sorted-by-object draws the farthest first whatever the file order,
// so parallel quads composite as exactly as per-pixel sorting does.
TEST(Transparency, SortedByObjectDrawsTheFarthestObjectFirst) {
  for (const std::array<int, 3> order : {std::array<int, 3>{0, 1, 2}, std::array<int, 3>{2, 0, 1}}) {
    test::LitSettings settings = emission_only();
    settings.transparency.mode = TransparencyMode::SortedByObject;
    RenderStats stats;
    expect_everywhere(render(stacked_quads(order), settings, stats), closed_form(3), 3);
  }
}

TEST(Transparency, SortedByObjectFollowsObjectOrderNotDepth) {
  // Two crossing quads: A tilted through B. Sorted by object (bounds centres at the same depth:
  // file order), A is drawn first everywhere, so where A is in front of B the result is wrong in
  // the way a sorting renderer's is; exact sorting composites per pixel by depth.
  Scene scene = stacked_quads({0, 1, 2});
  scene.instances.resize(2);
  scene.primitives.resize(2);
  auto &tilted = scene.primitives[0];
  tilted.positions = {{-50, -50, -2}, {50, -50, 0}, {50, 50, 0}, {-50, 50, -2}};
  tilted.bounds = {};
  for (const auto &v : tilted.positions)
    tilted.bounds.extend(v);
  scene.instances[0] = make_instance(glm::mat4(1.0f), 0, -1, tilted.bounds);
  auto &flat = scene.primitives[1];
  for (auto &v : flat.positions)
    v.z = -1.0f;
  flat.bounds = {};
  for (const auto &v : flat.positions)
    flat.bounds.extend(v);
  scene.instances[1] = make_instance(glm::mat4(1.0f), 1, -1, flat.bounds);
  const glm::dvec3 e0(kEmission[0]), e1(kEmission[1]);
  const glm::dvec3 a_over_b = e0 * 0.5 + e1 * 0.25, b_over_a = e1 * 0.5 + e0 * 0.25;

  RenderStats stats;
  const RenderOutput exact = render(scene, emission_only(), stats);
  test::LitSettings sorted_settings = emission_only();
  sorted_settings.transparency.mode = TransparencyMode::SortedByObject;
  const RenderOutput sorted = render(scene, sorted_settings, stats);
  // Right half of the image: the tilted quad is nearer (z > -1).
  const size_t right = size_t(H / 2) * W + size_t(W - 2), left = size_t(H / 2) * W + 1;
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(exact.beauty.rgba[size_t(c)][right], a_over_b[c], 1e-6);
    EXPECT_NEAR(exact.beauty.rgba[size_t(c)][left], b_over_a[c], 1e-6);
    // Sorted by object: instance 0 first (composited first, so behind) everywhere.
    EXPECT_NEAR(sorted.beauty.rgba[size_t(c)][right], b_over_a[c], 1e-6);
    EXPECT_NEAR(sorted.beauty.rgba[size_t(c)][left], b_over_a[c], 1e-6);
  }
}

TEST(Transparency, SameBytesForAnyThreadCount) {
  const Scene scene = load_gltf(test::scene_file("AlphaBlendModeTest"), {});
  test::LitSettings settings = test::settings(160, 90);
  settings.transparency.layers_layer = true;
  RenderStats stats;
  settings.threads = 1;
  const RenderOutput one = render(scene, settings, stats);
  settings.threads = 3;
  const RenderOutput three = render(scene, settings, stats);
  EXPECT_GT(*std::max_element(one.transparent_layers.begin(), one.transparent_layers.end()), 0u);
  for (int c = 0; c < 4; ++c)
    EXPECT_EQ(one.beauty.rgba[size_t(c)], three.beauty.rgba[size_t(c)]);
  EXPECT_EQ(one.transparent_layers, three.transparent_layers);
}

TEST(Transparency, FragmentMemoryLimitIsAClearError) {
  test::LitSettings settings = emission_only();
  constexpr uint64_t kFragmentBytes = 12, kFragments = 3 * W * H;
  settings.transparency.max_fragment_bytes = kFragments * kFragmentBytes; // exactly enough
  RenderStats stats;
  EXPECT_NO_THROW(render(stacked_quads({0, 1, 2}), settings, stats));
  settings.transparency.max_fragment_bytes = kFragments * kFragmentBytes - 1; // one fragment short
  try {
    render(stacked_quads({0, 1, 2}), settings, stats);
    FAIL() << "no error";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("transparency.max_fragment_bytes"), std::string::npos) << e.what();
  }
}

// AlphaBlendModeTest, checked against expectations built without the forward pass: the BLEND
// box is alpha × (the same box rendered opaque) + (1 − alpha) × (the scene without it), alpha
// read by OIIO from the texture at the pixel's uv; a MASK box shows exactly where the texture's
// alpha is above its cutoff.
TEST(Transparency, AlphaBlendModeTestMatchesIndependentExpectations) {
  const Scene scene = load_gltf(test::scene_file("AlphaBlendModeTest"), {});
  test::LitSettings settings = test::settings(960, 540);
  settings.aovs = {Layer::Id, Layer::UV, Layer::Z};
  settings.lighting.shadows = ShadowMethod::None; // the three renders differ in what casts shadows otherwise
  // The test boxes by material, and by position for the BLEND box (the BLEND decal shares its material).
  auto box = [&](const std::string &material, float x) {
    for (size_t i = 0; i < scene.instances.size(); ++i)
      if (scene.material_of(scene.primitives[size_t(scene.instances[i].primitive)]).name == material &&
          std::abs(scene.instances[i].world[3].x - x) < 1e-3f)
        return i;
    ADD_FAILURE() << "no box of " << material << " at x = " << x;
    return size_t(0);
  };
  const size_t blend_box = box("MatBlend", -1.5f);
  RenderStats stats;
  const RenderOutput actual = render(scene, settings, stats);
  Scene opaque = scene;
  for (Material &m : opaque.materials)
    m.alpha_mode = AlphaMode::Opaque;
  const RenderOutput as_opaque = render(opaque, settings, stats);
  Scene without = scene;
  without.instances.erase(without.instances.begin() + std::ptrdiff_t(blend_box));
  const RenderOutput behind = render(without, settings, stats);

  OIIO::ImageBuf texture((test::scene_file("AlphaBlendModeTest").parent_path() / "AlphaBlendLabels.png").string());
  ASSERT_TRUE(texture.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << texture.geterror();
  auto texture_alpha = [&](float u, float v) {
    float px[4];
    texture.interppixel_NDC(u - std::floor(u), v - std::floor(v), px, OIIO::ImageBuf::WrapPeriodic);
    return px[3];
  };
  // The range of alpha within +-24 texels of (u, v): wider than the mip footprint at this size, so
  // that where it is narrow dsr's trilinear lookup and this bilinear one must agree.
  const float reach = 24.0f / float(texture.spec().width);
  auto alpha_range = [&](float u, float v) {
    float lo = 1.0f, hi = 0.0f;
    for (int j = -3; j <= 3; ++j)
      for (int i = -3; i <= 3; ++i) {
        const float a = texture_alpha(u + reach * float(i) / 3.0f, v + reach * float(j) / 3.0f);
        lo = std::min(lo, a);
        hi = std::max(hi, a);
      }
    return std::pair(lo, hi);
  };
  size_t blend_checked = 0, mask_shown = 0, mask_hidden = 0;
  const float cutoffs[3] = {0.25f, 0.5f, 0.75f};
  const size_t mask_boxes[3] = {box("MatCutoff25", 0.0f), box("MatCutoffDefault", 1.5f), box("MatCutoff75", 3.0f)};
  for (size_t i = 0; i < as_opaque.gbuffer.pixel_count(); ++i) {
    const uint32_t inst = as_opaque.gbuffer.id[1][i];
    if (inst == kNoHit) continue;
    const float u = as_opaque.gbuffer.plane(Layer::UV, 0)[i], v = as_opaque.gbuffer.plane(Layer::UV, 1)[i];
    const float alpha = texture_alpha(u, v);
    const auto [lo, hi] = alpha_range(u, v);
    if (inst == blend_box) {
      const float radiance = as_opaque.beauty.rgba[1][i], background = behind.beauty.rgba[1][i];
      if (hi - lo > 0.15f || std::abs(radiance - background) < 1e-3f) continue;
      const float expected = alpha * radiance + (1.0f - alpha) * background;
      EXPECT_NEAR(actual.beauty.rgba[1][i], expected, (hi - lo + 0.01f) * std::abs(radiance - background) + 1e-5f)
          << "pixel " << i << " alpha " << alpha;
      ++blend_checked;
    }
    for (int k = 0; k < 3; ++k) {
      if (inst != mask_boxes[k] || (lo < cutoffs[k] + 0.02f && hi > cutoffs[k] - 0.02f)) continue;
      // The box's front face, not its back face seen through a cut-out.
      const bool shown = actual.gbuffer.id[1][i] == mask_boxes[k] &&
                         actual.gbuffer.plane(Layer::Z, 0)[i] == as_opaque.gbuffer.plane(Layer::Z, 0)[i];
      EXPECT_EQ(shown, alpha >= cutoffs[k]) << "pixel " << i << " alpha " << alpha << " cutoff " << cutoffs[k];
      ++(shown ? mask_shown : mask_hidden);
    }
  }
  EXPECT_GT(blend_checked, 1000u) << "BLEND pixels checked";
  EXPECT_GT(mask_shown, 1000u) << "MASK pixels shown";
  EXPECT_GT(mask_hidden, 1000u) << "MASK pixels cut out";
  EXPECT_GT(stats.counters.at("transparent_fragments"), 0u);
}

} // namespace
} // namespace dsr

namespace dsr {
namespace {

// A lit plane y = 0 and, between it and a point light at (10, 5, 0), vertical BLEND quads at
// x = 5 and 6 that the camera above the plane does not see: only their shadows reach the image.
Scene plane_behind_quads(std::vector<float> alphas) {
  Scene s;
  auto add = [&](std::vector<glm::vec3> positions, glm::vec3 normal, Material m) {
    Primitive p;
    p.positions = std::move(positions);
    p.indices = {0, 1, 2, 0, 2, 3};
    p.normals.assign(4, normal);
    p.material = int(s.materials.size());
    for (const auto &v : p.positions)
      p.bounds.extend(v);
    s.materials.push_back(m);
    s.primitives.push_back(std::move(p));
    s.instances.push_back(make_instance(glm::mat4(1.0f), int(s.primitives.size()) - 1, -1, s.primitives.back().bounds));
    s.bounds.extend(s.instances.back().world_bounds);
  };
  Material plane;
  plane.metallic_factor = 0.0f;
  add({{-20, 0, 20}, {20, 0, 20}, {20, 0, -20}, {-20, 0, -20}}, {0, 1, 0}, plane);
  for (size_t k = 0; k < alphas.size(); ++k) {
    Material glass;
    glass.alpha_mode = AlphaMode::Blend;
    glass.double_sided = true;
    glass.base_color_factor = glm::vec4(1.0f, 1.0f, 1.0f, alphas[k]);
    const float x = 5.0f + float(k);
    add({{x, 0.5f, -10}, {x, 0.5f, 10}, {x, 4.8f, 10}, {x, 4.8f, -10}}, {-1, 0, 0}, glass);
  }
  return s;
}

test::LitSettings lit_from_the_side(TransparentShadows mode) {
  test::LitSettings s = test::settings(32, 32);
  s.camera.eye = glm::vec3(-3.0f, 10.0f, 0.0f);
  s.camera.target = glm::vec3(-3.0f, 0.0f, 0.0f);
  s.camera.up = glm::vec3(0.0f, 0.0f, -1.0f);
  s.camera.yfov_degrees = 20.0f;
  Light light;
  light.type = LightType::Point;
  light.position = glm::vec3(10.0f, 5.0f, 0.0f);
  light.intensity = 100.0f;
  s.lights = std::vector<Light>{light};
  s.lights_mode = LightsMode::Replace;
  s.transparency.shadows = mode;
  s.transparency.layers_layer = true;
  return s;
}

TEST(Transparency, ShadowsThroughBlendSurfacesFollowTheSetting) {
  RenderStats stats;
  const RenderOutput open = render(plane_behind_quads({}), lit_from_the_side(TransparentShadows::Transmittance), stats);
  const RenderOutput opaque_mode =
      render(plane_behind_quads({0.5f, 0.25f}), lit_from_the_side(TransparentShadows::Opaque), stats);
  const RenderOutput transmitted =
      render(plane_behind_quads({0.5f, 0.25f}), lit_from_the_side(TransparentShadows::Transmittance), stats);
  const RenderOutput solid =
      render(plane_behind_quads({1.0f}), lit_from_the_side(TransparentShadows::Transmittance), stats);
  size_t lit = 0;
  for (size_t i = 0; i < open.beauty.rgba[0].size(); ++i) {
    ASSERT_EQ(transmitted.transparent_layers[i], 0u) << "the quads must stay out of view";
    const float l = open.beauty.rgba[0][i];
    if (l <= 1e-3f) continue;
    ++lit;
    EXPECT_EQ(opaque_mode.beauty.rgba[0][i], l) << "opaque mode: BLEND surfaces cast no shadow";
    EXPECT_NEAR(transmitted.beauty.rgba[0][i], 0.5f * 0.75f * l, 1e-6f * l) << "through alpha 0.5 and 0.25";
    EXPECT_EQ(solid.beauty.rgba[0][i], 0.0f) << "alpha 1 occludes";
  }
  EXPECT_GT(lit, 900u);
}

} // namespace
} // namespace dsr
