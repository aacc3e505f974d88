// Ray-traced shadows: an analytic shadow, no acne far from the origin or at millimetre scale,
// lights on a surface and inside a closed mesh, an alpha-MASK cut-out, thread-count determinism.
#include <bit>
#include <cmath>
#include <optional>

#include <gtest/gtest.h>
#include <hwy/targets.h>

#include "dsr/render.hpp"
#include "dsr/shading.hpp"
#include "raytrace/ray_packets.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

// Scenes of several meshes, each its own primitive, instance and material.
struct SceneBuilder {
  Scene scene;

  Material &add(std::vector<glm::vec3> positions, std::vector<uint32_t> indices, glm::mat4 world = glm::mat4(1.0f)) {
    Primitive p;
    p.positions = std::move(positions);
    p.indices = std::move(indices);
    p.material = int(scene.materials.size());
    for (const auto &v : p.positions)
      p.bounds.extend(v);
    scene.primitives.push_back(std::move(p));
    scene.materials.emplace_back();
    const int index = int(scene.primitives.size()) - 1;
    scene.instances.push_back(make_instance(world, index, -1, scene.primitives.back().bounds));
    scene.bounds.extend(scene.instances.back().world_bounds.min);
    scene.bounds.extend(scene.instances.back().world_bounds.max);
    return scene.materials.back();
  }

  // A square in the plane y = height, facing +y, split into n x n cells.
  Material &grid(glm::vec3 centre, float size, int n, glm::mat4 world = glm::mat4(1.0f)) {
    std::vector<glm::vec3> v;
    std::vector<uint32_t> idx;
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i)
        v.push_back(centre + glm::vec3(size * (float(i) / float(n) - 0.5f), 0.0f, size * (float(j) / float(n) - 0.5f)));
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
        idx.insert(idx.end(), {a, c, b, b, c, d}); // counter-clockwise seen from +y
      }
    return add(std::move(v), std::move(idx), world);
  }

  Material &sphere(glm::vec3 centre, float radius, int slices, int stacks) {
    std::vector<glm::vec3> v;
    std::vector<uint32_t> idx;
    for (int j = 0; j <= stacks; ++j) {
      const float theta = kPi<float> * float(j) / float(stacks);
      for (int i = 0; i <= slices; ++i) {
        const float phi = 2.0f * kPi<float> * float(i) / float(slices);
        v.push_back(centre + radius * glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                                -std::sin(theta) * std::sin(phi)));
      }
    }
    for (int j = 0; j < stacks; ++j)
      for (int i = 0; i < slices; ++i) {
        const uint32_t a = uint32_t(j * (slices + 1) + i), b = a + 1, c = a + uint32_t(slices + 1), d = c + 1;
        idx.insert(idx.end(), {a, c, b, b, c, d});
      }
    return add(std::move(v), std::move(idx));
  }

  // An axis-aligned box, faces outward.
  Material &box(glm::vec3 lo, glm::vec3 hi) {
    std::vector<glm::vec3> v;
    for (int k = 0; k < 8; ++k)
      v.emplace_back((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
    std::vector<uint32_t> idx = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
                                 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
    return add(std::move(v), std::move(idx));
  }
};

Light point_light(glm::vec3 position, float intensity) {
  Light l;
  l.position = position;
  l.intensity = intensity;
  return l;
}

Light directional_light(glm::vec3 direction) {
  Light l;
  l.type = LightType::Directional;
  l.direction = glm::normalize(direction);
  l.intensity = 2.0f;
  return l;
}

RenderOutput render_lit(const Scene &scene, std::vector<Light> lights, glm::vec3 eye, glm::vec3 target, bool shadows,
                        int size = 160, RenderStats *stats_out = nullptr, int threads = 2,
                        std::optional<glm::vec2> near_far = std::nullopt, bool packets = true) {
  test::LitSettings s = test::settings(size, size);
  s.lighting.shadow_packets = packets;
  if (near_far) {
    s.camera.znear = near_far->x;
    s.camera.zfar = near_far->y;
  }
  s.threads = threads;
  s.camera.eye = eye;
  s.camera.target = target;
  s.camera.up = std::abs(glm::normalize(target - eye).y) > 0.99f ? glm::vec3(0, 0, -1) : glm::vec3(0, 1, 0);
  s.lights = std::move(lights);
  s.lights_mode = LightsMode::Replace;
  s.lighting.shadows = shadows ? ShadowMethod::RayTraced : ShadowMethod::None;
  s.aovs = {Layer::P};
  RenderStats stats;
  RenderOutput out = render(scene, s, stats);
  if (stats_out) *stats_out = stats;
  return out;
}

glm::vec3 position(const RenderOutput &o, size_t i) {
  return {o.gbuffer.plane(Layer::P, 0)[i], o.gbuffer.plane(Layer::P, 1)[i], o.gbuffer.plane(Layer::P, 2)[i]};
}

TEST(Shadows, SphereOverAPlaneCastsTheShadowOfSimilarTriangles) {
  // A point light at height H above the plane y = 0, a sphere of radius r centred at height h
  // below it. The cone from the light tangent to the sphere has sin(angle) = r / (H - h), so
  // the shadow is a disc of radius R = H r / sqrt((H - h)^2 - r^2).
  const float H = 4.0f, h = 1.5f, r = 0.5f;
  const float R = H * r / std::sqrt((H - h) * (H - h) - r * r);
  SceneBuilder b;
  b.grid({0, 0, 0}, 8.0f, 8);
  b.sphere({0, h, 0}, r, 96, 48);
  constexpr int kSize = 320;
  const RenderOutput out = render_lit(b.scene, {point_light({0, H, 0}, 30.0f)}, {0, 9, 0.01f}, {0, 0, 0}, true, kSize);
  // One pixel is about 2.3 cm on the plane; the tessellated silhouette is within 0.6 mm of the
  // sphere's. Pixels more than 3 pixels from the edge must be wholly lit or wholly dark.
  const float margin = 3 * 9.0f * 2.0f * std::tan(0.5f * 45.0f * kPi<float> / 180.0f) / float(kSize);
  int inside = 0, outside = 0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (out.gbuffer.id[1][i] != 0u) continue; // plane pixels only
    const glm::vec3 p = position(out, i);
    const float rho = std::hypot(p.x, p.z);
    const float radiance = out.beauty.rgba[0][i];
    if (rho < R - margin) {
      EXPECT_EQ(radiance, 0.0f) << "lit inside the shadow at rho " << rho << " (R = " << R << ")";
      ++inside;
    } else if (rho > R + margin) {
      EXPECT_GT(radiance, 0.0f) << "dark outside the shadow at rho " << rho << " (R = " << R << ")";
      ++outside;
    }
  }
  EXPECT_GT(inside, 500); // the annulus between the sphere's silhouette and the shadow's edge
  EXPECT_GT(outside, 5000);
}

// Every lit pixel of a surface that nothing occludes must be exactly as bright as without shadows.
void expect_no_acne(const Scene &scene, const std::vector<Light> &lights, glm::vec3 eye, glm::vec3 target,
                    std::optional<glm::vec2> near_far = std::nullopt) {
  RenderStats stats;
  const RenderOutput shadowed = render_lit(scene, lights, eye, target, true, 160, &stats, 2, near_far);
  const RenderOutput unshadowed = render_lit(scene, lights, eye, target, false, 160, nullptr, 2, near_far);
  int wrong = 0, covered = 0;
  for (size_t i = 0; i < shadowed.gbuffer.pixel_count(); ++i) {
    if (!shadowed.gbuffer.covered(i)) continue;
    ++covered;
    wrong += shadowed.beauty.rgba[0][i] != unshadowed.beauty.rgba[0][i];
  }
  EXPECT_EQ(wrong, 0) << "of " << covered << " pixels";
  EXPECT_GT(covered, 10000);
  EXPECT_GT(stats.counters.at("shadow_rays_cast"), 10000u);
  EXPECT_EQ(stats.counters.at("shadow_rays_occluded"), 0u);
}

TEST(Shadows, NoAcneOnAPlane100KilometresFromTheOrigin) {
  const glm::vec3 centre(1e5f, 0.0f, -1e5f);
  SceneBuilder b;
  b.grid(centre, 200.0f, 64);
  // A sun 5 degrees above the horizon, and a point light 1 m above the plane.
  const float elevation = 5.0f * kPi<float> / 180.0f;
  const std::vector<Light> lights = {directional_light({std::cos(elevation), -std::sin(elevation), 0.0f}),
                                     point_light(centre + glm::vec3(3, 1, 2), 50.0f)};
  // Explicit near and far: 100 km out, float view depths are only good to about 1 cm, which an
  // auto-framed near plane of a few millimetres (far * 1e-5) cannot afford.
  expect_no_acne(b.scene, lights, centre + glm::vec3(0, 60, 80), centre, glm::vec2(1.0f, 1000.0f));
}

// A plane far from the origin along its own normal, tilted so that every coordinate of its points
// is large: here the offset is the 256-ulp step in every coordinate, not the near-origin one.
TEST(Shadows, NoAcneOnATiltedPlaneFarAlongItsNormal) {
  const glm::vec3 normal = glm::normalize(glm::vec3(1, 2, 1));
  const glm::vec3 centre = 2e4f * normal;
  const glm::vec3 tangent = glm::normalize(glm::cross(normal, glm::vec3(0, 0, 1)));
  const glm::mat4 world(glm::vec4(tangent, 0), glm::vec4(normal, 0), glm::vec4(glm::cross(tangent, normal), 0),
                        glm::vec4(centre, 1));
  SceneBuilder b;
  b.grid({0, 0, 0}, 200.0f, 64, world);
  const float elevation = 5.0f * kPi<float> / 180.0f;
  const std::vector<Light> lights = {directional_light(-(std::sin(elevation) * normal + std::cos(elevation) * tangent)),
                                     point_light(centre + 1.0f * normal + 3.0f * tangent, 50.0f)};
  expect_no_acne(b.scene, lights, centre + 60.0f * normal + 80.0f * glm::cross(tangent, normal), centre,
                 glm::vec2(1.0f, 1000.0f));
}

// offset_ray_origin against Wachter and Binder's rule written out in bits: int(256 n) ulps away
// from the surface in integer space, or n / 65536 for a coordinate below 1/32.
TEST(Shadows, RayOriginOffsetIsWachterAndBinders) {
  const auto bits = [](float f) { return std::bit_cast<int32_t>(f); };
  const glm::vec3 far = offset_ray_origin({1.0f, 2.0f, -3.0f}, {0.0f, 0.6f, 0.8f});
  EXPECT_EQ(far.x, 1.0f);                    // n.x = 0: unchanged
  EXPECT_EQ(bits(far.y), bits(2.0f) + 153);  // int(256 * 0.6) ulps up
  EXPECT_EQ(bits(far.z), bits(-3.0f) - 204); // int(256 * 0.8) ulps towards +z
  EXPECT_GT(far.z, -3.0f);
  const glm::vec3 near = offset_ray_origin({0.01f, -0.02f, 0.03125f}, {1.0f, 0.0f, -1.0f});
  EXPECT_EQ(near.x, 0.01f + 1.0f / 65536.0f); // below 1/32: a fixed step
  EXPECT_EQ(near.y, -0.02f);
  EXPECT_EQ(bits(near.z), bits(0.03125f) - 256); // 1/32 itself takes the ulp step
}

TEST(Shadows, NoAcneAtMillimetreScale) {
  SceneBuilder b;
  b.grid({0, 0, 0}, 0.002f, 64); // a 2 mm square at the origin
  const float elevation = 5.0f * kPi<float> / 180.0f;
  const std::vector<Light> lights = {directional_light({std::cos(elevation), -std::sin(elevation), 0.0f}),
                                     point_light({0.0002f, 0.0001f, 0.0001f}, 1e-6f)};
  expect_no_acne(b.scene, lights, {0, 0.0012f, 0.0016f}, {0, 0, 0});
}

TEST(Shadows, ALightOnASurfaceIsNotShadowedByIt) {
  // A point light lying exactly in the floor plane lights a wall standing on the floor.
  SceneBuilder b;
  b.grid({0, 0, 0}, 6.0f, 6);
  std::vector<glm::vec3> wall = {{-3, 0, -2}, {3, 0, -2}, {-3, 3, -2}, {3, 3, -2}};
  b.add(wall, {0, 1, 2, 1, 3, 2});
  const std::vector<Light> lights = {point_light({0, 0, 0}, 20.0f)};
  RenderStats stats;
  const RenderOutput shadowed = render_lit(b.scene, lights, {0, 2, 6}, {0, 1, -2}, true, 160, &stats);
  const RenderOutput unshadowed = render_lit(b.scene, lights, {0, 2, 6}, {0, 1, -2}, false);
  int wall_pixels = 0;
  for (size_t i = 0; i < shadowed.gbuffer.pixel_count(); ++i) {
    ASSERT_TRUE(std::isfinite(shadowed.beauty.rgba[0][i]));
    if (shadowed.gbuffer.id[1][i] != 1u) continue;
    ++wall_pixels;
    EXPECT_EQ(shadowed.beauty.rgba[0][i], unshadowed.beauty.rgba[0][i]) << "wall pixel " << i;
  }
  EXPECT_GT(wall_pixels, 2000);
  // The floor's pixels have the light in their plane: NoL = 0, no ray is cast for them.
  EXPECT_GT(stats.counters.at("shadow_rays_skipped_unreached"), 2000u);
}

TEST(Shadows, ALightInsideAClosedMeshLightsNothingOutside) {
  SceneBuilder b;
  b.grid({0, 0, 0}, 6.0f, 6);
  b.box({-0.5f, 0.5f, -0.5f}, {0.5f, 1.5f, 0.5f});
  RenderStats stats;
  const RenderOutput out =
      render_lit(b.scene, {point_light({0, 1, 0}, 20.0f)}, {0, 4, 5}, {0, 0, 0}, true, 160, &stats);
  int floor_pixels = 0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (out.gbuffer.id[1][i] != 0u) continue;
    ++floor_pixels;
    EXPECT_EQ(out.beauty.rgba[0][i], 0.0f) << "floor pixel " << i;
  }
  EXPECT_GT(floor_pixels, 5000);
  EXPECT_EQ(stats.counters.at("shadow_rays_occluded"), stats.counters.at("shadow_rays_cast"));
}

TEST(Shadows, AnAlphaMaskLeafCastsItsCutOutShadow) {
  // A horizontal leaf at height 1 whose alpha (COLOR_0) ramps from 0 at x = -1 to 1 at x = +1,
  // cut off at 0.5, under a light straight above: the floor is dark under x > 0 and lit under x < 0.
  SceneBuilder b;
  b.grid({0, 0, 0}, 6.0f, 6);
  Material &leaf = b.add({{-1, 1, 1}, {1, 1, 1}, {-1, 1, -1}, {1, 1, -1}}, {0, 1, 2, 1, 3, 2});
  leaf.alpha_mode = AlphaMode::Mask;
  leaf.alpha_cutoff = 0.5f;
  leaf.double_sided = true;
  b.scene.primitives[1].colors = {{1, 1, 1, 0}, {1, 1, 1, 1}, {1, 1, 1, 0}, {1, 1, 1, 1}};
  // Seen from below the leaf's height, so that the floor under it is visible.
  const RenderOutput out = render_lit(b.scene, {directional_light({0, -1, 0})}, {0, 0.6f, 4}, {0, 0, 0}, true, 200);
  int dark = 0, lit = 0;
  for (size_t i = 0; i < out.gbuffer.pixel_count(); ++i) {
    if (out.gbuffer.id[1][i] != 0u) continue;
    const glm::vec3 p = position(out, i);
    if (std::abs(p.z) > 0.95f) continue;
    if (p.x > 0.05f && p.x < 0.95f) {
      EXPECT_EQ(out.beauty.rgba[0][i], 0.0f) << "under the opaque half at x " << p.x;
      ++dark;
    } else if (p.x < -0.05f && p.x > -0.95f) {
      EXPECT_GT(out.beauty.rgba[0][i], 0.0f) << "under the cut-out half at x " << p.x;
      ++lit;
    }
  }
  EXPECT_GT(dark, 200);
  EXPECT_GT(lit, 200);
}

TEST(Shadows, IdenticalForOneAndTwoThreadsAndWithoutPackets) {
  SceneBuilder b;
  b.grid({0, 0, 0}, 8.0f, 8);
  b.sphere({0, 1.5f, 0}, 0.5f, 48, 24);
  b.box({1, 0, -1}, {2, 1, 0});
  const std::vector<Light> lights = {point_light({0, 4, 0}, 30.0f), point_light({-2, 2, 2}, 10.0f),
                                     directional_light({1, -1, -0.5f})};
  const RenderOutput one = render_lit(b.scene, lights, {3, 5, 6}, {0, 0, 0}, true, 160, nullptr, 1);
  const RenderOutput two = render_lit(b.scene, lights, {3, 5, 6}, {0, 0, 0}, true, 160, nullptr, 2);
  // rtcOccluded1 per ray instead of rtcOccluded16 packets: the same answers.
  const RenderOutput single =
      render_lit(b.scene, lights, {3, 5, 6}, {0, 0, 0}, true, 160, nullptr, 2, std::nullopt, false);
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(one.beauty.rgba[size_t(c)], two.beauty.rgba[size_t(c)]) << "channel " << c;
    EXPECT_EQ(single.beauty.rgba[size_t(c)], two.beauty.rgba[size_t(c)]) << "channel " << c;
  }
}

// The shading stage makes a tile's packets once and traces them again for each light, with new
// directions and segments from the same origins: that relies on Embree writing tfar alone, so that
// a traced packet keeps the time, mask, id and flags it was made with and answers a second
// query as a new packet does.
// Through BLEND surfaces a shadow ray's light is scaled by the product of (1 - alpha), multiplied
// in increasing order of alpha whatever order Embree meets them in: for alphas 0.1, 0.3, 0.7 the
// float products of the two orders differ in the last bit. Each lane's quads come in a different
// order along its ray; lane 12 crosses each quad through the edge its two triangles share, and
// crosses each surface once all the same.
TEST(Shadows, TransmittanceIsTheProductInIncreasingOrderOfAlpha) {
  SceneBuilder b;
  const float alphas[3] = {0.7f, 0.1f, 0.3f}; // the quads at x = 1, 2, 3
  for (int k = 0; k < 3; ++k) {
    const float x = float(k + 1);
    Material &m = b.add({{x, -1, -1}, {x, 1, -1}, {x, 1, 1}, {x, -1, 1}}, {0, 1, 2, 0, 2, 3});
    m.alpha_mode = AlphaMode::Blend;
    m.double_sided = true;
    m.base_color_factor.a = alphas[k];
  }
  RaySceneStats stats;
  const RayScene rays(b.scene, stats, true);
  OcclusionPacket p;
  for (int i = 0; i < 16; ++i) {
    const bool backwards = i % 2 == 1; // from x = 4 towards -x: the quads in the other order
    p.origin[0][i] = backwards ? 4.0f : 0.0f;
    p.origin[1][i] = -0.5f + float(i) / 16.0f;
    p.origin[2][i] = 0.25f; // lane 12 (y = 0.25) runs exactly along the quads' diagonals y = z
    p.direction[0][i] = backwards ? -1.0f : 1.0f;
    p.direction[1][i] = p.direction[2][i] = 0.0f;
    p.tnear[i] = 0.0f;
    p.tfar[i] = 4.0f;
    p.valid[i] = -1;
  }
  OcclusionPacket *packets[] = {&p};
  trace_occlusion(rays, packets);
  const float increasing = ((1.0f * (1.0f - 0.1f)) * (1.0f - 0.3f)) * (1.0f - 0.7f);
  const float decreasing = ((1.0f * (1.0f - 0.7f)) * (1.0f - 0.3f)) * (1.0f - 0.1f);
  ASSERT_NE(increasing, decreasing);
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(p.occluded[i], 0) << "lane " << i;
    EXPECT_EQ(p.transmittance[i], increasing) << "lane " << i;
  }
  // One mesh (one instance) folded into two parallel sheets: a ray crosses it twice, at two
  // distances, and is attenuated twice.
  SceneBuilder folded;
  Material &m =
      folded.add({{1, -1, -1}, {1, 1, -1}, {1, 1, 1}, {1, -1, 1}, {2, -1, -1}, {2, 1, -1}, {2, 1, 1}, {2, -1, 1}},
                 {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7});
  m.alpha_mode = AlphaMode::Blend;
  m.double_sided = true;
  m.base_color_factor.a = 0.5f;
  const RayScene twice(folded.scene, stats, true);
  trace_occlusion(twice, packets);
  for (int i = 0; i < 16; ++i)
    EXPECT_EQ(p.transmittance[i], 0.25f) << "lane " << i;
}

TEST(Shadows, APacketTracedAgainAnswersAsANewOne) {
  SceneBuilder b;
  b.box({-1, -1, -1}, {1, 1, 1});
  RaySceneStats stats;
  const RayScene rays(b.scene, stats);
  // Rays from x = -3 toward +x: lanes 0-7 at heights inside the box, 8-15 above it.
  const auto aim = [](OcclusionPacket &p, float dx, float dy) {
    for (int i = 0; i < 16; ++i) {
      p.origin[0][i] = -3.0f;
      p.origin[1][i] = i < 8 ? 0.1f * float(i) - 0.2f : 1.2f + 0.05f * float(i - 8);
      p.origin[2][i] = 0.0f;
      p.tnear[i] = 0.0f;
      const glm::vec3 d = glm::normalize(glm::vec3(dx, dy, 0.0f));
      p.direction[0][i] = d.x;
      p.direction[1][i] = d.y;
      p.direction[2][i] = d.z;
      p.tfar[i] = 10.0f;
      p.valid[i] = -1;
    }
  };
  OcclusionPacket reused, fresh;
  aim(reused, 1.0f, 0.0f);
  OcclusionPacket *first[] = {&reused};
  trace_occlusion(rays, first);
  for (int i = 0; i < 16; ++i)
    EXPECT_EQ(reused.occluded[i], i < 8 ? 1 : 0) << "lane " << i;
  // Aimed down, every lane meets the box's face x = -1 (at heights -0.8 to 0.95).
  aim(reused, 1.0f, -0.3f);
  aim(fresh, 1.0f, -0.3f);
  OcclusionPacket *second[] = {&reused, &fresh};
  trace_occlusion(rays, second);
  const OcclusionPacket made{};
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(fresh.occluded[i], 1) << "lane " << i;
    EXPECT_EQ(reused.occluded[i], 1) << "lane " << i;
    EXPECT_EQ(reused.time[i], made.time[i]);
    EXPECT_EQ(reused.mask[i], made.mask[i]);
    EXPECT_EQ(reused.id[i], made.id[i]);
    EXPECT_EQ(reused.flags[i], made.flags[i]);
  }
}

// Shadow rays are made by the SIMD kernel: the same rays, and so the same image, on AVX2 and
// AVX-512 (each target this CPU supports).
TEST(Shadows, IdenticalForEverySimdTarget) {
  std::vector<int64_t> targets;
  for (int64_t target : hwy::SupportedAndGeneratedTargets())
    if (target <= HWY_AVX2) targets.push_back(target);
  DSR_NEED_TWO_SIMD_TARGETS(targets.size(), shading_simd_target());
  SceneBuilder b;
  b.grid({0, 0, 0}, 8.0f, 8);
  b.sphere({0, 1.5f, 0}, 0.5f, 48, 24);
  const std::vector<Light> lights = {point_light({0, 4, 0}, 30.0f), point_light({-2, 2, 2}, 10.0f),
                                     directional_light({1, -1, -0.5f})};
  std::vector<RenderOutput> images;
  for (int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    images.push_back(render_lit(b.scene, lights, {3, 5, 6}, {0, 0, 0}, true));
  }
  hwy::SetSupportedTargetsForTest(0);
  for (size_t k = 1; k < images.size(); ++k)
    for (int c = 0; c < 4; ++c)
      EXPECT_EQ(images[k].beauty.rgba[size_t(c)], images[0].beauty.rgba[size_t(c)])
          << hwy::TargetName(targets[k]) << " and " << hwy::TargetName(targets[0]) << " differ in channel " << c;
}

} // namespace
} // namespace dsr
